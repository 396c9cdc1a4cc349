// The reduced-precision paths' accuracy check on the shipped models: windows of freshly simulated
// traffic (every lane change, lane keeping once a second; not a recording of the training data),
// each path against FP32. The goal: the same decision on >= 99.9% of the windows and every
// probability within 1e-2, with the uncertain windows recomputed in FP32.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <string_view>
#include <vector>

#include "core/features/samples.hpp"
#include "core/model/model.hpp"
#include "core/sim/recorder.hpp"

namespace lanecast::testing {

// Simulated once per test binary (the BF16 and INT8 tests share it).
inline const core::Recording& unseen_recording() {
  static const core::Recording recording = [] {
    core::RecordingPlan plan = core::default_recording_plan(17, 42);
    plan.minutes = 5.0;
    plan.warmup_s = 120.0;
    return *core::simulate_recording(plan);
  }();
  return recording;
}

// A reduced-precision prediction (Model::predict_bf16 or predict_int8): false when the model
// does not have the path.
using ReducedPredict =
    std::function<bool(const core::Model& model, const float* windows, Eigen::Index n,
                       core::LstmWorkspace& ws, float* out, float band, Eigen::Index* recomputed)>;

inline void expect_shipped_decisions_kept(const char* path, float band,
                                          const ReducedPredict& predict) {
  const core::Recording& recording = unseen_recording();
  for (const char* file : {"cacc.json", "acc.json", "cacc_signed_ego_2s.json"}) {
    SCOPED_TRACE(file);
    core::Result<std::shared_ptr<const core::Model>> loaded =
        core::load_model(std::filesystem::path(LANECAST_MODELS_DIR) / file);
    ASSERT_TRUE(loaded) << loaded.status().message();
    const core::Model& model = **loaded;
    ASSERT_EQ(model.num_outputs(), 1);
    core::SampleOptions options;
    options.spec = model.spec();
    options.keep_stride_frames = 25;
    const core::SampleSet windows = *core::extract_samples(recording, options);
    ASSERT_GT(windows.size(), 2000U);
    ASSERT_GT(windows.count_label(1), 10U);
    const auto n = static_cast<Eigen::Index>(windows.size());
    std::vector<float> fp32(windows.size()), kernel_only(windows.size()), reduced(windows.size());
    core::LstmWorkspace ws = model.make_workspace(n);
    model.predict(windows.row(0), n, ws, fp32.data());
    ASSERT_TRUE(predict(model, windows.row(0), n, ws, kernel_only.data(), 0.0F, nullptr));
    Eigen::Index recomputed = 0;
    ASSERT_TRUE(predict(model, windows.row(0), n, ws, reduced.data(), band, &recomputed));
    std::size_t same = 0;
    float kernel_worst = 0.0F;
    std::vector<float> diff;
    for (std::size_t i = 0; i < fp32.size(); ++i) {
      kernel_worst = std::max(kernel_worst, std::abs(fp32[i] - kernel_only[i]));
      diff.push_back(std::abs(fp32[i] - reduced[i]));
      same += (fp32[i] >= 0.5F) == (reduced[i] >= 0.5F) ? 1U : 0U;
    }
    std::sort(diff.begin(), diff.end());
    // The kernels alone miss 1e-2 on the ReLU models (BF16 1.7e-2, INT8 up to 1.3e-1 for CACC,
    // where the sigmoid is steep); recomputing the uncertain windows in FP32 leaves the
    // near-saturated ones' ~1e-3. INT8's band is the narrower (0.01): at 0.02 one CACC window of
    // FP32 0.055 came out of the INT8 kernel at 0.015, unrecomputed. CACC's windows are mostly
    // certain (6-11% recomputed); the 2 s horizon model's are not (~half).
    EXPECT_LE(diff.back(), 1e-2F);
    EXPECT_GE(static_cast<double>(same) / static_cast<double>(fp32.size()), 0.999)
        << same << " of " << fp32.size() << " decisions kept";
    if (std::string_view(file) == "cacc.json") {
      EXPECT_LT(recomputed, n / 8);
    }
    std::printf(
        "%s: %s vs FP32 on %zu windows: %zu decisions kept, difference p50 %.1e p99 %.1e "
        "max %.1e (%lld windows recomputed in FP32; the %s kernel alone: max %.1e)\n",
        file, path, fp32.size(), same, static_cast<double>(diff[diff.size() / 2]),
        static_cast<double>(diff[diff.size() * 99 / 100]), static_cast<double>(diff.back()),
        static_cast<long long>(recomputed), path, static_cast<double>(kernel_worst));
  }
}

}  // namespace lanecast::testing
