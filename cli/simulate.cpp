// lanecast simulate --out DIR: lanecast's embedded data, highD-format recordings of simulated
// highway traffic.
#include <atomic>
#include <cstdio>
#include <mutex>
#include <thread>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "core/sim/recorder.hpp"

namespace lanecast::cli {

namespace {
const std::vector<OptionSpec> kSimulateOptions = {
    {"out", true,
     "folder to write NN_recordingMeta.csv, NN_tracksMeta.csv, NN_tracks.csv into (required)"},
    {"recordings", true, "number of recordings (default 16)"},
    {"first-id", true, "id of the first recording (default 1)"},
    {"seed", true, "seed (default 1); the same seed and options give byte-identical files"},
    {"minutes", true, "recorded minutes per recording (default 17, like highD)"},
    {"location", true,
     "simulate every recording at this location, 1..6 (default: the locations in turn by id)"},
    {"lanes", true, "2 or 3 lanes per direction (default: by simulated location)"},
    {"flow", true, "inflow in vehicles per hour and direction (default: by location, 1700-2700)"},
    {"truck-share", true, "fraction of trucks in the inflow, 0..1 (default: by location, ~0.17)"},
    {"speed-limit", true, "speed limit in km/h, or 'none' (default: by location)"},
    {"aborted-share", true,
     "share of started lane changes that turn back before the crossing, 0..0.5 (default 0.05; no "
     "published rate: sweep it)"},
    {"uncaused-aborts", true,
     "share of aborted lane changes with no cause in the traffic, 0..1 (default 1); the others "
     "turn back from a closing gap, drawn in proportion to how hard the target lane's follower "
     "would brake for the ego (no published figure)"},
    {"fragmented-share", true,
     "share of completed lane changes that pause part way, 0..1 (default 0.25, as measured on "
     "NGSIM)"},
    {"signal-lead", true,
     "median seconds by which a turn indicator set before a lane change precedes its lateral "
     "start, log-normal (default 1.5; no published distribution: sweep it)"},
    {"unfollowed-signals", true,
     "signals that no lane change follows, per signalled lane change, 0..1 (default 0.05; no "
     "published rate)"},
    {"no-indicator", false, "record no turn indicator (highD's columns only)"},
    {"warmup", true, "seconds simulated before recording starts (default 200)"},
    {"jobs", true, "recordings simulated in parallel (default 2)"},
    {"force", false, "write into a folder that is not empty"},
    {"help", false, "show this help"},
};
// The indicator's options; the shares signalled before and after the start stay the published ones.
core::Result<core::SignallingMix> signalling_mix(const Args& args) {
  core::SignallingMix mix;
  core::Result<double> lead = args.number("signal-lead", mix.lead_median_s, 0.1, 10.0);
  if (!lead) return lead.status();
  core::Result<double> unfollowed =
      args.number("unfollowed-signals", mix.unfollowed_share, 0.0, 1.0);
  if (!unfollowed) return unfollowed.status();
  mix.lead_median_s = *lead;
  mix.unfollowed_share = *unfollowed;
  return mix;
}

// The lane-change options: the shares of aborted and fragmented manoeuvres.
core::Result<core::LaneChangeMix> lane_change_mix(const Args& args) {
  core::LaneChangeMix mix;
  core::Result<double> aborted = args.number("aborted-share", mix.aborted_share, 0.0, 0.5);
  if (!aborted) return aborted.status();
  core::Result<double> uncaused =
      args.number("uncaused-aborts", mix.uncaused_abort_share, 0.0, 1.0);
  if (!uncaused) return uncaused.status();
  core::Result<double> fragmented = args.number("fragmented-share", mix.fragmented_share, 0.0, 1.0);
  if (!fragmented) return fragmented.status();
  mix.aborted_share = *aborted;
  mix.uncaused_abort_share = *uncaused;
  mix.fragmented_share = *fragmented;
  return mix;
}

// One plan per recording from the options: the location's defaults, then what was given.
core::Result<std::vector<core::RecordingPlan>> recording_plans(const Args& args) {
  core::Result<int> count = args.integer("recordings", 16, 1, 999);
  core::Result<int> first_id = args.integer("first-id", 1, 1, 9000);
  core::Result<std::uint64_t> seed = args.seed("seed", 1);
  core::Result<double> minutes = args.number("minutes", 17.0, 0.1, 240.0);
  core::Result<int> location = args.integer("location", 0, 1, core::kSimulatedLocations);
  core::Result<int> lanes = args.integer("lanes", 0, 2, 3);
  core::Result<double> flow = args.number("flow", 0.0, 1.0, 8000.0);
  core::Result<double> trucks = args.number("truck-share", -1.0, 0.0, 1.0);
  core::Result<core::LaneChangeMix> mix = lane_change_mix(args);
  core::Result<double> warmup = args.number("warmup", 200.0, 0.0, 3600.0);
  core::Result<core::SignallingMix> signalling = signalling_mix(args);
  for (const core::Status& s : {count.status(), first_id.status(), seed.status(), minutes.status(),
                                location.status(), lanes.status(), flow.status(), trucks.status(),
                                mix.status(), warmup.status(), signalling.status()}) {
    if (!s.is_ok()) return s;
  }
  double limit_kmh = 0.0;  // 0: by location
  if (args.has("speed-limit")) {
    const std::string v = *args.string("speed-limit", "");
    if (v == "none") {
      limit_kmh = -1.0;
    } else {
      core::Result<double> l = args.number("speed-limit", 0.0, 40.0, 250.0);
      if (!l) {
        return core::Status::invalid_argument(
            "--speed-limit: expected km/h in 40..250 or 'none', got '" + v + "'");
      }
      limit_kmh = *l;
    }
  }
  if (*first_id + *count - 1 > 9999) {
    return core::Status::invalid_argument("--first-id + --recordings: ids must stay <= 9999");
  }

  std::vector<core::RecordingPlan> plans;
  for (int k = 0; k < *count; ++k) {
    const int id = *first_id + k;
    core::RecordingPlan plan = *location == 0 ? core::default_recording_plan(id, *seed)
                                              : core::location_recording_plan(id, *location, *seed);
    plan.minutes = *minutes;
    plan.warmup_s = *warmup;
    if (*lanes != 0) plan.simulation.lanes_per_direction = *lanes;
    if (*flow > 0.0) plan.simulation.flow_veh_per_hour = *flow;
    if (*trucks >= 0.0) plan.simulation.truck_share = *trucks;
    if (limit_kmh < 0.0) plan.simulation.speed_limit_mps = -1.0;
    if (limit_kmh > 0.0) plan.simulation.speed_limit_mps = limit_kmh / 3.6;
    plan.simulation.lane_change_mix = *mix;
    plan.signalling = *signalling;
    plan.record_indicator = !args.has("no-indicator");
    if (const core::Status s = plan.validate(); !s.is_ok()) return s;
    plans.push_back(plan);
  }

  return plans;
}

// The output folder: made when missing; one that is not empty only with --force.
core::Status prepare_output(const std::string& out, bool force) {
  std::error_code ec;
  if (std::filesystem::exists(out, ec)) {
    if (!std::filesystem::is_directory(out, ec)) {
      return core::Status::invalid_argument(out + " exists and is not a folder");
    }
    if (!std::filesystem::is_empty(out, ec) && !force) {
      return core::Status::invalid_argument(out + " is not empty: give --force to write into it");
    }
  }
  std::filesystem::create_directories(out, ec);
  if (ec) return core::Status::io_error(out + ": " + ec.message());
  return core::Status::ok();
}

// Recordings are independent: simulates them on `jobs` threads and writes each as soon as it is
// done, with a line about it. The first error, if any.
core::Status simulate_all(const std::vector<core::RecordingPlan>& plans, const std::string& out,
                          int jobs) {
  std::atomic<std::size_t> next{0};
  std::mutex mutex;
  core::Status first_error;
  int vehicles = 0;
  int changes = 0;
  auto worker = [&] {
    for (std::size_t i = next++; i < plans.size(); i = next++) {
      core::Result<core::Recording> r = core::simulate_recording(plans[i]);
      core::Status s = r ? core::write_recording(*r, out) : r.status();
      std::lock_guard<std::mutex> lock(mutex);
      if (!s.is_ok()) {
        if (first_error.is_ok()) first_error = s;
        continue;
      }
      int lc = 0;
      for (const core::TrackMeta& t : r->tracks) lc += t.num_lane_changes;
      vehicles += r->meta.num_vehicles;
      changes += lc;
      std::printf(
          "recording %02d: location %d, %d+%d lanes, %.0f veh/h per direction, %d vehicles "
          "(%d trucks), %d lane changes\n",
          r->meta.id, r->meta.location_id, plans[i].simulation.lanes_per_direction,
          plans[i].simulation.lanes_per_direction, plans[i].simulation.flow_veh_per_hour,
          r->meta.num_vehicles, r->meta.num_trucks, lc);
      std::fflush(stdout);
    }
  };
  std::vector<std::thread> threads;
  for (int j = 0; j < std::min<int>(jobs, static_cast<int>(plans.size())); ++j)
    threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  if (!first_error.is_ok()) return first_error;
  std::printf("wrote %zu recordings to %s: %d vehicles, %d lane changes\n", plans.size(),
              out.c_str(), vehicles, changes);
  return core::Status::ok();
}

}  // namespace

int run_simulate(const std::vector<std::string>& argv) {
  const std::string usage = "lanecast simulate --out DIR [--recordings K] [--seed S] [options]";
  core::Result<Args> args = Args::parse(argv, kSimulateOptions);
  if (!args) return fail("simulate", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Simulates highway traffic (IDM car following, MOBIL lane "
                                  "changes with keep-right, lateral motion calibrated to "
                                  "published measurements: docs/simulation.md) and writes "
                                  "highD-format recordings of a 420 m window, like a drone's "
                                  "view.",
                                  kSimulateOptions)
                          .c_str());
    return kExitOk;
  }
  if (!args->positional().empty()) {
    return fail(
        "simulate",
        core::Status::invalid_argument("unexpected argument '" + args->positional().front() +
                                       "' (usage: " + usage + ")"),
        kExitUsage);
  }
  const std::string out = *args->string("out", "");
  if (out.empty())
    return fail("simulate", core::Status::invalid_argument("--out DIR is required"), kExitUsage);
  core::Result<int> jobs = args->integer("jobs", 2, 1, 64);
  if (!jobs) return fail("simulate", jobs.status(), kExitUsage);
  core::Result<std::vector<core::RecordingPlan>> plans = recording_plans(*args);
  if (!plans) return fail("simulate", plans.status(), kExitUsage);
  if (core::Status s = prepare_output(out, args->has("force")); !s.is_ok()) {
    return fail("simulate", s, s.code() == core::StatusCode::kIoError ? kExitFailed : kExitUsage);
  }
  if (core::Status s = simulate_all(*plans, out, *jobs); !s.is_ok()) return fail("simulate", s);
  return kExitOk;
}

}  // namespace lanecast::cli
