#include "metrics/histogram.h"

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::metrics {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(HistogramTest, HandSizedCountsAndDensity) {
  const std::vector<double> v = {0, 0.5, 1, 1.5, 2};
  auto h = MakeHistogram(v, 2, 0, 2);
  ASSERT_TRUE(h.ok()) << h.status();
  // [0, 1) holds 0 and 0.5; [1, 2] holds 1, 1.5 and the upper edge 2.
  EXPECT_THAT(h->counts, ElementsAre(2, 3));
  EXPECT_EQ(h->total, 5);
  EXPECT_EQ(h->outside, 0);
  EXPECT_DOUBLE_EQ(h->bin_width(), 1);
  EXPECT_DOUBLE_EQ(h->BinCenter(0), 0.5);
  EXPECT_DOUBLE_EQ(h->BinCenter(1), 1.5);
  EXPECT_DOUBLE_EQ(h->Density(0), 0.4);
  EXPECT_DOUBLE_EQ(h->Density(1), 0.6);
}

TEST(HistogramTest, OutsideAndNanAreCountedOutside) {
  const std::vector<double> v = {-1, 0.25, 3, std::nan(""), 0.75};
  auto h = MakeHistogram(v, 4, 0, 1);
  ASSERT_TRUE(h.ok());
  EXPECT_THAT(h->counts, ElementsAre(0, 1, 0, 1));
  EXPECT_EQ(h->total, 5);
  EXPECT_EQ(h->outside, 3);
  // Density is per total sample, so the bins integrate to 2/5.
  EXPECT_DOUBLE_EQ(h->Density(1), 1 / (5 * 0.25));
}

TEST(HistogramTest, DensityIntegratesToOne) {
  std::mt19937_64 engine(1);
  std::vector<double> v(1000);
  for (double& x : v) x = (engine() >> 11) * 0x1.0p-53 * 7 - 3;
  auto h = MakeHistogram(v, 37);
  ASSERT_TRUE(h.ok());
  double integral = 0;
  for (int i = 0; i < h->bins(); ++i)
    integral += h->Density(i) * h->bin_width();
  EXPECT_NEAR(integral, 1.0, 1e-12);
  EXPECT_EQ(h->outside, 0);
}

TEST(HistogramTest, AutoRangeOfConstantValues) {
  const std::vector<double> v(9, 4.0);
  auto h = MakeHistogram(v, 3);
  ASSERT_TRUE(h.ok()) << h.status();
  EXPECT_DOUBLE_EQ(h->lo, 3.5);
  EXPECT_DOUBLE_EQ(h->hi, 4.5);
  EXPECT_THAT(h->counts, ElementsAre(0, 9, 0));
  const std::vector<double> one = {-2};
  EXPECT_TRUE(MakeHistogram(one, 1).ok());
}

TEST(HistogramTest, BadInput) {
  const std::vector<double> v = {1, 2};
  EXPECT_THAT(MakeHistogram(v, 0, 0, 1).status().message(), HasSubstr("bin"));
  EXPECT_EQ(MakeHistogram(v, 2, 1, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(MakeHistogram(v, 2, 2, 1).ok());
  EXPECT_FALSE(MakeHistogram(v, 2, 0, INFINITY).ok());
  EXPECT_FALSE(MakeHistogram({}, 2).ok());
  const std::vector<double> inf = {1, INFINITY};
  EXPECT_THAT(MakeHistogram(inf, 2).status().message(),
              HasSubstr("not finite"));
}

TEST(Histogram2DTest, HandSized) {
  const std::vector<double> x = {0.1, 0.9, 0.9, 0.4, 5};
  const std::vector<double> y = {0.1, 0.1, 0.8, 0.6, 0.5};
  auto h = MakeHistogram2D(x, y, 2, 2, 0, 1, 0, 1);
  ASSERT_TRUE(h.ok()) << h.status();
  EXPECT_EQ(h->Count(0, 0), 1);
  EXPECT_EQ(h->Count(1, 0), 1);
  EXPECT_EQ(h->Count(0, 1), 1);
  EXPECT_EQ(h->Count(1, 1), 1);
  EXPECT_EQ(h->outside, 1);
  EXPECT_EQ(h->total, 5);
  // 1 / (5 samples x 0.25 area).
  EXPECT_DOUBLE_EQ(h->Density(1, 1), 0.8);
}

TEST(Histogram2DTest, BadInput) {
  const std::vector<double> x = {1, 2};
  const std::vector<double> y = {1};
  EXPECT_THAT(MakeHistogram2D(x, y, 2, 2, 0, 1, 0, 1).status().message(),
              HasSubstr("2 x values and 1 y values"));
  EXPECT_FALSE(MakeHistogram2D(x, x, 0, 2, 0, 1, 0, 1).ok());
  EXPECT_FALSE(MakeHistogram2D(x, x, 2, 2, 0, 1, 1, 0).ok());
  auto empty = MakeHistogram2D({}, {}, 2, 2, 0, 1, 0, 1);
  ASSERT_TRUE(empty.ok());
  EXPECT_EQ(empty->Density(0, 0), 0.0);
}

TEST(MedianTest, OddEvenEmpty) {
  const std::vector<double> odd = {5, 1, 3};
  const std::vector<double> even = {4, 1, 3, 2};
  EXPECT_EQ(Median(odd), 3);
  EXPECT_EQ(Median(even), 2.5);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(LaplaceFitTest, HandSized) {
  const std::vector<double> v = {-1, 0, 1};
  const LaplaceFit fit = FitLaplace(v);
  ASSERT_TRUE(fit.defined);
  EXPECT_EQ(fit.location, 0);
  EXPECT_DOUBLE_EQ(fit.scale, 2.0 / 3);
  EXPECT_DOUBLE_EQ(fit.Density(0), 0.75);
  EXPECT_DOUBLE_EQ(fit.Density(2.0 / 3), 0.75 * std::exp(-1.0));
}

TEST(LaplaceFitTest, UsesTheMedianNotTheMean) {
  // Median 1, mean 25.75: b = (1 + 0 + 0 + 99) / 4 with the median.
  const std::vector<double> v = {0, 1, 1, 100};
  const LaplaceFit fit = FitLaplace(v);
  EXPECT_EQ(fit.location, 1);
  EXPECT_DOUBLE_EQ(fit.scale, 25);
}

TEST(LaplaceFitTest, NotDefinedCases) {
  EXPECT_FALSE(FitLaplace({}).defined);
  const std::vector<double> same(10, 3.0);
  const LaplaceFit fit = FitLaplace(same);
  EXPECT_FALSE(fit.defined);
  EXPECT_EQ(fit.Density(3), 0.0);
}

TEST(LaplaceFitTest, RecoversScaleOfLaplaceSamples) {
  // Inverse-CDF samples of Laplace(0.5, 2).
  std::mt19937_64 engine(9);
  std::vector<double> v(100000);
  for (double& x : v) {
    const double u = ((engine() >> 11) + 0.5) * 0x1.0p-53 - 0.5;
    x = 0.5 - 2 * (u < 0 ? -1 : 1) * std::log(1 - 2 * std::abs(u));
  }
  const LaplaceFit fit = FitLaplace(v);
  EXPECT_NEAR(fit.location, 0.5, 0.03);
  EXPECT_NEAR(fit.scale, 2.0, 0.03);
}

}  // namespace
}  // namespace mocast::metrics
