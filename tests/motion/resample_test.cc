#include "motion/resample.h"

#include <cmath>

#include "gtest/gtest.h"
#include "motion/angle.h"
#include "motion/bvh.h"
#include "tests/motion/test_util.h"

namespace mocast::motion {
namespace {

TEST(ResampleTest, DownsamplingKeepsTheBandAndRemovesAliases) {
  std::vector<Joint> joints(1);
  joints[0].name = "Root";
  joints[0].channels = {ChannelType::kXPosition, ChannelType::kZRotation};
  Clip clip;
  clip.skeleton = Skeleton::Create(joints).value();
  clip.sample_rate_hz = 120;
  const int n = 1200;
  clip.frames.resize(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = i / 120.0;
    // 1 Hz (kept) plus 40 Hz (above the new 15 Hz Nyquist: must go, or it
    // would alias to 10 Hz); the rotation also spins through +-180.
    clip.frames(i, 0) =
        10 * std::sin(2 * M_PI * t) + 3 * std::sin(2 * M_PI * 40 * t);
    clip.frames(i, 1) = WrapAngle(90 * t + 10 * std::sin(2 * M_PI * t));
  }
  absl::StatusOr<Clip> out = Resample(clip, 30);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->num_frames(), (n - 1) / 4 + 1);
  double worst = 0, worst_angle = 0;
  for (int k = 40; k < out->num_frames() - 40; ++k) {
    const double t = k / 30.0;
    worst = std::max(worst,
                     std::abs(out->frames(k, 0) - 10 * std::sin(2 * M_PI * t)));
    worst_angle =
        std::max(worst_angle,
                 std::abs(WrappedDifference(
                     out->frames(k, 1), 90 * t + 10 * std::sin(2 * M_PI * t))));
    ASSERT_GE(out->frames(k, 1), -180);
    ASSERT_LT(out->frames(k, 1), 180);
  }
  EXPECT_LT(worst, 0.15);  // the 3-unit 40 Hz component is gone
  EXPECT_LT(worst_angle, 0.05);
}

TEST(ResampleTest, UpsamplingInterpolatesLinearly) {
  absl::StatusOr<Clip> clip =
      ReadBvhFile(testing::TestDataPath("cmu-max_131_01.bvh"));
  ASSERT_TRUE(clip.ok());
  absl::StatusOr<Clip> out = Resample(*clip, 2 * clip->sample_rate_hz);
  ASSERT_TRUE(out.ok());
  for (int k = 0; k + 2 < out->num_frames(); k += 2) {
    for (int c = 0; c < clip->num_channels(); ++c) {
      ASSERT_NEAR(WrappedDifference(out->frames(k, c), clip->frames(k / 2, c)),
                  0, 1e-9);
    }
  }
}

TEST(ResampleTest, InterpolatesAnglesTheShortWay) {
  std::vector<Joint> joints(1);
  joints[0].name = "Root";
  joints[0].channels = {ChannelType::kXPosition, ChannelType::kZRotation};
  Clip clip;
  clip.skeleton = Skeleton::Create(joints).value();
  clip.sample_rate_hz = 1;
  clip.frames.resize(2, 2);
  clip.frames << 0, 170, 10, -170;
  absl::StatusOr<Clip> out = Resample(clip, 2);
  ASSERT_TRUE(out.ok());
  ASSERT_EQ(out->num_frames(), 3);
  EXPECT_DOUBLE_EQ(out->frames(1, 0), 5);     // translation: plain
  EXPECT_DOUBLE_EQ(out->frames(1, 1), -180);  // 170 -> 190 == -170
  EXPECT_DOUBLE_EQ(out->frames(2, 1), -170);
}

TEST(ResampleTest, RejectsBadRateAndEmptyClip) {
  Clip clip;
  clip.sample_rate_hz = 30;
  EXPECT_FALSE(Resample(clip, 30).ok());
  std::vector<Joint> joints(1);
  joints[0].name = "Root";
  clip.skeleton = Skeleton::Create(joints).value();
  clip.frames.resize(3, 0);
  EXPECT_EQ(Resample(clip, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Resample(clip, -5).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(Resample(clip, 60).ok());
}

}  // namespace
}  // namespace mocast::motion
