#include "cli/early_warning.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

namespace lanecast::cli {
namespace {

// `detected` of `n` lane changes, each warned `lead_s` ahead, and `false_alarms` over one
// vehicle-hour.
core::AlarmReport alarms(int n, int detected, double lead_s, int false_alarms) {
  core::AlarmReport r;
  for (int i = 0; i < n; ++i) {
    r.lane_changes.push_back({1, i + 1, 100, i < detected, i < detected ? lead_s : 0.0});
  }
  r.vehicles.push_back({1, 1, 1.0, false_alarms});
  r.false_alarms = false_alarms;
  r.exposure_hours = 1.0;
  return r;
}

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(EarlyWarningReport, SetsTheBaselinesAtTheRecallOfWarningsAheadAndJudgesTheGoalThere) {
  EarlyWarningReport r;
  r.test = {1};
  ArmResult a;
  a.name = "CACC, ideal";
  a.features = "cacc";
  a.sensing = "ideal";
  a.report = alarms(10, 10, 2.2, 2);     // recall 1, every warning 2.2 s ahead, 2 per hour
  for (std::size_t i = 0; i < 9; ++i) {  // 9 of the 10 warnings name the side, rightly
    a.report.lane_changes[i].side = core::Side::kLeft;
    a.report.lane_changes[i].warned = core::Side::kLeft;
  }
  a.baselines["lateral speed threshold"] = {alarms(10, 10, 1.2, 7), alarms(10, 10, 2.2, 150)};
  // At the model's recall of warnings >= 1 s ahead: 20 per hour (10x); >= 2 s: 8 (4x).
  a.baselines_warned["lateral speed threshold"] = {alarms(10, 10, 1.5, 20), alarms(10, 10, 2.5, 8)};
  a.baseline_curves["lateral speed threshold"] = {};
  r.arms.push_back(a);
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / ("ew_report_" + std::to_string(::getpid()));
  ASSERT_TRUE(write_early_warning_report(r, out.string()).is_ok());
  const std::string readme = read(out / "README.md");
  EXPECT_NE(readme.find("| CACC, ideal | lateral speed threshold | 1.000, 20.00 | 10.0x | 1.000, "
                        "8.00 | 4.0x |"),
            std::string::npos)
      << readme;
  EXPECT_NE(readme.find("| 10 | 9 of 9 (100.0%) |"), std::string::npos);  // the side column
  EXPECT_NE(readme.find("| the same, at the recall of lane changes warned >= 1 s ahead | lateral "
                        "speed threshold: 10.0x | yes |"),
            std::string::npos);
  EXPECT_NE(readme.find("| the same, at the recall of lane changes warned >= 2 s ahead | lateral "
                        "speed threshold: 4.0x | **no** |"),
            std::string::npos);
  const nlohmann::json results = nlohmann::json::parse(read(out / "results.json"));
  EXPECT_TRUE(results.dump().find("at_recall_warned_1s_ahead") != std::string::npos);
  std::filesystem::remove_all(out);
}

// With --site-data, each model's calibrated rule is reported beside the shipped one, and the goals
// are judged at it too: all three at one rule, and the advantage at the recall of warnings ahead.
TEST(EarlyWarningReport, ReportsTheRuleCalibratedForTheSiteAndJudgesTheGoalsAtIt) {
  EarlyWarningReport r;
  r.test = {1};
  r.site = {201, 202};
  r.site_data = {"site/"};
  r.budget = 2.0;
  ArmResult a;
  a.name = "CACC, ideal";
  a.features = "cacc";
  a.sensing = "ideal";
  a.report = alarms(10, 10, 2.6, 4);
  a.baselines["lateral speed threshold"] = {alarms(10, 10, 1.2, 7), alarms(10, 10, 2.6, 150)};
  a.baselines_warned["lateral speed threshold"] = {alarms(10, 10, 1.5, 20), alarms(10, 10, 2.5, 8)};
  a.baseline_curves["lateral speed threshold"] = {};
  SiteCalibrated site;
  site.rule = {0.9, 0.45, 3, 5};
  site.on_site = alarms(20, 19, 1.9, 2);
  site.report = alarms(10, 9, 1.8, 1);  // recall 0.9, 1.8 s ahead, 1 per hour
  site.baselines_at_recall["lateral speed threshold"] = alarms(10, 9, 1.0, 3);
  site.baselines_warned["lateral speed threshold"] = {alarms(10, 9, 1.5, 6), alarms(10, 9, 2.5, 4)};
  a.site = site;
  r.arms.push_back(a);
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / ("ew_site_" + std::to_string(::getpid()));
  ASSERT_TRUE(write_early_warning_report(r, out.string()).is_ok());
  const std::string readme = read(out / "README.md");
  EXPECT_NE(readme.find("early-warning --site-data site/ --out"), std::string::npos) << readme;
  EXPECT_NE(readme.find("on recordings 201,202 of the held-out location"), std::string::npos);
  EXPECT_NE(readme.find("| CACC, ideal | ideal | on 0.900, off 0.450, 3 of 5 frames | 2.00, 0.950 "
                        "| 0.900 ["),
            std::string::npos);
  EXPECT_NE(readme.find("| lateral speed threshold 3.00, 3.0x | lateral speed threshold 6.00, "
                        "6.0x | lateral speed threshold 4.00, 4.0x |"),
            std::string::npos);
  EXPECT_NE(readme.find("at one rule, calibrated for the site | recall 0.900, median lead 1.80 s, "
                        "1.00 false alarms per vehicle-hour | **no** |"),
            std::string::npos);
  EXPECT_NE(readme.find("| <= 2 false alarms per vehicle-hour at the rule calibrated for the site "
                        "| 1.00 | yes |"),
            std::string::npos);
  EXPECT_NE(readme.find("warned >= 1 s ahead, >= 5x fewer false alarms than the best lateral "
                        "baseline | lateral speed threshold: 6.0x | yes |"),
            std::string::npos);
  EXPECT_NE(readme.find("warned >= 2 s ahead, >= 5x fewer false alarms than the best lateral "
                        "baseline | lateral speed threshold: 4.0x | **no** |"),
            std::string::npos);
  const nlohmann::json results = nlohmann::json::parse(read(out / "results.json"));
  EXPECT_EQ(results["site"]["recordings"], nlohmann::json({201, 202}));
  const nlohmann::json& calibrated = results["arms"][0]["site_calibrated"];
  EXPECT_DOUBLE_EQ(calibrated["rule"]["threshold"].get<double>(), 0.9);
  EXPECT_DOUBLE_EQ(calibrated["alarms"]["false_alarms_per_vehicle_hour"].get<double>(), 1.0);
  EXPECT_TRUE(
      calibrated["baselines"]["lateral speed threshold"].contains("at_recall_warned_2s_ahead"));
  std::filesystem::remove_all(out);
}

// The recipe's features are what its option text says (the text the report prints to remake
// models/default.json): the CACC arm reads all eight roles, the ACC arm the three ahead.
TEST(EarlyWarningRecipe, ItsSpecIsItsOptionText) {
  const core::Result<core::FeatureSpec> cacc = early_warning_spec("cacc");
  ASSERT_TRUE(cacc) << cacc.status().message();
  EXPECT_EQ(cacc->roles.size(), 8U);
  EXPECT_EQ(cacc->frames, 5);
  EXPECT_EQ(cacc->frame_stride, 10);
  EXPECT_EQ(cacc->missing, core::MissingEncoding::kMask);
  EXPECT_EQ(cacc->ego_quantities.size(), 9U);
  EXPECT_EQ(cacc->features_per_frame(), 49);
  EXPECT_EQ(cacc->preset, "custom");
  const core::Result<core::FeatureSpec> acc = early_warning_spec("acc");
  ASSERT_TRUE(acc) << acc.status().message();
  const std::vector<core::Role> ahead = {core::Role::kLP, core::Role::kPV, core::Role::kRP};
  EXPECT_EQ(acc->roles, ahead);
  EXPECT_EQ(acc->quantities, cacc->quantities);
  EXPECT_FALSE(early_warning_spec("following"));
}

}  // namespace
}  // namespace lanecast::cli
