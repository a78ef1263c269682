#include "bench/dct.h"

#include <cmath>
#include <numbers>
#include <vector>

#include "gtest/gtest.h"

namespace mocast::bench {
namespace {

TEST(DctBasisTest, IsOrthonormal) {
  for (int n : {1, 2, 5, 16}) {
    const DctBasis dct(n);
    ASSERT_EQ(dct.size(), n);
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) {
        double dot = 0;
        for (int i = 0; i < n; ++i) dot += dct.at(a, i) * dct.at(b, i);
        EXPECT_NEAR(dot, a == b ? 1.0 : 0.0, 1e-12)
            << n << " " << a << " " << b;
      }
    }
  }
}

TEST(DctBasisTest, HandComputedLengthTwo) {
  // n = 2: rows (1, 1) / sqrt 2 and (cos(pi/4), cos(3pi/4)) = (1, -1) / sqrt 2.
  const DctBasis dct(2);
  const double in[2] = {3, 1};
  double out[2];
  dct.Forward(in, out);
  EXPECT_NEAR(out[0], 4 / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(out[1], 2 / std::sqrt(2.0), 1e-12);
}

TEST(DctBasisTest, ConstantHasOnlyDc) {
  const DctBasis dct(16);
  std::vector<double> in(16, 2.5), out(16);
  dct.Forward(in.data(), out.data());
  EXPECT_NEAR(out[0], 2.5 * 4, 1e-12);  // sqrt(16) * mean
  for (int k = 1; k < 16; ++k) EXPECT_NEAR(out[k], 0, 1e-12);
}

TEST(DctBasisTest, InverseUndoesForwardAndEnergyIsPreserved) {
  const DctBasis dct(16);
  std::vector<double> in(16), out(16), back(16);
  double energy = 0;
  for (int i = 0; i < 16; ++i) {
    in[i] = std::sin(0.7 * i) * 30 + i;
    energy += in[i] * in[i];
  }
  dct.Forward(in.data(), out.data());
  double coefficient_energy = 0;
  for (double x : out) coefficient_energy += x * x;
  EXPECT_NEAR(coefficient_energy, energy, 1e-9 * energy);
  dct.Inverse(out.data(), back.data());
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(back[i], in[i], 1e-11);
}

TEST(DctBasisTest, SingleCoefficientIsACosine) {
  const DctBasis dct(8);
  std::vector<double> coefficients(8, 0.0), out(8);
  coefficients[3] = 1;
  dct.Inverse(coefficients.data(), out.data());
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(
        out[i],
        std::sqrt(2.0 / 8) * std::cos(std::numbers::pi * (2 * i + 1) * 3 / 16),
        1e-12);
  }
}

}  // namespace
}  // namespace mocast::bench
