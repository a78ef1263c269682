#include "motion/angle.h"

#include <cmath>
#include <limits>

#include "gtest/gtest.h"

namespace mocast::motion {
namespace {

TEST(WrappedDifferenceTest, WrapsIntoHalfOpenRange) {
  EXPECT_DOUBLE_EQ(WrappedDifference(1, 359), 2);
  EXPECT_DOUBLE_EQ(WrappedDifference(359, 1), -2);
  EXPECT_DOUBLE_EQ(WrappedDifference(10, 5), 5);
  EXPECT_DOUBLE_EQ(WrappedDifference(-170, 170), 20);
  EXPECT_DOUBLE_EQ(WrappedDifference(180, 0), -180);  // +180 maps to -180
  EXPECT_DOUBLE_EQ(WrappedDifference(0, 180), -180);
  EXPECT_DOUBLE_EQ(WrappedDifference(720 + 30, 0), 30);
  EXPECT_DOUBLE_EQ(WrappedDifference(-1e6, 0), WrapAngle(-1e6));
}

TEST(WrappedDifferenceTest, StaysInRangeForManyValues) {
  for (double a = -1000; a <= 1000; a += 7.3) {
    for (double b = -1000; b <= 1000; b += 11.9) {
      const double d = WrappedDifference(a, b);
      ASSERT_GE(d, -180.0);
      ASSERT_LT(d, 180.0);
      // d is congruent to a - b modulo 360.
      const double k = (a - b - d) / 360.0;
      ASSERT_NEAR(k, std::round(k), 1e-9);
    }
  }
  EXPECT_GE(WrapAngle(-1e-300), -180.0);
  EXPECT_LT(WrapAngle(-1e-300), 180.0);
  EXPECT_LT(WrapAngle(180.0 - 1e-13), 180.0);
}

TEST(WrappedDifferenceTest, ExactForSmallDifferences) {
  EXPECT_EQ(WrappedDifference(1e-20, 0), 1e-20);
  EXPECT_EQ(WrappedDifference(0.1, 0.1 - 1e-15), 0.1 - (0.1 - 1e-15));
  EXPECT_EQ(WrappedDifference(-179.5, 179.75), 0.75);
}

TEST(WrappedDifferenceTest, NanPropagates) {
  EXPECT_TRUE(std::isnan(
      WrappedDifference(std::numeric_limits<double>::quiet_NaN(), 0)));
}

}  // namespace
}  // namespace mocast::motion
