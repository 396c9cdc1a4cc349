#include "clients/monitor.hpp"

#include <chrono>
#include <fstream>
#include <memory>
#include <thread>
#include <unordered_map>

#include "clients/latency_histogram.hpp"
#include "wire/conversions.hpp"
#include "wire/topics.hpp"

namespace lanecast::clients {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kMaxIntentsPerTake = 512;

// The monitor's readers: intents and the service's status, on the partitions asked for.
struct MonitorEntities {
  wire::Topics topics;
  wire::Entity subscriber;
  wire::Entity intents;
  wire::Entity status;

  explicit MonitorEntities(const MonitorOptions& o)
      : topics(wire::create_topics(o.domain_id, wire::kOutputTopics)) {
    wire::Qos sq;
    sq.partitions(o.partitions);
    subscriber = wire::Entity(dds_create_subscriber(topics.participant.get(), sq.get(), nullptr),
                              "create subscriber");
    wire::Qos iq;
    wire::intent_reader_qos(iq, 8, static_cast<std::int64_t>(o.requested_deadline_ms * 1e6),
                            o.exclusive);
    intents =
        wire::Entity(dds_create_reader(subscriber.get(), topics.intent.get(), iq.get(), nullptr),
                     "create intent reader");
    wire::Qos stq;
    wire::status_qos(stq);
    status =
        wire::Entity(dds_create_reader(subscriber.get(), topics.status.get(), stq.get(), nullptr),
                     "create status reader");
  }
};

// What the monitor gathers from the intents it takes: counts per model and ego, order, latency,
// the live score per model, the JSON lines of the log.
class IntentTally {
 public:
  IntentTally(const MonitorOptions& options, std::ofstream& log,
              const std::function<void(const std::string&)>& on_event)
      : options_(options), log_(log), on_event_(on_event) {}

  void add(const lanecast_LaneChangeIntent& intent, std::int64_t received_ns,
           MonitorReport& report) {
    ++report.intents;
    ++second_intents_;
    const std::string model = std::string(intent.model_name) + " " + intent.model_version;
    count_model(model, report);
    auto [it, inserted] = last_frame_.try_emplace(intent.ego_id, intent.frame);
    if (!inserted) {
      if (intent.frame <= it->second) ++report.out_of_order;
      it->second = std::max(it->second, intent.frame);
    }
    const std::int64_t latency_ns = received_ns - intent.state_written_ns;
    latency_.record_ns(latency_ns);
    second_latency_.record_ns(latency_ns);
    service_.record_ns(intent.service_time_ns);
    if (options_.recording != nullptr) {
      auto& score = scores_[model];
      if (!score) score = std::make_unique<LiveScore>(*options_.recording, options_.score);
      score->add(intent.ego_id, intent.frame, intent.change,
                 core::side_of(static_cast<double>(intent.left_probability),
                               static_cast<double>(intent.right_probability)),
                 intent.seconds_to_crossing);
    }
    if (log_) log_ << log_line(intent, model, latency_ns).dump() << '\n';
  }

  // The second just ended, and the per-second figures start again.
  MonitorSecond end_second(double t_s) {
    MonitorSecond s;
    s.t_s = t_s;
    s.intents = second_intents_;
    s.egos = last_frame_.size();
    s.p50_ms = second_latency_.quantile_ms(0.5);
    s.p99_ms = second_latency_.quantile_ms(0.99);
    s.model = current_model_;
    second_intents_ = 0;
    second_latency_.clear();
    return s;
  }

  void finish(MonitorReport& report) const {
    report.egos = last_frame_.size();
    report.p50_ms = latency_.quantile_ms(0.5);
    report.p99_ms = latency_.quantile_ms(0.99);
    report.max_ms = latency_.max_ms();
    report.service_p50_ms = service_.quantile_ms(0.5);
    report.service_p99_ms = service_.quantile_ms(0.99);
    for (const auto& [model, score] : scores_) report.scores[model] = score->to_json();
  }

 private:
  // Counts an intent for its model; a change of model is said once as it happens.
  void count_model(const std::string& model, MonitorReport& report) {
    if (model != current_model_) {
      if (!current_model_.empty() && on_event_) {
        on_event_("intents now come from model " + model + " (was " + current_model_ + ")");
      }
      current_model_ = model;
      bool known = false;
      for (const auto& [name, count] : report.models) known = known || name == model;
      if (!known) report.models.emplace_back(model, 0);
    }
    for (auto& [name, count] : report.models) {
      if (name == model) ++count;
    }
  }

  static nlohmann::json log_line(const lanecast_LaneChangeIntent& intent, const std::string& model,
                                 std::int64_t latency_ns) {
    return {{"ego", intent.ego_id},
            {"frame", intent.frame},
            {"source_time_ns", intent.source_time_ns},
            {"p_change", intent.change_probability},
            {"change", intent.change},
            {"roles_present", intent.roles_present},
            {"model", model},
            {"preset", intent.feature_preset},
            {"latency_ns", latency_ns},
            {"service_time_ns", intent.service_time_ns}};
  }

  const MonitorOptions& options_;
  std::ofstream& log_;
  const std::function<void(const std::string&)>& on_event_;
  LatencyHistogram latency_;
  LatencyHistogram service_;
  LatencyHistogram second_latency_;
  std::unordered_map<std::int32_t, std::int64_t> last_frame_;
  std::map<std::string, std::unique_ptr<LiveScore>> scores_;
  std::string current_model_;
  std::uint64_t second_intents_ = 0;
};

}  // namespace

nlohmann::json MonitorReport::to_json() const {
  nlohmann::json m = nlohmann::json::array();
  for (const auto& [name, n] : models) m.push_back({{"model", name}, {"intents", n}});
  return {{"intents", intents},
          {"egos", egos},
          {"seconds", seconds},
          {"rate", rate},
          {"latency_ms", {{"p50", p50_ms}, {"p99", p99_ms}, {"max", max_ms}}},
          {"service_time_ms", {{"p50", service_p50_ms}, {"p99", service_p99_ms}}},
          {"deadline_missed", deadline_missed},
          {"out_of_order", out_of_order},
          {"models", m},
          {"scores", scores},
          {"service_status", service_status}};
}

core::Result<MonitorReport> run_monitor(const MonitorOptions& options,
                                        const std::function<void(const MonitorSecond&)>& on_second,
                                        const std::function<void(const std::string&)>& on_event) {
  if (options.duration_s <= 0.0 && options.idle_exit_s <= 0.0 && options.stop == nullptr) {
    return core::Status::invalid_argument("monitor: give a duration or an idle exit");
  }
  std::ofstream log;
  if (!options.log_path.empty()) {
    log.open(options.log_path, std::ios::binary);
    if (!log) return core::Status::io_error("cannot write " + options.log_path);
  }
  MonitorReport report;
  try {
    MonitorEntities dds(options);
    IntentTally tally(options, log, on_event);
    const auto start = Clock::now();
    auto next_second = start + std::chrono::seconds(1);
    Clock::time_point first{};
    Clock::time_point last{};
    bool any = false;
    std::vector<void*> samples(kMaxIntentsPerTake, nullptr);
    std::vector<dds_sample_info_t> infos(kMaxIntentsPerTake);
    for (;;) {
      const auto now = Clock::now();
      if (options.stop != nullptr && options.stop->load()) break;
      if (options.duration_s > 0.0 &&
          now - start > std::chrono::duration<double>(options.duration_s)) {
        break;
      }
      if (options.idle_exit_s > 0.0) {
        if (any && now - last > std::chrono::duration<double>(options.idle_exit_s)) break;
        if (!any && now - start > std::chrono::duration<double>(options.wait_s)) {
          return core::Status::failed_precondition(
              "no intent within " + std::to_string(options.wait_s) +
              " s (is lanecastd running, and is something feeding it?)");
        }
      }
      samples[0] = nullptr;
      const int n = dds_take(dds.intents.get(), samples.data(), infos.data(), kMaxIntentsPerTake,
                             kMaxIntentsPerTake);
      const std::int64_t received = dds_time();
      for (std::size_t i = 0; i < static_cast<std::size_t>(std::max(n, 0)); ++i) {
        if (!infos[i].valid_data) continue;
        if (!any) first = now;
        any = true;
        last = now;
        tally.add(*static_cast<const lanecast_LaneChangeIntent*>(samples[i]), received, report);
      }
      if (n > 0) dds_return_loan(dds.intents.get(), samples.data(), n);
      samples[0] = nullptr;
      const int ns = dds_take(dds.status.get(), samples.data(), infos.data(), kMaxIntentsPerTake,
                              kMaxIntentsPerTake);
      for (std::size_t i = 0; i < static_cast<std::size_t>(std::max(ns, 0)); ++i) {
        if (infos[i].valid_data) {
          report.service_status =
              wire::status_to_json(*static_cast<const lanecast_ServiceStatus*>(samples[i]));
        }
      }
      if (ns > 0) dds_return_loan(dds.status.get(), samples.data(), ns);
      if (Clock::now() >= next_second) {
        const MonitorSecond second =
            tally.end_second(std::chrono::duration<double>(next_second - start).count());
        if (on_second && any) on_second(second);
        next_second += std::chrono::seconds(1);
      }
      if (n <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    dds_requested_deadline_missed_status_t missed{};
    if (dds_get_requested_deadline_missed_status(dds.intents.get(), &missed) >= 0) {
      report.deadline_missed = missed.total_count;
    }
    report.seconds = any ? std::chrono::duration<double>(last - first).count() : 0.0;
    report.rate = report.seconds > 0.0 ? static_cast<double>(report.intents) / report.seconds : 0.0;
    tally.finish(report);
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  return report;
}

}  // namespace lanecast::clients
