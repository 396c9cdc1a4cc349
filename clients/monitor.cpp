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
    wire::Topics topics = wire::create_topics(options.domain_id, wire::kOutputTopics);
    wire::Qos sq;
    sq.partitions(options.partitions);
    wire::Entity subscriber(dds_create_subscriber(topics.participant.get(), sq.get(), nullptr),
                            "create subscriber");
    wire::Qos iq;
    wire::intent_reader_qos(iq, 8, static_cast<std::int64_t>(options.requested_deadline_ms * 1e6),
                            options.exclusive);
    wire::Entity reader(dds_create_reader(subscriber.get(), topics.intent.get(), iq.get(), nullptr),
                        "create intent reader");
    wire::Qos stq;
    wire::status_qos(stq);
    wire::Entity status_reader(
        dds_create_reader(subscriber.get(), topics.status.get(), stq.get(), nullptr),
        "create status reader");

    LatencyHistogram latency;
    LatencyHistogram service;
    LatencyHistogram second_latency;
    std::unordered_map<std::int32_t, std::int64_t> last_frame;
    std::map<std::string, std::unique_ptr<LiveScore>> scores;
    std::string current_model;
    std::uint64_t second_intents = 0;
    const auto start = Clock::now();
    auto next_second = start + std::chrono::seconds(1);
    Clock::time_point first{};
    Clock::time_point last{};
    bool any = false;
    constexpr int kMax = 512;
    std::vector<void*> samples(kMax, nullptr);
    std::vector<dds_sample_info_t> infos(kMax);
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
      const int n = dds_take(reader.get(), samples.data(), infos.data(), kMax, kMax);
      const std::int64_t received = dds_time();
      for (int k = 0; k < n; ++k) {
        const auto i = static_cast<std::size_t>(k);
        if (!infos[i].valid_data) continue;
        const auto* intent = static_cast<const lanecast_LaneChangeIntent*>(samples[i]);
        if (!any) first = now;
        any = true;
        last = now;
        ++report.intents;
        ++second_intents;
        const std::string model = std::string(intent->model_name) + " " + intent->model_version;
        if (model != current_model) {
          if (!current_model.empty() && on_event) {
            on_event("intents now come from model " + model + " (was " + current_model + ")");
          }
          current_model = model;
          bool known = false;
          for (const auto& [name, count] : report.models) known = known || name == model;
          if (!known) report.models.emplace_back(model, 0);
        }
        for (auto& [name, count] : report.models) {
          if (name == model) ++count;
        }
        auto [it, inserted] = last_frame.try_emplace(intent->ego_id, intent->frame);
        if (!inserted) {
          if (intent->frame <= it->second) ++report.out_of_order;
          it->second = std::max(it->second, intent->frame);
        }
        const std::int64_t lat = received - intent->state_written_ns;
        latency.record_ns(lat);
        second_latency.record_ns(lat);
        service.record_ns(intent->service_time_ns);
        if (options.recording != nullptr) {
          auto& score = scores[model];
          if (!score) score = std::make_unique<LiveScore>(*options.recording, options.score);
          score->add(intent->ego_id, intent->frame, intent->change);
        }
        if (log) {
          log << nlohmann::json{{"ego", intent->ego_id},
                                {"frame", intent->frame},
                                {"source_time_ns", intent->source_time_ns},
                                {"p_change", intent->change_probability},
                                {"change", intent->change},
                                {"roles_present", intent->roles_present},
                                {"model", model},
                                {"preset", intent->feature_preset},
                                {"latency_ns", lat},
                                {"service_time_ns", intent->service_time_ns}}
                     .dump()
              << '\n';
        }
      }
      if (n > 0) dds_return_loan(reader.get(), samples.data(), n);
      samples[0] = nullptr;
      const int ns = dds_take(status_reader.get(), samples.data(), infos.data(), kMax, kMax);
      for (int k = 0; k < ns; ++k) {
        const auto i = static_cast<std::size_t>(k);
        if (infos[i].valid_data) {
          report.service_status =
              wire::status_to_json(*static_cast<const lanecast_ServiceStatus*>(samples[i]));
        }
      }
      if (ns > 0) dds_return_loan(status_reader.get(), samples.data(), ns);
      if (Clock::now() >= next_second) {
        if (on_second && any) {
          MonitorSecond s;
          s.t_s = std::chrono::duration<double>(next_second - start).count();
          s.intents = second_intents;
          s.egos = last_frame.size();
          s.p50_ms = second_latency.quantile_ms(0.5);
          s.p99_ms = second_latency.quantile_ms(0.99);
          s.model = current_model;
          on_second(s);
        }
        second_intents = 0;
        second_latency.clear();
        next_second += std::chrono::seconds(1);
      }
      if (n <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    dds_requested_deadline_missed_status_t missed{};
    if (dds_get_requested_deadline_missed_status(reader.get(), &missed) >= 0) {
      report.deadline_missed = missed.total_count;
    }
    report.egos = last_frame.size();
    report.seconds = any ? std::chrono::duration<double>(last - first).count() : 0.0;
    report.rate = report.seconds > 0.0 ? static_cast<double>(report.intents) / report.seconds : 0.0;
    report.p50_ms = latency.quantile_ms(0.5);
    report.p99_ms = latency.quantile_ms(0.99);
    report.max_ms = latency.max_ms();
    report.service_p50_ms = service.quantile_ms(0.5);
    report.service_p99_ms = service.quantile_ms(0.99);
    for (const auto& [model, score] : scores) report.scores[model] = score->to_json();
  } catch (const wire::DdsError& e) {
    return core::Status::io_error(std::string("DDS: ") + e.what());
  }
  return report;
}

}  // namespace lanecast::clients
