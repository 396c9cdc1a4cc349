#include "wire/conversions.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <cstring>
#include <limits>

#include "core/model/model.hpp"

namespace lanecast::wire {
namespace {

VehicleSample some_sample() {
  VehicleSample s;
  s.vehicle_id = 42;
  s.source_time_ns = 1'234'567'890'123;
  s.frame = 77;
  s.segment_id = 3;
  s.x_m = 101.25;
  s.y_m = 13.5;
  s.vx_mps = -31.0;
  s.vy_mps = 0.4;
  s.ax_mps2 = -0.2;
  s.ay_mps2 = 0.05;
  s.length_m = 4.6;
  s.width_m = 1.9;
  s.lane_id = 5;
  s.driving_direction = 1;
  s.reported_neighbours = {1, 2, 3, 0, 0, 6, 7, 8};
  s.indicator = static_cast<int>(core::Indicator::kRight);
  return s;
}

TEST(Conversions, ASampleRoundTripsThroughTheWireStructWithTheReceiptTimes) {
  const VehicleSample s = some_sample();
  lanecast_VehicleState state{};
  sample_to_wire(s, state);
  const VehicleSample back = sample_from_wire(state, 555, 666);
  EXPECT_EQ(back.vehicle_id, s.vehicle_id);
  EXPECT_EQ(back.source_time_ns, s.source_time_ns);
  EXPECT_EQ(back.frame, s.frame);
  EXPECT_EQ(back.segment_id, s.segment_id);
  for (const auto& [a, b] : {std::pair{back.x_m, s.x_m},
                             {back.y_m, s.y_m},
                             {back.vx_mps, s.vx_mps},
                             {back.vy_mps, s.vy_mps},
                             {back.ax_mps2, s.ax_mps2},
                             {back.ay_mps2, s.ay_mps2},
                             {back.length_m, s.length_m},
                             {back.width_m, s.width_m}}) {
    EXPECT_EQ(a, b);
  }
  EXPECT_EQ(back.lane_id, s.lane_id);
  EXPECT_EQ(back.driving_direction, s.driving_direction);
  EXPECT_EQ(back.reported_neighbours, s.reported_neighbours);
  EXPECT_EQ(back.indicator, s.indicator);
  EXPECT_EQ(back.receive_ns, 555);
  EXPECT_EQ(back.written_ns, 666);
}

TEST(Conversions, AnyBitPatternOfAStateConvertsWithoutJudgingIt) {
  // Validation is the session's job (validation.hpp): the conversion keeps what came.
  lanecast_VehicleState state{};
  state.vehicle_id = -7;
  state.x_m = std::numeric_limits<double>::quiet_NaN();
  state.vx_mps = std::numeric_limits<double>::infinity();
  state.lane_id = -3;
  state.driving_direction = 9;
  const VehicleSample s = sample_from_wire(state, 0, 0);
  EXPECT_EQ(s.vehicle_id, -7);
  EXPECT_TRUE(std::isnan(s.x_m));
  EXPECT_TRUE(std::isinf(s.vx_mps));
  EXPECT_EQ(s.lane_id, -3);
  EXPECT_EQ(s.driving_direction, 9);
}

lanecast_RoadGeometry geometry(std::vector<double> upper, std::vector<double> lower) {
  lanecast_RoadGeometry g{};
  g.num_upper_markings = static_cast<std::uint8_t>(upper.size());
  g.num_lower_markings = static_cast<std::uint8_t>(lower.size());
  for (std::size_t i = 0; i < upper.size() && i < 8; ++i) g.upper_lane_markings_m[i] = upper[i];
  for (std::size_t i = 0; i < lower.size() && i < 8; ++i) g.lower_lane_markings_m[i] = lower[i];
  return g;
}

TEST(Conversions, GeometryFromTheWireAcceptsARoadAndNamesWhatIsWrongOtherwise) {
  EXPECT_TRUE(geometry_from_wire(geometry({8.0, 12.0, 16.0}, {21.0, 25.0, 29.0})).is_ok());
  const struct {
    lanecast_RoadGeometry g;
    const char* expected;
  } bad[] = {
      {geometry({8.0}, {21.0, 25.0}), "upper_lane_markings_m: expected 2..8 markings, got 1"},
      {geometry({8.0, 12.0}, {21.0, 25.0, 29.0, 33.0, 37.0, 41.0, 45.0, 49.0, 53.0}),
       "lower_lane_markings_m: expected 2..8 markings, got 9"},
      {geometry({8.0, std::numeric_limits<double>::quiet_NaN()}, {21.0, 25.0}),
       "upper_lane_markings_m[1]: expected a finite position"},
      {geometry({8.0, 12.0}, {25.0, 21.0}), "lower_lane_markings_m[1]: markings must be strictly"},
      {geometry({8.0, 30.0}, {21.0, 25.0}), "the lower carriageway must lie below the upper one"},
  };
  for (const auto& [g, expected] : bad) {
    const auto r = geometry_from_wire(g);
    ASSERT_FALSE(r.is_ok()) << expected;
    EXPECT_NE(r.status().message().find(expected), std::string::npos) << r.status().message();
  }
}

TEST(Conversions, GeometryToTheWireRoundTripsAndRefusesMoreMarkingsThanTheWireHolds) {
  core::RecordingMeta meta;
  meta.upper_lane_markings_m = {8.0, 12.0, 16.0};
  meta.lower_lane_markings_m = {21.0, 25.0, 29.0};
  lanecast_RoadGeometry g{};
  ASSERT_TRUE(geometry_to_wire(9, meta, g));
  EXPECT_EQ(g.segment_id, 9U);
  const auto lanes = geometry_from_wire(g);
  ASSERT_TRUE(lanes.is_ok()) << lanes.status().message();
  meta.upper_lane_markings_m.assign(9, 1.0);
  EXPECT_FALSE(geometry_to_wire(9, meta, g));
}

TEST(Conversions, TextIsCutToTheFieldAndAlwaysTerminated) {
  char field[8];
  std::memset(field, 'x', sizeof field);
  copy_text("short", field);
  EXPECT_STREQ(field, "short");
  copy_text("a much longer name", field);
  EXPECT_STREQ(field, "a much ");
  copy_text("", field);
  EXPECT_STREQ(field, "");
}

TEST(Conversions, TheStatusAsJsonCarriesItsFigures) {
  lanecast_ServiceStatus s{};
  copy_text("lanecastd-a", s.instance);
  copy_text("early-warning", s.model_name);
  copy_text("3", s.model_version);
  s.active_vehicles = 12;
  s.intents_published = 3456;
  s.overloaded = true;
  s.keyless_intent_readers = 2;
  s.ownership_strength = -1;
  const nlohmann::json j = status_to_json(s);
  EXPECT_EQ(j.at("instance"), "lanecastd-a");
  EXPECT_EQ(j.at("model"), "early-warning 3");
  EXPECT_EQ(j.at("active_vehicles"), 12);
  EXPECT_EQ(j.at("intents_published"), 3456);
  EXPECT_EQ(j.at("overloaded"), true);
  EXPECT_EQ(j.at("keyless_intent_readers"), 2);
  EXPECT_EQ(j.at("ownership_strength"), -1);
}

// The ROS 2 mirror is a copy of the bytes: each field at the same place, so the same values.
#define LANECAST_SAME_PLACE(Wire, Ros2, field) \
  EXPECT_EQ(offsetof(Wire, field), offsetof(Ros2, field)) << #field

TEST(Conversions, AnIntentInItsRos2MirrorHasEveryFieldAtItsPlaceWithItsValue) {
  using Ros2 = lanecast_msgs_msg_dds__LaneChangeIntent_;
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, ego_id);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, segment_id);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, source_time_ns);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, change_probability);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, change);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, roles_present);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, model_name);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, feature_preset);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, service_time_ns);
  LANECAST_SAME_PLACE(lanecast_LaneChangeIntent, Ros2, seconds_to_crossing);
  lanecast_LaneChangeIntent intent{};
  intent.ego_id = 17;
  intent.frame = 1234;
  intent.change_probability = 0.75F;
  intent.change = true;
  intent.right_probability = -1.0F;
  copy_text("early-warning", intent.model_name);
  intent.service_time_ns = 987'654;
  intent.seconds_to_crossing = 2.5F;
  const Ros2 ros2 = mirror<Ros2>(intent);
  EXPECT_EQ(ros2.ego_id, 17);
  EXPECT_EQ(ros2.frame, 1234);
  EXPECT_EQ(ros2.change_probability, 0.75F);
  EXPECT_TRUE(ros2.change);
  EXPECT_EQ(ros2.right_probability, -1.0F);
  EXPECT_STREQ(ros2.model_name, "early-warning");
  EXPECT_EQ(ros2.service_time_ns, 987'654);
  EXPECT_EQ(ros2.seconds_to_crossing, 2.5F);
}

TEST(Conversions, AStatusInItsRos2MirrorHasItsFiguresAtTheirPlaces) {
  using Ros2 = lanecast_msgs_msg_dds__ServiceStatus_;
  LANECAST_SAME_PLACE(lanecast_ServiceStatus, Ros2, instance);
  LANECAST_SAME_PLACE(lanecast_ServiceStatus, Ros2, latency_p99_ms);
  LANECAST_SAME_PLACE(lanecast_ServiceStatus, Ros2, intents_published);
  LANECAST_SAME_PLACE(lanecast_ServiceStatus, Ros2, model_name);
  LANECAST_SAME_PLACE(lanecast_ServiceStatus, Ros2, ownership_strength);
  LANECAST_SAME_PLACE(lanecast_ServiceStatus, Ros2, keyless_intent_readers);
  lanecast_ServiceStatus status{};
  copy_text("lanecastd-a", status.instance);
  status.intents_published = 3456;
  status.keyless_intent_readers = 2;
  const Ros2 ros2 = mirror<Ros2>(status);
  EXPECT_STREQ(ros2.instance, "lanecastd-a");
  EXPECT_EQ(ros2.intents_published, 3456U);
  EXPECT_EQ(ros2.keyless_intent_readers, 2U);
}
#undef LANECAST_SAME_PLACE

}  // namespace
}  // namespace lanecast::wire
