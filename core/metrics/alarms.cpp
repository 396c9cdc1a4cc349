#include "core/metrics/alarms.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "core/features/samples.hpp"
#include "core/random.hpp"

namespace lanecast::core {

namespace {

constexpr double kNoFigure = std::numeric_limits<double>::quiet_NaN();

nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// Returns whether the frame started a new run.
bool append_frame(std::vector<FrameRun>& runs, int frame) {
  if (!runs.empty() && runs.back().last + 1 == frame) {
    runs.back().last = frame;
    return false;
  }
  runs.push_back({frame, frame});
  return true;
}

double median_of(std::vector<double> values) {
  if (values.empty()) return kNoFigure;
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

struct Episode {
  FrameRun frames;
  Side side = Side::kUnknown;                               // at its first frame
  float seconds = std::numeric_limits<float>::quiet_NaN();  // estimated there
};

// Alarm runs less than `bridge` frames apart joined into episodes.
std::vector<Episode> episodes_of(const AlarmTrack& track, int bridge) {
  std::vector<Episode> episodes;
  for (std::size_t i = 0; i < track.alarms.size(); ++i) {
    const FrameRun& run = track.alarms[i];
    if (!episodes.empty() && run.first - episodes.back().frames.last - 1 < bridge) {
      episodes.back().frames.last = run.last;
    } else {
      episodes.push_back({run, i < track.alarm_sides.size() ? track.alarm_sides[i] : Side::kUnknown,
                          i < track.alarm_seconds.size()
                              ? track.alarm_seconds[i]
                              : std::numeric_limits<float>::quiet_NaN()});
    }
  }
  return episodes;
}

struct Crossing {
  int frame = 0;  // the first frame in the new lane
  Side side = Side::kUnknown;
};

std::vector<Crossing> crossings_of(const Recording& recording, int vehicle_id) {
  std::vector<Crossing> crossings;
  const int direction = recording.track(vehicle_id).driving_direction;
  const std::span<const TrackRow> rows = recording.track_rows(vehicle_id);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    if (rows[i].lane_id == rows[i - 1].lane_id) continue;
    const bool left =
        manoeuvre_of(rows[i - 1].lane_id, rows[i].lane_id, direction) == Manoeuvre::kLeft;
    crossings.push_back({rows[i].frame, left ? Side::kLeft : Side::kRight});
  }
  return crossings;
}

double percentile(std::vector<double>& values, double q) {
  std::sort(values.begin(), values.end());
  const double pos = q * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (values[hi] - values[lo]) * (pos - static_cast<double>(lo));
}

Interval interval_of(std::vector<double> values) {
  std::erase_if(values, [](double v) { return std::isnan(v); });
  if (values.empty()) return {kNoFigure, kNoFigure};
  return {percentile(values, 0.025), percentile(values, 0.975)};
}

}  // namespace

Side side_of(double left_probability, double right_probability) {
  if (!(left_probability >= 0.0) || !(right_probability >= 0.0)) return Side::kUnknown;
  return left_probability >= right_probability ? Side::kLeft : Side::kRight;
}

AlarmTrack alarm_track(int vehicle_id, int first_frame, std::span<const float> probabilities,
                       const DecisionRule& rule, std::span<const Side> sides,
                       std::span<const float> seconds) {
  AlarmTrack track;
  track.vehicle_id = vehicle_id;
  if (probabilities.empty()) return track;
  track.served.push_back({first_frame, first_frame + static_cast<int>(probabilities.size()) - 1});
  DecisionState state;
  for (std::size_t i = 0; i < probabilities.size(); ++i) {
    if (state.update(rule, static_cast<double>(probabilities[i])) &&
        append_frame(track.alarms, first_frame + static_cast<int>(i))) {
      track.alarm_sides.push_back(i < sides.size() ? sides[i] : Side::kUnknown);
      track.alarm_seconds.push_back(i < seconds.size() ? seconds[i]
                                                       : std::numeric_limits<float>::quiet_NaN());
    }
  }
  return track;
}

void AlarmTracker::add(int vehicle_id, int frame, bool change, Side side,
                       float seconds_to_crossing) {
  AlarmTrack& t = tracks_[vehicle_id];
  if (!t.served.empty() && frame <= t.served.back().last) {
    ++ignored_;
    return;
  }
  t.vehicle_id = vehicle_id;
  append_frame(t.served, frame);
  if (change && append_frame(t.alarms, frame)) {
    t.alarm_sides.push_back(side);
    t.alarm_seconds.push_back(seconds_to_crossing);
  }
}

std::vector<AlarmTrack> AlarmTracker::tracks() const {
  std::vector<AlarmTrack> out;
  out.reserve(tracks_.size());
  for (const auto& [id, track] : tracks_) out.push_back(track);
  std::sort(out.begin(), out.end(),
            [](const AlarmTrack& a, const AlarmTrack& b) { return a.vehicle_id < b.vehicle_id; });
  return out;
}

std::size_t AlarmReport::detected() const {
  return static_cast<std::size_t>(std::count_if(lane_changes.begin(), lane_changes.end(),
                                                [](const auto& c) { return c.detected; }));
}

double AlarmReport::recall() const {
  return lane_changes.empty()
             ? kNoFigure
             : static_cast<double>(detected()) / static_cast<double>(lane_changes.size());
}

double AlarmReport::recall_with_lead(double min_lead_s) const {
  if (lane_changes.empty()) return kNoFigure;
  const auto early = std::count_if(
      lane_changes.begin(), lane_changes.end(),
      [min_lead_s](const LaneChangeOutcome& c) { return c.detected && c.lead_s >= min_lead_s; });
  return static_cast<double>(early) / static_cast<double>(lane_changes.size());
}

std::vector<double> AlarmReport::leads_s() const {
  std::vector<double> leads;
  for (const LaneChangeOutcome& c : lane_changes) {
    if (c.detected) leads.push_back(c.lead_s);
  }
  return leads;
}

double AlarmReport::median_lead_s() const { return median_of(leads_s()); }

std::size_t AlarmReport::right_side() const {
  return static_cast<std::size_t>(
      std::count_if(lane_changes.begin(), lane_changes.end(), [](const LaneChangeOutcome& c) {
        return c.detected && c.warned != Side::kUnknown && c.warned == c.side;
      }));
}

std::vector<double> AlarmReport::time_errors_s() const {
  std::vector<double> errors;
  for (const LaneChangeOutcome& c : lane_changes) {
    if (c.detected && !std::isnan(c.estimated_s)) {
      errors.push_back(std::abs(c.estimated_s - c.until_crossing_s));
    }
  }
  return errors;
}

std::size_t AlarmReport::sided() const {
  return static_cast<std::size_t>(std::count_if(
      lane_changes.begin(), lane_changes.end(),
      [](const LaneChangeOutcome& c) { return c.detected && c.warned != Side::kUnknown; }));
}

double AlarmReport::side_accuracy() const {
  const std::size_t n = sided();
  return n == 0 ? kNoFigure : static_cast<double>(right_side()) / static_cast<double>(n);
}

double AlarmReport::false_alarms_per_hour() const {
  return exposure_hours > 0.0 ? false_alarms / exposure_hours : kNoFigure;
}

double AlarmReport::false_alarm_time_share() const {
  return exposure_hours > 0.0 ? false_alarm_hours / exposure_hours : kNoFigure;
}

void AlarmReport::append(const AlarmReport& other) {
  lane_changes.insert(lane_changes.end(), other.lane_changes.begin(), other.lane_changes.end());
  vehicles.insert(vehicles.end(), other.vehicles.begin(), other.vehicles.end());
  false_alarm_episodes.insert(false_alarm_episodes.end(), other.false_alarm_episodes.begin(),
                              other.false_alarm_episodes.end());
  episodes += other.episodes;
  unjudged_episodes += other.unjudged_episodes;
  false_alarms += other.false_alarms;
  exposure_hours += other.exposure_hours;
  false_alarm_hours += other.false_alarm_hours;
}

AlarmReport judge_alarms(const Recording& recording, std::span<const AlarmTrack> tracks,
                         const AlarmOptions& options) {
  const int fps = recording.meta.frame_rate;
  auto frames = [fps](double s) { return static_cast<int>(std::lround(s * fps)); };
  const int bridge = frames(options.bridge_s);
  const int before = frames(options.before_s);
  const int after = frames(options.after_s);
  const int tail = frames(options.unjudged_tail_s);
  const auto num_tracks = static_cast<int>(recording.tracks.size());
  AlarmReport report;
  for (const AlarmTrack& track : tracks) {
    if (track.served.empty() || track.vehicle_id < 1 || track.vehicle_id > num_tracks) continue;
    const int last = track.served.back().last;
    const int judged_until = last - tail;  // episodes starting later are not judged
    VehicleExposure exposure{recording.meta.id, track.vehicle_id, 0.0, 0};
    int exposed_frames = 0;
    for (const FrameRun& run : track.served) {
      exposed_frames += std::max(0, std::min(run.last, judged_until) - run.first + 1);
    }
    exposure.hours = exposed_frames / static_cast<double>(fps) / 3600.0;
    const std::vector<Crossing> crossings = crossings_of(recording, track.vehicle_id);
    const std::vector<Episode> episodes = episodes_of(track, bridge);
    for (const Episode& episode : episodes) {
      const FrameRun& e = episode.frames;
      if (e.first > judged_until) {
        ++report.unjudged_episodes;
        continue;
      }
      ++report.episodes;
      const bool near_a_change =
          std::any_of(crossings.begin(), crossings.end(), [&](const Crossing& c) {
            return e.first <= c.frame + after && e.last >= c.frame - before;
          });
      if (near_a_change) continue;
      ++exposure.false_alarms;
      report.false_alarm_episodes.push_back({recording.meta.id, track.vehicle_id, e});
      report.false_alarm_hours += (e.last - e.first + 1) / static_cast<double>(fps) / 3600.0;
    }
    for (const Crossing& crossing : crossings) {
      const int c = crossing.frame;
      if (track.served.front().first > c - before || last < c - 1) continue;  // not served 5 s
      LaneChangeOutcome outcome{recording.meta.id, track.vehicle_id, c, false, 0.0, crossing.side};
      for (const Episode& episode : episodes) {
        const FrameRun& e = episode.frames;
        if (e.first <= c - 1 && e.last >= c - before) {
          outcome.detected = true;
          outcome.lead_s = std::min(options.lead_cap_s, (c - e.first) / static_cast<double>(fps));
          outcome.warned = episode.side;
          outcome.estimated_s = static_cast<double>(episode.seconds);
          outcome.until_crossing_s = (c - e.first) / static_cast<double>(fps);
          break;  // episodes are in order: the first is the earliest warning
        }
      }
      report.lane_changes.push_back(outcome);
    }
    report.false_alarms += exposure.false_alarms;
    report.exposure_hours += exposure.hours;
    report.vehicles.push_back(exposure);
  }
  return report;
}

AlarmIntervals bootstrap_intervals(const AlarmReport& report, std::uint64_t seed, int resamples) {
  Rng rng(seed);
  std::vector<double> recall, lead, rate;
  const std::size_t changes = report.lane_changes.size();
  const std::size_t vehicles = report.vehicles.size();
  std::vector<double> leads;
  for (int r = 0; r < resamples; ++r) {
    std::size_t detected = 0;
    leads.clear();
    for (std::size_t i = 0; i < changes; ++i) {
      const LaneChangeOutcome& c = report.lane_changes[rng.below(changes)];
      if (!c.detected) continue;
      ++detected;
      leads.push_back(c.lead_s);
    }
    recall.push_back(changes ? static_cast<double>(detected) / static_cast<double>(changes)
                             : kNoFigure);
    lead.push_back(median_of(leads));
    double hours = 0.0;
    double alarms = 0.0;
    for (std::size_t i = 0; i < vehicles; ++i) {
      const VehicleExposure& v = report.vehicles[rng.below(vehicles)];
      hours += v.hours;
      alarms += v.false_alarms;
    }
    rate.push_back(hours > 0.0 ? alarms / hours : kNoFigure);
  }
  return {interval_of(recall), interval_of(lead), interval_of(rate)};
}

namespace {

// The estimates' errors at the warnings: how many, their median and 90th percentile (none when
// the model estimates none).
struct TimeErrors {
  std::size_t count = 0;
  double p50 = 0.0;
  double p90 = 0.0;
};
std::optional<TimeErrors> time_errors_of(const AlarmReport& report) {
  std::vector<double> errors = report.time_errors_s();
  if (errors.empty()) return std::nullopt;
  return TimeErrors{errors.size(), percentile(errors, 0.5), percentile(errors, 0.9)};
}

nlohmann::json time_error_json(const AlarmReport& report) {
  const std::optional<TimeErrors> t = time_errors_of(report);
  if (!t) return nullptr;
  return {{"lane_changes", t->count}, {"p50", t->p50}, {"p90", t->p90}};
}

}  // namespace

nlohmann::json alarm_report_json(const AlarmReport& report, std::uint64_t seed) {
  const AlarmIntervals ci = bootstrap_intervals(report, seed);
  auto interval = [](const Interval& i) { return nlohmann::json{number(i.low), number(i.high)}; };
  return {{"lane_changes", report.lane_changes.size()},
          {"detected", report.detected()},
          {"recall", number(report.recall())},
          {"recall_ci95", interval(ci.recall)},
          {"median_lead_s", number(report.median_lead_s())},
          {"median_lead_s_ci95", interval(ci.median_lead_s)},
          {"leads_s", report.leads_s()},
          {"warned_side_named", report.sided()},
          {"warned_side_right", report.right_side()},
          {"warned_side_accuracy", number(report.side_accuracy())},
          {"episodes", report.episodes},
          {"unjudged_episodes", report.unjudged_episodes},
          {"false_alarms", report.false_alarms},
          {"exposure_vehicle_hours", report.exposure_hours},
          {"false_alarms_per_vehicle_hour", number(report.false_alarms_per_hour())},
          {"false_alarms_per_vehicle_hour_ci95", interval(ci.false_alarms_per_hour)},
          {"false_alarm_time_share", number(report.false_alarm_time_share())},
          {"time_to_crossing_error_s", time_error_json(report)}};
}

std::string format_alarm_report(const AlarmReport& report, std::uint64_t seed) {
  const AlarmIntervals ci = bootstrap_intervals(report, seed);
  char b[512];
  std::snprintf(b, sizeof b,
                "recall %.3f [%.3f, %.3f] (%zu of %zu lane changes), median lead %.2f s "
                "[%.2f, %.2f], false alarms %.2f per vehicle-hour [%.2f, %.2f] (%d in %.1f h, on "
                "%.2f%% of the time)",
                report.recall(), ci.recall.low, ci.recall.high, report.detected(),
                report.lane_changes.size(), report.median_lead_s(), ci.median_lead_s.low,
                ci.median_lead_s.high, report.false_alarms_per_hour(), ci.false_alarms_per_hour.low,
                ci.false_alarms_per_hour.high, report.false_alarms, report.exposure_hours,
                100.0 * report.false_alarm_time_share());
  std::string line = b;
  if (report.sided() > 0) {
    std::snprintf(b, sizeof b, ", the side named right for %zu of %zu (%.1f%%)",
                  report.right_side(), report.sided(), 100.0 * report.side_accuracy());
    line += b;
  }
  if (const std::optional<TimeErrors> t = time_errors_of(report)) {
    std::snprintf(b, sizeof b,
                  ", the seconds to the crossing estimated at the warning off by a median of "
                  "%.2f s (p90 %.2f)",
                  t->p50, t->p90);
    line += b;
  }
  return line;
}

}  // namespace lanecast::core
