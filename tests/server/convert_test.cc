// Tests of proto/convert.h: channels, skeletons (with group overrides and
// end sites), stream headers, frames, group lists and quality.
#include "proto/convert.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/joint_group.h"
#include "motion/skeleton.h"

namespace mocast::proto {
namespace {

using motion::ChannelType;
using motion::JointGroup;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Root (X, Y, Z position, Z rotation) and Arm (Z, X rotation) with a
// left_hand override and an end site.
motion::Skeleton SmallSkeleton() {
  std::vector<motion::Joint> joints(2);
  joints[0].name = "Root";
  joints[0].channels = {ChannelType::kXPosition, ChannelType::kYPosition,
                        ChannelType::kZPosition, ChannelType::kZRotation};
  joints[1].name = "Arm";
  joints[1].parent = 0;
  joints[1].offset = Eigen::Vector3d(0, 1.5, -2);
  joints[1].channels = {ChannelType::kZRotation, ChannelType::kXRotation};
  joints[1].group = JointGroup::kLeftHand;
  joints[1].end_site = Eigen::Vector3d(0, 0.25, 0);
  auto skeleton = motion::Skeleton::Create(std::move(joints));
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  return *skeleton;
}

TEST(ConvertTest, ChannelsRoundTripAndUnknownOnesFail) {
  for (int i = 0; i < 6; ++i) {
    const auto type = static_cast<ChannelType>(i);
    const v1::Channel channel = ChannelToProto(type);
    EXPECT_EQ(static_cast<int>(channel), i + 1);
    auto back = ChannelFromProto(channel);
    ASSERT_TRUE(back.ok());
    EXPECT_EQ(*back, type);
  }
  EXPECT_EQ(ChannelToProto(ChannelType::kXRotation), v1::X_ROTATION);
  EXPECT_EQ(ChannelFromProto(v1::CHANNEL_UNSPECIFIED).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ChannelFromProto(7).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ChannelFromProto(-1).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ConvertTest, SkeletonRoundTripsWithOverridesAndEndSites) {
  const motion::Skeleton skeleton = SmallSkeleton();
  const v1::Skeleton proto = SkeletonToProto(skeleton);
  ASSERT_EQ(proto.joints_size(), 2);
  EXPECT_EQ(proto.joints(0).name(), "Root");
  EXPECT_EQ(proto.joints(0).parent(), -1);
  EXPECT_THAT(proto.joints(0).offset(), ElementsAre(0, 0, 0));
  EXPECT_THAT(proto.joints(0).channels(),
              ElementsAre(v1::X_POSITION, v1::Y_POSITION, v1::Z_POSITION,
                          v1::Z_ROTATION));
  EXPECT_EQ(proto.joints(0).group(), "");  // inferred, not sent
  EXPECT_TRUE(proto.joints(0).end_site().empty());
  EXPECT_EQ(proto.joints(1).parent(), 0);
  EXPECT_THAT(proto.joints(1).offset(), ElementsAre(0, 1.5, -2));
  EXPECT_EQ(proto.joints(1).group(), "left_hand");
  EXPECT_THAT(proto.joints(1).end_site(), ElementsAre(0, 0.25, 0));

  auto back = SkeletonFromProto(proto);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(back->SameLayout(skeleton));
  EXPECT_EQ(back->num_channels(), 6);
  EXPECT_EQ(back->joint(1).group, JointGroup::kLeftHand);
  EXPECT_EQ(back->channel(4).group, JointGroup::kLeftHand);
  ASSERT_TRUE(back->joint(1).end_site.has_value());
  EXPECT_EQ(*back->joint(1).end_site, Eigen::Vector3d(0, 0.25, 0));
  EXPECT_FALSE(back->joint(0).end_site.has_value());
  EXPECT_FALSE(back->joint(0).group.has_value());
}

TEST(ConvertTest, BadSkeletonsNameTheJoint) {
  const v1::Skeleton good = SkeletonToProto(SmallSkeleton());
  struct Case {
    const char* what;
    std::function<void(v1::Skeleton*)> spoil;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"offset of 2 values",
       [](v1::Skeleton* s) {
         s->mutable_joints(1)->mutable_offset()->RemoveLast();
       },
       "joint 1 (\"Arm\"): offset has 2 values"},
      {"end site of 4 values",
       [](v1::Skeleton* s) { s->mutable_joints(1)->add_end_site(1); },
       "joint 1 (\"Arm\"): end site has 4 values"},
      {"unspecified channel",
       [](v1::Skeleton* s) {
         s->mutable_joints(1)->set_channels(1, v1::CHANNEL_UNSPECIFIED);
       },
       "joint 1 (\"Arm\"), channel 1: channel is CHANNEL_UNSPECIFIED"},
      {"unknown channel value",
       [](v1::Skeleton* s) {
         s->mutable_joints(0)->set_channels(0, static_cast<v1::Channel>(42));
       },
       "joint 0 (\"Root\"), channel 0: unknown channel value 42"},
      {"unknown group",
       [](v1::Skeleton* s) { s->mutable_joints(1)->set_group("tail"); },
       "joint 1 (\"Arm\"): unknown joint group \"tail\""},
      {"seven channels",
       [](v1::Skeleton* s) {
         for (int i = 0; i < 5; ++i)
           s->mutable_joints(1)->add_channels(v1::Y_ROTATION);
       },
       "joint 1 (\"Arm\"): 7 channels"},
      {"duplicate name",
       [](v1::Skeleton* s) { s->mutable_joints(1)->set_name("Root"); }, "Root"},
      {"second root",
       [](v1::Skeleton* s) { s->mutable_joints(1)->set_parent(-1); }, ""},
      {"no joints", [](v1::Skeleton* s) { s->clear_joints(); }, ""},
  };
  for (const Case& c : cases) {
    v1::Skeleton bad = good;
    c.spoil(&bad);
    auto result = SkeletonFromProto(bad);
    ASSERT_FALSE(result.ok()) << c.what;
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument)
        << c.what;
    EXPECT_THAT(std::string(result.status().message()), HasSubstr(c.message))
        << c.what;
  }
  v1::Skeleton huge;
  for (int i = 0; i <= motion::kMaxJoints; ++i) {
    v1::Joint* joint = huge.add_joints();
    joint->set_name("J" + std::to_string(i));
    joint->set_parent(i - 1);
  }
  EXPECT_THAT(std::string(SkeletonFromProto(huge).status().message()),
              HasSubstr("1025 joints"));
}

TEST(ConvertTest, StreamNamesAreOneTo128PrintableCharacters) {
  EXPECT_TRUE(ValidateStreamName("a").ok());
  EXPECT_TRUE(ValidateStreamName(std::string(128, 'x')).ok());
  EXPECT_TRUE(ValidateStreamName(" studio/A~1 ").ok());
  EXPECT_FALSE(ValidateStreamName("").ok());
  EXPECT_THAT(std::string(ValidateStreamName(std::string(129, 'x')).message()),
              HasSubstr("129 characters"));
  EXPECT_THAT(std::string(ValidateStreamName("ab\ncd").message()),
              HasSubstr("byte 10) at position 2"));
  EXPECT_FALSE(ValidateStreamName("del\x7f").ok());
  EXPECT_FALSE(ValidateStreamName("\x1f").ok());
  EXPECT_FALSE(ValidateStreamName("caf\xc3\xa9").ok());
  EXPECT_FALSE(ValidateStreamName(absl::string_view("a\0b", 3)).ok());
  EXPECT_EQ(ValidateStreamName("").code(), absl::StatusCode::kInvalidArgument);
}

TEST(ConvertTest, StreamHeadersAreValidatedAndRoundTrip) {
  StreamDescription description;
  description.name = "studio";
  description.skeleton = SmallSkeleton();
  description.sample_rate_hz = 2000;
  description.tier_bitrates_bps = {1000, 8000};
  description.reference_pose.assign(description.skeleton.num_channels(), 0.0);
  description.reference_pose[0] = 0.1;  // sent as float32
  const v1::StreamHeader proto = StreamHeaderToProto(description);
  EXPECT_EQ(proto.stream(), "studio");
  EXPECT_EQ(proto.sample_rate_hz(), 2000);
  EXPECT_THAT(proto.tier_bitrates_bps(), ElementsAre(1000, 8000));
  auto back = StreamHeaderFromProto(proto);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->name, "studio");
  EXPECT_EQ(back->sample_rate_hz, 2000);
  EXPECT_THAT(back->tier_bitrates_bps, ElementsAre(1000, 8000));
  EXPECT_TRUE(back->skeleton.SameLayout(description.skeleton));
  ASSERT_EQ(back->reference_pose.size(), description.reference_pose.size());
  EXPECT_EQ(back->reference_pose[0], static_cast<float>(0.1));
  // A reference pose is optional, but one of the wrong size or with a value
  // that is not finite is refused.
  v1::StreamHeader no_reference = proto;
  no_reference.clear_reference_pose();
  ASSERT_TRUE(StreamHeaderFromProto(no_reference).ok());
  EXPECT_TRUE(StreamHeaderFromProto(no_reference)->reference_pose.empty());
  v1::StreamHeader short_reference = proto;
  short_reference.mutable_reference_pose()->RemoveLast();
  EXPECT_THAT(
      std::string(StreamHeaderFromProto(short_reference).status().message()),
      HasSubstr("reference pose has"));
  v1::StreamHeader nan_reference = proto;
  nan_reference.set_reference_pose(1, std::nanf(""));
  EXPECT_EQ(StreamHeaderFromProto(nan_reference).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(
      std::string(StreamHeaderFromProto(nan_reference).status().message()),
      HasSubstr("reference pose of"));

  for (double rate :
       {0.0, -1.0, 2000.001, 1e9, std::numeric_limits<double>::quiet_NaN(),
        std::numeric_limits<double>::infinity()}) {
    v1::StreamHeader bad = proto;
    bad.set_sample_rate_hz(rate);
    auto result = StreamHeaderFromProto(bad);
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument)
        << rate;
    EXPECT_THAT(std::string(result.status().message()),
                HasSubstr("sample rate"));
  }
  v1::StreamHeader tiny = proto;
  tiny.set_sample_rate_hz(1e-3);
  EXPECT_TRUE(StreamHeaderFromProto(tiny).ok());
  for (double tier : {0.0, -5.0, std::numeric_limits<double>::infinity()}) {
    v1::StreamHeader bad = proto;
    bad.add_tier_bitrates_bps(tier);
    EXPECT_THAT(std::string(StreamHeaderFromProto(bad).status().message()),
                HasSubstr("tier 2 rate"));
  }
  v1::StreamHeader no_skeleton = proto;
  no_skeleton.clear_skeleton();
  EXPECT_THAT(
      std::string(StreamHeaderFromProto(no_skeleton).status().message()),
      HasSubstr("bad skeleton"));
  v1::StreamHeader no_name = proto;
  no_name.clear_stream();
  EXPECT_EQ(StreamHeaderFromProto(no_name).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ConvertTest, FramesGoThroughFloatAndBadOnesNameTheFrame) {
  const std::vector<double> values = {0.1, -2.5, 1e-3, 359.999};
  v1::Frame frame;
  FrameToProto(values, 17, 123456, &frame);
  EXPECT_EQ(frame.sequence(), 17u);
  EXPECT_EQ(frame.capture_time_us(), 123456);
  ASSERT_EQ(frame.values_size(), 4);
  EXPECT_EQ(frame.values(0), 0.1f);
  EXPECT_EQ(frame.values(1), -2.5f);
  std::vector<double> back;
  ASSERT_TRUE(FrameValuesFromProto(frame, 4, &back).ok());
  ASSERT_EQ(back.size(), 4u);
  EXPECT_EQ(back[0], static_cast<double>(0.1f));
  EXPECT_EQ(back[1], -2.5);
  EXPECT_EQ(back[3], static_cast<double>(359.999f));

  absl::Status count = FrameValuesFromProto(frame, 5, &back);
  EXPECT_EQ(count.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(count.message(), "frame 17: 4 values, the skeleton has 5 channels");
  frame.set_values(2, std::numeric_limits<float>::quiet_NaN());
  absl::Status nan = FrameValuesFromProto(frame, 4, &back);
  EXPECT_EQ(nan.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(nan.message()), HasSubstr("frame 17, channel 2"));
  frame.set_values(2, -std::numeric_limits<float>::infinity());
  EXPECT_FALSE(FrameValuesFromProto(frame, 4, &back).ok());
}

TEST(ConvertTest, GroupNamesAndMasks) {
  google::protobuf::RepeatedPtrField<std::string> names;
  auto all = GroupMaskFromNames(names);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(*all, codec::kAllGroups);
  *names.Add() = "right_leg";
  *names.Add() = "left_arm";
  *names.Add() = "left_arm";
  auto mask = GroupMaskFromNames(names);
  ASSERT_TRUE(mask.ok());
  EXPECT_EQ(*mask, 0x84);  // bits 2 (left_arm) and 7 (right_leg)
  EXPECT_THAT(GroupNames(*mask), ElementsAre("left_arm", "right_leg"));
  EXPECT_THAT(GroupNames(0), ElementsAre());
  EXPECT_EQ(GroupNames(codec::kAllGroups).size(), 8u);
  *names.Add() = "Left_Arm";
  auto bad = GroupMaskFromNames(names);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("\"Left_Arm\""));
}

TEST(ConvertTest, QualityUndefinedIsNaNAndExactIsInfinity) {
  metrics::WindowedQuality quality;
  quality.window.mse = 2;
  quality.window.vmse = 3;
  quality.window.psnr_db = 40;
  quality.window.vpsnr_db = std::numeric_limits<double>::infinity();
  quality.total.mse = 0;
  v1::GroupQuality proto;
  QualityToProto("left_arm", quality, &proto);
  EXPECT_EQ(proto.group(), "left_arm");
  EXPECT_EQ(proto.mse(), 2);
  EXPECT_EQ(proto.vmse(), 3);
  EXPECT_EQ(proto.psnr_db(), 40);
  EXPECT_TRUE(std::isinf(proto.vpsnr_db()) && proto.vpsnr_db() > 0);
  EXPECT_TRUE(std::isnan(proto.total_psnr_db()));
  EXPECT_TRUE(std::isnan(proto.total_vpsnr_db()));
  EXPECT_EQ(proto.total_mse(), 0);
}

}  // namespace
}  // namespace mocast::proto
