#include "core/model/lstm_cell.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/random.hpp"

namespace lanecast::core {
namespace {

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }
double activate(double x, bool relu) { return relu ? std::max(x, 0.0) : std::tanh(x); }

// The step as the LSTM equations write it, in double precision: the specification.
void naive_cell_step(const std::vector<float>& gates, std::ptrdiff_t h, std::ptrdiff_t windows,
                     bool first, bool relu, std::vector<double>& cell, std::vector<double>& out) {
  for (std::ptrdiff_t w = 0; w < windows; ++w) {
    for (std::ptrdiff_t u = 0; u < h; ++u) {
      const auto at = [&](std::ptrdiff_t gate) {
        return static_cast<double>(gates[static_cast<std::size_t>(w * 4 * h + gate * h + u)]);
      };
      const auto k = static_cast<std::size_t>(w * h + u);
      const double candidate = sigmoid(at(0)) * activate(at(2), relu);
      cell[k] = first ? candidate : sigmoid(at(1)) * cell[k] + candidate;
      out[k] = activate(cell[k], relu) * sigmoid(at(3));
    }
  }
}

TEST(LstmCell, MatchesTheEquationsForEveryActivationAndStep) {
  if (!lstm_cell_fits(16)) GTEST_SKIP() << "this CPU lacks AVX-512";
  constexpr std::ptrdiff_t kUnits = 48;
  constexpr std::ptrdiff_t kWindows = 5;
  Rng rng(7);
  for (const bool relu : {false, true}) {
    std::vector<float> cell(kUnits * kWindows);
    std::vector<double> want_cell(cell.size());
    for (std::size_t i = 0; i < cell.size(); ++i) {
      cell[i] = static_cast<float>(rng.normal() * 2.0);
      want_cell[i] = static_cast<double>(cell[i]);
    }
    for (const bool first : {true, false, false}) {
      // Gates over the whole range the sigmoid and tanh resolve, and beyond it.
      std::vector<float> gates(4 * kUnits * kWindows);
      for (float& g : gates) g = static_cast<float>(rng.normal() * 6.0);
      gates[0] = 200.0F;
      gates[1] = -200.0F;
      gates[2] = 1e-8F;
      gates[3] = -3e38F;
      gates[4] = 3e38F;
      std::vector<float> out(cell.size());
      lstm_cell_step(gates.data(), kUnits, kWindows, first, relu, cell.data(), out.data());
      std::vector<double> want_out(cell.size());
      naive_cell_step(gates, kUnits, kWindows, first, relu, want_cell, want_out);
      for (std::size_t i = 0; i < cell.size(); ++i) {
        const double scale = std::max(1.0, std::abs(want_cell[i]));
        ASSERT_NEAR(cell[i], want_cell[i], 1e-6 * scale) << "relu " << relu << " element " << i;
        ASSERT_NEAR(out[i], want_out[i], 1e-6 * scale) << "relu " << relu << " element " << i;
        want_cell[i] =
            static_cast<double>(cell[i]);  // the next step starts from the kernel's own state
      }
    }
  }
}

TEST(LstmCell, GivesAHandComputedStep) {
  if (!lstm_cell_fits(16)) GTEST_SKIP() << "this CPU lacks AVX-512";
  std::vector<float> gates(4 * 16, 0.5F);
  std::vector<float> cell(16, 0.0F);
  std::vector<float> out(16, -1.0F);
  lstm_cell_step(gates.data(), 16, 1, true, false, cell.data(), out.data());
  const double want = std::tanh(sigmoid(0.5) * std::tanh(0.5)) * sigmoid(0.5);
  for (float v : out) EXPECT_NEAR(v, want, 1e-6);
}

TEST(LstmCell, FitsOnlyWholeVectorsOfUnits) {
  EXPECT_FALSE(lstm_cell_fits(20));
  EXPECT_FALSE(lstm_cell_fits(0));
}

}  // namespace
}  // namespace lanecast::core
