// The check that a packed product's bias store equals filling C with the bias and accumulating,
// shared by the BF16 and INT8 kernels' tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <limits>
#include <vector>

#include "core/random.hpp"

namespace lanecast::core {

// A product's shape: C is m x n, the inner dimension k.
struct ProductShape {
  int m = 0;
  int k = 0;
  int n = 0;
};
// Shapes covering bands of 4, 3, 2 and 1 row blocks of 16 and every column tail of the kernels'
// six-column tiles.
inline const std::vector<ProductShape> kBiasStoreShapes = {
    {16, 3, 1}, {32, 24, 5}, {48, 128, 11}, {512, 128, 40}, {112, 7, 6}, {64, 12, 3}, {80, 9, 2}};

// Random operands of a product of that shape: A (m x k) and the columns X (k x n), X >= 0 when
// `nonnegative` (the INT8 path's inputs are ReLU outputs).
struct ProductOperands {
  std::vector<float> a;
  std::vector<float> x;
};
inline ProductOperands random_operands(const ProductShape& shape, Rng& rng, bool nonnegative) {
  ProductOperands ops{std::vector<float>(static_cast<std::size_t>(shape.m * shape.k)),
                      std::vector<float>(static_cast<std::size_t>(shape.k * shape.n))};
  for (float& v : ops.a) v = static_cast<float>(rng.normal());
  for (float& v : ops.x) {
    v = static_cast<float>(nonnegative ? std::max(0.0, rng.normal()) : rng.normal());
  }
  return ops;
}

// `product(c, bias)` computes C (M x N, ldc = M) += A * B, or C = bias + A * B when bias is given.
// Runs it onto C filled with the bias and, with the bias given, onto C full of NaN (which must not
// be read), and expects the same bits.
template <typename Product>
void expect_bias_store_equals_filled(int m, int n, Rng& rng, Product product) {
  std::vector<float> bias(static_cast<std::size_t>(m));
  for (float& v : bias) v = static_cast<float>(rng.normal());
  std::vector<float> filled(static_cast<std::size_t>(m * n));
  for (int col = 0; col < n; ++col) std::copy(bias.begin(), bias.end(), filled.begin() + col * m);
  product(filled.data(), nullptr);
  std::vector<float> onto(static_cast<std::size_t>(m * n), std::numeric_limits<float>::quiet_NaN());
  product(onto.data(), bias.data());
  for (std::size_t i = 0; i < onto.size(); ++i)
    ASSERT_EQ(onto[i], filled[i]) << m << " x " << n << " at " << i;
}

}  // namespace lanecast::core
