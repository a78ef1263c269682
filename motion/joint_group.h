// JointGroup: the eight joint groups of Table 5-1 of the seed. Every channel
// (DOF) of a skeleton belongs to exactly one group; the codec codes groups
// independently and the metrics pool errors per group.
#ifndef MOCAST_MOTION_JOINT_GROUP_H_
#define MOCAST_MOTION_JOINT_GROUP_H_

#include <array>
#include <optional>

#include "absl/strings/string_view.h"

namespace mocast::motion {

// The value is the group's reference number in Table 5-1; never reorder.
enum class JointGroup : int {
  kRootTorso = 0,
  kNeckHead = 1,
  kLeftArm = 2,
  kLeftHand = 3,
  kRightArm = 4,
  kRightHand = 5,
  kLeftLeg = 6,
  kRightLeg = 7,
};

inline constexpr int kNumJointGroups = 8;

inline constexpr std::array<JointGroup, kNumJointGroups> kAllJointGroups = {
    JointGroup::kRootTorso, JointGroup::kNeckHead, JointGroup::kLeftArm,
    JointGroup::kLeftHand,  JointGroup::kRightArm, JointGroup::kRightHand,
    JointGroup::kLeftLeg,   JointGroup::kRightLeg};

// The group's canonical name: "root_torso", "neck_head", "left_arm",
// "left_hand", "right_arm", "right_hand", "left_leg", "right_leg".
absl::string_view JointGroupName(JointGroup group);

// Parses a canonical name; nullopt for anything else.
std::optional<JointGroup> ParseJointGroup(absl::string_view name);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_JOINT_GROUP_H_
