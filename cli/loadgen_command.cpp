// lanecast loadgen: a live simulated fleet against lanecastd, measured.
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/svg.hpp"
#include "clients/loadgen.hpp"
#include "core/data/highd_io.hpp"

namespace lanecast::cli {

namespace {

const std::vector<OptionSpec> kLoadgenOptions = {
    {"vehicles", true, "fleet size to reach (default 2000)"},
    {"rate", true, "frames per second published per vehicle (default 25)"},
    {"duration", true, "seconds of load (default 30)"},
    {"warmup", true, "first seconds left out of the figures (default 3)"},
    {"ramp", true, "seconds over which segments start one after another (default 0)"},
    {"partitions", true, "partitions the segments are spread over (default 1)"},
    {"partition-prefix", true, "partition names PREFIX-i (default: the default partition when 1)"},
    {"domain", true, "DDS domain id (default: CYCLONEDDS_URI's, else 0)"},
    {"deadline", true, "ms after a state's write by which its intent must arrive (default 200)"},
    {"take-coalesce", true,
     "us the receiver waits after a wake-up before taking intents, so a packet's intents are "
     "taken together (default 50; 0: at once)"},
    {"window-frames", true,
     "frames an ego needs before its first intent: the served model's span, 1 if it pads its "
     "history (default 5)"},
    {"flow", true, "vehicles per hour and direction on each segment (default 3000)"},
    {"seed", true, "simulation seed (default 1)"},
    {"reidentify", true,
     "every vehicle takes a new id every this many seconds (churn; default 0: never)"},
    {"flood-ids-per-s", true,
     "besides the fleet, this many new vehicle ids per second that send one state each and "
     "fall silent, into the first segment (tests the service's session.new_vehicles_per_s)"},
    {"flood-start", true, "seconds after the start at which the flood begins (default 10)"},
    {"flood-duration", true, "seconds the flood lasts (default 2)"},
    {"max-p99-ms", true, "fail (exit 1) when the p99 latency exceeds this"},
    {"min-rate", true, "fail (exit 1) when fewer intents per second arrive"},
    {"sweep", false, "ramp the fleet (--vehicles is the start) until a target is missed"},
    {"sweep-step", true, "vehicles added per sweep round (default 500)"},
    {"json", true, "write the report as JSON"},
    {"plot", true, "write PREFIX-latency.svg and PREFIX-rate.svg"},
    {"help", false, "show this help"},
};

void print_report(const clients::LoadgenReport& r) {
  std::printf(
      "loadgen: %d segments, %.0f vehicles on average (%llu distinct), %.1f s measured\n"
      "  sent %llu states, expected %llu intents: predicted %llu, lost %llu (late %llu), "
      "out of order %llu, duplicates %llu\n"
      "  achieved %.0f predictions/s; latency state write -> intent receipt: p50 %.3f ms, p90 "
      "%.3f, p99 %.3f, p99.9 %.3f, max %.3f\n"
      "  publisher lag max %.1f ms; service: deadline misses %llu, superseded %llu; flood: %llu "
      "new ids sent\n",
      r.segments, r.mean_vehicles, static_cast<unsigned long long>(r.distinct_vehicles), r.seconds,
      static_cast<unsigned long long>(r.sent), static_cast<unsigned long long>(r.expected),
      static_cast<unsigned long long>(r.predicted), static_cast<unsigned long long>(r.lost),
      static_cast<unsigned long long>(r.late), static_cast<unsigned long long>(r.out_of_order),
      static_cast<unsigned long long>(r.duplicates), r.achieved_rate, r.p50_ms, r.p90_ms, r.p99_ms,
      r.p999_ms, r.max_ms, r.publish_lag_max_ms,
      static_cast<unsigned long long>(r.service_deadline_missed),
      static_cast<unsigned long long>(r.service_superseded),
      static_cast<unsigned long long>(r.flood_sent));
}

core::Result<clients::LoadgenOptions> loadgen_options(const Args& args) {
  const auto vehicles = args.integer("vehicles", 2000, 1, 200000);
  const auto rate = args.number("rate", 25.0, 1.0, 1000.0);
  const auto duration = args.number("duration", 30.0, 1.0, 86400.0);
  const auto warmup = args.number("warmup", 3.0, 0.0, 3600.0);
  const auto ramp = args.number("ramp", 0.0, 0.0, 3600.0);
  const auto partitions = args.integer("partitions", 1, 1, 200);
  const auto prefix = args.string("partition-prefix", "");
  const auto domain = args.integer("domain", -1, -1, 230);
  const auto deadline = args.number("deadline", 200.0, 1.0, 60000.0);
  const auto frames = args.integer("window-frames", 5, 1, 256);
  const auto coalesce = args.integer("take-coalesce", 50, 0, 10000);
  const auto flow = args.number("flow", 3000.0, 100.0, 8000.0);
  const auto seed = args.seed("seed", 1);
  const auto reidentify = args.number("reidentify", 0.0, 0.0, 86400.0);
  const auto flood_rate = args.number("flood-ids-per-s", 0.0, 0.0, 1e6);
  const auto flood_start = args.number("flood-start", 10.0, 0.0, 86400.0);
  const auto flood_duration = args.number("flood-duration", 2.0, 0.0, 86400.0);
  for (const core::Status& s :
       {vehicles.status(), rate.status(), duration.status(), warmup.status(), ramp.status(),
        partitions.status(), prefix.status(), domain.status(), deadline.status(), frames.status(),
        coalesce.status(), flow.status(), seed.status(), reidentify.status(), flood_rate.status(),
        flood_start.status(), flood_duration.status()}) {
    if (!s.is_ok()) return s;
  }
  clients::LoadgenOptions o;
  o.vehicles = vehicles.value();
  o.rate_hz = rate.value();
  o.duration_s = duration.value();
  o.warmup_s = warmup.value();
  o.ramp_s = ramp.value();
  o.partitions = partitions.value();
  o.partition_prefix = prefix.value();
  if (o.partitions > 1 && o.partition_prefix.empty()) o.partition_prefix = "segment";
  o.domain_id = domain.value();
  o.deadline_ms = deadline.value();
  o.window_frames = frames.value();
  o.take_coalesce_us = coalesce.value();
  o.flow_veh_per_hour = flow.value();
  o.seed = seed.value();
  o.reidentify_s = reidentify.value();
  o.flood = {flood_rate.value(), flood_start.value(), flood_duration.value()};
  return o;
}

// What a run must hold: nothing lost, out of order or late by the service's deadline, and the
// latency and rate asked for (0: not asked).
struct Targets {
  double max_p99_ms = 0.0;
  double min_rate = 0.0;
  bool held_by(const clients::LoadgenReport& r) const {
    return r.lost == 0 && r.out_of_order == 0 && r.service_deadline_missed == 0 &&
           (max_p99_ms <= 0.0 || r.p99_ms <= max_p99_ms) &&
           (min_rate <= 0.0 || r.achieved_rate >= min_rate);
  }
};

void print_loadgen_second(const clients::LoadgenSecond& s) {
  std::printf(
      "  t=%3.0f s  %5d vehicles  sent %7.0f/s  intents %7.0f/s  p50 %.3f ms  p99 %.3f ms"
      "  (in the service %.3f ms, in transit %.3f ms)  publisher lag %.1f ms\n",
      s.t_s, s.vehicles, s.sent_per_s, s.intents_per_s, s.p50_ms, s.p99_ms, s.service_p99_ms,
      s.transit_p99_ms, s.publish_lag_ms);
  std::fflush(stdout);
}

// PREFIX-latency.svg and PREFIX-rate.svg of a run's seconds.
core::Status write_plots(const std::string& prefix, const std::vector<clients::LoadgenSecond>& t) {
  ChartSeries p50{"p50", "#1f77b4", {}};
  ChartSeries p99{"p99", "#d62728", {}};
  ChartSeries sent{"states sent/s", "#7f7f7f", {}};
  ChartSeries got{"intents/s", "#2ca02c", {}};
  ChartSeries in_service{"p99 in the service (a period late)", "#ff7f0e", {}};
  ChartSeries transit{"p99 in transit (both DDS hops)", "#8c564b", {}};
  ChartSeries lag{"publisher lag", "#9467bd", {}};
  for (const clients::LoadgenSecond& s : t) {
    p50.points.emplace_back(s.t_s, s.p50_ms);
    p99.points.emplace_back(s.t_s, s.p99_ms);
    if (s.service_p99_ms > 0.0) in_service.points.emplace_back(s.t_s, s.service_p99_ms);
    transit.points.emplace_back(s.t_s, s.transit_p99_ms);
    lag.points.emplace_back(s.t_s, s.publish_lag_ms);
    sent.points.emplace_back(s.t_s, s.sent_per_s);
    got.points.emplace_back(s.t_s, s.intents_per_s);
  }
  ChartOptions latency;
  latency.title = "latency, state write to intent receipt";
  latency.x_label = "time (s)";
  latency.y_label = "ms";
  latency.y_min = 0.0;
  ChartOptions rates;
  rates.title = "rates";
  rates.x_label = "time (s)";
  rates.y_label = "per second";
  rates.y_min = 0.0;
  if (core::Status s = core::write_file(prefix + "-latency.svg",
                                        line_chart({p50, p99, in_service, transit, lag}, latency));
      !s.is_ok()) {
    return s;
  }
  return core::write_file(prefix + "-rate.svg", line_chart({sent, got}, rates));
}

}  // namespace

int run_loadgen(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast loadgen --vehicles N [--rate 25] [--duration S] [--partitions K] [--max-p99-ms MS] "
      "[--min-rate R] [--sweep]";
  core::Result<Args> args = Args::parse(argv, kLoadgenOptions);
  if (!args) return fail("loadgen", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Drives the traffic simulator live for a fleet over several road "
                                  "segments, publishes every vehicle's state each frame, "
                                  "subscribes to the intents and reports predictions, losses, "
                                  "order, latency percentiles and the service's own status.",
                                  kLoadgenOptions)
                          .c_str());
    return kExitOk;
  }
  if (!args->positional().empty()) {
    return fail(
        "loadgen",
        core::Status::invalid_argument("unexpected argument '" + args->positional()[0] + "'"),
        kExitUsage);
  }
  core::Result<clients::LoadgenOptions> o = loadgen_options(*args);
  const auto max_p99 = args->number("max-p99-ms", 0.0, 0.0, 1e6);
  const auto min_rate = args->number("min-rate", 0.0, 0.0, 1e9);
  const auto step = args->integer("sweep-step", 500, 1, 100000);
  for (const core::Status& s : {o.status(), max_p99.status(), min_rate.status(), step.status()}) {
    if (!s.is_ok()) return fail("loadgen", s, kExitUsage);
  }
  if (const core::Status s = check_output_file(*args, "json"); !s.is_ok())
    return fail("loadgen", s);
  const Targets targets{*max_p99, *min_rate};
  const bool sweep = args->has("sweep");

  // One run, or (--sweep) runs of a growing fleet until one misses a target.
  nlohmann::json rounds = nlohmann::json::array();
  clients::LoadgenReport last;
  bool ok = true;
  int best = 0;
  do {
    std::printf("loadgen: %d vehicles at %.0f Hz for %.0f s\n", o->vehicles, o->rate_hz,
                o->duration_s);
    std::fflush(stdout);
    core::Result<clients::LoadgenReport> report = clients::run_loadgen(*o, print_loadgen_second);
    if (!report) return fail("loadgen", report.status());
    print_report(*report);
    rounds.push_back(report->to_json());
    last = *report;
    ok = targets.held_by(*report);
    if (ok) best = static_cast<int>(report->mean_vehicles);
    o->vehicles += *step;
  } while (sweep && ok);
  if (sweep) {
    std::printf("loadgen sweep: the highest fleet that held the targets: %d vehicles\n", best);
  }
  if (args->has("json")) {
    const nlohmann::json out =
        sweep ? nlohmann::json{{"rounds", rounds}, {"best_vehicles", best}} : last.to_json();
    if (core::Status s = core::write_file(*args->string("json", ""), out.dump(2) + "\n");
        !s.is_ok()) {
      return fail("loadgen", s);
    }
  }
  if (args->has("plot")) {
    if (core::Status s = write_plots(*args->string("plot", ""), last.timeline); !s.is_ok()) {
      return fail("loadgen", s);
    }
  }
  if (!ok) {
    std::printf("loadgen: a target was missed (loss, order, --max-p99-ms or --min-rate)\n");
    return kExitFailed;
  }
  return kExitOk;
}

}  // namespace lanecast::cli
