#include "proto/convert.h"

#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "motion/joint_group.h"
#include "motion/status_macros.h"

namespace mocast::proto {
namespace {

using motion::ChannelType;

std::string JointLabel(int index, absl::string_view name) {
  return absl::StrCat("joint ", index, " (\"", name, "\")");
}

absl::StatusOr<Eigen::Vector3d> VectorFromProto(
    const google::protobuf::RepeatedField<double>& values, int joint,
    absl::string_view joint_name, absl::string_view field) {
  if (values.empty()) return Eigen::Vector3d::Zero();
  if (values.size() != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(JointLabel(joint, joint_name), ": ", field, " has ",
                     values.size(), " values, expected 3 or none"));
  }
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

void VectorToProto(const Eigen::Vector3d& v,
                   google::protobuf::RepeatedField<double>* out) {
  out->Add(v.x());
  out->Add(v.y());
  out->Add(v.z());
}

double OrNaN(const std::optional<double>& value) {
  return value.value_or(std::numeric_limits<double>::quiet_NaN());
}

}  // namespace

v1::Channel ChannelToProto(ChannelType type) {
  switch (type) {
    case ChannelType::kXPosition:
      return v1::X_POSITION;
    case ChannelType::kYPosition:
      return v1::Y_POSITION;
    case ChannelType::kZPosition:
      return v1::Z_POSITION;
    case ChannelType::kXRotation:
      return v1::X_ROTATION;
    case ChannelType::kYRotation:
      return v1::Y_ROTATION;
    case ChannelType::kZRotation:
      return v1::Z_ROTATION;
  }
  return v1::CHANNEL_UNSPECIFIED;
}

absl::StatusOr<ChannelType> ChannelFromProto(int channel) {
  switch (channel) {
    case v1::X_POSITION:
      return ChannelType::kXPosition;
    case v1::Y_POSITION:
      return ChannelType::kYPosition;
    case v1::Z_POSITION:
      return ChannelType::kZPosition;
    case v1::X_ROTATION:
      return ChannelType::kXRotation;
    case v1::Y_ROTATION:
      return ChannelType::kYRotation;
    case v1::Z_ROTATION:
      return ChannelType::kZRotation;
    default:
      break;
  }
  if (channel == v1::CHANNEL_UNSPECIFIED) {
    return absl::InvalidArgumentError("channel is CHANNEL_UNSPECIFIED");
  }
  return absl::InvalidArgumentError(
      absl::StrCat("unknown channel value ", channel));
}

v1::Skeleton SkeletonToProto(const motion::Skeleton& skeleton) {
  v1::Skeleton proto;
  for (const motion::Joint& joint : skeleton.joints()) {
    v1::Joint* out = proto.add_joints();
    out->set_name(joint.name);
    out->set_parent(joint.parent);
    VectorToProto(joint.offset, out->mutable_offset());
    for (ChannelType type : joint.channels) {
      out->add_channels(ChannelToProto(type));
    }
    if (joint.group.has_value()) {
      out->set_group(std::string(motion::JointGroupName(*joint.group)));
    }
    if (joint.end_site.has_value()) {
      VectorToProto(*joint.end_site, out->mutable_end_site());
    }
  }
  return proto;
}

absl::StatusOr<motion::Skeleton> SkeletonFromProto(const v1::Skeleton& proto) {
  // Skeleton::Create checks the counts too, but only after the joints are
  // built: bound them first so a huge message costs nothing.
  if (proto.joints_size() > motion::kMaxJoints) {
    return absl::InvalidArgumentError(
        absl::StrCat("skeleton has ", proto.joints_size(),
                     " joints, more than ", motion::kMaxJoints));
  }
  std::vector<motion::Joint> joints;
  joints.reserve(proto.joints_size());
  for (int i = 0; i < proto.joints_size(); ++i) {
    const v1::Joint& in = proto.joints(i);
    motion::Joint joint;
    joint.name = in.name();
    joint.parent = in.parent();
    ASSIGN_OR_RETURN(joint.offset,
                     VectorFromProto(in.offset(), i, in.name(), "offset"));
    if (!in.end_site().empty()) {
      ASSIGN_OR_RETURN(joint.end_site, VectorFromProto(in.end_site(), i,
                                                       in.name(), "end site"));
    }
    if (in.channels_size() > motion::kMaxChannelsPerJoint) {
      return absl::InvalidArgumentError(
          absl::StrCat(JointLabel(i, in.name()), ": ", in.channels_size(),
                       " channels, more than ", motion::kMaxChannelsPerJoint));
    }
    for (int c = 0; c < in.channels_size(); ++c) {
      absl::StatusOr<ChannelType> type = ChannelFromProto(in.channels(c));
      if (!type.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat(JointLabel(i, in.name()), ", channel ", c, ": ",
                         type.status().message()));
      }
      joint.channels.push_back(*type);
    }
    if (!in.group().empty()) {
      std::optional<motion::JointGroup> group =
          motion::ParseJointGroup(in.group());
      if (!group.has_value()) {
        return absl::InvalidArgumentError(
            absl::StrCat(JointLabel(i, in.name()), ": unknown joint group \"",
                         in.group(), "\""));
      }
      joint.group = *group;
    }
    joints.push_back(std::move(joint));
  }
  return motion::Skeleton::Create(std::move(joints));
}

absl::Status ValidateStreamName(absl::string_view name) {
  if (name.empty()) {
    return absl::InvalidArgumentError("stream name is empty");
  }
  if (name.size() > static_cast<size_t>(kMaxStreamNameLength)) {
    return absl::InvalidArgumentError(
        absl::StrCat("stream name has ", name.size(), " characters, more than ",
                     kMaxStreamNameLength));
  }
  for (size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c > 0x7e) {
      return absl::InvalidArgumentError(
          absl::StrCat("stream name has a non-printable character (byte ",
                       static_cast<int>(c), ") at position ", i));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<StreamDescription> StreamHeaderFromProto(
    const v1::StreamHeader& proto) {
  RETURN_IF_ERROR(ValidateStreamName(proto.stream()));
  StreamDescription description;
  description.name = proto.stream();
  absl::StatusOr<motion::Skeleton> skeleton =
      SkeletonFromProto(proto.skeleton());
  if (!skeleton.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("stream \"", proto.stream(),
                     "\": bad skeleton: ", skeleton.status().message()));
  }
  description.skeleton = *std::move(skeleton);
  const double rate = proto.sample_rate_hz();
  if (!(rate > 0 && rate <= kMaxSampleRateHz)) {
    return absl::InvalidArgumentError(
        absl::StrCat("stream \"", proto.stream(), "\": sample rate ", rate,
                     " Hz is not in (0, ", kMaxSampleRateHz, "]"));
  }
  description.sample_rate_hz = rate;
  for (int i = 0; i < proto.tier_bitrates_bps_size(); ++i) {
    const double bps = proto.tier_bitrates_bps(i);
    if (!(bps > 0 && std::isfinite(bps))) {
      return absl::InvalidArgumentError(
          absl::StrCat("stream \"", proto.stream(), "\": tier ", i, " rate ",
                       bps, " bit/s is not finite and positive"));
    }
    description.tier_bitrates_bps.push_back(bps);
  }
  const int channels = description.skeleton.num_channels();
  if (proto.reference_pose_size() != 0 &&
      proto.reference_pose_size() != channels) {
    return absl::InvalidArgumentError(
        absl::StrCat("stream \"", proto.stream(), "\": reference pose has ",
                     proto.reference_pose_size(), " values, the skeleton has ",
                     channels, " channels"));
  }
  for (int c = 0; c < proto.reference_pose_size(); ++c) {
    const float v = proto.reference_pose(c);
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(
          absl::StrCat("stream \"", proto.stream(), "\": reference pose of ",
                       description.skeleton.ChannelLabel(c), " is not finite"));
    }
    description.reference_pose.push_back(v);
  }
  return description;
}

v1::StreamHeader StreamHeaderToProto(const StreamDescription& description) {
  v1::StreamHeader proto;
  proto.set_stream(description.name);
  *proto.mutable_skeleton() = SkeletonToProto(description.skeleton);
  proto.set_sample_rate_hz(description.sample_rate_hz);
  for (double bps : description.tier_bitrates_bps) {
    proto.add_tier_bitrates_bps(bps);
  }
  for (double v : description.reference_pose) {
    proto.add_reference_pose(static_cast<float>(v));
  }
  return proto;
}

void FrameToProto(absl::Span<const double> values, uint64_t sequence,
                  int64_t capture_time_us, v1::Frame* out) {
  out->set_sequence(sequence);
  out->set_capture_time_us(capture_time_us);
  out->mutable_values()->Reserve(static_cast<int>(values.size()));
  for (double v : values) out->add_values(static_cast<float>(v));
}

absl::Status FrameValuesFromProto(const v1::Frame& frame, int num_channels,
                                  std::vector<double>* values) {
  if (frame.values_size() != num_channels) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame ", frame.sequence(), ": ", frame.values_size(),
                     " values, the skeleton has ", num_channels, " channels"));
  }
  values->resize(num_channels);
  for (int c = 0; c < num_channels; ++c) {
    const float v = frame.values(c);
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(
          absl::StrCat("frame ", frame.sequence(), ", channel ", c, ": value ",
                       v, " is not finite"));
    }
    (*values)[c] = v;
  }
  return absl::OkStatus();
}

absl::StatusOr<codec::GroupMask> GroupMaskFromNames(
    const google::protobuf::RepeatedPtrField<std::string>& names) {
  if (names.empty()) return codec::kAllGroups;
  codec::GroupMask mask = 0;
  for (const std::string& name : names) {
    std::optional<motion::JointGroup> group = motion::ParseJointGroup(name);
    if (!group.has_value()) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown joint group \"", name, "\""));
    }
    mask |= codec::GroupBit(*group);
  }
  return mask;
}

std::vector<std::string> GroupNames(codec::GroupMask mask) {
  std::vector<std::string> names;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    if (codec::HasGroup(mask, g)) {
      names.emplace_back(motion::JointGroupName(g));
    }
  }
  return names;
}

void QualityToProto(absl::string_view group,
                    const metrics::WindowedQuality& quality,
                    v1::GroupQuality* out) {
  out->set_group(std::string(group));
  out->set_psnr_db(OrNaN(quality.window.psnr_db));
  out->set_vpsnr_db(OrNaN(quality.window.vpsnr_db));
  out->set_vmse(quality.window.vmse);
  out->set_mse(quality.window.mse);
  out->set_total_psnr_db(OrNaN(quality.total.psnr_db));
  out->set_total_vpsnr_db(OrNaN(quality.total.vpsnr_db));
  out->set_total_vmse(quality.total.vmse);
  out->set_total_mse(quality.total.mse);
}

}  // namespace mocast::proto
