#include "metrics/statistics.h"

#include <cmath>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::metrics {
namespace {

using motion::ChannelType;
using motion::JointGroup;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(SummarizeTest, HandSizedSequence) {
  const std::vector<double> v = {1, 2, 3, 4};
  const DofSummary s = Summarize(v);
  EXPECT_EQ(s.count, 4);
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_DOUBLE_EQ(s.range, 3);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  // Population form: sqrt((2.25 + 0.25 + 0.25 + 2.25) / 4).
  EXPECT_DOUBLE_EQ(s.stddev, std::sqrt(1.25));
}

TEST(SummarizeTest, PopulationStandardDeviation) {
  // The textbook set with mean 5 and population standard deviation 2 (the
  // sample form, 1/(N-1), would give 2.138).
  const std::vector<double> v = {2, 4, 4, 4, 5, 5, 7, 9};
  const DofSummary s = Summarize(v);
  EXPECT_DOUBLE_EQ(s.mean, 5);
  EXPECT_DOUBLE_EQ(s.stddev, 2);
}

TEST(SummarizeTest, NegativeValuesAndUnorderedInput) {
  const std::vector<double> v = {-3, 7, -10, 0};
  const DofSummary s = Summarize(v);
  EXPECT_DOUBLE_EQ(s.min, -10);
  EXPECT_DOUBLE_EQ(s.max, 7);
  EXPECT_DOUBLE_EQ(s.range, 17);
  EXPECT_DOUBLE_EQ(s.mean, -1.5);
}

TEST(SummarizeTest, EmptyIsAllZero) {
  const DofSummary s = Summarize({});
  EXPECT_EQ(s.count, 0);
  EXPECT_EQ(s.min, 0);
  EXPECT_EQ(s.max, 0);
  EXPECT_EQ(s.range, 0);
  EXPECT_EQ(s.mean, 0);
  EXPECT_EQ(s.stddev, 0);
}

TEST(SummarizeTest, SingleValue) {
  const std::vector<double> v = {-42.25};
  const DofSummary s = Summarize(v);
  EXPECT_EQ(s.count, 1);
  EXPECT_EQ(s.min, -42.25);
  EXPECT_EQ(s.max, -42.25);
  EXPECT_EQ(s.range, 0);
  EXPECT_EQ(s.mean, -42.25);
  EXPECT_EQ(s.stddev, 0);
}

TEST(SummarizeTest, ConstantSignalIsExact) {
  // 0.1 is not representable; a naive sum / N would not give it back.
  const std::vector<double> v(1001, 0.1);
  const DofSummary s = Summarize(v);
  EXPECT_EQ(s.mean, 0.1);
  EXPECT_EQ(s.stddev, 0.0);
  EXPECT_EQ(s.range, 0.0);
}

TEST(SummarizeTest, LargeOffsetKeepsPrecision) {
  // Values near 1e9 with a spread of 1: the accumulation relative to the
  // first value keeps the variance exact.
  const std::vector<double> v = {1e9 + 1, 1e9 + 2, 1e9 + 3, 1e9 + 4};
  EXPECT_DOUBLE_EQ(Summarize(v).stddev, std::sqrt(1.25));
}

// Eq. 5-1 as printed, for comparing with the reduced form.
double Eq51(double range, double sigma, double span) {
  return 16 - (std::log2(65536 * sigma / span) + std::log2(span / range));
}

TEST(ResolutionBitsTest, ReducesFromEquation51) {
  // Positions: 6 m span; angles: 360 degree span (eq. 5-2).
  EXPECT_NEAR(ResolutionBits(0.265, 0.0005, 16), Eq51(0.265, 0.0005, 6), 1e-12);
  EXPECT_NEAR(ResolutionBits(131.2, 0.03, 16), Eq51(131.2, 0.03, 360), 1e-12);
  EXPECT_NEAR(ResolutionBits(48.2, 0.03, 16), std::log2(48.2 / 0.03), 1e-12);
}

TEST(ResolutionBitsTest, MatchesTable54TypicalShoulder) {
  // Left shoulder theta_5,3, range 337.6 degrees: Table 5-4 typical 13 bits.
  EXPECT_EQ(std::floor(ResolutionBits(337.6, 0.03, 16)), 13);
}

TEST(ResolutionBitsTest, CapsAtHardwareBits) {
  EXPECT_EQ(ResolutionBits(360, 0.001, 16), 16);  // log2 = 18.5
  EXPECT_EQ(ResolutionBits(70, 0.03, 8), 8);      // log2 = 11.2
  EXPECT_NEAR(ResolutionBits(70, 70.0 / 64, 8), 6, 1e-12);
}

TEST(ResolutionBitsTest, FloorsAtZero) {
  EXPECT_EQ(ResolutionBits(0.01, 0.03, 16), 0);
  EXPECT_EQ(ResolutionBits(0.03, 0.03, 16), 0);
}

TEST(ResolutionBitsTest, ZeroRangeHasNoBits) {
  EXPECT_EQ(ResolutionBits(0, 0.03, 16), 0);
  EXPECT_EQ(ResolutionBits(-1, 0.03, 16), 0);
  EXPECT_EQ(ResolutionBits(std::nan(""), 0.03, 16), 0);
}

TEST(ResolutionBitsTest, NoNoiseGivesHardwareBits) {
  EXPECT_EQ(ResolutionBits(10, 0, 16), 16);
}

TEST(ResolutionParamsTest, PicksSigmaAndBitsByKindAndGroup) {
  ResolutionParams p;
  p.angle_sigma_deg = 0.5;
  p.position_sigma = 0.25;
  p.glove_sigma_deg = 2;
  EXPECT_EQ(NoiseSigma(p, ChannelType::kZRotation, JointGroup::kLeftArm), 0.5);
  EXPECT_EQ(NoiseSigma(p, ChannelType::kXPosition, JointGroup::kRootTorso),
            0.25);
  EXPECT_EQ(NoiseSigma(p, ChannelType::kXRotation, JointGroup::kRightHand), 2);
  EXPECT_EQ(NoiseSigma(p, ChannelType::kYPosition, JointGroup::kLeftHand),
            0.25);
  EXPECT_EQ(HardwareBits(p, JointGroup::kLeftHand), 8);
  EXPECT_EQ(HardwareBits(p, JointGroup::kRightHand), 8);
  EXPECT_EQ(HardwareBits(p, JointGroup::kNeckHead), 16);
  EXPECT_TRUE(IsGloveGroup(JointGroup::kLeftHand));
  EXPECT_FALSE(IsGloveGroup(JointGroup::kLeftArm));
}

TEST(ResolutionParamsTest, Validation) {
  EXPECT_TRUE(ValidateResolutionParams({}).ok());
  ResolutionParams p;
  p.angle_sigma_deg = 0;
  EXPECT_THAT(ValidateResolutionParams(p).message(), HasSubstr("angle sigma"));
  p = {};
  p.position_sigma = -1;
  EXPECT_THAT(ValidateResolutionParams(p).message(),
              HasSubstr("position sigma"));
  p = {};
  p.glove_sigma_deg = std::nan("");
  EXPECT_THAT(ValidateResolutionParams(p).message(), HasSubstr("glove sigma"));
  p = {};
  p.glove_bits = 0;
  EXPECT_EQ(ValidateResolutionParams(p).code(),
            absl::StatusCode::kInvalidArgument);
  p = {};
  p.body_bits = 65;
  EXPECT_FALSE(ValidateResolutionParams(p).ok());
}

TEST(FirstDifferencesTest, PositionsUsePlainSubtraction) {
  const std::vector<double> v = {1, 4, 2, 362};
  EXPECT_THAT(FirstDifferences(v, /*rotation=*/false), ElementsAre(3, -2, 360));
}

TEST(FirstDifferencesTest, RotationsWrap) {
  const std::vector<double> v = {179, -179, 1, 359};
  EXPECT_THAT(FirstDifferences(v, /*rotation=*/true), ElementsAre(2, -180, -2));
}

TEST(FirstDifferencesTest, ShortInputs) {
  EXPECT_TRUE(FirstDifferences({}, true).empty());
  const std::vector<double> one = {5};
  EXPECT_TRUE(FirstDifferences(one, false).empty());
}

}  // namespace
}  // namespace mocast::metrics
