#include "clients/live_score.hpp"

#include <algorithm>
#include <cmath>

#include "core/features/samples.hpp"

namespace lanecast::clients {

LiveScore::LiveScore(const core::Recording& recording, LiveScoreOptions options)
    : recording_(recording), options_(options), frame_rate_(recording.meta.frame_rate) {
  for (const core::LaneChange& c : core::find_lane_changes(recording)) {
    changes_[c.vehicle_id].push_back({c.frame, false, 0});
  }
}

void LiveScore::add(std::int32_t ego_id, std::int64_t frame_number, bool change, core::Side side,
                    float seconds_to_crossing) {
  const auto frame = static_cast<int>(frame_number);
  alarms_.add(ego_id, frame, change, side, seconds_to_crossing);
  const auto frames = [this](double s) { return static_cast<int>(std::lround(s * frame_rate_)); };
  bool positive = false;
  bool clear = true;
  const auto it = changes_.find(ego_id);
  if (it != changes_.end()) {
    for (Change& c : it->second) {
      if (std::abs(frame - c.frame) <= frames(options_.tolerance_s)) positive = true;
      if (frame == c.frame) ++(change ? tp_at_ : fn_at_);
      if (frame >= c.frame - frames(options_.clear_after_s) &&
          frame <= c.frame + frames(options_.clear_before_s)) {
        clear = false;
      }
      if (frame >= c.frame - frames(options_.horizon_s) &&
          frame <= c.frame + frames(options_.tolerance_s)) {
        c.seen = true;
        if (change && (c.first_alarm == 0 || frame < c.first_alarm)) c.first_alarm = frame;
      }
    }
  }
  if (positive) {
    ++(change ? tp_ : fn_);
  } else if (clear) {
    ++(change ? fp_ : tn_);
  } else {
    ++unscored_;
  }
}

namespace {
double ratio(std::uint64_t a, std::uint64_t b) {
  return b == 0 ? 0.0 : static_cast<double>(a) / static_cast<double>(b);
}
}  // namespace

double LiveScore::accuracy() const { return ratio(tp_ + tn_, tp_ + tn_ + fp_ + fn_); }
double LiveScore::balanced_accuracy() const {
  return 0.5 * (ratio(tp_, tp_ + fn_) + ratio(tn_, tn_ + fp_));
}
double LiveScore::balanced_accuracy_at_crossing() const {
  return 0.5 * (ratio(tp_at_, tp_at_ + fn_at_) + ratio(tn_, tn_ + fp_));
}
double LiveScore::precision() const { return ratio(tp_, tp_ + fp_); }
double LiveScore::recall() const { return ratio(tp_, tp_ + fn_); }

std::size_t LiveScore::lane_changes_seen() const {
  std::size_t n = 0;
  for (const auto& [id, list] : changes_) {
    for (const Change& c : list) n += c.seen ? 1 : 0;
  }
  return n;
}

std::size_t LiveScore::lane_changes_detected() const {
  std::size_t n = 0;
  for (const auto& [id, list] : changes_) {
    for (const Change& c : list) n += c.first_alarm != 0 ? 1 : 0;
  }
  return n;
}

double LiveScore::median_lead_time_s() const {
  std::vector<double> leads;
  for (const auto& [id, list] : changes_) {
    for (const Change& c : list) {
      if (c.first_alarm != 0)
        leads.push_back(static_cast<double>(c.frame - c.first_alarm) / frame_rate_);
    }
  }
  if (leads.empty()) return 0.0;
  std::sort(leads.begin(), leads.end());
  return leads[leads.size() / 2];
}

core::AlarmReport LiveScore::alarms() const {
  const std::vector<core::AlarmTrack> tracks = alarms_.tracks();
  return core::judge_alarms(recording_, tracks);
}

nlohmann::json LiveScore::to_json() const {
  nlohmann::json alarms = core::alarm_report_json(this->alarms(), 1);
  alarms.erase("leads_s");
  alarms["out_of_order_ignored"] = alarms_.ignored();
  return {{"alarms", alarms},
          {"true_positives", tp_},
          {"false_positives", fp_},
          {"true_negatives", tn_},
          {"false_negatives", fn_},
          {"unscored", unscored_},
          {"accuracy", accuracy()},
          {"balanced_accuracy", balanced_accuracy()},
          {"balanced_accuracy_at_crossing", balanced_accuracy_at_crossing()},
          {"crossings_scored", crossings_scored()},
          {"precision", precision()},
          {"recall", recall()},
          {"lane_changes_seen", lane_changes_seen()},
          {"lane_changes_detected", lane_changes_detected()},
          {"median_lead_time_s", median_lead_time_s()}};
}

}  // namespace lanecast::clients
