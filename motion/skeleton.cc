#include "motion/skeleton.h"

#include <cmath>
#include <unordered_set>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "motion/group_mapping.h"

namespace mocast::motion {

namespace {
constexpr std::array<absl::string_view, 6> kChannelNames = {
    "Xposition", "Yposition", "Zposition",
    "Xrotation", "Yrotation", "Zrotation"};
}  // namespace

absl::string_view ChannelTypeName(ChannelType type) {
  return kChannelNames[static_cast<int>(type)];
}

std::optional<ChannelType> ParseChannelType(absl::string_view name) {
  for (int i = 0; i < 6; ++i) {
    if (absl::EqualsIgnoreCase(name, kChannelNames[i])) {
      return static_cast<ChannelType>(i);
    }
  }
  return std::nullopt;
}

absl::StatusOr<Skeleton> Skeleton::Create(std::vector<Joint> joints) {
  if (joints.empty()) {
    return absl::InvalidArgumentError("skeleton has no joints");
  }
  if (joints.size() > static_cast<size_t>(kMaxJoints)) {
    return absl::InvalidArgumentError(
        absl::StrCat("skeleton has ", joints.size(), " joints; at most ",
                     kMaxJoints, " are allowed"));
  }
  std::unordered_set<std::string> names;
  size_t total_channels = 0;
  for (size_t i = 0; i < joints.size(); ++i) {
    const Joint& j = joints[i];
    const std::string where = absl::StrCat("joint ", i, " '", j.name, "'");
    if (j.name.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("joint ", i, " has an empty name"));
    }
    if (!names.insert(j.name).second) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": duplicate joint name"));
    }
    if (i == 0 && j.parent != -1) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": the first joint must be the root (parent -1)"));
    }
    if (i > 0 && (j.parent < 0 || j.parent >= static_cast<int>(i))) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, ": bad parent ", j.parent,
          " (must be the index of an earlier joint; only joint 0 is a root)"));
    }
    if (j.channels.size() > static_cast<size_t>(kMaxChannelsPerJoint)) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": ", j.channels.size(), " channels; at most ",
                       kMaxChannelsPerJoint, " are allowed"));
    }
    for (size_t a = 0; a < j.channels.size(); ++a) {
      for (size_t b = a + 1; b < j.channels.size(); ++b) {
        if (j.channels[a] == j.channels[b]) {
          return absl::InvalidArgumentError(
              absl::StrCat(where, ": channel ", ChannelTypeName(j.channels[a]),
                           " appears twice"));
        }
      }
    }
    if (!j.offset.allFinite() || (j.end_site && !j.end_site->allFinite())) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, ": offset is not finite"));
    }
    total_channels += j.channels.size();
  }
  if (total_channels > static_cast<size_t>(kMaxChannels)) {
    return absl::InvalidArgumentError(
        absl::StrCat("skeleton has ", total_channels, " channels; at most ",
                     kMaxChannels, " are allowed"));
  }

  Skeleton s;
  s.joint_groups_ = InferJointGroups(joints);
  s.joints_ = std::move(joints);
  s.first_channel_.reserve(s.joints_.size());
  for (size_t i = 0; i < s.joints_.size(); ++i) {
    s.first_channel_.push_back(static_cast<int>(s.channels_.size()));
    for (ChannelType type : s.joints_[i].channels) {
      const JointGroup group = s.joint_groups_[i];
      s.group_channels_[static_cast<int>(group)].push_back(
          static_cast<int>(s.channels_.size()));
      s.channels_.push_back({static_cast<int>(i), type, group});
    }
  }
  return s;
}

std::string Skeleton::ChannelLabel(int channel) const {
  const ChannelInfo& c = channels_[channel];
  return absl::StrCat(joints_[c.joint].name, ".", ChannelTypeName(c.type));
}

std::optional<int> Skeleton::FindJoint(absl::string_view name) const {
  for (int i = 0; i < num_joints(); ++i) {
    if (joints_[i].name == name) return i;
  }
  return std::nullopt;
}

bool Skeleton::SameLayout(const Skeleton& other) const {
  if (num_joints() != other.num_joints()) return false;
  for (int i = 0; i < num_joints(); ++i) {
    const Joint& a = joints_[i];
    const Joint& b = other.joints_[i];
    if (a.name != b.name || a.parent != b.parent || a.channels != b.channels ||
        (a.offset - b.offset).cwiseAbs().maxCoeff() > 1e-9) {
      return false;
    }
  }
  return true;
}

}  // namespace mocast::motion
