#include "motion/joint_group.h"

#include "absl/strings/string_view.h"

namespace mocast::motion {

namespace {
constexpr std::array<absl::string_view, kNumJointGroups> kNames = {
    "root_torso", "neck_head",  "left_arm", "left_hand",
    "right_arm",  "right_hand", "left_leg", "right_leg"};
}  // namespace

absl::string_view JointGroupName(JointGroup group) {
  return kNames[static_cast<int>(group)];
}

std::optional<JointGroup> ParseJointGroup(absl::string_view name) {
  for (int i = 0; i < kNumJointGroups; ++i) {
    if (kNames[i] == name) return static_cast<JointGroup>(i);
  }
  return std::nullopt;
}

}  // namespace mocast::motion
