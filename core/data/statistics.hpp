// Aggregate statistics of recordings, simulated or real, so the two can be compared side by side
// (`lanecast inspect`) and the simulator's realism can be tested.
#pragma once

#include <span>
#include <vector>

#include "core/data/recording.hpp"

namespace lanecast::core {

struct Percentiles {
  std::size_t count = 0;
  double p10 = 0.0;
  double p50 = 0.0;
  double p90 = 0.0;
};
// Linear-interpolated percentiles of `values` (NaN when empty).
Percentiles percentiles(std::vector<double> values);

struct DatasetStatistics {
  int recordings = 0;
  int vehicles = 0;
  int cars = 0;
  int trucks = 0;
  int direction1 = 0;
  int direction2 = 0;
  double duration_s = 0.0;
  int lane_changes_found = 0;     // laneId changes in the tracks
  int lane_changes_declared = 0;  // sum of tracksMeta numLaneChanges
  int cars_changing = 0;          // cars with at least one lane change
  int trucks_changing = 0;
  Percentiles car_mean_speed_mps;
  Percentiles truck_mean_speed_mps;
  Percentiles visible_time_s;
  Percentiles min_thw_s;  // per vehicle, over vehicles that ever had a leader
  double max_abs_ax_mps2 = 0.0;
  double min_ax_mps2 = 0.0;
  double max_ax_mps2 = 0.0;
  double max_abs_vy_mps = 0.0;

  double truck_share() const { return vehicles ? static_cast<double>(trucks) / vehicles : 0.0; }
  double cars_changing_share() const {
    return cars ? static_cast<double>(cars_changing) / cars : 0.0;
  }
  double trucks_changing_share() const {
    return trucks ? static_cast<double>(trucks_changing) / trucks : 0.0;
  }
  double vehicles_per_15_min() const {
    return duration_s > 0 ? vehicles * 900.0 / duration_s : 0.0;
  }
};

DatasetStatistics compute_statistics(std::span<const Recording* const> recordings);

}  // namespace lanecast::core
