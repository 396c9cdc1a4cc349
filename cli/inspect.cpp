// lanecast inspect DIR...: what a dataset holds, and the statistics that compare simulated traffic
// with real highD.
#include <cmath>
#include <cstdio>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "core/data/lateral_statistics.hpp"
#include "core/data/statistics.hpp"
#include "core/roles/lanes.hpp"

namespace lanecast::cli {

namespace {

const std::vector<OptionSpec> kInspectOptions = {
    {"recording", true, "only this recording id (repeatable; default: all)"},
    {"help", false, "show this help"},
};

std::string pct(const core::Percentiles& p, const char* unit) {
  if (p.count == 0) return "n/a";
  char buffer[128];
  std::snprintf(buffer, sizeof buffer, "%.2f %s (p10 %.2f, p90 %.2f, n=%zu)", p.p50, unit, p.p10,
                p.p90, p.count);
  return buffer;
}

void print_statistics(const core::DatasetStatistics& s) {
  std::printf("  %-34s %-44s %s\n", "statistic", "value", "highD (real)");
  auto row = [](const char* name, const std::string& value, const char* target) {
    std::printf("  %-34s %-44s %s\n", name, value.c_str(), target);
  };
  char b[128];
  std::snprintf(b, sizeof b, "%d (%d cars, %d trucks)", s.vehicles, s.cars, s.trucks);
  row("vehicles", b, "~110,000 in 60 recordings");
  std::snprintf(b, sizeof b, "%.0f", s.vehicles_per_15_min());
  row("vehicles per 15 min", b, "~1,000");
  std::snprintf(b, sizeof b, "%.1f %%", 100.0 * s.truck_share());
  row("truck share", b, "15-20 %");
  std::snprintf(b, sizeof b, "%.1f %% (%d of %d)", 100.0 * s.cars_changing_share(), s.cars_changing,
                s.cars);
  row("cars changing lane", b, "10-15 %");
  std::snprintf(b, sizeof b, "%.1f %% (%d of %d)", 100.0 * s.trucks_changing_share(),
                s.trucks_changing, s.trucks);
  row("trucks changing lane", b, "< 5 %");
  row("car mean speed", pct(s.car_mean_speed_mps, "m/s"),
      "median ~33 (p10 ~26, p90 ~39), no limit");
  row("truck mean speed", pct(s.truck_mean_speed_mps, "m/s"), "~23-24");
  row("time visible", pct(s.visible_time_s, "s"), "median ~13");
  row("minimum time headway", pct(s.min_thw_s, "s"), "median ~1.3 (p10 ~0.5-0.6)");
  std::snprintf(b, sizeof b, "%.2f .. %.2f m/s2", s.min_ax_mps2, s.max_ax_mps2);
  row("longitudinal acceleration", b, "within [-8, 3]");
  std::snprintf(b, sizeof b, "%.2f m/s", s.max_abs_vy_mps);
  row("max |lateral speed|", b, "<= 2.5");
}

void print_lateral_realism(const std::vector<const core::Recording*>& recordings, int vehicles) {
  const std::vector<core::RealismRow> rows =
      core::lateral_realism(core::compute_lateral_statistics(recordings), vehicles);
  std::printf("\nlateral motion against published measurements (docs/simulation.md):\n");
  for (const core::RealismRow& r : rows) {
    std::printf("  %-6s %s\n         measured: %s\n         target:   %s  [%s]\n",
                !r.checked ? "info"
                : r.within ? "ok"
                           : "OUTSIDE",
                r.quantity.c_str(), r.measured.c_str(), r.target.c_str(), r.source.c_str());
  }
}

}  // namespace

int run_inspect(const std::vector<std::string>& argv) {
  const std::string usage = "lanecast inspect DIR... [--recording N]";
  core::Result<Args> args = Args::parse(argv, kInspectOptions);
  if (!args) return fail("inspect", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Summarises highD-format recordings (real or simulated): "
                                  "vehicles by class and direction, lanes, lane changes, and "
                                  "the statistics that compare traffic with real highD.",
                                  kInspectOptions)
                          .c_str());
    return kExitOk;
  }
  if (args->positional().empty()) {
    return fail("inspect",
                core::Status::invalid_argument("expected a data folder (usage: " + usage + ")"),
                kExitUsage);
  }
  core::Result<std::vector<int>> only = recording_ids(*args);
  if (!only) return fail("inspect", only.status(), kExitUsage);
  std::vector<std::filesystem::path> dirs(args->positional().begin(), args->positional().end());
  core::Result<std::vector<core::Recording>> recordings = core::read_recordings(dirs, *only);
  if (!recordings) return fail("inspect", recordings.status());

  std::vector<const core::Recording*> all;
  for (const core::Recording& r : *recordings) {
    all.push_back(&r);
    const core::RecordingMeta& m = r.meta;
    const core::LaneGeometry lanes(m);
    const core::Recording* one[] = {&r};
    const core::DatasetStatistics s = core::compute_statistics(one);
    std::printf(
        "recording %02d: location %d, %.1f s (%d frames at %d fps), speed limit %s, "
        "%d+%d lanes\n",
        m.id, m.location_id, m.duration_s, r.num_frames(), m.frame_rate,
        m.speed_limit_mps < 0
            ? "none"
            : (std::to_string(static_cast<int>(std::lround(m.speed_limit_mps * 3.6))) + " km/h")
                  .c_str(),
        lanes.lanes_per_direction(1), lanes.lanes_per_direction(2));
    std::printf(
        "  vehicles %d: %d cars, %d trucks; direction 1 (upper, -x) %d, direction 2 "
        "(lower, +x) %d\n",
        s.vehicles, s.cars, s.trucks, s.direction1, s.direction2);
    std::printf("  lane changes: %d found in the tracks, %d declared by numLaneChanges%s\n",
                s.lane_changes_found, s.lane_changes_declared,
                s.lane_changes_found == s.lane_changes_declared ? "" : "  (MISMATCH)");
  }
  std::printf("\nall %zu recording(s):\n", all.size());
  const core::DatasetStatistics statistics = core::compute_statistics(all);
  print_statistics(statistics);
  print_lateral_realism(all, statistics.vehicles);
  return kExitOk;
}

}  // namespace lanecast::cli
