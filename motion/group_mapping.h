// Mapping of joints onto the eight JointGroups of Table 5-1.
//
// Inference works from joint names alone, with rules by side (Left/L/l/left,
// Right/R/r/right, as prefix, "_L"/"_R" suffix or "L_" token) and by part
// (fingers, arm, leg, neck and head, torso). It places every joint of the CMU
// MotionBuilder, 3dsMax and Daz layouts, Character Creator (CC_Base_*),
// Bandai Namco (joint_*), Mixamo (mixamorig:*) and the thesis skeleton. The
// root is always root_torso; a joint no rule matches takes its parent's group.
//
// An explicit map (text: one "JOINT_NAME GROUP_NAME" per line, '#' starts a
// comment) overrides inference for the joints it names.
#ifndef MOCAST_MOTION_GROUP_MAPPING_H_
#define MOCAST_MOTION_GROUP_MAPPING_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "motion/joint_group.h"
#include "motion/skeleton.h"

namespace mocast::motion {

// The group of each joint, in joint order. A joint whose `group` is set keeps
// it. `joints` must be parent-before-child (as Skeleton::Create checks).
std::vector<JointGroup> InferJointGroups(const std::vector<Joint>& joints);

using GroupMap = std::vector<std::pair<std::string, JointGroup>>;

// Parses map text. InvalidArgument with `source` and the line number for a
// line that is not two fields or names an unknown group.
absl::StatusOr<GroupMap> ParseGroupMap(absl::string_view text,
                                       absl::string_view source);
absl::StatusOr<GroupMap> ReadGroupMapFile(const std::string& path);

// Returns `skeleton` with the map's groups applied as overrides (and joints
// it does not name re-inferred, so children follow a moved parent).
// InvalidArgument if the map names a joint the skeleton does not have.
absl::StatusOr<Skeleton> ApplyGroupMap(const Skeleton& skeleton,
                                       const GroupMap& map);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_GROUP_MAPPING_H_
