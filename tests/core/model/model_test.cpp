#include "core/model/model.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/data/highd_io.hpp"
#include "core/random.hpp"
#include "tests/core/model/naive_lstm.hpp"

namespace lanecast::core {
namespace {

ModelDefinition small_model(OutputKind output = OutputKind::kBinary) {
  ModelDefinition def;
  def.name = "test-cacc";
  def.version = "1";
  def.spec = *feature_preset("acc");
  def.network = random_network(6, 16, 2, 8, Activation::kRelu, output, 21);
  Rng rng(4);
  def.normalisation.mean = Eigen::VectorXf(6);
  def.normalisation.std = Eigen::VectorXf(6);
  for (Eigen::Index i = 0; i < 6; ++i) {
    def.normalisation.mean(i) = static_cast<float>(rng.uniform(0, 40));
    def.normalisation.std(i) = static_cast<float>(rng.uniform(1, 20));
  }
  def.provenance = {{"data", "unit test"}};
  std::vector<std::vector<float>> windows;
  for (int w = 0; w < 4; ++w) {
    std::vector<float> v(30);
    for (float& x : v) x = static_cast<float>(rng.uniform(0, 60));
    windows.push_back(v);
  }
  EXPECT_TRUE(attach_test_vectors(def, windows).is_ok());
  return def;
}

std::string text_with(const ModelDefinition& def,
                      const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = model_to_json(def);
  edit(j);
  return j.dump();
}

std::string load_error(const std::string& text) {
  Result<ModelDefinition> def = model_from_text(text);
  if (!def) return def.status().message();
  Result<std::shared_ptr<const Model>> model = Model::create(std::move(*def));
  return model ? "" : model.status().message();
}

TEST(ModelFile, KeepsItsDecisionRule) {
  ModelDefinition def = small_model();
  EXPECT_FALSE(model_to_json(def)["decision"].contains("k"));  // a plain threshold, as version 1
  def.decision = {0.7, 0.4, 3, 5};
  const nlohmann::json j = model_to_json(def);
  EXPECT_EQ(j["decision"]["off_threshold"], 0.4);
  Result<ModelDefinition> back = model_from_text(j.dump());
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->decision, def.decision);
  EXPECT_FALSE(j["decision"].contains("release"));  // one frame, as files before it
  def.decision.release = 50;
  back = model_from_text(model_to_text(def));
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->decision.release, 50);
}

// The profile a file says it was trained under; a provenance that names none, or names it with
// something other than a string, gives "".
TEST(ModelFile, ReadsTheSensingItWasTrainedUnder) {
  const auto sensing_of = [](const nlohmann::json& provenance) {
    ModelDefinition def = small_model(OutputKind::kBinary);
    def.provenance = provenance;
    return (*Model::create(std::move(def)))->trained_sensing();
  };
  EXPECT_EQ(sensing_of({{"sensing", {{"profile", "radar"}, {"seed", 1}}}}), "radar");
  EXPECT_EQ(sensing_of({{"data", "unit test"}}), "");
  EXPECT_EQ(sensing_of({{"sensing", "radar"}}), "");
  EXPECT_EQ(sensing_of({{"sensing", {{"profile", 5}}}}), "");
}

TEST(ModelFile, KeepsWhetherItPadsItsHistory) {
  ModelDefinition def = small_model();
  EXPECT_FALSE(model_to_json(def)["features"].contains("pad_history"));  // files before it
  def.spec.pad_history = true;
  Result<ModelDefinition> back = model_from_text(model_to_text(def));
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_TRUE(back->spec.pad_history);
  EXPECT_EQ(back->spec.history_needed(), 1);
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j["features"]["pad_history"] = 1; })),
            "features.pad_history: expected true or false");
}

TEST(ModelFile, RoundTripsAndReplaysItsTestVectors) {
  for (OutputKind kind :
       {OutputKind::kBinary, OutputKind::kThreeClass, OutputKind::kThreeClassTime}) {
    const ModelDefinition def = small_model(kind);
    Result<ModelDefinition> back = model_from_text(model_to_text(def));
    ASSERT_TRUE(back) << back.status().message();
    EXPECT_EQ(back->network.output_kind, kind);
    EXPECT_EQ(back->network.output.w, def.network.output.w);
    EXPECT_EQ(back->spec, def.spec);
    EXPECT_EQ(back->network.lstm[1].w_hh, def.network.lstm[1].w_hh);
    EXPECT_EQ(back->normalisation.std, def.normalisation.std);
    EXPECT_EQ(back->provenance, def.provenance);
    Result<std::shared_ptr<const Model>> model = Model::create(std::move(*back));
    ASSERT_TRUE(model) << model.status().message();
    EXPECT_EQ((*model)->name(), "test-cacc");
  }
}

// The seconds to the crossing: the fourth output as it is (at least 0), beside a softmax over the
// first three; NaN from a model without them.
TEST(ModelFile, ReadsTheSecondsToTheCrossingFromTheTimeOutput) {
  const std::shared_ptr<const Model> timed =
      *Model::create(small_model(OutputKind::kThreeClassTime));
  ASSERT_TRUE(timed->has_time_output());
  EXPECT_EQ(timed->num_classes(), 3);
  EXPECT_EQ(timed->num_outputs(), 4);
  const float row[] = {0.2F, 0.5F, 0.3F, 2.75F};
  EXPECT_FLOAT_EQ(timed->change_probability(row), 0.8F);
  EXPECT_FLOAT_EQ(timed->seconds_to_crossing(row), 2.75F);
  const float early[] = {0.9F, 0.05F, 0.05F, -0.4F};
  EXPECT_FLOAT_EQ(timed->seconds_to_crossing(early), 0.0F);
  const std::shared_ptr<const Model> plain = *Model::create(small_model(OutputKind::kThreeClass));
  EXPECT_FALSE(plain->has_time_output());
  EXPECT_TRUE(std::isnan(plain->seconds_to_crossing(row)));
  // A softmax+linear layer must have four rows.
  EXPECT_EQ(load_error(text_with(
                small_model(OutputKind::kThreeClass),
                [](nlohmann::json& j) { j["layers"][3]["activation"] = "softmax+linear"; })),
            "layers[3].w: expected 4x8, got 3x8");
}

TEST(ModelFile, PredictNormalisesThenRunsTheNetwork) {
  const ModelDefinition def = small_model();
  const std::shared_ptr<const Model> model = *Model::create(def);
  const std::vector<float>& raw = def.test_vectors.inputs[2];
  std::vector<float> normalised(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const auto f = static_cast<Eigen::Index>(i % 6);
    normalised[i] = (raw[i] - def.normalisation.mean(f)) / def.normalisation.std(f);
  }
  LstmWorkspace ws = model->make_workspace(1);
  float p = 0.0F;
  model->predict(raw.data(), 1, ws, &p);
  EXPECT_NEAR(p, testing::naive_forward(def.network, 5, normalised.data())[0], 1e-5);
}

TEST(ModelFile, SavesAndLoadsFiles) {
  const auto path = std::filesystem::temp_directory_path() / "lanecast_model_test.json";
  ASSERT_TRUE(save_model(small_model(), path).is_ok());
  Result<std::shared_ptr<const Model>> model = load_model(path);
  ASSERT_TRUE(model) << model.status().message();
  std::filesystem::remove(path);
  EXPECT_FALSE(load_model(path));
}

TEST(ModelFile, AParseWithACancelFlagReadsTheSameAndStopsOnceItIsSet) {
  const ModelDefinition def = small_model();
  const std::string text = model_to_text(def);
  std::atomic<bool> cancel{false};
  Result<ModelDefinition> read = model_from_text(text, &cancel);
  ASSERT_TRUE(read) << read.status().message();
  EXPECT_EQ(read->network.lstm[0].w_ih, def.network.lstm[0].w_ih);
  EXPECT_EQ(read->test_vectors.outputs, def.test_vectors.outputs);
  // A bad file is still a parse error, not a cancellation.
  Result<ModelDefinition> truncated = model_from_text(text.substr(0, text.size() / 2), &cancel);
  ASSERT_FALSE(truncated);
  EXPECT_EQ(truncated.status().code(), StatusCode::kParseError);
  cancel.store(true);
  Result<ModelDefinition> cancelled = model_from_text(text, &cancel);
  ASSERT_FALSE(cancelled);
  EXPECT_EQ(cancelled.status().code(), StatusCode::kCancelled);
}

TEST(ModelFileErrors, NameTheJsonPathAndWhatWasExpected) {
  const ModelDefinition def = small_model();
  EXPECT_EQ(load_error(text_with(def,
                                 [](nlohmann::json& j) {
                                   j["layers"][1]["w_hh"] = nlohmann::json::array();
                                   for (int r = 0; r < 64; ++r)
                                     j["layers"][1]["w_hh"].push_back(std::vector<float>(8, 0.0F));
                                 })),
            "layers[1].w_hh: expected 64x16, got 64x8");
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["layers"][0]["w_ih"][3][2] = "x"; })),
      "layers[0].w_ih[3][2]: expected a number, got string");
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["layers"][2]["bias"][1] = nullptr; })),
      "layers[2].bias[1]: expected a number, got null");
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j.erase("normalisation"); })),
            "normalisation: missing");
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j["format_version"] = 2; })),
            "format_version: this lanecast reads version 1, got 2");
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j["features"]["roles"][0] = "XX"; })),
            "features.roles[0]: expected a role (LA, LP, PV, RP, RA, RF, FV, LF), got 'XX'");
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j["decision"]["threshold"] = 1.5; })),
            "decision.threshold: expected a probability in (0, 1)");
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j["decision"]["k"] = 2; })),
            "decision.n: missing");
  EXPECT_EQ(load_error(text_with(def,
                                 [](nlohmann::json& j) {
                                   j["decision"]["k"] = 4;
                                   j["decision"]["n"] = 3;
                                 })),
            "decision.k: expected 1..n (3), got 4");
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["decision"]["off_threshold"] = 0.9; })),
      "decision.off_threshold: expected a probability in (0, threshold]");
  EXPECT_EQ(load_error(text_with(def, [](nlohmann::json& j) { j["decision"]["release"] = 0; })),
            "decision.release: expected 1..1000 frames, got 0");
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["normalisation"]["std"][0] = 0.0; })),
      "normalisation.std: expected positive values");
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["layers"][3]["activation"] = "tanh"; })),
      "layers[3].activation: expected 'sigmoid' (keep/change), 'softmax' (keep/left/right) or "
      "'softmax+linear' (keep/left/right and the seconds to the crossing), got 'tanh'");
  // The spec's features per frame must be what the network takes.
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["features"]["quantities"] = {"dp"}; })),
      "normalisation: expected 3 values in mean and std (one per feature of a frame)");
  EXPECT_EQ(load_error(text_with(def,
                                 [](nlohmann::json& j) {
                                   j["features"]["quantities"] = {"dp"};
                                   j["normalisation"]["mean"] = {0.0, 0.0, 0.0};
                                   j["normalisation"]["std"] = {1.0, 1.0, 1.0};
                                 })),
            "layers[0].w_ih: expected 64x3, got 64x6");
  const std::string truncated = model_to_text(def).substr(0, 500);
  EXPECT_EQ(load_error(truncated).rfind("not valid JSON: ", 0), 0U) << load_error(truncated);
}

TEST(ModelFileErrors, RejectsAFileWhoseTestVectorsDoNotReproduce) {
  const ModelDefinition def = small_model();
  const std::string message = load_error(text_with(def, [](nlohmann::json& j) {
    j["test_vectors"]["outputs"][1][0] = j["test_vectors"]["outputs"][1][0].get<double>() + 0.01;
  }));
  EXPECT_EQ(message.rfind("test_vectors.outputs[1][0]: the model computes", 0), 0U) << message;
  // A changed weight is caught by the vectors even though every shape is right.
  const std::string tampered = load_error(text_with(def, [](nlohmann::json& j) {
    j["layers"][3]["bias"][0] = j["layers"][3]["bias"][0].get<double>() + 0.5;
  }));
  EXPECT_NE(tampered.find("the model computes"), std::string::npos) << tampered;
  EXPECT_EQ(
      load_error(text_with(def, [](nlohmann::json& j) { j["test_vectors"]["tolerance"] = 0.5; })),
      "test_vectors.tolerance: expected a value in (0, 0.01]");
}

// tests/data/pytorch_lstm.json was written by tools/export_pytorch.py from a PyTorch model (see
// tests/data/README.md); its test vectors are PyTorch's own outputs.
TEST(ModelFile, MatchesPyTorchOnTheExportedFixture) {
  const std::filesystem::path path =
      std::filesystem::path(LANECAST_TEST_DATA_DIR) / "pytorch_lstm.json";
  Result<std::shared_ptr<const Model>> model = load_model(path);
  ASSERT_TRUE(model) << model.status().message();
  const ModelDefinition& def = (*model)->definition();
  EXPECT_EQ(def.provenance.value("exporter", ""), "tools/export_pytorch.py");
  EXPECT_LE(def.test_vectors.tolerance, 1e-5);
  ASSERT_GE(def.test_vectors.inputs.size(), 8U);
  LstmWorkspace ws = (*model)->make_workspace(1);
  for (std::size_t i = 0; i < def.test_vectors.inputs.size(); ++i) {
    float p = 0.0F;
    (*model)->predict(def.test_vectors.inputs[i].data(), 1, ws, &p);
    EXPECT_NEAR(p, def.test_vectors.outputs[i][0], 1e-5) << i;
  }
}

}  // namespace
}  // namespace lanecast::core
