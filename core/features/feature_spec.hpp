// What a model sees: ordered roles x quantities per frame, plus the ego's own lateral state, over
// a window of frames. The spec travels inside model files so the service builds exactly the
// windows a model was trained on.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/roles/roles.hpp"
#include "core/status.hpp"

namespace lanecast::core {

// Per neighbour role, relative to the ego. The paper's Eq. (1) uses the Manhattan magnitudes:
// dp = |dx| + |dy|, dv = |dvx| + |dvy|, da = |dax| + |day|. The signed deltas are in the ego's
// driver frame: x forward, y to the driver's left.
enum class Quantity : std::uint8_t { kDp, kDv, kDa, kDx, kDy, kDvx, kDvy, kDax, kDay };
// The ego's own state, in the driver frame (x forward, y positive to the left): lateral offset
// from its lane's centre, lateral speed and acceleration, forward speed and acceleration, and the
// number of driving lanes to its left and to its right (0 where the road ends); its turn
// indicator (+1 left, -1 right, 0 off or not reported), whether its source reports one (1, 0),
// and how long it has been on, in seconds (positive to the left, capped at kIndicatorTimeCap_s).
enum class EgoQuantity : std::uint8_t {
  kLaneOffset,
  kVy,
  kAy,
  kVx,
  kAx,
  kLanesLeft,
  kLanesRight,
  kIndicator,
  kIndicatorKnown,
  kIndicatorTime,
};
inline constexpr double kIndicatorTimeCap_s = 10.0;

// How an absent neighbour is encoded: the paper's zeros, or zeros plus a presence flag per role.
enum class MissingEncoding : std::uint8_t { kZeros, kMask };

// Where a lane-change window ends relative to f_lc, the first frame in the new lane.
//  kAtCrossing: the window includes f_lc (the seed's Eq. 2 read literally, t = f_lc);
//  kBeforeCrossing: it ends at f_lc - 1.
// A horizon moves either end tau seconds earlier.
enum class WindowEnd : std::uint8_t { kAtCrossing, kBeforeCrossing };

std::string_view quantity_name(Quantity q);
std::string_view ego_quantity_name(EgoQuantity q);
std::string_view missing_encoding_name(MissingEncoding m);
std::string_view window_end_name(WindowEnd w);
bool parse_quantity(std::string_view name, Quantity& out);
bool parse_ego_quantity(std::string_view name, EgoQuantity& out);
bool parse_missing_encoding(std::string_view name, MissingEncoding& out);
bool parse_window_end(std::string_view name, WindowEnd& out);

struct FeatureSpec {
  std::string preset;  // the preset it came from, or "custom"
  std::vector<Role> roles;
  std::vector<Quantity> quantities;
  std::vector<EgoQuantity> ego_quantities;
  int frames = 5;
  // The window's frames are this many frames apart: frames x frame_stride frames of history at the
  // cost of `frames` (1: consecutive frames, as in the paper).
  int frame_stride = 1;
  MissingEncoding missing = MissingEncoding::kZeros;
  // A window that reaches back before the ego's first frame repeats that frame's scene in the
  // frames it lacks, so the model answers from the first frame a vehicle is seen instead of once
  // its whole span has filled. Training, evaluation and lanecastd pad the same way.
  bool pad_history = false;
  WindowEnd window_end = WindowEnd::kAtCrossing;
  double horizon_s = 0.0;

  // Features in one frame: per role its quantities (then its presence flag with kMask), in role
  // order, then the ego quantities.
  Eigen::Index features_per_frame() const;
  Eigen::Index features_per_window() const { return features_per_frame() * frames; }
  // Frames from the window's first to its last, both included: (frames - 1) * frame_stride + 1.
  int span_frames() const { return (frames - 1) * frame_stride + 1; }
  // Frames a vehicle must have been seen for before its first window: 1 with pad_history.
  int history_needed() const { return pad_history ? 1 : span_frames(); }
  // The lane geometry is needed (lane offset, lanes to either side).
  bool needs_lane_geometry() const;
  // Names of one frame's features, e.g. "LA.dp", "LA.present", "ego.vy".
  std::vector<std::string> feature_names() const;
  bool uses_acceleration() const;
  // Checks that the spec is usable (something to encode, frames >= 1, no repeats, horizon >= 0).
  Status validate() const;

  bool operator==(const FeatureSpec&) const = default;
};

// Presets: "cacc" (all 8 roles, dp dv da: 24 per frame), "acc" (LP PV RP, dp dv: 6),
// "following" (LF FV RF, dp dv da), "acc-alongside" (LP PV RP LA RA, dp dv da), each 5 frames.
Result<FeatureSpec> feature_preset(std::string_view name);
std::vector<std::string_view> feature_preset_names();

}  // namespace lanecast::core
