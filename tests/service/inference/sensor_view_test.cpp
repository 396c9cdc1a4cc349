#include "service/inference/sensor_view.hpp"

#include <gtest/gtest.h>

namespace lanecast::service {
namespace {

core::Kinematics at(double x, double y) { return {x, y, 0, 0, 0, 0}; }

TEST(SensorView, KeepsOnlyNeighboursAheadWithinRangeAndFieldOfView) {
  SensorView view;
  view.enabled = true;
  view.range_m = 150.0;
  view.field_of_view_deg = 20.0;  // +-10 degrees
  core::Scene scene;
  scene.driving_direction = 2;  // towards +x
  scene.ego = at(100.0, 20.0);
  scene.neighbours[static_cast<std::size_t>(core::Role::kPV)] = at(140.0, 20.0);  // ahead
  scene.neighbours[static_cast<std::size_t>(core::Role::kLP)] = at(110.0, 16.0);  // 21.8 deg
  scene.neighbours[static_cast<std::size_t>(core::Role::kRP)] = at(130.0, 24.0);  // 7.6 deg
  scene.neighbours[static_cast<std::size_t>(core::Role::kFV)] = at(80.0, 20.0);   // behind
  scene.neighbours[static_cast<std::size_t>(core::Role::kLA)] = at(300.0, 20.0);  // too far
  apply_sensor_view(view, scene);
  EXPECT_TRUE(scene.neighbours[static_cast<std::size_t>(core::Role::kPV)]);
  EXPECT_FALSE(scene.neighbours[static_cast<std::size_t>(core::Role::kLP)]);
  EXPECT_TRUE(scene.neighbours[static_cast<std::size_t>(core::Role::kRP)]);
  EXPECT_FALSE(scene.neighbours[static_cast<std::size_t>(core::Role::kFV)]);
  EXPECT_FALSE(scene.neighbours[static_cast<std::size_t>(core::Role::kLA)]);
}

TEST(SensorView, ForwardIsMinusXInDirectionOne) {
  SensorView view;
  view.enabled = true;
  core::Scene scene;
  scene.driving_direction = 1;
  scene.ego = at(100.0, 10.0);
  scene.neighbours[static_cast<std::size_t>(core::Role::kPV)] = at(60.0, 10.0);
  scene.neighbours[static_cast<std::size_t>(core::Role::kFV)] = at(140.0, 10.0);
  apply_sensor_view(view, scene);
  EXPECT_TRUE(scene.neighbours[static_cast<std::size_t>(core::Role::kPV)]);
  EXPECT_FALSE(scene.neighbours[static_cast<std::size_t>(core::Role::kFV)]);
}

TEST(SensorView, AppliesOnlyWhenEnabledAndToListedPresets) {
  SensorView view;
  EXPECT_FALSE(view.applies_to("acc"));
  view.enabled = true;
  EXPECT_TRUE(view.applies_to("acc"));
  EXPECT_FALSE(view.applies_to("cacc"));
}

}  // namespace
}  // namespace lanecast::service
