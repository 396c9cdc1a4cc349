#include "core/features/samples.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>
#include <unordered_map>

#include "core/data/number_text.hpp"
#include "core/random.hpp"

namespace lanecast::core {

void SampleSet::append(const SampleSet& other) {
  info.insert(info.end(), other.info.begin(), other.info.end());
  features.insert(features.end(), other.features.begin(), other.features.end());
}

SampleSet SampleSet::subset(const std::vector<std::size_t>& indexes) const {
  SampleSet out;
  out.spec = spec;
  out.info.reserve(indexes.size());
  out.features.reserve(indexes.size() * row_size());
  for (std::size_t i : indexes) {
    out.info.push_back(info[i]);
    out.features.insert(out.features.end(), row(i), row(i) + row_size());
  }
  return out;
}

std::size_t SampleSet::count_label(int label) const {
  return static_cast<std::size_t>(std::count_if(
      info.begin(), info.end(), [&](const SampleInfo& s) { return s.label == label; }));
}

Manoeuvre manoeuvre_of(int from_lane, int to_lane, int driving_direction) {
  if (from_lane == to_lane) return Manoeuvre::kKeep;
  const bool higher = to_lane > from_lane;
  // Direction 1 moves towards -x: its left is +y, the higher lane id.
  const bool left = driving_direction == 1 ? higher : !higher;
  return left ? Manoeuvre::kLeft : Manoeuvre::kRight;
}

std::vector<LaneChange> find_lane_changes(const Recording& recording) {
  std::vector<LaneChange> changes;
  for (const TrackMeta& track : recording.tracks) {
    const std::span<const TrackRow> rows = recording.track_rows(track.id);
    for (std::size_t i = 1; i < rows.size(); ++i) {
      if (rows[i].lane_id != rows[i - 1].lane_id) {
        changes.push_back(
            {track.id, rows[i].frame, rows[i - 1].lane_id, rows[i].lane_id,
             manoeuvre_of(rows[i - 1].lane_id, rows[i].lane_id, track.driving_direction)});
      }
    }
  }
  return changes;
}

namespace {

struct Candidate {
  int vehicle_id = 0;
  int end_frame = 0;
  double end_x_m = 0.0;
};

constexpr int kPositionBins = 10;

// Lane-keeping windows drawn so that their positions along the road are spread like those of the
// lane-change windows (pitfall: LK windows from track starts sit elsewhere on the road), preferring
// distinct vehicles.
std::vector<Candidate> draw_keeping(std::vector<Candidate> candidates,
                                    const std::vector<SampleInfo>& changes, std::size_t target,
                                    double x_lo, double x_hi, Rng& rng) {
  auto bin_of = [&](double x) {
    const double t = x_hi > x_lo ? (x - x_lo) / (x_hi - x_lo) : 0.0;
    return std::clamp(static_cast<int>(t * kPositionBins), 0, kPositionBins - 1);
  };
  rng.shuffle(candidates);
  // Within the shuffled order, a vehicle's first candidate goes before its second, and so on.
  std::unordered_map<int, int> seen;
  std::vector<std::pair<int, std::size_t>> rank(candidates.size());
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    rank[i] = {seen[candidates[i].vehicle_id]++, i};
  }
  std::stable_sort(rank.begin(), rank.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::vector<Candidate>> pools(kPositionBins);
  for (const auto& [r, i] : rank)
    pools[static_cast<std::size_t>(bin_of(candidates[i].end_x_m))].push_back(candidates[i]);
  for (auto& pool : pools) std::reverse(pool.begin(), pool.end());  // take from the back

  std::vector<int> change_bins;
  change_bins.reserve(changes.size());
  for (const SampleInfo& s : changes) change_bins.push_back(bin_of(s.end_x_m));
  rng.shuffle(change_bins);

  std::vector<Candidate> drawn;
  for (std::size_t k = 0; k < target && !change_bins.empty(); ++k) {
    const int want = change_bins[k % change_bins.size()];
    // The wanted bin, else the nearest bin that still has candidates.
    int chosen = -1;
    for (int d = 0; d < kPositionBins && chosen < 0; ++d) {
      for (int b : {want - d, want + d}) {
        if (b >= 0 && b < kPositionBins && !pools[static_cast<std::size_t>(b)].empty()) {
          chosen = b;
          break;
        }
      }
    }
    if (chosen < 0) break;  // no candidates left anywhere
    auto& pool = pools[static_cast<std::size_t>(chosen)];
    drawn.push_back(pool.back());
    pool.pop_back();
  }
  return drawn;
}

}  // namespace

namespace {

// The early-warning windows of one recording (SampleOptions::warning_horizon_s).
SampleSet extract_warning_samples(const Recording& recording, const SampleOptions& options) {
  const FeatureSpec& spec = options.spec;
  const int fps = recording.meta.frame_rate;
  const int horizon = static_cast<int>(std::lround(options.warning_horizon_s * fps));
  const int after = static_cast<int>(std::lround(options.warning_after_s * fps));
  const int stride = std::max(1, options.keep_stride_frames);
  std::unordered_map<int, std::vector<LaneChange>> changes;
  for (const LaneChange& lc : find_lane_changes(recording)) changes[lc.vehicle_id].push_back(lc);
  const RecordingScenes scenes(recording, options.roles, options.view_range_m,
                               options.view_field_of_view_deg);
  SampleSet out;
  out.spec = spec;
  std::vector<float> window(out.row_size());
  for (const TrackMeta& track : recording.tracks) {
    const std::vector<LaneChange>& own = changes[track.id];
    const int first_end = track.initial_frame + spec.history_needed() - 1;
    for (int end = (first_end + stride - 1) / stride * stride; end <= track.final_frame;
         end += stride) {
      const LaneChange* next = nullptr;
      bool just_after = false;
      for (const LaneChange& lc : own) {
        if (lc.frame > end && next == nullptr) next = &lc;
        if (lc.frame <= end && end - lc.frame <= after) just_after = true;
      }
      const bool change = next != nullptr && next->frame - end <= horizon;
      if (just_after || (!change && track.final_frame - end < horizon)) continue;
      if (!scenes.encode_window(spec, track.id, end, window)) continue;
      SampleInfo info;
      info.recording_id = recording.meta.id;
      info.vehicle_id = track.id;
      info.end_frame = end;
      info.label = change ? 1 : 0;
      info.lane_change_frame = change ? next->frame : 0;
      info.manoeuvre = change ? next->manoeuvre : Manoeuvre::kKeep;
      info.crossing_in_s = change ? static_cast<double>(next->frame - end) / fps : 0.0;
      info.end_x_m = recording.row_at(track.id, end)->centre_x_m();
      out.info.push_back(info);
      out.features.insert(out.features.end(), window.begin(), window.end());
    }
  }
  return out;
}

}  // namespace

namespace {

Status check_sample_options(const SampleOptions& options) {
  if (!(options.warning_horizon_s >= 0.0) || options.warning_horizon_s > 60.0 ||
      !(options.warning_after_s >= 0.0)) {
    return Status::invalid_argument(
        "sample options: expected a warning horizon in [0, 60] s and a time after >= 0");
  }
  if (options.warning_horizon_s > 0.0) {
    if (options.keep_stride_frames < 0) {
      return Status::invalid_argument("sample options: strides must be >= 0");
    }
    return Status::ok();
  }
  if (!(options.keep_per_change >= 0.0) || options.keep_stride_frames < 0 ||
      !(options.keep_clearance_after_s >= 0.0) || !(options.keep_clearance_before_s >= 0.0)) {
    return Status::invalid_argument("sample options: ratios, strides and clearances must be >= 0");
  }
  return Status::ok();
}

// Lane changes: the window ends at f_lc (or f_lc - 1), minus the horizon, and holds no earlier
// lane change.
std::vector<SampleInfo> lane_change_windows(const Recording& recording, const FeatureSpec& spec) {
  const int n = spec.span_frames();  // frames from the first of a window to its last
  const int horizon_frames =
      static_cast<int>(std::lround(spec.horizon_s * recording.meta.frame_rate));
  std::vector<SampleInfo> out;
  for (const LaneChange& lc : find_lane_changes(recording)) {
    const TrackMeta& track = recording.track(lc.vehicle_id);
    const int end =
        lc.frame - (spec.window_end == WindowEnd::kBeforeCrossing ? 1 : 0) - horizon_frames;
    const int first = end - n + 1;
    if (first < track.initial_frame || end > track.final_frame) continue;
    bool clean = true;
    for (int f = first; f <= std::min(end, lc.frame - 1); ++f) {
      clean = clean && recording.row_at(lc.vehicle_id, f)->lane_id == lc.from_lane;
    }
    if (!clean) continue;
    SampleInfo info;
    info.recording_id = recording.meta.id;
    info.vehicle_id = lc.vehicle_id;
    info.end_frame = end;
    info.lane_change_frame = lc.frame;
    info.label = 1;
    info.manoeuvre = lc.manoeuvre;
    info.end_x_m = recording.row_at(lc.vehicle_id, end)->centre_x_m();
    out.push_back(info);
  }
  return out;
}

// Lane-keeping candidates, one every `stride` frames: in one lane from the `before` clearance
// ahead of the window to the `after` clearance past it. Also the recording's span of x.
std::vector<Candidate> keeping_candidates(const Recording& recording, int n, int stride,
                                          int before_frames, int after_frames, double& x_lo,
                                          double& x_hi) {
  std::vector<Candidate> candidates;
  x_lo = std::numeric_limits<double>::infinity();
  x_hi = -x_lo;
  for (const TrackMeta& track : recording.tracks) {
    const std::span<const TrackRow> rows = recording.track_rows(track.id);
    for (const TrackRow& r : rows) {
      x_lo = std::min(x_lo, r.centre_x_m());
      x_hi = std::max(x_hi, r.centre_x_m());
    }
    std::size_t a = 0;
    while (a < rows.size()) {
      std::size_t b = a;
      while (b + 1 < rows.size() && rows[b + 1].lane_id == rows[a].lane_id) ++b;
      // Constant lane over rows[a..b].
      const int seg_first = rows[a].frame + (a > 0 ? before_frames : 0);
      const int lo = seg_first + n - 1;
      const int hi = rows[b].frame - after_frames;
      for (int e = (lo + stride - 1) / stride * stride; e <= hi; e += stride) {
        candidates.push_back({track.id, e, recording.row_at(track.id, e)->centre_x_m()});
      }
      a = b + 1;
    }
  }
  return candidates;
}

// The lane-keeping windows: every candidate with a stride, else `keep_per_change` per lane change
// drawn from them (draw_keeping), in order of vehicle and frame.
std::vector<Candidate> choose_keeping(const Recording& recording, const SampleOptions& options,
                                      const std::vector<SampleInfo>& changes) {
  const int fps = recording.meta.frame_rate;
  const int n = options.spec.span_frames();
  const int stride = options.keep_stride_frames > 0 ? options.keep_stride_frames : fps;
  double x_lo = 0.0;
  double x_hi = 0.0;
  std::vector<Candidate> candidates = keeping_candidates(
      recording, n, stride, static_cast<int>(std::lround(options.keep_clearance_before_s * fps)),
      static_cast<int>(std::lround(options.keep_clearance_after_s * fps)), x_lo, x_hi);
  if (options.keep_stride_frames > 0) return candidates;
  const auto recording_salt = static_cast<std::uint64_t>(static_cast<unsigned>(recording.meta.id));
  Rng rng(options.seed * std::uint64_t{0x9e3779b97f4a7c15} + recording_salt);
  const auto target = static_cast<std::size_t>(
      std::llround(options.keep_per_change * static_cast<double>(changes.size())));
  std::vector<Candidate> keeping =
      draw_keeping(std::move(candidates), changes, target, x_lo, x_hi, rng);
  std::sort(keeping.begin(), keeping.end(), [](const Candidate& a, const Candidate& b) {
    return std::make_pair(a.vehicle_id, a.end_frame) < std::make_pair(b.vehicle_id, b.end_frame);
  });
  return keeping;
}

}  // namespace

Result<SampleSet> extract_samples(const Recording& recording, const SampleOptions& options) {
  const FeatureSpec& spec = options.spec;
  LANECAST_RETURN_IF_ERROR(spec.validate());
  LANECAST_RETURN_IF_ERROR(check_sample_options(options));
  if (options.warning_horizon_s > 0.0) return extract_warning_samples(recording, options);

  const RecordingScenes scenes(recording, options.roles, options.view_range_m,
                               options.view_field_of_view_deg);
  SampleSet out;
  out.spec = spec;
  std::vector<float> window(out.row_size());
  auto add = [&](const SampleInfo& info) {
    if (!scenes.encode_window(spec, info.vehicle_id, info.end_frame, window)) return;
    out.info.push_back(info);
    out.features.insert(out.features.end(), window.begin(), window.end());
  };
  for (const SampleInfo& info : lane_change_windows(recording, spec)) add(info);
  const std::vector<SampleInfo> change_info = out.info;
  for (const Candidate& c : choose_keeping(recording, options, change_info)) {
    SampleInfo info;
    info.recording_id = recording.meta.id;
    info.vehicle_id = c.vehicle_id;
    info.end_frame = c.end_frame;
    info.label = 0;
    info.end_x_m = c.end_x_m;
    add(info);
  }
  return out;
}

Result<SampleSet> extract_samples(const std::vector<const Recording*>& recordings,
                                  const SampleOptions& options) {
  SampleSet all;
  all.spec = options.spec;
  for (const Recording* r : recordings) {
    Result<SampleSet> one = extract_samples(*r, options);
    if (!one) return one.status().with_context("recording " + std::to_string(r->meta.id));
    all.append(*one);
  }
  if (all.count_label(1) == 0) {
    if (options.warning_horizon_s > 0.0) {
      return Status::failed_precondition("no window of " + std::to_string(options.spec.frames) +
                                         " frames in the data ends within " +
                                         std::to_string(options.warning_horizon_s) +
                                         " s before a crossing");
    }
    return Status::failed_precondition(
        "no lane change in the data fits a window of " + std::to_string(options.spec.frames) +
        " frames ending " + std::to_string(options.spec.horizon_s) + " s before the crossing");
  }
  return all;
}

bool parse_split_kind(std::string_view name, SplitKind& out) {
  if (name == "recording") {
    out = SplitKind::kRecording;
  } else if (name == "random") {
    out = SplitKind::kRandom;
  } else {
    return false;
  }
  return true;
}

namespace {

// The split by recording of SplitOptions' explicit lists.
Result<Split> split_by_listed_recordings(const SampleSet& samples, const std::vector<int>& ids,
                                         const SplitOptions& options) {
  const std::set<int> present(ids.begin(), ids.end());
  const std::set<int> test(options.test_recordings.begin(), options.test_recordings.end());
  const std::set<int> val(options.validation_recordings.begin(),
                          options.validation_recordings.end());
  for (const auto& [name, listed] : {std::pair{"test", &test}, {"validation", &val}}) {
    for (int id : *listed) {
      if (!present.count(id)) {
        return Status::failed_precondition(std::string(name) + " recording " + std::to_string(id) +
                                           " is not in the data");
      }
      if (std::string_view(name) == "test" && val.count(id)) {
        return Status::invalid_argument("recording " + std::to_string(id) +
                                        " is listed for both validation and test");
      }
    }
  }
  Split split;
  split.test_recordings.assign(test.begin(), test.end());
  split.validation_recordings.assign(val.begin(), val.end());
  for (int id : ids) {
    if (!test.count(id) && !val.count(id)) split.train_recordings.push_back(id);
  }
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const int r = samples.info[i].recording_id;
    (test.count(r) ? split.test : val.count(r) ? split.validation : split.train).push_back(i);
  }
  if (split.train.empty()) return Status::failed_precondition("the training split is empty");
  return split;
}

}  // namespace

Result<Split> split_samples(const SampleSet& samples, const SplitOptions& options) {
  const double sum = options.train + options.validation + options.test;
  if (!(options.train > 0.0) || options.validation < 0.0 || options.test < 0.0 ||
      std::abs(sum - 1.0) > 1e-6) {
    return Status::invalid_argument(
        "split fractions: expected train > 0, validation >= 0, test >= 0 summing to 1");
  }
  Rng rng(options.seed ^ 0x5bd1e995ULL);
  Split split;
  auto count_of = [](double fraction, std::size_t n) {
    if (fraction <= 0.0) return std::size_t{0};
    return std::max<std::size_t>(
        1, static_cast<std::size_t>(std::llround(fraction * static_cast<double>(n))));
  };
  if (options.kind == SplitKind::kRecording) {
    std::vector<int> ids;
    for (const SampleInfo& s : samples.info) ids.push_back(s.recording_id);
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    if (!options.test_recordings.empty() || !options.validation_recordings.empty()) {
      return split_by_listed_recordings(samples, ids, options);
    }
    const std::size_t n_test = count_of(options.test, ids.size());
    const std::size_t n_val = count_of(options.validation, ids.size());
    if (n_test + n_val >= ids.size()) {
      return Status::failed_precondition(
          "a split by recording needs more recordings than its validation and test parts take: "
          "got " +
          std::to_string(ids.size()) + " recording(s), need at least " +
          std::to_string(n_test + n_val + 1) + " (or split at random)");
    }
    rng.shuffle(ids);
    split.test_recordings.assign(ids.begin(), ids.begin() + static_cast<std::ptrdiff_t>(n_test));
    split.validation_recordings.assign(ids.begin() + static_cast<std::ptrdiff_t>(n_test),
                                       ids.begin() + static_cast<std::ptrdiff_t>(n_test + n_val));
    split.train_recordings.assign(ids.begin() + static_cast<std::ptrdiff_t>(n_test + n_val),
                                  ids.end());
    for (auto* v :
         {&split.test_recordings, &split.validation_recordings, &split.train_recordings}) {
      std::sort(v->begin(), v->end());
    }
    const std::set<int> test(split.test_recordings.begin(), split.test_recordings.end());
    const std::set<int> val(split.validation_recordings.begin(), split.validation_recordings.end());
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const int r = samples.info[i].recording_id;
      (test.count(r) ? split.test : val.count(r) ? split.validation : split.train).push_back(i);
    }
  } else {
    std::vector<std::size_t> order(samples.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    rng.shuffle(order);
    const std::size_t n_test = count_of(options.test, order.size());
    const std::size_t n_val = count_of(options.validation, order.size());
    if (n_test + n_val >= order.size()) {
      return Status::failed_precondition("too few samples (" + std::to_string(order.size()) +
                                         ") to split into train, validation and test");
    }
    split.test.assign(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(n_test));
    split.validation.assign(order.begin() + static_cast<std::ptrdiff_t>(n_test),
                            order.begin() + static_cast<std::ptrdiff_t>(n_test + n_val));
    split.train.assign(order.begin() + static_cast<std::ptrdiff_t>(n_test + n_val), order.end());
    for (auto* v : {&split.test, &split.validation, &split.train}) std::sort(v->begin(), v->end());
  }
  if (split.train.empty()) return Status::failed_precondition("the training split is empty");
  return split;
}

std::string format_samples_csv(const SampleSet& samples) {
  std::string out = "label,recording,vehicle,end_frame,lane_change_frame,manoeuvre";
  const std::vector<std::string> names = samples.spec.feature_names();
  const int n = samples.spec.frames;
  for (int t = 0; t < n; ++t) {
    for (const std::string& name : names) {
      out += ",t" + std::to_string(t - (n - 1)) + "." + name;
    }
  }
  out += '\n';
  static constexpr std::array<std::string_view, 3> kManoeuvres = {"keep", "left", "right"};
  char buffer[32];
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const SampleInfo& s = samples.info[i];
    append_int(out, s.label);
    out += ',';
    append_int(out, s.recording_id);
    out += ',';
    append_int(out, s.vehicle_id);
    out += ',';
    append_int(out, s.end_frame);
    out += ',';
    append_int(out, s.lane_change_frame);
    out += ',';
    out += kManoeuvres[static_cast<std::size_t>(s.manoeuvre)];
    const float* row = samples.row(i);
    for (std::size_t k = 0; k < samples.row_size(); ++k) {
      out += ',';
      const auto r = std::to_chars(buffer, buffer + sizeof buffer, row[k]);
      out.append(buffer, r.ptr);
    }
    out += '\n';
  }
  return out;
}

}  // namespace lanecast::core
