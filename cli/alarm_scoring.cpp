#include "cli/alarm_scoring.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "cli/dataset.hpp"
#include "core/data/number_text.hpp"
#include "core/roles/lanes.hpp"

namespace lanecast::cli {

namespace {

constexpr std::size_t kFramesPerForward = 512;

// The rule of `shape` at on threshold `on`.
core::DecisionRule scaled(const core::DecisionRule& shape, double on) {
  core::DecisionRule rule = shape;
  rule.on_threshold = on;
  rule.off_threshold = on * shape.off_threshold / shape.on_threshold;
  return rule;
}

// The rule of `shape` at the highest threshold where `reaches` holds, for a `reaches` that holds
// below some threshold and not above it (bisection); `shape` itself where it never holds.
template <typename Reaches>
core::DecisionRule highest_threshold(const core::DecisionRule& shape, const Reaches& reaches) {
  double lo = 1e-4;
  double hi = 1.0 - 1e-6;
  if (!reaches(lo)) return shape;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (reaches(mid) ? lo : hi) = mid;
  }
  return scaled(shape, lo);
}

}  // namespace

RecordingScores frame_scores(const core::Recording& recording, const core::FeatureSpec& spec,
                             core::RoleSource roles, double view_range_m,
                             double view_field_of_view_deg, const WindowScorer& score) {
  const core::RecordingScenes scenes(recording, roles, view_range_m, view_field_of_view_deg);
  const auto row = static_cast<std::size_t>(spec.features_per_window());
  std::vector<float> windows(kFramesPerForward * row);
  RecordingScores out;
  out.recording = &recording;
  for (const core::TrackMeta& track : recording.tracks) {
    VehicleScores v;
    v.vehicle_id = track.id;
    v.first_frame = track.initial_frame + spec.history_needed() - 1;
    for (int start = v.first_frame; start <= track.final_frame;
         start += static_cast<int>(kFramesPerForward)) {
      const auto n = static_cast<std::size_t>(
          std::min<int>(static_cast<int>(kFramesPerForward), track.final_frame - start + 1));
      for (std::size_t i = 0; i < n; ++i) {
        scenes.encode_window(spec, track.id, start + static_cast<int>(i),
                             std::span<float>(windows).subspan(i * row, row));
      }
      v.scores.resize(v.scores.size() + n);
      v.sides.resize(v.scores.size(), core::Side::kUnknown);
      v.seconds.resize(v.scores.size(), std::numeric_limits<float>::quiet_NaN());
      const std::size_t at = v.scores.size() - n;
      score(windows.data(), n, {v.scores.data() + at, v.sides.data() + at, v.seconds.data() + at});
    }
    if (!v.scores.empty()) out.vehicles.push_back(std::move(v));
  }
  return out;
}

RecordingScores model_scores(const core::Model& model, const core::Recording& recording,
                             core::RoleSource roles, double view_range_m,
                             double view_field_of_view_deg) {
  const auto outputs = static_cast<std::size_t>(model.num_outputs());
  core::LstmWorkspace workspace =
      model.make_workspace(static_cast<Eigen::Index>(kFramesPerForward));
  std::vector<float> probabilities(kFramesPerForward * outputs);
  return frame_scores(
      recording, model.spec(), roles, view_range_m, view_field_of_view_deg,
      [&](const float* windows, std::size_t n, const WindowOutputs& out) {
        model.predict(windows, static_cast<Eigen::Index>(n), workspace, probabilities.data());
        for (std::size_t i = 0; i < n; ++i) {
          const float* row = probabilities.data() + i * outputs;
          out.scores[i] = model.change_probability(row);
          if (model.num_classes() == 3)
            out.sides[i] = core::side_of(static_cast<double>(row[1]), static_cast<double>(row[2]));
          out.seconds[i] = model.seconds_to_crossing(row);
        }
      });
}

std::vector<RecordingScores> scores_of(const core::Model& model,
                                       const std::vector<const core::Recording*>& recordings,
                                       const core::SensingProfile& sensing) {
  std::vector<RecordingScores> scores;
  for (const core::Recording* r : recordings) {
    scores.push_back(model_scores(model, *r, core::RoleSource::kRecorded, sensing.range_m,
                                  sensing.field_of_view_deg));
  }
  return scores;
}

std::vector<float> score_samples(const core::Model& model, const core::SampleSet& samples) {
  std::vector<float> scores(samples.size());
  constexpr std::size_t kBatch = 256;
  core::LstmWorkspace ws = model.make_workspace(kBatch);
  const auto k = static_cast<std::size_t>(model.num_outputs());
  std::vector<float> out(kBatch * k);
  for (std::size_t start = 0; start < samples.size(); start += kBatch) {
    const std::size_t n = std::min(kBatch, samples.size() - start);
    model.predict(samples.row(start), static_cast<Eigen::Index>(n), ws, out.data());
    for (std::size_t i = 0; i < n; ++i)
      scores[start + i] = model.change_probability(out.data() + i * k);
  }
  return scores;
}

const char* baseline_name(Baseline b) {
  return b == Baseline::kLateralSpeed ? "lateral speed threshold" : "lateral offset threshold";
}

RecordingScores baseline_scores(Baseline baseline, const core::Recording& recording,
                                int history_frames) {
  const core::LaneGeometry lanes(recording.meta);
  RecordingScores out;
  out.recording = &recording;
  for (const core::TrackMeta& track : recording.tracks) {
    VehicleScores v;
    v.vehicle_id = track.id;
    v.first_frame = track.initial_frame + history_frames - 1;
    for (const core::TrackRow& r : recording.track_rows(track.id)) {
      if (r.frame < v.first_frame) continue;
      const double s = baseline == Baseline::kLateralSpeed
                           ? std::abs(r.y_velocity_mps)
                           : std::abs(core::lane_offset_left_m(lanes, r.lane_id, r.centre_y_m(),
                                                               track.driving_direction));
      v.scores.push_back(static_cast<float>(s / (s + 1.0)));
    }
    if (!v.scores.empty()) out.vehicles.push_back(std::move(v));
  }
  return out;
}

std::vector<RecordingScores> baseline_scores_of(
    Baseline baseline, const std::vector<const core::Recording*>& recordings,
    const core::FeatureSpec& spec) {
  std::vector<RecordingScores> out;
  for (const core::Recording* r : recordings)
    out.push_back(baseline_scores(baseline, *r, spec.history_needed()));
  return out;
}

double baseline_value(double score) { return score / (1.0 - score); }

nlohmann::json rule_json(const core::DecisionRule& rule) {
  return {{"threshold", rule.on_threshold},
          {"off_threshold", rule.off_threshold},
          {"k", rule.k},
          {"n", rule.n},
          {"release", rule.release}};
}

std::string rule_text(const core::DecisionRule& rule) {
  std::string t = core::format_text("on %.3f, off %.3f, %d of %d frames", rule.on_threshold,
                                    rule.off_threshold, rule.k, rule.n);
  if (rule.release > 1) t += core::format_text(", ends after %d frames below off", rule.release);
  return t;
}

core::AlarmReport judge(const std::vector<RecordingScores>& scores, const core::DecisionRule& rule,
                        const core::AlarmOptions& options) {
  core::AlarmReport report;
  std::vector<core::AlarmTrack> tracks;
  for (const RecordingScores& r : scores) {
    tracks.clear();
    for (const VehicleScores& v : r.vehicles) {
      tracks.push_back(
          core::alarm_track(v.vehicle_id, v.first_frame, v.scores, rule, v.sides, v.seconds));
    }
    report.append(core::judge_alarms(*r.recording, tracks, options));
  }
  return report;
}

core::DecisionRule rule_for_recall(const std::vector<RecordingScores>& scores,
                                   const core::DecisionRule& shape, double recall,
                                   double min_lead_s) {
  // Recall falls as the threshold rises (every alarm frame at a higher threshold is one at a
  // lower, and alarms start later): bisect for the highest threshold that keeps it.
  return highest_threshold(shape, [&](double on) {
    return judge(scores, scaled(shape, on)).recall_with_lead(min_lead_s) >= recall;
  });
}

core::DecisionRule rule_for_lead(const std::vector<RecordingScores>& scores,
                                 const core::DecisionRule& shape, double lead_s) {
  // The median lead falls as the threshold rises (alarms start later, or not at all).
  return highest_threshold(
      shape, [&](double on) { return judge(scores, scaled(shape, on)).median_lead_s() >= lead_s; });
}

core::DecisionRule rule_for_budget(const std::vector<RecordingScores>& scores,
                                   const core::DecisionRule& shape, double budget) {
  // False alarms are not quite monotonic in the threshold (a higher one can split an episode),
  // so every threshold of a grid on the logit scale is tried.
  core::DecisionRule best = scaled(shape, 1.0 - 1e-6);
  double best_recall = -1.0;
  for (int i = 0; i <= 400; ++i) {
    const double logit = -7.0 + 14.0 * i / 400.0;
    const core::DecisionRule rule = scaled(shape, 1.0 / (1.0 + std::exp(-logit)));
    const core::AlarmReport r = judge(scores, rule);
    if (!(r.false_alarms_per_hour() <= budget)) continue;
    if (r.recall() > best_recall) {
      best_recall = r.recall();
      best = rule;
    }
  }
  return best;
}

core::Result<RuleCalibration> calibrate_rule(const std::vector<RecordingScores>& scores,
                                             const core::DecisionRule& rule,
                                             const core::DecisionRule& shape, double budget) {
  RuleCalibration c;
  c.before = judge(scores, rule);
  if (c.before.lane_changes.empty() || !(c.before.exposure_hours > 0.0)) {
    return core::Status::failed_precondition(
        "the recordings hold no lane change served for the whole of the 5 s before it: nothing "
        "to calibrate on");
  }
  c.rule = rule_for_budget(scores, shape, budget);
  c.after = judge(scores, c.rule);
  if (!(c.after.false_alarms_per_hour() <= budget)) {
    return core::Status::failed_precondition(core::format_text(
        "no threshold of the rule's shape keeps within %g false alarms per vehicle-hour on these "
        "recordings (the highest raises %.2f)",
        budget, c.after.false_alarms_per_hour()));
  }
  return c;
}

core::Result<core::EpochScore> warning_epoch_score(
    const core::SampleSet& windows, const std::vector<const core::Recording*>& validation,
    const core::SensingProfile& sensing, const core::DecisionRule& shape, double budget,
    double min_recall) {
  if (windows.size() == 0) {
    return core::Status::failed_precondition(
        "choosing the epoch by validation lead (--select-epoch lead): the split has no "
        "validation windows");
  }
  const core::FeatureSpec spec = windows.spec;
  std::vector<float> test_window(windows.row(0), windows.row(0) + windows.row_size());
  return core::EpochScore([=](const core::LstmNetwork& network, const core::Normalisation& n) {
    core::TrainResult epoch;
    epoch.network = network;
    epoch.normalisation = n;
    const core::Result<std::shared_ptr<const core::Model>> model =
        model_from_training(epoch, spec, test_window.data());
    if (!model) return std::numeric_limits<double>::quiet_NaN();
    const std::vector<RecordingScores> scores = scores_of(**model, validation, sensing);
    const core::AlarmReport r = judge(scores, rule_for_budget(scores, shape, budget));
    return r.recall() >= min_recall ? r.median_lead_s() : r.recall() - 1.0;
  });
}

std::vector<CurvePoint> alarm_curve(const std::vector<RecordingScores>& scores,
                                    const core::DecisionRule& shape, int points) {
  std::vector<CurvePoint> curve;
  for (int i = 0; i < points; ++i) {
    const double logit = -6.0 + 12.0 * i / (points - 1);
    const core::DecisionRule rule = scaled(shape, 1.0 / (1.0 + std::exp(-logit)));
    const core::AlarmReport r = judge(scores, rule);
    curve.push_back({rule.on_threshold, r.recall(), r.median_lead_s(), r.false_alarms_per_hour()});
  }
  return curve;
}

double best_lead_within(const std::vector<CurvePoint>& curve, double budget, double min_recall) {
  double best = std::numeric_limits<double>::quiet_NaN();
  for (const CurvePoint& p : curve) {
    if (p.false_alarms_per_hour <= budget && p.recall >= min_recall &&
        (std::isnan(best) || p.median_lead_s > best)) {
      best = p.median_lead_s;
    }
  }
  return best;
}

}  // namespace lanecast::cli
