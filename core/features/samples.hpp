// Labelled feature windows from recordings: lane changes (label 1) and lane keeping (label 0),
// with seeded balancing, recording or random splits, and a plain CSV export.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/data/recording.hpp"
#include "core/features/feature_spec.hpp"
#include "core/features/features.hpp"
#include "core/status.hpp"

namespace lanecast::core {

// Lane-change direction in the driver's frame (left/right from each vehicle's driving direction).
enum class Manoeuvre : std::uint8_t { kKeep = 0, kLeft = 1, kRight = 2 };

struct SampleInfo {
  int recording_id = 0;
  int vehicle_id = 0;
  int end_frame = 0;          // last frame of the window
  int lane_change_frame = 0;  // f_lc for lane changes, 0 for lane keeping
  int label = 0;              // 1: lane change, 0: lane keeping
  Manoeuvre manoeuvre = Manoeuvre::kKeep;
  double end_x_m = 0.0;  // ego centre x at the window's end (for spreading LK windows)
  // Early-warning windows labelled 'change': seconds from the window's end to the crossing.
  double crossing_in_s = 0.0;
};

// Windows with their labels; features are row-major, one row of spec.features_per_window() floats
// per sample (frame-major within a row).
struct SampleSet {
  FeatureSpec spec;
  std::vector<SampleInfo> info;
  std::vector<float> features;

  std::size_t size() const { return info.size(); }
  std::size_t row_size() const { return static_cast<std::size_t>(spec.features_per_window()); }
  const float* row(std::size_t i) const { return features.data() + i * row_size(); }
  // Appends the samples of `other` (same spec).
  void append(const SampleSet& other);
  // The samples at `indexes`, in that order.
  SampleSet subset(const std::vector<std::size_t>& indexes) const;
  std::size_t count_label(int label) const;
};

struct SampleOptions {
  FeatureSpec spec;
  RoleSource roles = RoleSource::kRecorded;
  // Lane keeping windows per lane change window (1 = the paper's balanced set). Ignored when
  // keep_stride_frames > 0.
  double keep_per_change = 1.0;
  // When > 0: every lane-keeping window on this stride of end frames (the natural class ratio).
  int keep_stride_frames = 0;
  // A lane-keeping window needs the vehicle in its lane, and in view, for this long after it...
  double keep_clearance_after_s = 5.0;
  // ...and no lane change this long before it (the lateral motion of a change lasts beyond f_lc).
  double keep_clearance_before_s = 3.0;
  // When > 0, the early-warning labels instead: every window whose end frame lies on
  // keep_stride_frames (1 when 0) over every track, at the natural class ratio, labelled 1 when
  // the vehicle's next crossing comes within this many seconds after the window's end. Windows
  // ending within warning_after_s after a crossing (where an alarm is neither right nor wrong) and
  // windows without a crossing ahead that end less than the horizon before the track does (what
  // follows is out of view) are left out. The paper's options above (spec.window_end,
  // spec.horizon_s, keep_*) then do not apply.
  double warning_horizon_s = 0.0;
  double warning_after_s = 1.0;
  // A sensor's view (SensingProfile::range_m, field_of_view_deg): with a range > 0, neighbours
  // outside it are absent from every window.
  double view_range_m = 0.0;
  double view_field_of_view_deg = 0.0;
  std::uint64_t seed = 1;
};

// The lane changes of one vehicle: frames where laneId differs from the previous frame's.
struct LaneChange {
  int vehicle_id = 0;
  int frame = 0;  // f_lc: the first frame in the new lane
  int from_lane = 0;
  int to_lane = 0;
  Manoeuvre manoeuvre = Manoeuvre::kLeft;
};
std::vector<LaneChange> find_lane_changes(const Recording& recording);
Manoeuvre manoeuvre_of(int from_lane, int to_lane, int driving_direction);

// Extracts the labelled windows of one recording.
Result<SampleSet> extract_samples(const Recording& recording, const SampleOptions& options);
// Extracts and concatenates the samples of several recordings; fails when no lane change fits.
Result<SampleSet> extract_samples(const std::vector<const Recording*>& recordings,
                                  const SampleOptions& options);

enum class SplitKind : std::uint8_t { kRecording, kRandom };
struct SplitOptions {
  SplitKind kind = SplitKind::kRecording;
  double train = 0.7;
  double validation = 0.15;
  double test = 0.15;
  std::uint64_t seed = 1;
  // A split by recording with these exact recordings for validation and test (the rest train),
  // instead of a seeded draw by the fractions; e.g. a location held out for testing.
  std::vector<int> validation_recordings;
  std::vector<int> test_recordings;
};
struct Split {
  std::vector<std::size_t> train, validation, test;  // indexes into the SampleSet
  std::vector<int> train_recordings, validation_recordings, test_recordings;  // recording splits
};
// Splits by recording (whole recordings to one part, so no scene is in two parts) or at random.
Result<Split> split_samples(const SampleSet& samples, const SplitOptions& options);
bool parse_split_kind(std::string_view name, SplitKind& out);

// label,recording,vehicle,end_frame,lane_change_frame,manoeuvre,<frame>.<feature>...
std::string format_samples_csv(const SampleSet& samples);

}  // namespace lanecast::core
