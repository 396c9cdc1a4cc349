// lanecast plot DIR --recording N (--frame F [--ego ID] | --track ID) --out FILE.svg: people look
// at traffic, they do not read it.
#include <cstdio>
#include <map>

#include "cli/commands.hpp"
#include "cli/common.hpp"
#include "cli/svg.hpp"
#include "core/features/samples.hpp"
#include "core/roles/lanes.hpp"
#include "core/roles/roles.hpp"

namespace lanecast::cli {

namespace {

const std::vector<OptionSpec> kPlotOptions = {
    {"recording", true, "recording id (required)"},
    {"frame", true, "draw this frame (1-based)"},
    {"ego", true, "with --frame: highlight this vehicle and its eight neighbours"},
    {"track", true, "instead of a frame: this vehicle's lateral position and lane over time"},
    {"out", true, "SVG file to write (required)"},
    {"help", false, "show this help"},
};

std::string scene_svg(const core::Recording& r, int frame, int ego) {
  const core::LaneGeometry lanes(r.meta);
  const std::vector<double>& up = r.meta.upper_lane_markings_m;
  const std::vector<double>& lo = r.meta.lower_lane_markings_m;
  double x_max = 0.0;
  for (const core::TrackRow& row : r.rows) x_max = std::max(x_max, row.x_m + row.width_m);
  const double sx = 3.0;  // px per metre along the road
  const double sy = 6.0;  // px per metre across it (lateral scale x2, for legibility)
  const double margin = 40.0;
  const double y0 = up.front() - 3.0;
  const double y1 = lo.back() + 3.0;
  const double width = x_max * sx + 2 * margin;
  const double height = (y1 - y0) * sy + 2 * margin + 40;
  auto X = [&](double x) { return margin + x * sx; };
  auto Y = [&](double y) { return margin + 20 + (y - y0) * sy; };
  Svg svg(width, height);
  svg.rect(X(0), Y(up.front()), x_max * sx, (up.back() - up.front()) * sy, "#d9d9d9");
  svg.rect(X(0), Y(lo.front()), x_max * sx, (lo.back() - lo.front()) * sy, "#d9d9d9");
  for (const auto* markings : {&up, &lo}) {
    for (std::size_t i = 0; i < markings->size(); ++i) {
      const bool edge = i == 0 || i + 1 == markings->size();
      svg.line(X(0), Y((*markings)[i]), X(x_max), Y((*markings)[i]), "white", edge ? 2.0 : 1.2,
               edge ? "" : "12,12");
    }
  }
  // The ego's neighbours by role, from the recording's id columns.
  std::map<int, std::string> role_of;
  if (const core::TrackRow* e = ego > 0 ? r.row_at(ego, frame) : nullptr) {
    const core::NeighbourIds ids = core::recorded_neighbours(*e);
    for (core::Role role : core::kAllRoles) {
      if (ids[static_cast<std::size_t>(role)] != 0)
        role_of[ids[static_cast<std::size_t>(role)]] = std::string(core::role_name(role));
    }
  }
  int shown = 0;
  for (std::uint32_t i : r.frame_row_indexes(frame)) {
    const core::TrackRow& row = r.rows[i];
    const bool truck = r.track(row.id).vehicle_class == core::VehicleClass::kTruck;
    std::string fill = truck ? "#e69f00" : "#0072b2";
    if (row.id == ego) fill = "#d7191c";
    const auto role = role_of.find(row.id);
    const bool neighbour = role != role_of.end();
    svg.rect(X(row.x_m), Y(row.y_m), row.width_m * sx, row.height_m * sy, fill,
             neighbour ? "#1a9641" : "#333", neighbour ? 3.0 : 0.8);
    // Velocity arrow: where the vehicle is in 1 s.
    const double cx = row.centre_x_m();
    const double cy = row.centre_y_m();
    svg.arrow(X(cx), Y(cy), X(cx + row.x_velocity_mps * 1.0), Y(cy + row.y_velocity_mps * 1.0),
              "#222", 1.0);
    std::string label = std::to_string(row.id);
    if (neighbour) label += " " + role->second;
    if (row.id == ego) label += " ego";
    svg.text(X(row.x_m), Y(row.y_m) - 3, label, 10, neighbour || row.id == ego ? "#000" : "#333");
    ++shown;
  }
  char title[256];
  std::snprintf(title, sizeof title,
                "recording %02d, frame %d (t = %.2f s): %d vehicles; cars blue, trucks orange%s; "
                "arrows: 1 s of travel; lateral scale x2",
                r.meta.id, frame, (frame - 1) / static_cast<double>(r.meta.frame_rate), shown,
                ego > 0 ? ", ego red, its neighbours outlined green" : "");
  svg.text(margin, 22, title, 13);
  svg.text(X(x_max) - 4, Y(up.front()) - 6, "direction 1 (towards -x)", 11, "#444", "end");
  svg.text(X(x_max) - 4, Y(lo.back()) + 16, "direction 2 (towards +x)", 11, "#444", "end");
  return svg.str();
}

std::string track_svg(const core::Recording& r, int id) {
  const core::TrackMeta& t = r.track(id);
  const core::LaneGeometry lanes(r.meta);
  ChartSeries y{"centre y (m)", "#0072b2", {}};
  for (const core::TrackRow& row : r.track_rows(id)) {
    y.points.emplace_back((row.frame - 1) / static_cast<double>(r.meta.frame_rate),
                          row.centre_y_m());
  }
  ChartOptions o;
  std::string changes;
  for (const core::LaneChange& lc : core::find_lane_changes(r)) {
    if (lc.vehicle_id != id) continue;
    char b[96];
    std::snprintf(b, sizeof b, "%s %s lane change %d->%d at frame %d", changes.empty() ? "" : ";",
                  lc.manoeuvre == core::Manoeuvre::kLeft ? "left" : "right", lc.from_lane,
                  lc.to_lane, lc.frame);
    changes += b;
  }
  o.title = "recording " + std::to_string(r.meta.id) + ", vehicle " + std::to_string(id) + " (" +
            (t.vehicle_class == core::VehicleClass::kTruck ? "truck" : "car") + ", direction " +
            std::to_string(t.driving_direction) +
            "):" + (changes.empty() ? " no lane change" : changes);
  o.x_label = "time (s)";
  o.y_label = "y (m)";
  const auto& markings =
      t.driving_direction == 1 ? r.meta.upper_lane_markings_m : r.meta.lower_lane_markings_m;
  for (std::size_t i = 0; i < markings.size(); ++i) {
    o.reference_lines.emplace_back(markings[i],
                                   "marking y=" + std::to_string(markings[i]).substr(0, 5));
  }
  o.y_min = markings.front() - 0.5;
  o.y_max = markings.back() + 0.5;
  return line_chart({y}, o);
}

}  // namespace

int run_plot(const std::vector<std::string>& argv) {
  const std::string usage =
      "lanecast plot DIR --recording N (--frame F [--ego ID] | --track ID) --out FILE.svg";
  core::Result<Args> args = Args::parse(argv, kPlotOptions);
  if (!args) return fail("plot", args.status(), kExitUsage);
  if (args->has("help")) {
    std::printf("%s", format_help(usage,
                                  "Draws one frame of a recording like highD's visualiser, or "
                                  "one vehicle's lateral position over time, as SVG.",
                                  kPlotOptions)
                          .c_str());
    return kExitOk;
  }
  core::Result<int> id = args->integer("recording", 0, 1, 9999);
  core::Result<int> frame = args->integer("frame", 0, 1, 100000000);
  core::Result<int> ego = args->integer("ego", 0, 1, 100000000);
  core::Result<int> track = args->integer("track", 0, 1, 100000000);
  for (const core::Status& s : {id.status(), frame.status(), ego.status(), track.status()}) {
    if (!s.is_ok()) return fail("plot", s, kExitUsage);
  }
  const std::string out = *args->string("out", "");
  if (args->positional().size() != 1 || *id == 0 || out.empty() ||
      ((*frame == 0) == (*track == 0))) {
    return fail("plot", core::Status::invalid_argument("usage: " + usage), kExitUsage);
  }
  if (const core::Status s = check_output_file(*args, "out"); !s.is_ok()) return fail("plot", s);
  core::Result<core::Recording> r = core::read_recording(args->positional().front(), *id);
  if (!r) return fail("plot", r.status());
  std::string svg;
  if (*frame != 0) {
    if (*frame > r->num_frames()) {
      return fail(
          "plot",
          core::Status::invalid_argument("--frame: recording " + std::to_string(*id) +
                                         " has frames 1.." + std::to_string(r->num_frames())),
          kExitUsage);
    }
    if (*ego != 0 &&
        (*ego > static_cast<int>(r->tracks.size()) || r->row_at(*ego, *frame) == nullptr)) {
      return fail("plot",
                  core::Status::invalid_argument("--ego: vehicle " + std::to_string(*ego) +
                                                 " is not in frame " + std::to_string(*frame)),
                  kExitUsage);
    }
    svg = scene_svg(*r, *frame, *ego);
  } else {
    if (*track > static_cast<int>(r->tracks.size())) {
      return fail(
          "plot",
          core::Status::invalid_argument("--track: recording " + std::to_string(*id) +
                                         " has vehicles 1.." + std::to_string(r->tracks.size())),
          kExitUsage);
    }
    svg = track_svg(*r, *track);
  }
  if (const core::Status s = core::write_file(out, svg); !s.is_ok()) return fail("plot", s);
  std::printf("wrote %s\n", out.c_str());
  return kExitOk;
}

}  // namespace lanecast::cli
