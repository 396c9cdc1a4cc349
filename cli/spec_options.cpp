#include "cli/spec_options.hpp"

#include <sstream>

namespace lanecast::cli {

using core::Result;
using core::Status;

void append_spec_options(std::vector<OptionSpec>& options) {
  options.push_back(
      {"features", true, "feature preset: cacc, acc, following, acc-alongside (default cacc)"});
  options.push_back(
      {"quantities", true,
       "override the preset's quantities: comma list of dp,dv,da,dx,dy,dvx,dvy,dax,day"});
  options.push_back({"ego", true, "add the ego's lateral state: comma list of lane_offset,vy,ay"});
  options.push_back({"frames", true, "frames per window (default 5)"});
  options.push_back(
      {"frame-stride", true, "frames between a window's frames (default 1: consecutive)"});
  options.push_back(
      {"window-end", true, "at_crossing (default, the paper's Eq. 2) or before_crossing"});
  options.push_back(
      {"horizon", true, "end lane-change windows this many seconds earlier (default 0)"});
  options.push_back({"mask", false, "add a presence flag per neighbour role"});
  options.push_back({"pad-history", false,
                     "answer from a vehicle's first frame: a window reaching back before it "
                     "repeats that frame"});
  options.push_back(
      {"roles-from", true, "neighbour ids: recorded (default) or computed from positions"});
}

namespace {
std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}
}  // namespace

Result<core::FeatureSpec> spec_from_args(const Args& args) {
  Result<std::string> preset = args.string("features", "cacc");
  Result<core::FeatureSpec> spec = core::feature_preset(*preset);
  if (!spec) return Status::invalid_argument("--features: " + spec.status().message());
  if (args.has("quantities")) {
    spec->quantities.clear();
    for (const std::string& q : split_commas(*args.string("quantities", ""))) {
      core::Quantity v{};
      if (!core::parse_quantity(q, v))
        return Status::invalid_argument("--quantities: unknown quantity '" + q + "'");
      spec->quantities.push_back(v);
    }
    spec->preset = "custom";
  }
  for (const std::string& q : split_commas(*args.string("ego", ""))) {
    core::EgoQuantity v{};
    if (!core::parse_ego_quantity(q, v))
      return Status::invalid_argument(
          "--ego: unknown ego quantity '" + q +
          "' (expected lane_offset, vy, ay, vx, ax, lanes_left or lanes_right)");
    spec->ego_quantities.push_back(v);
    spec->preset = "custom";
  }
  Result<int> frames = args.integer("frames", 5, 1, 250);
  if (!frames) return frames.status();
  spec->frames = *frames;
  Result<int> stride = args.integer("frame-stride", 1, 1, 25);
  if (!stride) return stride.status();
  spec->frame_stride = *stride;
  if (*stride != 1) spec->preset = "custom";
  Result<double> horizon = args.number("horizon", 0.0, 0.0, 30.0);
  if (!horizon) return horizon.status();
  spec->horizon_s = *horizon;
  const std::string end = *args.string("window-end", "at_crossing");
  if (!core::parse_window_end(end, spec->window_end)) {
    return Status::invalid_argument("--window-end: expected at_crossing or before_crossing, got '" +
                                    end + "'");
  }
  if (args.has("mask")) spec->missing = core::MissingEncoding::kMask;
  spec->pad_history = args.has("pad-history");
  if (spec->pad_history) spec->preset = "custom";
  LANECAST_RETURN_IF_ERROR(spec->validate());
  return spec;
}

Result<core::RoleSource> role_source_from_args(const Args& args) {
  const std::string s = *args.string("roles-from", "recorded");
  if (s == "recorded") return core::RoleSource::kRecorded;
  if (s == "computed") return core::RoleSource::kComputed;
  return Status::invalid_argument("--roles-from: expected recorded or computed, got '" + s + "'");
}

}  // namespace lanecast::cli
