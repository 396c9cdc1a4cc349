#include "core/train/trainer.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/random.hpp"
#include "tests/core/model/naive_lstm.hpp"

namespace lanecast::core {
namespace {

struct GradCase {
  Activation activation;
  OutputKind output;
  LossWeighting weighting = {};  // positive weight (binary), focal gamma
};

class GradientCheck : public ::testing::TestWithParam<GradCase> {};

// Every parameter block's analytic gradient against central differences of the loss.
// A small network and batch whose loss the gradient check differentiates numerically.
struct GradProblem {
  static constexpr Eigen::Index kFrames = 4;
  static constexpr Eigen::Index kBatch = 12;
  LstmNetwork net;
  std::vector<float> windows;
  std::vector<int> classes;
  std::vector<float> seconds;  // time output: the lane changes' seconds to the crossing, else NaN
  LossWeighting weighting;
  TrainScratchPtr scratch = make_train_scratch();

  explicit GradProblem(const GradCase& c) : weighting(c.weighting) {
    TrainOptions o;
    o.units = 6;
    o.dense_units = 4;
    o.activation = c.activation;
    o.output = c.output;
    Rng rng(3);
    net = initial_network(3, o, rng);
    // Non-zero biases so every path carries gradient.
    for (auto& l : net.lstm) {
      for (Eigen::Index i = 0; i < l.bias.size(); ++i)
        l.bias(i) = static_cast<float>(rng.uniform(-0.3, 0.5));
    }
    net.dense.bias =
        Eigen::VectorXf::Constant(net.dense.bias.size(), 1.5F);  // live ReLUs, off the kink
    windows.resize(kFrames * kBatch * 3);
    for (float& v : windows) v = static_cast<float>(rng.normal() * 0.5);  // keeps ReLU units live
    classes.resize(kBatch);
    for (Eigen::Index i = 0; i < kBatch; ++i)
      classes[static_cast<std::size_t>(i)] =
          static_cast<int>(i % (c.output == OutputKind::kBinary ? 2 : 3));
    if (c.output == OutputKind::kThreeClassTime) {
      // Errors on both sides of the Huber loss's 1 s.
      for (const int y : classes) {
        seconds.push_back(y == 0 ? std::nanf("") : static_cast<float>(rng.uniform(0.0, 4.0)));
      }
    }
  }
  // The loss, and the gradients into `grads` when given.
  double loss(LstmNetwork* grads = nullptr) {
    return loss_and_gradients(net, kFrames, windows.data(), classes.data(), kBatch, 0.0, nullptr,
                              grads, *scratch, nullptr, weighting,
                              seconds.empty() ? nullptr : seconds.data());
  }
};

// One parameter block's analytic gradient against central differences of the loss, skipping
// parameters where a ReLU switches within the step (no derivative there).
void check_block(GradProblem& p, const std::vector<bool>& base_pattern, const std::string& name,
                 float* weights, const float* analytic, Eigen::Index size) {
  constexpr float kEps = 3e-3F;
  double diff = 0.0;
  double norm = 0.0;
  Eigen::Index skipped = 0;
  for (Eigen::Index i = 0; i < size; ++i) {
    const float saved = weights[i];
    weights[i] = saved + kEps;
    const double plus = p.loss();
    const bool kink_plus = relu_pattern(*p.scratch) != base_pattern;
    weights[i] = saved - kEps;
    const double minus = p.loss();
    const bool kink_minus = relu_pattern(*p.scratch) != base_pattern;
    weights[i] = saved;
    if (kink_plus || kink_minus) {
      ++skipped;
      continue;
    }
    const double numeric = (plus - minus) / (2.0 * static_cast<double>(kEps));
    const auto a = static_cast<double>(analytic[i]);
    diff += (numeric - a) * (numeric - a);
    norm += numeric * numeric + a * a;
  }
  EXPECT_LE(skipped * 4, size) << name << ": too many parameters sit at a ReLU kink";
  ASSERT_GT(norm, 1e-8) << name << " carries no gradient";
  // 2% of the gradient, plus the float rounding of the loss (~1e-6) over 2 eps per parameter.
  const double allowed =
      2e-2 * std::sqrt(norm) + 2e-4 * std::sqrt(static_cast<double>(size - skipped));
  EXPECT_LT(std::sqrt(diff), allowed) << name << ": |numeric - analytic| = " << std::sqrt(diff)
                                      << ", |gradient| ~ " << std::sqrt(norm / 2);
}

TEST_P(GradientCheck, MatchesFiniteDifferencesForEveryParameterBlock) {
  GradProblem p(GetParam());
  LstmNetwork grads;
  p.loss(&grads);
  const std::vector<bool> base = relu_pattern(*p.scratch);
  LstmNetwork& net = p.net;
  for (std::size_t l = 0; l < net.lstm.size(); ++l) {
    const std::string n = "lstm[" + std::to_string(l) + "]";
    check_block(p, base, n + ".w_ih", net.lstm[l].w_ih.data(), grads.lstm[l].w_ih.data(),
                net.lstm[l].w_ih.size());
    check_block(p, base, n + ".w_hh", net.lstm[l].w_hh.data(), grads.lstm[l].w_hh.data(),
                net.lstm[l].w_hh.size());
    check_block(p, base, n + ".bias", net.lstm[l].bias.data(), grads.lstm[l].bias.data(),
                net.lstm[l].bias.size());
  }
  check_block(p, base, "dense.w", net.dense.w.data(), grads.dense.w.data(), net.dense.w.size());
  check_block(p, base, "dense.bias", net.dense.bias.data(), grads.dense.bias.data(),
              net.dense.bias.size());
  check_block(p, base, "output.w", net.output.w.data(), grads.output.w.data(), net.output.w.size());
  check_block(p, base, "output.bias", net.output.bias.data(), grads.output.bias.data(),
              net.output.bias.size());
}

INSTANTIATE_TEST_SUITE_P(
    Networks, GradientCheck,
    ::testing::Values(GradCase{Activation::kTanh, OutputKind::kBinary},
                      GradCase{Activation::kRelu, OutputKind::kBinary},
                      GradCase{Activation::kRelu, OutputKind::kBinary, {7.5}},
                      GradCase{Activation::kTanh, OutputKind::kBinary, {3.0, 2.0}},
                      GradCase{Activation::kTanh, OutputKind::kThreeClass, {1.0, 2.0}},
                      GradCase{Activation::kRelu, OutputKind::kThreeClass, {1.0, 0.5}},
                      GradCase{Activation::kTanh, OutputKind::kThreeClass},
                      GradCase{Activation::kRelu, OutputKind::kThreeClass},
                      GradCase{Activation::kTanh, OutputKind::kThreeClassTime}));

TEST(Trainer, TheTrainingForwardPassIsTheInferencePass) {
  TrainOptions o;
  o.units = 8;
  o.dense_units = 5;
  Rng rng(3);
  const LstmNetwork net = initial_network(4, o, rng);
  std::vector<float> windows(3 * 7 * 4);
  for (float& v : windows) v = static_cast<float>(rng.normal());
  const std::vector<int> classes(7, 0);
  TrainScratchPtr scratch = make_train_scratch();
  loss_and_gradients(net, 3, windows.data(), classes.data(), 7, 0.0, nullptr, nullptr, *scratch);
  for (Eigen::Index w = 0; w < 7; ++w) {
    EXPECT_NEAR(scratch_probability(*scratch, w),
                testing::naive_forward(net, 3, windows.data() + w * 12)[0], 1e-5);
  }
}

// The focal loss's value against its definition, -(1 - p)^gamma log p of each window's true class
// over the batch, from the probabilities the pass gives; gamma 0 is the plain cross-entropy.
TEST(Trainer, TheFocalLossIsItsDefinitionOverTheTrueClassProbabilities) {
  for (const OutputKind kind : {OutputKind::kBinary, OutputKind::kThreeClass}) {
    for (const double gamma : {0.0, 0.5, 2.0}) {
      GradProblem p(GradCase{Activation::kTanh, kind, {1.0, gamma}});
      const double loss = p.loss();
      double naive = 0.0;
      for (Eigen::Index w = 0; w < GradProblem::kBatch; ++w) {
        const int y = p.classes[static_cast<std::size_t>(w)];
        const auto p0 = static_cast<double>(scratch_probability(*p.scratch, w, 0));
        const double p_true = kind == OutputKind::kBinary
                                  ? (y == 1 ? p0 : 1.0 - p0)
                                  : static_cast<double>(scratch_probability(*p.scratch, w, y));
        naive += -std::pow(1.0 - p_true, gamma) * std::log(p_true);
      }
      EXPECT_NEAR(loss, naive / GradProblem::kBatch, 1e-6) << "gamma " << gamma;
    }
  }
  GradProblem plain(GradCase{Activation::kTanh, OutputKind::kThreeClass});
  GradProblem zero(GradCase{Activation::kTanh, OutputKind::kThreeClass, {1.0, 0.0}});
  LstmNetwork a;
  LstmNetwork b;
  EXPECT_EQ(plain.loss(&a), zero.loss(&b));
  EXPECT_EQ(a.output.w, b.output.w);
  // A larger gamma weighs the windows the network already gets right less: the loss falls.
  GradProblem focal(GradCase{Activation::kTanh, OutputKind::kThreeClass, {1.0, 2.0}});
  EXPECT_LT(focal.loss(), plain.loss());
}

// A task with a known answer: a lane change when the last frame's first feature is positive.
SampleSet separable_set(std::size_t n, std::uint64_t seed) {
  SampleSet s;
  s.spec.roles = {Role::kPV};
  s.spec.quantities = {Quantity::kDp, Quantity::kDv};
  s.spec.frames = 3;
  Rng rng(seed);
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<float> w(6);
    for (float& v : w) v = static_cast<float>(rng.normal() * 3.0 + 10.0);
    SampleInfo info;
    info.label = w[4] > 10.0F ? 1 : 0;
    info.manoeuvre = info.label ? Manoeuvre::kLeft : Manoeuvre::kKeep;
    s.info.push_back(info);
    s.features.insert(s.features.end(), w.begin(), w.end());
  }
  return s;
}

TEST(Trainer, LearnsASeparableTaskDeterministically) {
  const SampleSet train = separable_set(600, 1);
  const SampleSet val = separable_set(200, 2);
  TrainOptions o;
  o.units = 8;
  o.dense_units = 8;
  o.epochs = 25;
  o.learning_rate = 3e-3;
  o.seed = 5;
  std::vector<EpochReport> reports;
  Result<TrainResult> r =
      train_network(train, &val, o, [&](const EpochReport& e) { reports.push_back(e); });
  ASSERT_TRUE(r) << r.status().message();
  ASSERT_EQ(reports.size(), 25U);
  EXPECT_LT(reports.back().train_loss, reports.front().train_loss);
  EXPECT_GT(r->history[static_cast<std::size_t>(r->best_epoch - 1)].validation_accuracy, 0.93);
  // Normalisation comes from the training split only.
  EXPECT_NEAR(r->normalisation.mean(0), 10.0F, 0.5F);
  Result<TrainResult> again = train_network(train, &val, o);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->network.lstm[1].w_hh, r->network.lstm[1].w_hh);
  EXPECT_EQ(again->best_epoch, r->best_epoch);
}

TEST(Trainer, DrawnMasksGiveTheSameLossAndGradientsAsDrawingInside) {
  const SampleSet set = separable_set(40, 7);
  TrainOptions o;
  o.units = 8;
  o.dense_units = 8;
  Rng init(3);
  const LstmNetwork net = initial_network(2, o, init);  // PV x dp dv, 3 frames
  std::vector<int> classes;
  for (const SampleInfo& info : set.info) classes.push_back(info.label);
  TrainScratchPtr scratch = make_train_scratch();
  LstmNetwork inside = net;
  LstmNetwork given = net;
  Rng a(11);
  const double loss_inside = loss_and_gradients(net, 3, set.features.data(), classes.data(), 40,
                                                0.3, &a, &inside, *scratch);
  Rng b(11);
  const std::vector<Eigen::MatrixXf> masks = draw_dropout_masks(net, 3, 40, 0.3, b);
  const double loss_given = loss_and_gradients(net, 3, set.features.data(), classes.data(), 40, 0.3,
                                               nullptr, &given, *scratch, &masks);
  EXPECT_EQ(loss_inside, loss_given);
  EXPECT_EQ(inside.lstm[0].w_ih, given.lstm[0].w_ih);
  EXPECT_EQ(inside.lstm[1].w_hh, given.lstm[1].w_hh);
  EXPECT_EQ(a.uniform(), b.uniform()) << "both consumed the generator alike";
}

TEST(Trainer, DataParallelTrainingGivesTheOneThreadModelUpToRounding) {
  // Windows of 3 frames, so that splitting a batch moves columns of every step.
  const SampleSet train = separable_set(300, 21);
  TrainOptions o;
  o.units = 8;
  o.dense_units = 8;
  o.epochs = 3;
  o.batch = 32;  // 300 windows: the last batch of 12 splits unevenly too
  o.seed = 9;
  const Result<TrainResult> one = train_network(train, nullptr, o);
  ASSERT_TRUE(one) << one.status().message();
  for (int threads : {2, 3}) {
    o.threads = threads;
    const Result<TrainResult> many = train_network(train, nullptr, o);
    ASSERT_TRUE(many) << many.status().message();
    for (std::size_t l = 0; l < 2; ++l) {
      EXPECT_LT((many->network.lstm[l].w_hh - one->network.lstm[l].w_hh).cwiseAbs().maxCoeff(),
                1e-4F)
          << threads << " threads, layer " << l;
      EXPECT_LT((many->network.lstm[l].w_ih - one->network.lstm[l].w_ih).cwiseAbs().maxCoeff(),
                1e-4F)
          << threads << " threads, layer " << l;
    }
    for (std::size_t e = 0; e < one->history.size(); ++e) {
      EXPECT_NEAR(many->history[e].train_loss, one->history[e].train_loss, 1e-5);
      EXPECT_EQ(many->history[e].train_accuracy, one->history[e].train_accuracy);
    }
  }
  o.threads = 0;
  EXPECT_FALSE(o.validate().is_ok());
}

TEST(Trainer, StopsEarlyAndKeepsTheBestEpoch) {
  const SampleSet train = separable_set(300, 3);
  const SampleSet val = separable_set(100, 4);
  TrainOptions o;
  o.units = 8;
  o.dense_units = 8;
  o.epochs = 400;
  o.learning_rate = 1e-2;
  o.patience = 3;
  Result<TrainResult> r = train_network(train, &val, o);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->stopped_early);
  EXPECT_EQ(static_cast<int>(r->history.size()), r->best_epoch + 3);
  for (const EpochReport& e : r->history) {
    EXPECT_GE(e.validation_loss,
              r->history[static_cast<std::size_t>(r->best_epoch - 1)].validation_loss);
  }
}

TEST(Trainer, AScoreChoosesTheKeptEpochAndCountsThePatience) {
  const SampleSet train = separable_set(300, 3);
  const SampleSet val = separable_set(100, 4);
  TrainOptions o;
  o.units = 8;
  o.dense_units = 8;
  o.epochs = 20;
  o.learning_rate = 1e-2;
  o.patience = 2;
  // A score that peaks at the fourth epoch, whatever the losses do; the weights of that epoch are
  // the ones kept, recognised by the first LSTM layer's input weights.
  int calls = 0;
  Eigen::MatrixXf fourth;
  const EpochScore score = [&](const LstmNetwork& net, const Normalisation&) {
    ++calls;
    if (calls == 4) fourth = net.lstm[0].w_ih;
    return -std::abs(calls - 4.0);
  };
  Result<TrainResult> r = train_network(train, &val, o, {}, score);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->best_epoch, 4);
  EXPECT_TRUE(r->stopped_early);
  EXPECT_EQ(r->history.size(), 6U);
  EXPECT_EQ(r->network.lstm[0].w_ih, fourth);
  EXPECT_EQ(r->history[3].score, 0.0);
  EXPECT_TRUE(r->history[3].best);
  EXPECT_TRUE(std::isfinite(r->history[3].validation_loss));  // still reported

  // A score that is never a number keeps the first epoch rather than none.
  const EpochScore nan = [](const LstmNetwork&, const Normalisation&) {
    return std::numeric_limits<double>::quiet_NaN();
  };
  r = train_network(train, &val, o, {}, nan);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->best_epoch, 1);
  EXPECT_EQ(r->history.size(), 3U);
}

TEST(Trainer, RejectsBadOptionsAndEmptyData) {
  TrainOptions o;
  o.dropout = 1.0;
  EXPECT_FALSE(o.validate().is_ok());
  o = {};
  o.batch = 0;
  EXPECT_FALSE(o.validate().is_ok());
  for (const double gamma : {-0.5, 5.5, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.loss.focal_gamma = gamma;
    EXPECT_FALSE(o.validate().is_ok()) << gamma;
  }
  SampleSet empty;
  empty.spec = *feature_preset("acc");
  const Result<TrainResult> r = train_network(empty, nullptr, TrainOptions{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.status().message(), "the training split is empty");
}

TEST(Trainer, FitsNormalisationPerFeatureOverAllFrames) {
  SampleSet s;
  s.spec.roles = {Role::kPV};
  s.spec.quantities = {Quantity::kDp};
  s.spec.frames = 2;
  s.info.resize(2);
  s.features = {1, 3, 5, 7};  // one feature, four frames in all: mean 4, sd sqrt(5)
  const Normalisation n = fit_normalisation(s);
  EXPECT_FLOAT_EQ(n.mean(0), 4.0F);
  EXPECT_FLOAT_EQ(n.std(0), std::sqrt(5.0F));
  s.features = {2, 2, 2, 2};
  EXPECT_FLOAT_EQ(fit_normalisation(s).std(0), 1.0F);  // constant feature
}

}  // namespace
}  // namespace lanecast::core
