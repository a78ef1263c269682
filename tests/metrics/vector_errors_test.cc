// Tests of the instantaneous and vector errors (metrics/vector_errors.h),
// eqs. 6-7 to 6-14, on hand-computed cases.
#include "metrics/vector_errors.h"

#include <cmath>
#include <vector>

#include "gtest/gtest.h"

namespace mocast::metrics {
namespace {

TEST(InstantaneousDistanceTest, AbsoluteAndSquaredWithWrapping) {
  EXPECT_DOUBLE_EQ(InstantaneousDistance(359, 1, DofKind::kRotation), 2);
  EXPECT_DOUBLE_EQ(InstantaneousSquaredDistance(359, 1, DofKind::kRotation), 4);
  EXPECT_DOUBLE_EQ(InstantaneousDistance(359, 1, DofKind::kTranslation), 358);
  EXPECT_DOUBLE_EQ(InstantaneousDistance(1, 4, DofKind::kTranslation), 3);
  EXPECT_DOUBLE_EQ(InstantaneousSquaredDistance(1, 4, DofKind::kTranslation),
                   9);
  EXPECT_DOUBLE_EQ(InstantaneousDistance(-90, 90, DofKind::kRotation), 180);
}

TEST(WeightedVectorErrorTest, HandComputed) {
  // (1 * (1/2)^2 + 0.5 * (-2/4)^2) / 2 = (0.25 + 0.125) / 2.
  const std::vector<double> e = {1, -2};
  const std::vector<double> a = {1, 0.5};
  const std::vector<double> b = {2, 4};
  EXPECT_DOUBLE_EQ(WeightedVectorError(e, a, b), 0.1875);
  // With a in [0, 1] and |e| <= b the value is in [0, 1].
  const std::vector<double> at_range = {2, -4};
  const std::vector<double> ones = {1, 1};
  EXPECT_DOUBLE_EQ(WeightedVectorError(at_range, ones, b), 1);
  EXPECT_EQ(WeightedVectorError({}, {}, {}), 0);
}

TEST(MaxWeightedErrorTest, HandComputed) {
  const std::vector<double> e = {1, -2, 0.5};
  const std::vector<double> a = {1, 0.5, 1};
  const std::vector<double> b = {2, 4, 0.25};
  // max(0.5, 0.25, 2).
  EXPECT_DOUBLE_EQ(MaxWeightedError(e, a, b), 2);
  const std::vector<double> e2 = {1, -2};
  const std::vector<double> a2 = {1, 1};
  const std::vector<double> b2 = {2, 1};
  EXPECT_DOUBLE_EQ(MaxWeightedError(e2, a2, b2), 2);  // |-2| / 1
  EXPECT_EQ(MaxWeightedError({}, {}, {}), 0);
}

TEST(JointPositionErrorTest, HandComputed) {
  const std::vector<Eigen::Vector3d> u = {{0, 0, 0}, {1, 1, 1}};
  const std::vector<Eigen::Vector3d> u_approx = {{3, 4, 0}, {1, 1, 1}};
  const std::vector<double> ones = {1, 1};
  // (5 + 0) / 2.
  EXPECT_DOUBLE_EQ(JointPositionError(u, u_approx, ones, ones), 2.5);
  const std::vector<double> b = {5, 1};
  EXPECT_DOUBLE_EQ(JointPositionError(u, u_approx, ones, b), 0.5);
  // An impulse weight picks one joint: a = {0, 1}.
  const std::vector<double> impulse = {0, 1};
  EXPECT_DOUBLE_EQ(JointPositionError(u, u_approx, impulse, ones), 0);
  EXPECT_EQ(JointPositionError({}, {}, {}, {}), 0);
}

TEST(SequenceMeanTest, MeanOfPerSampleValues) {
  EXPECT_DOUBLE_EQ(SequenceMean(std::vector<double>{1, 2, 6}), 3);
  EXPECT_EQ(SequenceMean({}), 0);
}

}  // namespace
}  // namespace mocast::metrics
