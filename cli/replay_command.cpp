// lanecast replay DIR: publishes a highD-format recording to lanecastd as VehicleState samples.
#include <cstdio>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/dataset.hpp"
#include "clients/replay.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::cli {

namespace {

std::vector<OptionSpec> replay_options() {
  std::vector<OptionSpec> o = {
      {"recording", true, "recording id in DIR (default: the first one)"},
      {"speed", true, "1 (real time, default), 10, ... or max"},
      {"partition", true,
       "DDS partition to publish in (repeatable; default: the default partition)"},
      {"domain", true, "DDS domain id (default: CYCLONEDDS_URI's, else 0)"},
      {"segment", true, "road segment id of the samples (default 1)"},
      {"from-frame", true, "first frame (default 1)"},
      {"to-frame", true, "last frame (default: the last)"},
      {"wait", true, "seconds to wait for a subscriber before the first frame (default 10)"},
      {"drop-states", true,
       "share of states not written, 0..0.5, each drawn at random; a vehicle's first state is "
       "always written (a lossy source; default 0)"},
      {"drop-seed", true, "seed of the dropped states (default 1)"},
      {"help", false, "show this help"},
  };
  append_sensing_options(o);
  return o;
}

}  // namespace

namespace {

core::Result<clients::ReplayOptions> replay_options_from(const Args& args) {
  clients::ReplayOptions options;
  const core::Result<std::string> speed = args.string("speed", "1");
  if (!speed) return speed.status();
  if (*speed == "max") {
    options.speed = 0.0;
  } else {
    const core::Result<double> factor = args.number("speed", 1.0, 0.01, 10000.0);
    if (!factor) return factor.status();
    options.speed = *factor;
  }
  options.partitions = args.all("partition");
  const core::Result<int> domain = args.integer("domain", -1, -1, 230);
  const core::Result<int> segment = args.integer("segment", 1, 0, 1 << 30);
  const core::Result<int> from = args.integer("from-frame", 1, 1, 1 << 30);
  const core::Result<int> to = args.integer("to-frame", 0, 0, 1 << 30);
  const core::Result<double> wait = args.number("wait", 10.0, 0.0, 3600.0);
  const core::Result<double> drop = args.number("drop-states", 0.0, 0.0, 0.5);
  const core::Result<std::uint64_t> drop_seed = args.seed("drop-seed", 1);
  for (const core::Status& s : {domain.status(), segment.status(), from.status(), to.status(),
                                wait.status(), drop.status(), drop_seed.status()}) {
    if (!s.is_ok()) return s;
  }
  options.drop_share = *drop;
  options.drop_seed = *drop_seed;
  options.domain_id = *domain;
  options.segment_id = static_cast<std::uint32_t>(*segment);
  options.first_frame = *from;
  options.last_frame = *to;
  options.wait_for_reader_s = *wait;
  return options;
}

// The recording asked for, else the folder's first; a usage error is said as one.
core::Result<int> recording_id(const Args& args, const std::filesystem::path& dir,
                               bool& usage_error) {
  usage_error = args.has("recording");
  if (usage_error) return args.integer("recording", 1, 1, 9999);
  const core::Result<std::vector<int>> ids = core::list_recordings(dir);
  if (!ids) return ids.status();
  if (ids->empty()) return core::Status::not_found(dir.string() + ": no highD recordings");
  return ids->front();
}

// The recording as the sensing profile would have it received, said on stdout; and what lanecastd
// needs for its live path to see the sensor view the offline path does.
void apply_replay_sensing(const Sensing& sensing, core::Recording& recording) {
  if (sensing.profile.changes_recording()) {
    recording = core::sense_recording(recording, sensing.profile, sensing.seed);
    std::printf(
        "replay: as sensed by %s (seed %llu), the indicator reported for %.0f%% of "
        "vehicles\n",
        sensing.profile.name.c_str(), static_cast<unsigned long long>(sensing.seed),
        100.0 * sensing.profile.indicator_share);
  }
  if (sensing.profile.limits_view()) {
    // Which neighbours an ego's own radar sees is the service's sensor view, not the states.
    std::printf(
        "replay: serve with lanecastd --sensor_view.enabled=true --sensor_view.range_m=%g "
        "--sensor_view.field_of_view_deg=%g for the live path to see what the offline one does "
        "(a model trained under %s gets the view; another model, by its preset in "
        "sensor_view.presets)\n",
        sensing.profile.range_m, sensing.profile.field_of_view_deg, sensing.profile.name.c_str());
  }
}

}  // namespace

int run_replay(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast replay DIR [--recording N] [--speed 1|10|max] [--partition P] [--domain D]";
  const std::vector<OptionSpec> replay_specs = replay_options();
  core::Result<Args> args = Args::parse(argv, replay_specs);
  if (!args) return fail("replay", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Publishes a highD-format recording (real or simulated) frame by "
                                  "frame as VehicleState samples (box centres, source times on the "
                                  "recording's time axis), with its lane markings as RoadGeometry; "
                                  "a vehicle is unregistered after its last frame; with "
                                  "--sensing, the states a receiver would have of it.",
                                  replay_specs)
                          .c_str());
    return kExitOk;
  }
  if (args->positional().size() != 1) {
    return fail("replay",
                core::Status::invalid_argument("expected one data folder (usage: " + usage + ")"),
                kExitUsage);
  }
  const core::Result<clients::ReplayOptions> options = replay_options_from(*args);
  if (!options) return fail("replay", options.status(), kExitUsage);
  const std::filesystem::path dir = args->positional()[0];
  bool usage_error = false;
  const core::Result<int> id = recording_id(*args, dir, usage_error);
  if (!id) return fail("replay", id.status(), usage_error ? kExitUsage : kExitFailed);
  const core::Result<Sensing> sensing = sensing_from_args(*args);
  if (!sensing) return fail("replay", sensing.status(), kExitUsage);
  core::Result<core::Recording> recording = core::read_recording(dir, *id);
  if (!recording) return fail("replay", recording.status());
  apply_replay_sensing(*sensing, *recording);
  std::printf(
      "replay: recording %02d (%d frames, %zu vehicles) at %s\n", *id, recording->num_frames(),
      recording->tracks.size(),
      options->speed == 0.0 ? "max speed" : core::format_text("%gx", options->speed).c_str());
  std::fflush(stdout);
  core::Result<clients::ReplayReport> report =
      clients::replay_recording(*recording, *options, [&](int frames) {
        std::printf("replay: %d of %d frames\n", frames, recording->num_frames());
        std::fflush(stdout);
      });
  if (!report) return fail("replay", report.status());
  const clients::ReplayReport& r = *report;
  std::printf(
      "replay: sent %d frames, %llu samples of %llu vehicles in %.2f s (%.0f samples/s), worst "
      "lag behind schedule %.1f ms\n",
      r.frames, static_cast<unsigned long long>(r.samples),
      static_cast<unsigned long long>(r.vehicles), r.seconds, r.samples_per_s, r.max_lag_s * 1e3);
  if (options->drop_share > 0.0) {
    std::printf("replay: dropped %llu states (--drop-states %g)\n",
                static_cast<unsigned long long>(r.dropped), options->drop_share);
  }
  return kExitOk;
}

}  // namespace lanecast::cli
