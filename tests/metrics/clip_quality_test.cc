// Tests of the clip-level measures (metrics/clip_quality.h): per-DOF,
// group and stream pooling, vector, position and configuration errors and
// the natural-movement count, on a hand-built four-joint skeleton whose
// values are computed by hand, plus invariants on a bundled real clip.
#include "metrics/clip_quality.h"

#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"

namespace mocast::metrics {
namespace {

using motion::ChannelType;
using motion::Clip;
using motion::JointGroup;
using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

// Root (X, Y, Z position, Z rotation; root_torso), LShoulder (Z rotation),
// LElbow (Z rotation) and LWrist (no channels), each 1 unit along x from its
// parent, all three in left_arm. Channels: 0 X, 1 Y, 2 Z, 3 Root.Z,
// 4 LShoulder.Z, 5 LElbow.Z.
motion::Skeleton TestSkeleton(const std::string& root_name = "Root") {
  std::vector<motion::Joint> joints(4);
  joints[0].name = root_name;
  joints[0].channels = {ChannelType::kXPosition, ChannelType::kYPosition,
                        ChannelType::kZPosition, ChannelType::kZRotation};
  joints[0].group = JointGroup::kRootTorso;
  const char* names[] = {"", "LShoulder", "LElbow", "LWrist"};
  for (int j = 1; j < 4; ++j) {
    joints[j].name = names[j];
    joints[j].parent = j - 1;
    joints[j].offset = Eigen::Vector3d(1, 0, 0);
    if (j < 3) joints[j].channels = {ChannelType::kZRotation};
    joints[j].group = JointGroup::kLeftArm;
  }
  joints[3].end_site = Eigen::Vector3d(0.5, 0, 0);
  auto skeleton = motion::Skeleton::Create(std::move(joints));
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  return *skeleton;
}

Clip MakeClip(const std::vector<std::vector<double>>& rows, double rate_hz) {
  Clip clip;
  clip.skeleton = TestSkeleton();
  clip.sample_rate_hz = rate_hz;
  clip.frames.resize(static_cast<Eigen::Index>(rows.size()), 6);
  for (size_t n = 0; n < rows.size(); ++n) {
    for (int c = 0; c < 6; ++c) clip.frames(n, c) = rows[n][c];
  }
  return clip;
}

// The pooling case: errors X {0, 0, 0, -1} (R 3), Root.Z none (R 30),
// LShoulder.Z -1 throughout (R 10), LElbow.Z {-2, 0, 0, -2} through the
// wrap (R 350 as stored). Sampled at 4 Hz: bins 0, 1, 2, 1 Hz.
Clip PoolingOriginal() {
  return MakeClip({{0, 0, 5, 0, 0, 350},
                   {1, 0, 5, 10, 10, 355},
                   {2, 0, 5, 20, 0, 5},
                   {3, 0, 5, 30, 10, 10}},
                  4.0);
}
Clip PoolingApprox() {
  return MakeClip({{0, 0, 5, 0, 1, -8},
                   {1, 0, 5, 10, 11, 355},
                   {2, 0, 5, 20, 1, 5},
                   {4, 0, 5, 30, 11, 12}},
                  4.0);
}

TEST(ClipQualityTest, PerDofMeasures) {
  auto q = MeasureClipQuality(PoolingOriginal(), PoolingApprox());
  ASSERT_TRUE(q.ok()) << q.status();
  ASSERT_EQ(q->dofs.size(), 6u);
  EXPECT_EQ(q->frames, 4);
  EXPECT_EQ(q->sample_rate_hz, 4.0);
  EXPECT_DOUBLE_EQ(q->dofs[0].mse, 0.25);
  EXPECT_DOUBLE_EQ(q->dofs[0].range, 3);
  EXPECT_EQ(q->dofs[1].range, 0);
  EXPECT_EQ(q->dofs[1].psnr_db, std::nullopt);
  EXPECT_EQ(q->dofs[3].mse, 0);
  EXPECT_EQ(*q->dofs[3].psnr_db, kInf);
  EXPECT_DOUBLE_EQ(q->dofs[4].mse, 1);
  EXPECT_DOUBLE_EQ(q->dofs[5].mse, 2);
  EXPECT_DOUBLE_EQ(q->dofs[5].range, 350);
  EXPECT_DOUBLE_EQ(q->dofs[5].max_abs_error, 2);
  // Constant error -1: only the DC bin, weight 0.25.
  EXPECT_NEAR(q->dofs[4].vmse, 0.0625, 1e-14);
  // {-2, 0, 0, -2}: DC -1 (x 0.25) plus {-1, 1, 1, -1} at 1 Hz (x 0.5):
  // y = {-0.75, 0.25, 0.25, -0.75}, mean square 0.3125.
  EXPECT_NEAR(q->dofs[5].vmse, 0.3125, 1e-14);
}

TEST(ClipQualityTest, GroupAndStreamPooling) {
  auto q = MeasureClipQuality(PoolingOriginal(), PoolingApprox());
  ASSERT_TRUE(q.ok()) << q.status();
  const GroupQuality& arm = q->group(JointGroup::kLeftArm);
  EXPECT_EQ(arm.rotation.dofs, 2);
  EXPECT_DOUBLE_EQ(arm.rotation.mse, 3);
  EXPECT_DOUBLE_EQ(arm.rotation.sum_sq_range, 100 + 350 * 350);
  EXPECT_NEAR(*arm.rotation.psnr_db, 10 * std::log10(122600.0 / 3), 1e-12);
  EXPECT_NEAR(arm.rotation.vmse, 0.375, 1e-14);
  EXPECT_NEAR(*arm.rotation.vpsnr_db, 10 * std::log10(122600.0 / 0.375), 1e-10);
  EXPECT_EQ(arm.translation.dofs, 0);
  EXPECT_EQ(arm.translation.psnr_db, std::nullopt);

  const GroupQuality& torso = q->group(JointGroup::kRootTorso);
  EXPECT_EQ(torso.rotation.dofs, 1);
  EXPECT_EQ(torso.rotation.mse, 0);
  EXPECT_EQ(*torso.rotation.psnr_db, kInf);
  EXPECT_EQ(*torso.rotation.vpsnr_db, kInf);
  // Translations: only X has a range (Y, Z are constant).
  EXPECT_EQ(torso.translation.dofs, 1);
  EXPECT_NEAR(*torso.translation.psnr_db, 10 * std::log10(36.0), 1e-12);
  // X error {0, 0, 0, -1}: y = -0.0625 + 0.5 * {.25, .25, .25, -.75}.
  EXPECT_NEAR(torso.translation.vmse, 0.05078125, 1e-14);
  EXPECT_NEAR(*torso.translation.vpsnr_db, -10 * std::log10(0.05078125 / 9),
              1e-10);

  EXPECT_EQ(q->stream.rotation.dofs, 3);
  EXPECT_DOUBLE_EQ(q->stream.rotation.mse, 3);
  EXPECT_NEAR(*q->stream.rotation.psnr_db, 10 * std::log10(123500.0 / 3),
              1e-12);
  EXPECT_NEAR(q->stream.rotation.vmse, 0.375, 1e-14);
  EXPECT_NEAR(*q->stream.translation.psnr_db, 10 * std::log10(36.0), 1e-12);

  for (JointGroup g :
       {JointGroup::kNeckHead, JointGroup::kLeftHand, JointGroup::kRightArm,
        JointGroup::kRightHand, JointGroup::kLeftLeg, JointGroup::kRightLeg}) {
    const GroupQuality& empty = q->group(g);
    EXPECT_EQ(empty.rotation.dofs, 0);
    EXPECT_EQ(empty.rotation.psnr_db, std::nullopt);
    EXPECT_EQ(empty.rotation.vpsnr_db, std::nullopt);
    EXPECT_EQ(empty.w, std::nullopt);
    EXPECT_EQ(empty.max_m, std::nullopt);
    EXPECT_EQ(empty.mean_position_error, std::nullopt);
    EXPECT_EQ(empty.mean_configuration_error, std::nullopt);
    EXPECT_EQ(empty.unnatural_frames, 0);
  }
}

TEST(ClipQualityTest, VectorErrors) {
  auto q = MeasureClipQuality(PoolingOriginal(), PoolingApprox());
  ASSERT_TRUE(q.ok()) << q.status();
  // left_arm, b = range: w(n) = ((e_s / 10)^2 + (e_e / 350)^2) / 2.
  EXPECT_NEAR(*q->group(JointGroup::kLeftArm).w, 0.005 + 1.0 / 122500, 1e-15);
  EXPECT_DOUBLE_EQ(*q->group(JointGroup::kLeftArm).max_m, 0.1);
  // root_torso: X (b 3) and Root.Z (b 30); only frame 3 has an error.
  EXPECT_NEAR(*q->group(JointGroup::kRootTorso).w, 1.0 / 72, 1e-15);
  EXPECT_DOUBLE_EQ(*q->group(JointGroup::kRootTorso).max_m, 1.0 / 3);
  // Stream: the four DOFs with a range.
  EXPECT_NEAR(*q->stream.w, (1.0 / 9 + 0.04 + 8.0 / 122500) / 16, 1e-15);
  EXPECT_DOUBLE_EQ(*q->stream.max_m, 1.0 / 3);
}

TEST(ClipQualityTest, GivenNormalizersAndWeights) {
  ClipQualityOptions options;
  options.dof_normalizers = {1, 1, 1, 1, 1, 1};  // w in deg^2 and units^2
  auto q = MeasureClipQuality(PoolingOriginal(), PoolingApprox(), options);
  ASSERT_TRUE(q.ok()) << q.status();
  // left_arm: (sum over n of e_s^2 + e_e^2) / (2 * 4) = (4 + 8) / 8.
  EXPECT_DOUBLE_EQ(*q->group(JointGroup::kLeftArm).w, 1.5);
  EXPECT_DOUBLE_EQ(*q->group(JointGroup::kLeftArm).max_m, 2);
  // root_torso now has all four DOFs: (1) / (4 * 4).
  EXPECT_DOUBLE_EQ(*q->group(JointGroup::kRootTorso).w, 1.0 / 16);

  options.dof_weights = {1, 1, 1, 1, 0, 1};  // drop LShoulder's error
  q = MeasureClipQuality(PoolingOriginal(), PoolingApprox(), options);
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_DOUBLE_EQ(*q->group(JointGroup::kLeftArm).w, 1.0);
}

TEST(ClipQualityTest, NaturalMovementCountsFramesOncePerGroup) {
  auto q = MeasureClipQuality(PoolingOriginal(), PoolingApprox());
  ASSERT_TRUE(q.ok()) << q.status();
  // X jumps by 2 at frame 3 (original steps are 1): both d1 and d2 trigger,
  // the frame counts once.
  EXPECT_EQ(q->group(JointGroup::kRootTorso).unnatural_frames, 1);
  EXPECT_EQ(q->group(JointGroup::kLeftArm).unnatural_frames, 0);
  EXPECT_EQ(q->stream.unnatural_frames, 1);

  // Two DOFs of one group jumping at the same frame count once.
  Clip approx = PoolingOriginal();
  approx.frames(2, 4) += 40;
  approx.frames(2, 5) += 40;
  approx.frames(1, 0) += 5;
  q = MeasureClipQuality(PoolingOriginal(), approx);
  ASSERT_TRUE(q.ok()) << q.status();
  // The spike at frame 2 shows in d1 at frames 2 and 3 (and d2 at 2, 3).
  EXPECT_EQ(q->group(JointGroup::kLeftArm).unnatural_frames, 2);
  // X: spike at frame 1 shows at frames 1, 2 (d1) and 3 (d2).
  EXPECT_EQ(q->group(JointGroup::kRootTorso).unnatural_frames, 3);
  EXPECT_EQ(q->stream.unnatural_frames, 3);
}

// Positions: Root.Z turns {0, 45, 90, 135}; LElbow.Z {0, 10, 20, 30}.
Clip PositionOriginal() {
  return MakeClip({{0, 0, 0, 0, 0, 0},
                   {0, 0, 0, 45, 0, 10},
                   {0, 0, 0, 90, 0, 20},
                   {0, 0, 0, 135, 0, 30}},
                  30.0);
}

TEST(ClipQualityTest, JointPositionAndConfigurationErrors) {
  // The elbow 90 degrees off: the wrist moves by sqrt(2), the other joints
  // not at all.
  Clip approx = PositionOriginal();
  for (int n = 0; n < 4; ++n) approx.frames(n, 5) += 90;
  auto q = MeasureClipQuality(PositionOriginal(), approx);
  ASSERT_TRUE(q.ok()) << q.status();
  const GroupQuality& arm = q->group(JointGroup::kLeftArm);
  // p over LShoulder, LElbow, LWrist.
  EXPECT_NEAR(*arm.mean_position_error, std::sqrt(2.0) / 3, 1e-12);
  EXPECT_NEAR(*q->group(JointGroup::kRootTorso).mean_position_error, 0, 1e-12);
  EXPECT_NEAR(*q->stream.mean_position_error, std::sqrt(2.0) / 4, 1e-12);
  // eps: elbow and wrist relative to the shoulder (6 components, b = 1; the
  // wrist's squared distance is 2) and LElbow.Z (b = R = 30, e = 90;
  // LShoulder.Z has R = 0 and is left out): (2 + 9) / 7.
  EXPECT_NEAR(*arm.mean_configuration_error, 11.0 / 7, 1e-12);
  EXPECT_EQ(q->group(JointGroup::kRootTorso).mean_configuration_error,
            std::nullopt);
  EXPECT_EQ(q->stream.mean_configuration_error, std::nullopt);
}

TEST(ClipQualityTest, ConfigurationErrorIgnoresTheParentOfTheShoulder) {
  // Only the root turns 10 degrees further: every arm joint moves, but
  // relative to the shoulder in its parent's frame nothing changes.
  Clip approx = PositionOriginal();
  for (int n = 0; n < 4; ++n) approx.frames(n, 3) += 10;
  auto q = MeasureClipQuality(PositionOriginal(), approx);
  ASSERT_TRUE(q.ok()) << q.status();
  const GroupQuality& arm = q->group(JointGroup::kLeftArm);
  EXPECT_NEAR(*arm.mean_configuration_error, 0, 1e-20);
  // Shoulder, elbow and wrist at distances 1, 2 and |(2,0,0) + R(E)(1,0,0)|
  // from the root, each moved by 2 sin(5 deg) times that.
  const double chord = 2 * std::sin(5 * std::numbers::pi / 180);
  double wrist = 0;
  for (double e : {0.0, 10.0, 20.0, 30.0}) {
    const double r = e * std::numbers::pi / 180;
    wrist += std::hypot(2 + std::cos(r), std::sin(r)) / 4;
  }
  EXPECT_NEAR(*arm.mean_position_error, chord * (1 + 2 + wrist) / 3, 1e-12);
}

TEST(ClipQualityTest, IdenticalClips) {
  auto q = MeasureClipQuality(PoolingOriginal(), PoolingOriginal());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(*q->stream.rotation.psnr_db, kInf);
  EXPECT_EQ(*q->stream.rotation.vpsnr_db, kInf);
  EXPECT_EQ(*q->stream.translation.psnr_db, kInf);
  EXPECT_EQ(*q->stream.w, 0);
  EXPECT_EQ(*q->stream.max_m, 0);
  EXPECT_EQ(*q->stream.mean_position_error, 0);
  EXPECT_EQ(*q->group(JointGroup::kLeftArm).mean_configuration_error, 0);
  EXPECT_EQ(q->stream.unnatural_frames, 0);
}

TEST(ClipQualityTest, SingleFrame) {
  // N = 1: every range is 0, so nothing is pooled and no PSNR is defined.
  Clip original = MakeClip({{1, 2, 3, 4, 5, 6}}, 30);
  Clip approx = MakeClip({{1, 2, 3, 5, 5, 6}}, 30);
  auto q = MeasureClipQuality(original, approx);
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->stream.rotation.dofs, 0);
  EXPECT_EQ(q->stream.rotation.psnr_db, std::nullopt);
  EXPECT_EQ(q->stream.translation.psnr_db, std::nullopt);
  EXPECT_EQ(q->stream.w, std::nullopt);
  EXPECT_EQ(q->stream.unnatural_frames, 0);
  EXPECT_DOUBLE_EQ(q->dofs[3].mse, 1);
  EXPECT_DOUBLE_EQ(q->dofs[3].vmse, 0.0625);
  EXPECT_TRUE(q->stream.mean_position_error.has_value());
}

TEST(PoolDofErrorsTest, SkipsDofsWithoutRange) {
  std::vector<DofErrors> dofs(3);
  dofs[0].range = 2;
  dofs[0].mse = 1;
  dofs[0].vmse = 3;
  dofs[1].range = 0;
  dofs[1].mse = 100;
  dofs[2].range = 4;
  dofs[2].mse = 1;
  dofs[2].vmse = 1;
  const std::vector<int> all = {0, 1, 2};
  PooledErrors p = PoolDofErrors(dofs, all);
  EXPECT_EQ(p.dofs, 2);
  EXPECT_DOUBLE_EQ(p.mse, 2);
  EXPECT_DOUBLE_EQ(p.vmse, 4);
  EXPECT_DOUBLE_EQ(p.sum_sq_range, 20);
  EXPECT_DOUBLE_EQ(*p.pmse, 0.1);
  EXPECT_DOUBLE_EQ(*p.psnr_db, 10);
  EXPECT_DOUBLE_EQ(*p.vpmse, 0.2);
  const std::vector<int> only_constant = {1};
  p = PoolDofErrors(dofs, only_constant);
  EXPECT_EQ(p.dofs, 0);
  EXPECT_EQ(p.psnr_db, std::nullopt);
  EXPECT_EQ(p.vpsnr_db, std::nullopt);
}

TEST(ValidateClipPairTest, RejectsIncomparableClips) {
  const Clip original = PoolingOriginal();
  Clip shorter = PoolingOriginal();
  shorter.frames.conservativeResize(3, 6);
  absl::Status s = ValidateClipPair(original, shorter);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("4 frames"));
  EXPECT_EQ(MeasureClipQuality(original, shorter).status().code(),
            absl::StatusCode::kInvalidArgument);

  Clip renamed = PoolingOriginal();
  renamed.skeleton = TestSkeleton("Hips");
  s = ValidateClipPair(original, renamed);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("\"Hips\""));

  Clip other_rate = PoolingOriginal();
  other_rate.sample_rate_hz = 8;
  s = ValidateClipPair(original, other_rate);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("Hz"));

  Clip nan = PoolingOriginal();
  nan.frames(2, 4) = std::numeric_limits<double>::quiet_NaN();
  s = ValidateClipPair(original, nan);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("approximation"));
  EXPECT_EQ(MeasureClipQuality(nan, original).status().code(),
            absl::StatusCode::kInvalidArgument);

  Clip empty = PoolingOriginal();
  empty.frames.resize(0, 6);
  EXPECT_EQ(ValidateClipPair(empty, empty).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(MeasureClipQualityTest, RejectsBadOptions) {
  ClipQualityOptions options;
  options.dof_weights = {1, 2};
  EXPECT_EQ(MeasureClipQuality(PoolingOriginal(), PoolingApprox(), options)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  options = {};
  options.joint_normalizers = {1};
  EXPECT_EQ(MeasureClipQuality(PoolingOriginal(), PoolingApprox(), options)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  options = {};
  options.bands.weights = {1};
  EXPECT_EQ(MeasureClipQuality(PoolingOriginal(), PoolingApprox(), options)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(MeasureClipQualityTest, PoolingInvariantsOnARealClip) {
  auto original = motion::ReadBvhFile(std::string(MOCAST_TEST_DATA_DIR) +
                                      "/cmu-max_131_01.bvh");
  ASSERT_TRUE(original.ok()) << original.status();
  Clip approx = *original;
  for (int n = 0; n < approx.num_frames(); ++n) {
    for (int c = 0; c < approx.num_channels(); ++c) {
      approx.frames(n, c) += 0.3 * std::sin(0.7 * n + c);
    }
  }
  auto q = MeasureClipQuality(*original, approx);
  ASSERT_TRUE(q.ok()) << q.status();
  double mse = 0, vmse = 0, sum_sq_range = 0;
  int dofs = 0;
  for (int c = 0; c < original->num_channels(); ++c) {
    if (!motion::IsRotation(original->skeleton.channel(c).type)) continue;
    if (q->dofs[c].range <= 0) continue;
    ++dofs;
    mse += q->dofs[c].mse;
    vmse += q->dofs[c].vmse;
    sum_sq_range += q->dofs[c].range * q->dofs[c].range;
  }
  EXPECT_EQ(q->stream.rotation.dofs, dofs);
  EXPECT_NEAR(q->stream.rotation.mse, mse, 1e-9 * mse);
  EXPECT_NEAR(q->stream.rotation.vmse, vmse, 1e-9 * vmse);
  EXPECT_NEAR(*q->stream.rotation.psnr_db, 10 * std::log10(sum_sq_range / mse),
              1e-9);
  // Each DOF is in exactly one group: the group sums add up to the stream.
  double group_mse = 0;
  int group_dofs = 0;
  for (const GroupQuality& g : q->groups) {
    group_mse += g.rotation.mse;
    group_dofs += g.rotation.dofs;
  }
  EXPECT_EQ(group_dofs, dofs);
  EXPECT_NEAR(group_mse, mse, 1e-9 * mse);
  EXPECT_GT(*q->stream.mean_position_error, 0);
  EXPECT_GT(*q->group(JointGroup::kRightArm).mean_configuration_error, 0);
}

}  // namespace
}  // namespace mocast::metrics
