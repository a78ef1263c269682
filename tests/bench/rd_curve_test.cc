#include "bench/rd_curve.h"

#include <cmath>
#include <limits>
#include <vector>

#include "absl/status/status.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::bench {
namespace {

using ::testing::ElementsAre;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(MonotoneRdCurveTest, SortsAndDropsDominatedPoints) {
  // (300, 35) is dominated by (200, 36); (250, 36) by (200, 36).
  const std::vector<RdPoint> points = {{400, 42}, {100, 30}, {300, 35},
                                       {200, 36}, {250, 36}, {800, 48}};
  EXPECT_THAT(MonotoneRdCurve(points),
              ElementsAre(RdPoint{100, 30}, RdPoint{200, 36}, RdPoint{400, 42},
                          RdPoint{800, 48}));
}

TEST(MonotoneRdCurveTest, APointBetterThanSeveralRemovesThemAll) {
  const std::vector<RdPoint> points = {
      {100, 30}, {200, 36}, {300, 38}, {150, 40}, {400, 42}};
  EXPECT_THAT(
      MonotoneRdCurve(points),
      ElementsAre(RdPoint{100, 30}, RdPoint{150, 40}, RdPoint{400, 42}));
}

TEST(MonotoneRdCurveTest, DropsInvalidPoints) {
  const std::vector<RdPoint> points = {{0, 30},    {-5, 31},    {kInf, 60},
                                       {kNaN, 40}, {100, kNaN}, {50, 20}};
  EXPECT_THAT(MonotoneRdCurve(points), ElementsAre(RdPoint{50, 20}));
}

TEST(MonotoneRdCurveTest, EmptyInEmptyOut) {
  EXPECT_TRUE(MonotoneRdCurve(std::vector<RdPoint>{}).empty());
}

TEST(RateForVpsnrTest, InterpolatesLogRateLinearly) {
  const std::vector<RdPoint> points = {
      {100, 30}, {200, 36}, {400, 42}, {800, 48}};
  // Halfway between 36 and 42 dB: the geometric mean of 200 and 400.
  EXPECT_NEAR(*RateForVpsnr(points, 39), std::sqrt(200.0 * 400.0), 1e-9);
  // A third of the way from 42 to 48 dB: 400 * 2^(1/3).
  EXPECT_NEAR(*RateForVpsnr(points, 44), 400 * std::cbrt(2.0), 1e-9);
  EXPECT_NEAR(*RateForVpsnr(points, 30.5), 100 * std::pow(2.0, 0.5 / 6), 1e-9);
}

TEST(RateForVpsnrTest, ExactPointsGiveTheirRate) {
  const std::vector<RdPoint> points = {{100, 30}, {200, 36}, {400, 42}};
  EXPECT_DOUBLE_EQ(*RateForVpsnr(points, 30), 100);
  EXPECT_DOUBLE_EQ(*RateForVpsnr(points, 36), 200);
  EXPECT_DOUBLE_EQ(*RateForVpsnr(points, 42), 400);
}

TEST(RateForVpsnrTest, NotBracketedIsNullopt) {
  const std::vector<RdPoint> points = {{100, 30}, {200, 36}};
  EXPECT_FALSE(RateForVpsnr(points, 29.9).has_value());
  EXPECT_FALSE(RateForVpsnr(points, 36.1).has_value());
  EXPECT_FALSE(RateForVpsnr(points, kNaN).has_value());
  EXPECT_FALSE(RateForVpsnr(points, kInf).has_value());
  EXPECT_FALSE(RateForVpsnr(std::vector<RdPoint>{}, 35).has_value());
  EXPECT_FALSE(RateForVpsnr(std::vector<RdPoint>{{100, 35.5}}, 35).has_value());
  EXPECT_DOUBLE_EQ(*RateForVpsnr(std::vector<RdPoint>{{100, 35}}, 35), 100);
}

TEST(RateForVpsnrTest, UsesTheMonotoneCurve) {
  // Unsorted, with a dominated point (300, 35) that would bracket 35 dB
  // with (100, 30) if the raw points were used.
  const std::vector<RdPoint> points = {
      {300, 35}, {100, 30}, {150, 40}, {400, 42}};
  // Between (100, 30) and (150, 40): 100 * 1.5^(5/10).
  EXPECT_NEAR(*RateForVpsnr(points, 35), 100 * std::sqrt(1.5), 1e-9);
}

TEST(RateForVpsnrTest, InfiniteUpperPointGivesItsRate) {
  const std::vector<RdPoint> points = {{100, 30}, {1000, kInf}};
  EXPECT_DOUBLE_EQ(*RateForVpsnr(points, 50), 1000);
  EXPECT_FALSE(RateForVpsnr(points, 20).has_value());
}

TEST(LogSpacedTest, EndpointsAndGeometricSpacing) {
  const std::vector<double> v = LogSpaced(1, 100, 3);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_DOUBLE_EQ(v[0], 1);
  EXPECT_NEAR(v[1], 10, 1e-12);
  EXPECT_DOUBLE_EQ(v[2], 100);
  const std::vector<double> down = LogSpaced(8, 1, 4);
  ASSERT_EQ(down.size(), 4u);
  EXPECT_NEAR(down[1], 4, 1e-12);
  EXPECT_NEAR(down[2], 2, 1e-12);
  EXPECT_DOUBLE_EQ(down[3], 1);
}

TEST(LogSpacedTest, DegenerateCounts) {
  EXPECT_TRUE(LogSpaced(1, 10, 0).empty());
  EXPECT_TRUE(LogSpaced(1, 10, -3).empty());
  EXPECT_THAT(LogSpaced(5, 10, 1), ElementsAre(5.0));
}

}  // namespace
}  // namespace mocast::bench

namespace mocast::bench {
namespace {

// A fake codec: VPSNR 10 * x dB at 100 * x bit/s, counting its calls.
struct FakeCodec {
  std::vector<double> calls;
  absl::StatusOr<RdPoint> operator()(double x) {
    calls.push_back(x);
    return RdPoint{100 * x, 10 * x};
  }
};

std::vector<double> Parameters(const std::vector<SweepPoint>& sweep) {
  std::vector<double> out;
  for (const SweepPoint& s : sweep) out.push_back(s.parameter);
  return out;
}

TEST(SweepToBracketTest, WalksBothWaysUntilBracketed) {
  const std::vector<double> grid = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  FakeCodec codec;
  absl::StatusOr<std::vector<SweepPoint>> sweep =
      SweepToBracket(grid, 5, 25, 55, [&](double x) { return codec(x); });
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  // Up: 6 (60 dB > 55) stops at once; down: 5, 4, 3, 2 (20 dB < 25).
  EXPECT_THAT(codec.calls, ElementsAre(6, 5, 4, 3, 2));
  EXPECT_THAT(Parameters(*sweep), ElementsAre(2, 3, 4, 5, 6));
  EXPECT_EQ((*sweep)[0].point, (RdPoint{200, 20}));
  const std::vector<RdPoint> points = PointsOf(*sweep);
  EXPECT_NEAR(*RateForVpsnr(points, 25), std::sqrt(200.0 * 300.0), 1e-9);
  EXPECT_NEAR(*RateForVpsnr(points, 55), std::sqrt(500.0 * 600.0), 1e-9);
}

TEST(SweepToBracketTest, StartBelowTheRangeOnlyWalksUp) {
  const std::vector<double> grid = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  FakeCodec codec;
  absl::StatusOr<std::vector<SweepPoint>> sweep =
      SweepToBracket(grid, 1, 25, 45, [&](double x) { return codec(x); });
  ASSERT_TRUE(sweep.ok());
  EXPECT_THAT(codec.calls, ElementsAre(2, 3, 4, 5));
}

TEST(SweepToBracketTest, StopsAtTheGridEndsAndClampsTheStart) {
  const std::vector<double> grid = {1, 2, 3};
  FakeCodec codec;
  absl::StatusOr<std::vector<SweepPoint>> sweep =
      SweepToBracket(grid, 7, 0, 100, [&](double x) { return codec(x); });
  ASSERT_TRUE(sweep.ok());
  EXPECT_THAT(codec.calls, ElementsAre(3, 2, 1));
  EXPECT_THAT(Parameters(*sweep), ElementsAre(1, 2, 3));
  codec.calls.clear();
  sweep = SweepToBracket(grid, -4, 0, 100, [&](double x) { return codec(x); });
  ASSERT_TRUE(sweep.ok());
  EXPECT_THAT(codec.calls, ElementsAre(1, 2, 3));
  sweep = SweepToBracket(std::vector<double>{}, 0, 0, 100,
                         [&](double x) { return codec(x); });
  ASSERT_TRUE(sweep.ok());
  EXPECT_TRUE(sweep->empty());
}

TEST(SweepToBracketTest, ReturnsTheFirstError) {
  const std::vector<double> grid = {1, 2, 3, 4};
  int calls = 0;
  absl::StatusOr<std::vector<SweepPoint>> sweep =
      SweepToBracket(grid, 0, 0, 100, [&](double x) -> absl::StatusOr<RdPoint> {
        ++calls;
        if (x == 2) return absl::InternalError("boom");
        return RdPoint{x, x};
      });
  EXPECT_EQ(sweep.status().code(), absl::StatusCode::kInternal);
  EXPECT_EQ(calls, 2);
}

}  // namespace
}  // namespace mocast::bench
