// Skeleton: the joint hierarchy of a motion stream. Joints are stored parent
// before child (index 0 is the root); each joint has a name, an offset from
// its parent, its channels in file order and an optional end site. Every
// channel (DOF) belongs to one JointGroup, from an explicit per-joint override
// or inferred from the joint names (motion/group_mapping.h).
//
// A Skeleton is immutable after Create() and safe to share across threads.
#ifndef MOCAST_MOTION_SKELETON_H_
#define MOCAST_MOTION_SKELETON_H_

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "Eigen/Core"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "motion/joint_group.h"

namespace mocast::motion {

// A channel (degree of freedom) of a joint. Positions are in skeleton units,
// rotations in degrees. The values are part of the stream formats: never
// reorder.
enum class ChannelType : int {
  kXPosition = 0,
  kYPosition = 1,
  kZPosition = 2,
  kXRotation = 3,
  kYRotation = 4,
  kZRotation = 5,
};

inline bool IsRotation(ChannelType type) {
  return static_cast<int>(type) >= static_cast<int>(ChannelType::kXRotation);
}
// 0, 1, 2 for X, Y, Z.
inline int ChannelAxis(ChannelType type) { return static_cast<int>(type) % 3; }

// The BVH spelling: "Xposition" ... "Zrotation".
absl::string_view ChannelTypeName(ChannelType type);
// Parses the BVH spelling (case-insensitive, as real files vary).
std::optional<ChannelType> ParseChannelType(absl::string_view name);

inline constexpr int kMaxJoints = 1024;
inline constexpr int kMaxChannels = 4096;
inline constexpr int kMaxChannelsPerJoint = 6;

struct Joint {
  std::string name;
  int parent = -1;  // -1 for the root; otherwise a smaller index
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<ChannelType> channels;        // file order
  std::optional<Eigen::Vector3d> end_site;  // offset of an "End Site" child
  std::optional<JointGroup> group;  // explicit override; nullopt: inferred
};

// Where a channel lives: its joint, its type and its group.
struct ChannelInfo {
  int joint = 0;
  ChannelType type = ChannelType::kXPosition;
  JointGroup group = JointGroup::kRootTorso;
};

class Skeleton {
 public:
  // An empty skeleton (no joints); only useful as a placeholder.
  Skeleton() = default;

  // Validates and builds. InvalidArgument naming the joint when: there are no
  // joints or more than kMaxJoints; a name is empty or duplicated; joint 0 is
  // not the only root or a parent index is not that of an earlier joint; a
  // joint has more than kMaxChannelsPerJoint channels or repeats one; the
  // total exceeds kMaxChannels; an offset is not finite.
  static absl::StatusOr<Skeleton> Create(std::vector<Joint> joints);

  const std::vector<Joint>& joints() const { return joints_; }
  const Joint& joint(int index) const { return joints_[index]; }
  int num_joints() const { return static_cast<int>(joints_.size()); }
  int num_channels() const { return static_cast<int>(channels_.size()); }

  const ChannelInfo& channel(int index) const { return channels_[index]; }
  const std::vector<ChannelInfo>& channels() const { return channels_; }
  // Index of the joint's first channel in a frame.
  int first_channel(int joint) const { return first_channel_[joint]; }
  JointGroup joint_group(int joint) const { return joint_groups_[joint]; }
  // Channel indices of a group, ascending.
  const std::vector<int>& group_channels(JointGroup group) const {
    return group_channels_[static_cast<int>(group)];
  }

  // "LeftArm.Zrotation".
  std::string ChannelLabel(int channel) const;
  std::optional<int> FindJoint(absl::string_view name) const;

  // True when both have the same joints (names, parents, channels) and
  // offsets within 1e-9: frames of one are frames of the other.
  bool SameLayout(const Skeleton& other) const;

 private:
  std::vector<Joint> joints_;
  std::vector<ChannelInfo> channels_;
  std::vector<int> first_channel_;
  std::vector<JointGroup> joint_groups_;
  std::array<std::vector<int>, kNumJointGroups> group_channels_;
};

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_SKELETON_H_
