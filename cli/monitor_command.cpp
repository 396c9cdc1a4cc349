// lanecast monitor: watches lanecastd's intents live and, given the recording being replayed,
// scores them against its real lane changes.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "clients/monitor.hpp"
#include "core/data/highd_io.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::cli {

namespace {

const std::vector<OptionSpec> kMonitorOptions = {
    {"recording", true, "DIR/N: score the intents against recording N of DIR"},
    {"deadline", true, "request this intent deadline in ms (>= the service's offered one)"},
    {"exclusive", false, "EXCLUSIVE ownership: read services that run as primary and standby"},
    {"duration", true, "stop after this many seconds"},
    {"idle-exit", true,
     "stop this many seconds after the last intent (default 3 without --duration)"},
    {"wait", true, "seconds to wait for the first intent (default 30)"},
    {"partition", true, "DDS partition (repeatable; default: the default partition)"},
    {"domain", true, "DDS domain id (default: CYCLONEDDS_URI's, else 0)"},
    {"tolerance", true, "seconds around a crossing that count as 'change' (default 0.5)"},
    {"log", true, "write every intent as a JSON line to this file"},
    {"json", true, "write the final report as JSON"},
    {"quiet", false, "no line per second"},
    {"help", false, "show this help"},
};

double value_or_nan(const nlohmann::json& j) {
  return j.is_number() ? j.get<double>() : std::nan("");
}

void print_alarms(const std::string& model, const nlohmann::json& a) {
  std::printf(
      "  %-10s alarms (every intent, the model's decision rule): recall %.3f [%.3f, %.3f] of %d "
      "lane changes, median lead %.2f s [%.2f, %.2f], %.2f false alarms per vehicle-hour "
      "[%.2f, %.2f] (%d in %.2f h, on %.2f%% of the time)\n",
      model.c_str(), value_or_nan(a["recall"]), value_or_nan(a["recall_ci95"][0]),
      value_or_nan(a["recall_ci95"][1]), a["lane_changes"].get<int>(),
      value_or_nan(a["median_lead_s"]), value_or_nan(a["median_lead_s_ci95"][0]),
      value_or_nan(a["median_lead_s_ci95"][1]), value_or_nan(a["false_alarms_per_vehicle_hour"]),
      value_or_nan(a["false_alarms_per_vehicle_hour_ci95"][0]),
      value_or_nan(a["false_alarms_per_vehicle_hour_ci95"][1]), a["false_alarms"].get<int>(),
      value_or_nan(a["exposure_vehicle_hours"]), 100.0 * value_or_nan(a["false_alarm_time_share"]));
  if (const int named = a.value("warned_side_named", 0); named > 0) {
    std::printf("  %-10s the warning named the side of the change for %d of %d detected\n", "",
                a.value("warned_side_right", 0), named);
  }
}

void print_score(const std::string& model, const nlohmann::json& s) {
  print_alarms(model, s["alarms"]);
  const double tp = s["true_positives"].get<double>();
  const double fp = s["false_positives"].get<double>();
  const double tn = s["true_negatives"].get<double>();
  const double fn = s["false_negatives"].get<double>();
  std::printf(
      "  %-10s the paper's protocol (window ending at the crossing vs lane keeping): "
      "balanced accuracy %.2f%% over %d crossings\n",
      model.c_str(), 100.0 * s["balanced_accuracy_at_crossing"].get<double>(),
      s["crossings_scored"].get<int>());
  std::printf(
      "  %-10s live, every frame: balanced accuracy %.2f%%  accuracy %.2f%%  precision %.1f%%  "
      "recall %.1f%%  (TP %.0f "
      "FP %.0f TN %.0f FN %.0f)\n"
      "  %-10s lane changes detected %d of %d, median lead time %.2f s before the crossing\n",
      "", 100.0 * s["balanced_accuracy"].get<double>(), 100.0 * s["accuracy"].get<double>(),
      100.0 * s["precision"].get<double>(), 100.0 * s["recall"].get<double>(), tp, fp, tn, fn, "",
      s["lane_changes_detected"].get<int>(), s["lane_changes_seen"].get<int>(),
      s["median_lead_time_s"].get<double>());
}

}  // namespace

namespace {

core::Result<clients::MonitorOptions> monitor_options(const Args& args) {
  const auto deadline = args.number("deadline", 0.0, 0.0, 60000.0);
  const auto duration = args.number("duration", 0.0, 0.0, 86400.0);
  const auto idle = args.number("idle-exit", 0.0, 0.0, 3600.0);
  const auto wait = args.number("wait", 30.0, 0.1, 3600.0);
  const auto domain = args.integer("domain", -1, -1, 230);
  const auto tolerance = args.number("tolerance", 0.5, 0.0, 10.0);
  for (const core::Status& s : {deadline.status(), duration.status(), idle.status(), wait.status(),
                                domain.status(), tolerance.status()}) {
    if (!s.is_ok()) return s;
  }
  clients::MonitorOptions o;
  o.requested_deadline_ms = *deadline;
  o.exclusive = args.has("exclusive");
  o.duration_s = *duration;
  o.idle_exit_s = *idle > 0.0 ? *idle : (o.duration_s > 0.0 ? 0.0 : 3.0);
  o.wait_s = *wait;
  o.domain_id = *domain;
  o.partitions = args.all("partition");
  o.score.tolerance_s = *tolerance;
  if (args.has("log")) o.log_path = *args.string("log", "");
  return o;
}

// --recording DIR/N: recording N of DIR. `usage_error` says whether a failure was the option's.
core::Result<core::Recording> recording_to_score(const std::string& text, bool& usage_error) {
  const std::filesystem::path spec = text;
  int id = 0;
  usage_error = !core::parse_int(spec.filename().string(), id) || id < 1;
  if (usage_error) {
    return core::Status::invalid_argument("--recording: expected DIR/N (e.g. data/sim/12), got '" +
                                          spec.string() + "'");
  }
  return core::read_recording(spec.parent_path(), id);
}

void print_monitor_second(const clients::MonitorSecond& s) {
  std::printf(
      "monitor: t=%3.0f s  %5zu egos  %6llu intents/s  latency p50 %.2f ms p99 %.2f ms  model %s\n",
      s.t_s, s.egos, static_cast<unsigned long long>(s.intents), s.p50_ms, s.p99_ms,
      s.model.c_str());
  std::fflush(stdout);
}

void print_monitor_report(const clients::MonitorReport& r, double tolerance_s) {
  std::printf(
      "monitor: %llu intents for %zu egos over %.1f s (%.0f/s); latency state write -> intent "
      "receipt p50 %.2f ms, p99 %.2f ms, max %.2f ms; in the service p50 %.2f ms, p99 %.2f ms\n"
      "monitor: deadline misses seen here %llu, out of order %llu; models:",
      static_cast<unsigned long long>(r.intents), r.egos, r.seconds, r.rate, r.p50_ms, r.p99_ms,
      r.max_ms, r.service_p50_ms, r.service_p99_ms,
      static_cast<unsigned long long>(r.deadline_missed),
      static_cast<unsigned long long>(r.out_of_order));
  for (const auto& [model, n] : r.models) {
    std::printf(" %s (%llu intents)", model.c_str(), static_cast<unsigned long long>(n));
  }
  std::printf("\n");
  if (r.scores.empty()) return;
  std::printf(
      "monitor: live scores against the recording's lane changes (a frame within %.1f s of a "
      "crossing should say 'change'; paper, windows at the crossing on real highD: CACC 92.43%%, "
      "ACC 59.15%%):\n",
      tolerance_s);
  for (const auto& [model, s] : r.scores) print_score(model, s);
}

}  // namespace

int run_monitor(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast monitor [--recording DIR/N] [--deadline MS] [--duration S] [--partition P]";
  core::Result<Args> args = Args::parse(argv, kMonitorOptions);
  if (!args) return fail("monitor", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Subscribes to lanecastd's intents and shows egos, rate, latency "
                                  "(state write to intent receipt) and models; with --recording, "
                                  "scores the intents against the recording's real lane changes, "
                                  "per model.",
                                  kMonitorOptions)
                          .c_str());
    return kExitOk;
  }
  core::Result<clients::MonitorOptions> o = monitor_options(*args);
  if (!o) return fail("monitor", o.status(), kExitUsage);
  if (const core::Status s = check_output_file(*args, "json"); !s.is_ok())
    return fail("monitor", s);
  core::Recording recording;
  if (args->has("recording")) {
    bool usage_error = false;
    core::Result<core::Recording> r =
        recording_to_score(*args->string("recording", ""), usage_error);
    if (!r) return fail("monitor", r.status(), usage_error ? kExitUsage : kExitFailed);
    recording = std::move(*r);
    o->recording = &recording;
  }
  const bool quiet = args->has("quiet");
  core::Result<clients::MonitorReport> report = clients::run_monitor(
      *o,
      [quiet](const clients::MonitorSecond& s) {
        if (!quiet) print_monitor_second(s);
      },
      [](const std::string& event) {
        std::printf("monitor: HOT SWAP: %s\n", event.c_str());
        std::fflush(stdout);
      });
  if (!report) return fail("monitor", report.status());
  print_monitor_report(*report, o->score.tolerance_s);
  if (args->has("json")) {
    if (core::Status s =
            core::write_file(*args->string("json", ""), report->to_json().dump(2) + "\n");
        !s.is_ok()) {
      return fail("monitor", s);
    }
  }
  return kExitOk;
}

}  // namespace lanecast::cli
