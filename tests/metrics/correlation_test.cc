#include "metrics/correlation.h"

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "Eigen/Dense"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/synthetic.h"
#include "motion/thesis_skeleton.h"

namespace mocast::metrics {
namespace {

using ::testing::DoubleNear;
using ::testing::ElementsAre;
using ::testing::Pointwise;

// Standard normal deviates from a generator whose output the C++ standard
// fixes (std::normal_distribution is not portable).
class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) : engine_(seed) {}
  double operator()() {
    const double u1 = ((engine_() >> 11) + 1) * 0x1.0p-53;
    const double u2 = (engine_() >> 11) * 0x1.0p-53;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
  }

 private:
  std::mt19937_64 engine_;
};

// White noise through the kernel h(k) ~ exp(-2 alpha k^2): a stationary
// Gaussian process with rho(m) = exp(-alpha m^2).
std::vector<double> GaussianCorrelated(double alpha, int n, uint64_t seed) {
  const int half = static_cast<int>(std::ceil(5 / std::sqrt(4 * alpha)));
  std::vector<double> kernel;
  for (int k = -half; k <= half; ++k)
    kernel.push_back(std::exp(-2 * alpha * k * k));
  Gaussian g(seed);
  std::vector<double> noise(n + kernel.size());
  for (double& v : noise) v = g();
  std::vector<double> out(n, 0.0);
  for (int i = 0; i < n; ++i) {
    for (size_t k = 0; k < kernel.size(); ++k)
      out[i] += kernel[k] * noise[i + k];
  }
  return out;
}

std::vector<double> DirectLagSums(const std::vector<double>& x, int max_lag) {
  std::vector<double> s(max_lag + 1, 0.0);
  for (int m = 0; m <= max_lag; ++m) {
    for (size_t i = 0; i + m < x.size(); ++i) s[m] += x[i] * x[i + m];
  }
  return s;
}

TEST(AutocorrelationTest, HandSizedUnbiased) {
  const std::vector<double> x = {1, 2, 3};
  // r(0) = 14/3, r(1) = (2 + 6)/2, r(2) = 3/1 (eq. 5-7).
  EXPECT_THAT(Autocorrelation(x, 2),
              Pointwise(DoubleNear(1e-14), {14.0 / 3, 4.0, 3.0}));
}

TEST(AutocorrelationTest, HandSizedBiased) {
  const std::vector<double> x = {1, 2, 3};
  EXPECT_THAT(Autocorrelation(x, 2, LagNormalization::kBiased),
              Pointwise(DoubleNear(1e-14), {14.0 / 3, 8.0 / 3, 1.0}));
}

TEST(AutocorrelationTest, MaxLagIsClippedToLength) {
  const std::vector<double> x = {1, 2, 3};
  EXPECT_EQ(Autocorrelation(x, 100).size(), 3u);
  EXPECT_EQ(Autocorrelation(x, 0).size(), 1u);
}

TEST(AutocorrelationTest, EmptyAndNegativeLag) {
  EXPECT_TRUE(Autocorrelation({}, 5).empty());
  const std::vector<double> x = {1, 2};
  EXPECT_TRUE(Autocorrelation(x, -1).empty());
}

TEST(AutocorrelationTest, SingleSample) {
  const std::vector<double> x = {3};
  EXPECT_THAT(Autocorrelation(x, 9), ElementsAre(9.0));
  EXPECT_THAT(Autocovariance(x, 9), ElementsAre(0.0));
  EXPECT_TRUE(NormalizedAutocovariance(x, 9).empty());
}

TEST(AutocorrelationTest, FftPathMatchesDirectSum) {
  // 5000 x 301 products is above the direct-sum limit: the FFT path.
  Gaussian g(7);
  std::vector<double> x(5000);
  for (double& v : x) v = g() + 0.3;
  const std::vector<double> sums = DirectLagSums(x, 300);
  const std::vector<double> r = Autocorrelation(x, 300);
  ASSERT_EQ(r.size(), 301u);
  for (int m = 0; m <= 300; ++m) {
    EXPECT_NEAR(r[m], sums[m] / (5000 - m), 1e-9) << "lag " << m;
  }
}

TEST(AutocovarianceTest, HandSized) {
  const std::vector<double> x = {1, 2, 3};
  // Centred: -1, 0, 1.
  EXPECT_THAT(Autocovariance(x, 2),
              Pointwise(DoubleNear(1e-14), {2.0 / 3, 0.0, -1.0}));
  EXPECT_THAT(NormalizedAutocovariance(x, 2),
              Pointwise(DoubleNear(1e-14), {1.0, 0.0, -1.5}));
}

TEST(AutocovarianceTest, ConstantSignalIsExactlyZero) {
  const std::vector<double> x(4000, 0.1);
  for (double c : Autocovariance(x, 500)) EXPECT_EQ(c, 0.0);
  EXPECT_TRUE(NormalizedAutocovariance(x, 9).empty());
}

TEST(AutocovarianceTest, IgnoresTheMean) {
  const std::vector<double> x = {1, 5, 2, 8, 3};
  std::vector<double> shifted = x;
  for (double& v : shifted) v += 1000;
  EXPECT_THAT(Autocovariance(shifted, 4),
              Pointwise(DoubleNear(1e-9), Autocovariance(x, 4)));
}

TEST(StationarityTest, MeanStepIsReported) {
  std::vector<double> x(40, 0.0);
  for (int i = 20; i < 40; ++i) x[i] = 1.0;
  const StationarityCheck c = CheckStationarity(x, 2, 9);
  ASSERT_TRUE(c.defined);
  EXPECT_EQ(c.segments, 2);
  // Segment means 0 and 1, whole mean 0.5, range 1.
  EXPECT_DOUBLE_EQ(c.mean_deviation, 0.5);
  // Both segments are constant on their own: no autocovariance to compare.
  EXPECT_EQ(c.autocovariance_deviation, 0.0);
}

TEST(StationarityTest, PeriodicSignalIsStationary) {
  // A period-4 sequence: every segment of a multiple of 4 frames has the
  // same mean and nearly the same normalised autocovariance.
  std::vector<double> x;
  for (int i = 0; i < 400; ++i) x.push_back(i % 4 == 0 ? 3.0 : (i % 4) - 1.0);
  const StationarityCheck c = CheckStationarity(x, 4, 9);
  ASSERT_TRUE(c.defined);
  EXPECT_EQ(c.segments, 4);
  EXPECT_NEAR(c.mean_deviation, 0.0, 1e-12);
  EXPECT_LT(c.autocovariance_deviation, 0.05);
}

TEST(StationarityTest, ChangingCorrelationIsReported) {
  // Smooth first half, white second half: the lag-1 correlation differs.
  std::vector<double> x = GaussianCorrelated(0.015, 2000, 3);
  Gaussian g(4);
  for (int i = 1000; i < 2000; ++i) x[i] = 3 * g();
  const StationarityCheck c = CheckStationarity(x, 4, 9);
  ASSERT_TRUE(c.defined);
  EXPECT_GT(c.autocovariance_deviation, 0.3);
  const StationarityCheck s =
      CheckStationarity(GaussianCorrelated(0.015, 20000, 5), 4, 9);
  EXPECT_LT(s.autocovariance_deviation, 0.1);
  EXPECT_LT(s.mean_deviation, 0.05);
}

TEST(StationarityTest, SegmentsShrinkForShortSignals) {
  std::vector<double> x;
  for (int i = 0; i < 60; ++i) x.push_back(std::sin(i * 0.3));
  // Each segment needs 2 * (9 + 1) = 20 frames: 3 segments of 20.
  EXPECT_EQ(CheckStationarity(x, 8, 9).segments, 3);
}

TEST(StationarityTest, NotDefinedCases) {
  EXPECT_FALSE(CheckStationarity({}, 4, 9).defined);
  const std::vector<double> one = {1};
  EXPECT_FALSE(CheckStationarity(one, 4, 9).defined);
  const std::vector<double> constant(100, 2.5);
  const StationarityCheck c = CheckStationarity(constant, 4, 9);
  EXPECT_FALSE(c.defined);
  EXPECT_EQ(c.mean_deviation, 0.0);
  std::vector<double> short_signal;
  for (int i = 0; i < 30; ++i) short_signal.push_back(i);
  EXPECT_FALSE(CheckStationarity(short_signal, 4, 9).defined);
}

TEST(GaussianFitTest, ExactModelIsRecovered) {
  std::vector<double> rho;
  for (int m = 0; m < 20; ++m) rho.push_back(0.9 * std::exp(-0.02 * m * m));
  const GaussianCorrelationFit fit = FitGaussianCorrelation(rho, 10);
  ASSERT_TRUE(fit.defined);
  EXPECT_NEAR(fit.lambda, 0.9, 1e-12);
  EXPECT_NEAR(fit.alpha, 0.02, 1e-12);
  EXPECT_EQ(fit.points, 10);
  EXPECT_NEAR(fit.rms_log_error, 0.0, 1e-12);
  EXPECT_NEAR(fit.Evaluate(3), 0.9 * std::exp(-0.18), 1e-12);
}

TEST(GaussianFitTest, HandSizedWeightedLeastSquares) {
  // log rho = {0, -1, -3} at u = m^2 = {0, 1, 4}, weights rho^2 =
  // {1, e^-2, e^-6}: the normal equations of the weighted regression.
  const std::vector<double> rho = {1, std::exp(-1.0), std::exp(-3.0)};
  const double w[] = {1, std::exp(-2.0), std::exp(-6.0)};
  const double u[] = {0, 1, 4};
  const double y[] = {0, -1, -3};
  Eigen::Matrix2d normal = Eigen::Matrix2d::Zero();
  Eigen::Vector2d rhs = Eigen::Vector2d::Zero();
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d row(1, u[i]);
    normal += w[i] * row * row.transpose();
    rhs += w[i] * y[i] * row;
  }
  const Eigen::Vector2d ab = normal.inverse() * rhs;
  const GaussianCorrelationFit fit = FitGaussianCorrelation(rho, 10);
  ASSERT_TRUE(fit.defined);
  EXPECT_NEAR(fit.alpha, -ab(1), 1e-12);
  EXPECT_NEAR(fit.lambda, std::exp(ab(0)), 1e-12);
  EXPECT_EQ(fit.points, 3);
  // The points are not on one Gaussian: the residual is not zero.
  EXPECT_GT(fit.rms_log_error, 0.01);
}

TEST(GaussianFitTest, NonPositiveLagsAreLeftOut) {
  const std::vector<double> rho = {1, std::exp(-0.5), -0.1, 0.0,
                                   std::exp(-8.0)};
  const GaussianCorrelationFit fit = FitGaussianCorrelation(rho, 10);
  ASSERT_TRUE(fit.defined);
  EXPECT_EQ(fit.points, 3);
  EXPECT_NEAR(fit.alpha, 0.5, 1e-12);
  EXPECT_NEAR(fit.lambda, 1.0, 1e-12);
}

TEST(GaussianFitTest, OnlyLagsBelowFitLagsAreUsed) {
  std::vector<double> rho;
  for (int m = 0; m < 10; ++m) rho.push_back(std::exp(-0.1 * m * m));
  for (int m = 10; m < 30; ++m) rho.push_back(0.5);  // would spoil the fit
  const GaussianCorrelationFit fit = FitGaussianCorrelation(rho, 10);
  EXPECT_NEAR(fit.alpha, 0.1, 1e-12);
  EXPECT_EQ(fit.points, 10);
}

TEST(GaussianFitTest, NotDefinedCases) {
  EXPECT_FALSE(FitGaussianCorrelation({}, 10).defined);
  const std::vector<double> one = {1};
  EXPECT_FALSE(FitGaussianCorrelation(one, 10).defined);
  const std::vector<double> negative = {1, -0.5, -0.2};
  const GaussianCorrelationFit fit = FitGaussianCorrelation(negative, 10);
  EXPECT_FALSE(fit.defined);
  EXPECT_EQ(fit.Evaluate(1), 0.0);
  const std::vector<double> constant(50, 7.0);
  EXPECT_FALSE(FitGaussianCorrelation(NormalizedAutocovariance(constant, 9), 10)
                   .defined);
}

TEST(GaussianFitTest, RecoversAlphaOfGaussianCorrelatedNoise) {
  for (double alpha : {0.015, 0.05}) {
    const std::vector<double> x = GaussianCorrelated(alpha, 200000, 11);
    const GaussianCorrelationFit fit =
        FitGaussianCorrelation(NormalizedAutocovariance(x, 9), 10);
    ASSERT_TRUE(fit.defined);
    EXPECT_NEAR(fit.alpha, alpha, 0.05 * alpha);
    EXPECT_NEAR(fit.lambda, 1.0, 0.01);
  }
}

// The mean normalised autocovariance of the moving DOFs of a synthetic clip.
std::vector<double> MeanRho(const motion::Clip& clip) {
  std::vector<double> mean(10, 0.0);
  int count = 0;
  std::vector<double> column(clip.num_frames());
  for (int c = 0; c < clip.num_channels(); ++c) {
    for (int f = 0; f < clip.num_frames(); ++f) column[f] = clip.frames(f, c);
    const std::vector<double> rho = NormalizedAutocovariance(column, 9);
    if (rho.empty()) continue;
    for (int m = 0; m < 10; ++m) mean[m] += rho[m];
    ++count;
  }
  for (double& v : mean) v /= count;
  return mean;
}

TEST(GaussianFitTest, RecoversThesisAlphaFromSyntheticSource) {
  struct Case {
    motion::MotionType type;
    int frames;
    double tolerance;  // relative
  };
  for (const Case& c :
       {Case{motion::MotionType::kDance, 6000, 0.1},
        Case{motion::MotionType::kConversational, 20000, 0.2}}) {
    motion::SyntheticSource source(c.type, 1234);
    const motion::Clip clip = source.Generate(c.frames);
    const GaussianCorrelationFit fit =
        FitGaussianCorrelation(MeanRho(clip), 10);
    const double alpha = motion::ThesisAlpha(c.type);
    ASSERT_TRUE(fit.defined);
    EXPECT_NEAR(fit.alpha, alpha, c.tolerance * alpha);
    EXPECT_NEAR(fit.lambda, 1.0, 0.01);
  }
}

}  // namespace
}  // namespace mocast::metrics
