#include "motion/skeleton.h"

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::motion {
namespace {

using ::testing::HasSubstr;
using C = ChannelType;

Joint MakeJoint(std::string name, int parent, std::vector<ChannelType> ch) {
  Joint j;
  j.name = std::move(name);
  j.parent = parent;
  j.channels = std::move(ch);
  return j;
}

std::vector<Joint> SmallJoints() {
  return {MakeJoint("Hips", -1,
                    {C::kXPosition, C::kYPosition, C::kZPosition, C::kZRotation,
                     C::kXRotation, C::kYRotation}),
          MakeJoint("Spine", 0, {C::kZRotation, C::kXRotation}),
          MakeJoint("LeftUpLeg", 0, {C::kXRotation})};
}

TEST(SkeletonTest, BuildsChannelTable) {
  absl::StatusOr<Skeleton> s = Skeleton::Create(SmallJoints());
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->num_joints(), 3);
  EXPECT_EQ(s->num_channels(), 9);
  EXPECT_EQ(s->first_channel(1), 6);
  EXPECT_EQ(s->first_channel(2), 8);
  EXPECT_EQ(s->channel(7).joint, 1);
  EXPECT_EQ(s->channel(7).type, C::kXRotation);
  EXPECT_EQ(s->ChannelLabel(3), "Hips.Zrotation");
  EXPECT_EQ(s->joint_group(2), JointGroup::kLeftLeg);
  EXPECT_THAT(s->group_channels(JointGroup::kLeftLeg),
              ::testing::ElementsAre(8));
  EXPECT_EQ(s->group_channels(JointGroup::kRootTorso).size(), 8u);
  EXPECT_EQ(s->FindJoint("Spine"), 1);
  EXPECT_EQ(s->FindJoint("Nope"), std::nullopt);
  EXPECT_TRUE(s->SameLayout(*s));
}

TEST(SkeletonTest, ChannelNames) {
  EXPECT_EQ(ChannelTypeName(C::kZRotation), "Zrotation");
  EXPECT_EQ(ParseChannelType("XPOSITION"), C::kXPosition);
  EXPECT_EQ(ParseChannelType("Wrotation"), std::nullopt);
  EXPECT_TRUE(IsRotation(C::kXRotation));
  EXPECT_FALSE(IsRotation(C::kZPosition));
  EXPECT_EQ(ChannelAxis(C::kYRotation), 1);
}

TEST(SkeletonTest, RejectsDuplicateName) {
  std::vector<Joint> j = SmallJoints();
  j[2].name = "Spine";
  absl::StatusOr<Skeleton> s = Skeleton::Create(j);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("duplicate joint name"));
  EXPECT_THAT(s.status().message(), HasSubstr("'Spine'"));
}

TEST(SkeletonTest, RejectsBadParent) {
  for (int bad : {-1, 2, 5, -7}) {
    std::vector<Joint> j = SmallJoints();
    j[2].parent = bad;
    absl::StatusOr<Skeleton> s = Skeleton::Create(j);
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(s.status().message(), HasSubstr("bad parent")) << bad;
  }
  std::vector<Joint> j = SmallJoints();
  j[0].parent = 1;
  EXPECT_THAT(Skeleton::Create(j).status().message(), HasSubstr("root"));
}

TEST(SkeletonTest, RejectsTooManyChannelsOnAJoint) {
  std::vector<Joint> j = SmallJoints();
  j[1].channels = {C::kXPosition, C::kYPosition, C::kZPosition, C::kXRotation,
                   C::kYRotation, C::kZRotation, C::kXRotation};
  absl::StatusOr<Skeleton> s = Skeleton::Create(j);
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.status().message(), HasSubstr("7 channels"));
}

TEST(SkeletonTest, RejectsRepeatedChannel) {
  std::vector<Joint> j = SmallJoints();
  j[1].channels = {C::kXRotation, C::kXRotation};
  EXPECT_THAT(Skeleton::Create(j).status().message(),
              HasSubstr("appears twice"));
}

TEST(SkeletonTest, RejectsTooManyJoints) {
  std::vector<Joint> j;
  for (int i = 0; i <= kMaxJoints; ++i) {
    j.push_back(MakeJoint("j" + std::to_string(i), i - 1, {}));
  }
  absl::StatusOr<Skeleton> s = Skeleton::Create(j);
  EXPECT_THAT(s.status().message(), HasSubstr("1025 joints"));
  j.pop_back();
  EXPECT_TRUE(Skeleton::Create(j).ok());
}

TEST(SkeletonTest, RejectsTooManyChannels) {
  std::vector<Joint> j;
  const std::vector<C> six = {C::kXPosition, C::kYPosition, C::kZPosition,
                              C::kXRotation, C::kYRotation, C::kZRotation};
  for (int i = 0; i < kMaxChannels / 6 + 1; ++i) {
    j.push_back(MakeJoint("j" + std::to_string(i), i - 1, six));
  }
  absl::StatusOr<Skeleton> s = Skeleton::Create(j);
  EXPECT_THAT(s.status().message(), HasSubstr("channels; at most 4096"));
}

TEST(SkeletonTest, RejectsEmptyAndNonFinite) {
  EXPECT_FALSE(Skeleton::Create({}).ok());
  std::vector<Joint> j = SmallJoints();
  j[1].name = "";
  EXPECT_THAT(Skeleton::Create(j).status().message(), HasSubstr("empty name"));
  j = SmallJoints();
  j[1].offset.x() = std::nan("");
  EXPECT_THAT(Skeleton::Create(j).status().message(), HasSubstr("not finite"));
}

}  // namespace
}  // namespace mocast::motion
