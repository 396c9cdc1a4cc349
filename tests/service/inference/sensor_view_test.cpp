#include "service/inference/sensor_view.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <utility>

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

TEST(SensorView, AppliesOnlyWhenEnabledToListedPresetsAndSensingProfiles) {
  SensorView view;
  EXPECT_FALSE(view.applies_to("acc", ""));
  EXPECT_FALSE(view.applies_to("custom", "radar"));
  view.enabled = true;
  EXPECT_TRUE(view.applies_to("acc", ""));
  EXPECT_FALSE(view.applies_to("cacc", ""));
  EXPECT_TRUE(view.applies_to("custom", "radar"));  // trained on a radar's view
  EXPECT_FALSE(view.applies_to("custom", "ideal"));
  EXPECT_FALSE(view.applies_to("custom", "v2v"));
  view.sensing.clear();
  EXPECT_FALSE(view.applies_to("custom", "radar"));
}

// The shipped models: the radar one is served its view, the others are not.
TEST(SensorView, TheShippedRadarModelIsTheOneTrainedUnderRadar) {
  SensorView view;
  view.enabled = true;
  for (const auto& [name, limited] :
       {std::pair{"default_radar.json", true}, std::pair{"default.json", false},
        std::pair{"default_v2v.json", false}, std::pair{"acc.json", true},
        std::pair{"cacc.json", false}}) {
    core::Result<std::shared_ptr<const core::Model>> model =
        core::load_model(std::filesystem::path(LANECAST_MODELS_DIR) / name);
    ASSERT_TRUE(model) << name << ": " << model.status().message();
    EXPECT_EQ(view.applies_to(**model), limited) << name;
  }
}

}  // namespace
}  // namespace lanecast::service
