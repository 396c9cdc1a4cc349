// The realism targets of the simulator, checked on lanecast's default dataset (what
// `lanecast simulate --out DIR` writes with no other option: 16 recordings of 17 minutes).
// Targets are highD's published aggregates and the lateral-realism table of docs/simulation.md;
// each band says how close.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <thread>

#include <unistd.h>

#include "core/data/highd_io.hpp"
#include "core/data/lateral_statistics.hpp"
#include "core/data/statistics.hpp"
#include "core/roles/lanes.hpp"
#include "core/roles/roles.hpp"
#include "core/sim/recorder.hpp"

namespace lanecast::core {
namespace {

class DefaultDataset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    constexpr int kRecordings = 16;  // the CLI's default
    recordings_ = new std::vector<Recording>(kRecordings);
    std::atomic<int> next{0};
    auto work = [&] {
      for (int i = next++; i < kRecordings; i = next++) {
        (*recordings_)[static_cast<std::size_t>(i)] =
            *simulate_recording(default_recording_plan(i + 1, 1));
      }
    };
    std::thread t1(work);
    std::thread t2(work);
    t1.join();
    t2.join();
  }
  static void TearDownTestSuite() { delete recordings_; }

  static std::vector<const Recording*> all(bool unlimited_only = false) {
    std::vector<const Recording*> out;
    for (const Recording& r : *recordings_) {
      if (!unlimited_only || r.meta.speed_limit_mps < 0) out.push_back(&r);
    }
    return out;
  }
  static std::vector<Recording>* recordings_;
};
std::vector<Recording>* DefaultDataset::recordings_ = nullptr;

TEST_F(DefaultDataset, NoTwoBoxesInOneLaneOverlapAndNobodyLeavesTheRoad) {
  std::int64_t rows = 0;
  for (const Recording* r : all()) {
    const LaneGeometry lanes(r->meta);
    for (int f = 1; f <= r->num_frames(); ++f) {
      std::vector<const TrackRow*> in_frame;
      for (std::uint32_t i : r->frame_row_indexes(f)) in_frame.push_back(&r->rows[i]);
      std::sort(in_frame.begin(), in_frame.end(), [](const TrackRow* a, const TrackRow* b) {
        return std::make_pair(a->lane_id, a->x_m) < std::make_pair(b->lane_id, b->x_m);
      });
      for (std::size_t k = 0; k < in_frame.size(); ++k) {
        const TrackRow& row = *in_frame[k];
        ++rows;
        ASSERT_TRUE(lanes.is_driving_lane(row.lane_id))
            << "recording " << r->meta.id << " frame " << f;
        ASSERT_EQ(lanes.direction_of_lane(row.lane_id), r->track(row.id).driving_direction);
        ASSERT_EQ(row.lane_id, lanes.lane_at(row.centre_y_m()));  // laneId from the box centre
        if (k + 1 < in_frame.size() && in_frame[k + 1]->lane_id == row.lane_id) {
          ASSERT_GT(in_frame[k + 1]->x_m, row.x_m + row.width_m)
              << "overlap in recording " << r->meta.id << " frame " << f << " lane " << row.lane_id
              << ": vehicles " << row.id << " and " << in_frame[k + 1]->id;
        }
      }
    }
  }
  EXPECT_GT(rows, 4'000'000);
}

TEST_F(DefaultDataset, AccelerationsAndLateralSpeedsArePhysical) {
  const DatasetStatistics s = compute_statistics(all());
  EXPECT_GE(s.min_ax_mps2, -8.0);
  EXPECT_LE(s.max_ax_mps2, 3.0);
  EXPECT_LE(s.max_abs_vy_mps, 2.5);
}

TEST_F(DefaultDataset, ClassesAndLaneChangesLikeHighD) {
  const DatasetStatistics s = compute_statistics(all());
  EXPECT_GE(s.lane_changes_found, 1500);  // enough to train the paper's model
  EXPECT_EQ(s.lane_changes_found, s.lane_changes_declared);
  EXPECT_GE(s.truck_share(), 0.15);
  EXPECT_LE(s.truck_share(), 0.20);
  EXPECT_GE(s.cars_changing_share(), 0.10);
  EXPECT_LE(s.cars_changing_share(), 0.15);
  EXPECT_LT(s.trucks_changing_share(), 0.05);
  EXPECT_GE(s.vehicles_per_15_min(), 850.0);  // ~1,000
  EXPECT_LE(s.vehicles_per_15_min(), 1150.0);
}

TEST_F(DefaultDataset, SpeedsLikeHighD) {
  const DatasetStatistics s = compute_statistics(all(/*unlimited_only=*/true));
  EXPECT_NEAR(s.car_mean_speed_mps.p50, 33.0, 1.5);  // ~33
  EXPECT_NEAR(s.car_mean_speed_mps.p10, 26.0, 2.0);  // ~26
  EXPECT_NEAR(s.car_mean_speed_mps.p90, 39.0, 2.0);  // ~39
  const DatasetStatistics all_roads = compute_statistics(all());
  EXPECT_GE(all_roads.truck_mean_speed_mps.p50, 22.5);  // ~23-24
  EXPECT_LE(all_roads.truck_mean_speed_mps.p50, 24.5);
}

TEST_F(DefaultDataset, EveryLateralRealismRowWithinItsPublishedBand) {
  const std::vector<const Recording*> recordings = all();
  const DatasetStatistics aggregate = compute_statistics(recordings);
  for (const RealismRow& row :
       lateral_realism(compute_lateral_statistics(recordings), aggregate.vehicles)) {
    EXPECT_TRUE(!row.checked || row.within)
        << row.quantity << "\n  measured: " << row.measured << "\n  target:   " << row.target;
  }
}

TEST_F(DefaultDataset, VisibilityAndHeadwaysLikeHighD) {
  const DatasetStatistics s = compute_statistics(all());
  EXPECT_NEAR(s.visible_time_s.p50, 13.0, 1.5);
  // highD: median ~1.3 s, 10th percentile ~0.5-0.6 s.
  EXPECT_NEAR(s.min_thw_s.p50, 1.3, 0.15);
  EXPECT_GE(s.min_thw_s.p10, 0.45);
  EXPECT_LE(s.min_thw_s.p10, 0.7);
}

TEST_F(DefaultDataset, ReadsBackThroughTheLoaderWithRolesAsComputed) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("lanecast_realism_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const Recording& r = recordings_->at(1);
  ASSERT_TRUE(write_recording(r, dir).is_ok());
  Result<Recording> back = read_recording(dir, r.meta.id);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(*back, r);
  std::filesystem::remove_all(dir);
  // The id columns are what compute_roles gives on the written positions.
  for (int f = 1; f <= back->num_frames(); f += 7) {
    const auto rows = back->frame_row_indexes(f);
    const auto computed = compute_roles_in_frame(*back, f);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      ASSERT_EQ(computed[i], recorded_neighbours(back->rows[rows[i]]));
    }
  }
}

TEST_F(DefaultDataset, LateralVelocityIsTheDerivativeOfTheWrittenPosition) {
  const Recording& r = recordings_->at(0);
  double worst = 0.0;
  for (const TrackMeta& t : r.tracks) {
    const auto rows = r.track_rows(t.id);
    for (std::size_t i = 5; i + 5 < rows.size(); i += 3) {
      const double dy = (rows[i + 5].y_m - rows[i - 5].y_m) / (10.0 / r.meta.frame_rate);
      worst = std::max(worst, std::abs(dy - rows[i].y_velocity_mps));
    }
  }
  // Rounding to 0.01 m over 0.4 s (0.025 m/s either way), and the curvature of lateral
  // accelerations up to ~2 m/s2 in the steepest lane changes.
  EXPECT_LT(worst, 0.08);
}

}  // namespace
}  // namespace lanecast::core
