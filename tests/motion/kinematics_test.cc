#include "motion/kinematics.h"

#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "tests/motion/test_util.h"

namespace mocast::motion {
namespace {

using C = ChannelType;

Skeleton Chain() {
  std::vector<Joint> joints(3);
  joints[0].name = "Hips";
  joints[0].channels = {C::kXPosition, C::kYPosition, C::kZPosition,
                        C::kZRotation, C::kXRotation, C::kYRotation};
  joints[1].name = "Spine";
  joints[1].parent = 0;
  joints[1].offset = {0, 10, 0};
  joints[1].channels = {C::kZRotation, C::kXRotation};
  joints[2].name = "Head";
  joints[2].parent = 1;
  joints[2].offset = {0, 5, 0};
  joints[2].end_site = Eigen::Vector3d(0, 2, 0);
  return Skeleton::Create(joints).value();
}

void ExpectNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  EXPECT_NEAR((a - b).norm(), 0.0, 1e-12)
      << a.transpose() << " vs " << b.transpose();
}

TEST(KinematicsTest, HandComputedPositions) {
  const Skeleton s = Chain();
  // Root at (1,2,3), rotated 90 degrees about Z: the spine offset (0,10,0)
  // points along -X.
  double frame[8] = {1, 2, 3, 90, 0, 0, 0, 0};
  std::vector<Eigen::Vector3d> p = JointPositions(s, frame);
  ExpectNear(p[0], {1, 2, 3});
  ExpectNear(p[1], {-9, 2, 3});
  ExpectNear(p[2], {-14, 2, 3});
}

TEST(KinematicsTest, RotationsApplyInChannelOrderIntrinsically) {
  const Skeleton s = Chain();
  // Spine: Zrotation 90 then Xrotation 90: R = Rz(90) Rx(90). The head offset
  // (0,5,0) -> Rx: (0,0,5) -> Rz: (0,0,5). The other order would give
  // (-5,0,0).
  double frame[8] = {0, 0, 0, 0, 0, 0, 90, 90};
  Pose pose;
  ForwardKinematics(s, frame, &pose);
  ExpectNear(pose.positions[1], {0, 10, 0});
  ExpectNear(pose.positions[2], {0, 10, 5});
  // End site (0,2,0) through the head's orientation (= the spine's).
  ExpectNear(EndSitePosition(s, pose, 2), {0, 10, 7});
}

TEST(KinematicsTest, PositionChannelsAddToOffset) {
  std::vector<Joint> joints(2);
  joints[0].name = "Root";
  joints[0].offset = {100, 0, 0};
  joints[0].channels = {C::kYPosition};
  joints[1].name = "Child";
  joints[1].parent = 0;
  joints[1].offset = {0, 0, 1};
  joints[1].channels = {C::kXPosition};
  const Skeleton s = Skeleton::Create(joints).value();
  double frame[2] = {5, 7};
  std::vector<Eigen::Vector3d> p = JointPositions(s, frame);
  ExpectNear(p[0], {100, 5, 0});
  ExpectNear(p[1], {107, 5, 1});
}

TEST(KinematicsTest, AddingFullTurnsChangesNoPosition) {
  absl::StatusOr<Clip> clip =
      ReadBvhFile(testing::TestDataPath("cmu-max_131_01.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status();
  const Skeleton& s = clip->skeleton;
  for (int f = 0; f < clip->num_frames(); f += 97) {
    const std::vector<Eigen::Vector3d> base =
        JointPositions(s, clip->frames.row(f).data());
    for (int c = 0; c < s.num_channels(); ++c) {
      if (!IsRotation(s.channel(c).type)) continue;
      Eigen::RowVectorXd turned = clip->frames.row(f);
      turned[c] += (c % 2 == 0) ? 360.0 : -720.0;
      const std::vector<Eigen::Vector3d> p = JointPositions(s, turned.data());
      for (int j = 0; j < s.num_joints(); ++j) {
        ASSERT_LT((p[j] - base[j]).norm(), 1e-9)
            << "frame " << f << " " << s.ChannelLabel(c);
      }
    }
  }
}

TEST(KinematicsTest, BoneLengthsConstantOverRealClip) {
  for (const char* name : {"cmu-max_131_01.bvh", "cmu-daz_16_36.bvh"}) {
    absl::StatusOr<Clip> clip = ReadBvhFile(testing::TestDataPath(name));
    ASSERT_TRUE(clip.ok()) << clip.status();
    const Skeleton& s = clip->skeleton;
    Pose pose;
    for (int f = 0; f < clip->num_frames(); ++f) {
      ForwardKinematics(s, clip->frames.row(f).data(), &pose);
      for (int j = 1; j < s.num_joints(); ++j) {
        const Joint& joint = s.joint(j);
        // Joints without position channels keep the offset's length.
        bool has_position = false;
        for (C type : joint.channels) has_position |= !IsRotation(type);
        if (has_position) continue;
        const double length =
            (pose.positions[j] - pose.positions[joint.parent]).norm();
        ASSERT_NEAR(length, joint.offset.norm(), 1e-9)
            << name << " frame " << f << " joint " << joint.name;
      }
    }
  }
}

}  // namespace
}  // namespace mocast::motion
