#include "motion/resample.h"

#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "tests/motion/test_util.h"

namespace mocast::motion {
namespace {

TEST(ResampleTest, DownsamplesByAnIntegerFactorExactly) {
  absl::StatusOr<Clip> clip =
      ReadBvhFile(testing::TestDataPath("cmu-max_131_01.bvh"));
  ASSERT_TRUE(clip.ok());
  clip->sample_rate_hz = 120;  // the file says 1/0.0083333
  absl::StatusOr<Clip> out = Resample(*clip, 30);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->sample_rate_hz, 30);
  EXPECT_EQ(out->num_frames(), (clip->num_frames() - 1) / 4 + 1);
  for (int k = 0; k < out->num_frames(); ++k) {
    for (int c = 0; c < clip->num_channels(); ++c) {
      ASSERT_NEAR(out->frames(k, c), clip->frames(4 * k, c), 1e-9);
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
  EXPECT_DOUBLE_EQ(out->frames(1, 0), 5);    // translation: plain
  EXPECT_DOUBLE_EQ(out->frames(1, 1), 180);  // 170 -> 190 == -170
  EXPECT_DOUBLE_EQ(out->frames(2, 1), 190);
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
