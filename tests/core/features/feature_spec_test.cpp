#include "core/features/feature_spec.hpp"

#include <gtest/gtest.h>

namespace lanecast::core {
namespace {

TEST(FeatureSpec, PresetsMatchThePapersTableTwo) {
  const FeatureSpec cacc = *feature_preset("cacc");
  EXPECT_EQ(cacc.features_per_frame(), 24);
  EXPECT_EQ(cacc.features_per_window(), 120);  // 8 vehicles x 5 frames x 3
  const FeatureSpec acc = *feature_preset("acc");
  EXPECT_EQ(acc.features_per_frame(), 6);
  EXPECT_EQ(acc.features_per_window(), 30);  // 3 vehicles x 5 frames x 2
  EXPECT_EQ(acc.feature_names(),
            (std::vector<std::string>{"LP.dp", "LP.dv", "PV.dp", "PV.dv", "RP.dp", "RP.dv"}));
  EXPECT_EQ(feature_preset("following")->feature_names().front(), "LF.dp");
  EXPECT_EQ(feature_preset("acc-alongside")->roles.size(), 5U);
  EXPECT_TRUE(cacc.uses_acceleration());
  EXPECT_FALSE(acc.uses_acceleration());
  const Result<FeatureSpec> bad = feature_preset("cac");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().message(),
            "unknown feature preset 'cac', expected one of: cacc, acc, following, acc-alongside");
}

TEST(FeatureSpec, MaskAndEgoFeaturesExtendAFrame) {
  FeatureSpec spec = *feature_preset("acc");
  spec.missing = MissingEncoding::kMask;
  spec.ego_quantities = {EgoQuantity::kLaneOffset, EgoQuantity::kVy};
  EXPECT_EQ(spec.features_per_frame(), 3 * 3 + 2);
  const auto names = spec.feature_names();
  EXPECT_EQ(names[2], "LP.present");
  EXPECT_EQ(names.back(), "ego.vy");
}

TEST(FeatureSpec, ValidationRejectsUnusableSpecs) {
  FeatureSpec spec = *feature_preset("cacc");
  EXPECT_TRUE(spec.validate().is_ok());
  spec.frames = 0;
  EXPECT_FALSE(spec.validate().is_ok());
  spec = *feature_preset("cacc");
  spec.roles.push_back(Role::kLA);
  EXPECT_FALSE(spec.validate().is_ok());
  spec = *feature_preset("cacc");
  spec.horizon_s = -1.0;
  EXPECT_FALSE(spec.validate().is_ok());
  spec = FeatureSpec{};
  EXPECT_FALSE(spec.validate().is_ok());
  spec.ego_quantities = {EgoQuantity::kVy};
  EXPECT_TRUE(spec.validate().is_ok());
}

TEST(FeatureSpec, NamesParseBack) {
  Quantity q{};
  EXPECT_TRUE(parse_quantity("dvy", q));
  EXPECT_EQ(q, Quantity::kDvy);
  EXPECT_FALSE(parse_quantity("dz", q));
  WindowEnd w{};
  EXPECT_TRUE(parse_window_end("before_crossing", w));
  EXPECT_EQ(w, WindowEnd::kBeforeCrossing);
  MissingEncoding m{};
  EXPECT_TRUE(parse_missing_encoding("mask", m));
  EgoQuantity e{};
  EXPECT_TRUE(parse_ego_quantity("lane_offset", e));
}

}  // namespace
}  // namespace lanecast::core
