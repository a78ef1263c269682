#include "motion/group_mapping.h"

#include <cctype>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "absl/strings/strip.h"

namespace mocast::motion {

namespace {

enum class Side { kNone, kLeft, kRight };
enum class Part { kNone, kTorso, kHead, kArm, kFingers, kLeg, kHip };

// Words that may directly follow a one-letter side prefix in lower case, as in
// the 3dsMax layout's "lhand" or Daz's "lThigh" spelled in lower case.
constexpr std::initializer_list<absl::string_view> kSidedWords = {
    "hand",  "foot",  "toe",      "finger",  "thumb",    "index",    "mid",
    "ring",  "pinky", "shoulder", "shldr",   "collar",   "arm",      "forearm",
    "elbow", "wrist", "hip",      "thigh",   "shin",     "knee",     "leg",
    "upleg", "ankle", "calf",     "buttock", "clavicle", "upperarm", "eye"};

bool StartsWithAny(absl::string_view s,
                   std::initializer_list<absl::string_view> words) {
  for (absl::string_view w : words) {
    if (absl::StartsWith(s, w)) return true;
  }
  return false;
}

bool ContainsAny(absl::string_view s,
                 std::initializer_list<absl::string_view> words) {
  for (absl::string_view w : words) {
    if (absl::StrContains(s, w)) return true;
  }
  return false;
}

// Strips the namespace and rig prefixes of common layouts: "mixamorig:",
// "CC_Base_", "joint_".
absl::string_view StripPrefixes(absl::string_view name) {
  if (size_t colon = name.rfind(':'); colon != absl::string_view::npos) {
    name.remove_prefix(colon + 1);
  }
  for (absl::string_view prefix : {"CC_Base_", "cc_base_", "joint_"}) {
    absl::ConsumePrefix(&name, prefix);
  }
  return name;
}

// Finds the side and returns the name without it in `rest` (original case).
Side FindSide(absl::string_view name, absl::string_view* rest) {
  const std::string lower = absl::AsciiStrToLower(name);
  *rest = name;
  for (auto [word, side] :
       {std::pair{absl::string_view("left"), Side::kLeft},
        std::pair{absl::string_view("right"), Side::kRight}}) {
    if (absl::StartsWith(lower, word)) {
      rest->remove_prefix(word.size());
      return side;
    }
  }
  // Suffix "_L", ".L", "_l" ...
  if (name.size() > 2 &&
      (name[name.size() - 2] == '_' || name[name.size() - 2] == '.')) {
    const char c = lower.back();
    if (c == 'l' || c == 'r') {
      rest->remove_suffix(2);
      return c == 'l' ? Side::kLeft : Side::kRight;
    }
  }
  // One-letter prefix: "L_Thigh", "LThumb", "lShldr", "lhand".
  if (name.size() > 1 && (lower[0] == 'l' || lower[0] == 'r')) {
    const char next = name[1];
    const bool sided =
        next == '_' || next == ' ' ||
        std::isupper(static_cast<unsigned char>(next)) ||
        StartsWithAny(absl::string_view(lower).substr(1), kSidedWords);
    if (sided) {
      rest->remove_prefix(next == '_' || next == ' ' ? 2 : 1);
      return lower[0] == 'l' ? Side::kLeft : Side::kRight;
    }
  }
  return Side::kNone;
}

// The body part a (side-stripped, lower-case) name names. Order matters:
// toes before fingers ("MidToe1"), fingers before hands and arms
// ("LeftHandIndex1"), the head before the torso.
Part FindPart(absl::string_view lower) {
  if (ContainsAny(lower, {"toe", "foot", "ankle", "knee", "calf", "shin",
                          "thigh", "upleg", "leg", "buttock"})) {
    return Part::kLeg;
  }
  if (ContainsAny(lower, {"thumb", "index", "mid", "ring", "pinky", "little",
                          "finger"})) {
    return Part::kFingers;
  }
  if (ContainsAny(lower, {"head", "neck", "eye", "jaw", "tongue", "teeth",
                          "facial", "nose", "brow", "skull"})) {
    return Part::kHead;
  }
  if (ContainsAny(lower, {"shoulder", "shldr", "collar", "clavicle", "arm",
                          "elbow", "wrist", "hand"})) {
    return Part::kArm;
  }
  if (ContainsAny(lower, {"hip"})) return Part::kHip;
  if (ContainsAny(lower, {"spine", "back", "chest", "abdomen", "waist",
                          "pelvis", "torso", "rib", "breast", "belly", "root",
                          "body", "trunk"})) {
    return Part::kTorso;
  }
  return Part::kNone;
}

JointGroup Sided(Side side, JointGroup left, JointGroup right) {
  return side == Side::kLeft ? left : right;
}

}  // namespace

std::vector<JointGroup> InferJointGroups(const std::vector<Joint>& joints) {
  std::vector<JointGroup> groups(joints.size(), JointGroup::kRootTorso);
  for (size_t i = 0; i < joints.size(); ++i) {
    const Joint& joint = joints[i];
    if (joint.group) {
      groups[i] = *joint.group;
      continue;
    }
    if (i == 0 || joint.parent < 0) {
      groups[i] = JointGroup::kRootTorso;
      continue;
    }
    const JointGroup parent_group = groups[joint.parent];
    absl::string_view rest;
    const Side side = FindSide(StripPrefixes(joint.name), &rest);
    const std::string lower = absl::AsciiStrToLower(rest);
    Part part = FindPart(lower);
    // A "hand" joint below a wrist or hand joint is the finger base (3dsMax's
    // "lhand" under "LeftWrist"); otherwise it is the wrist itself, which
    // Table 5-1 counts in the arm.
    if (part == Part::kArm && absl::StrContains(lower, "hand")) {
      const std::string parent_lower =
          absl::AsciiStrToLower(joints[joint.parent].name);
      if (ContainsAny(parent_lower, {"wrist", "hand"})) part = Part::kFingers;
    }
    JointGroup group = parent_group;
    switch (part) {
      case Part::kTorso:
        group = JointGroup::kRootTorso;
        break;
      case Part::kHead:
        group = JointGroup::kNeckHead;
        break;
      case Part::kHip:  // a sided hip is the leg's first joint, "Hips" torso
        group = side == Side::kNone
                    ? JointGroup::kRootTorso
                    : Sided(side, JointGroup::kLeftLeg, JointGroup::kRightLeg);
        break;
      case Part::kArm:
        if (side != Side::kNone) {
          group = Sided(side, JointGroup::kLeftArm, JointGroup::kRightArm);
        }
        break;
      case Part::kFingers:
        if (side != Side::kNone) {
          group = Sided(side, JointGroup::kLeftHand, JointGroup::kRightHand);
        } else if (parent_group == JointGroup::kLeftArm) {
          group = JointGroup::kLeftHand;
        } else if (parent_group == JointGroup::kRightArm) {
          group = JointGroup::kRightHand;
        }
        break;
      case Part::kLeg:
        if (side != Side::kNone) {
          group = Sided(side, JointGroup::kLeftLeg, JointGroup::kRightLeg);
        }
        break;
      case Part::kNone:
        break;
    }
    groups[i] = group;
  }
  return groups;
}

absl::StatusOr<GroupMap> ParseGroupMap(absl::string_view text,
                                       absl::string_view source) {
  GroupMap map;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (size_t hash = line.find('#'); hash != absl::string_view::npos) {
      line = line.substr(0, hash);
    }
    std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    if (fields.empty()) continue;
    if (fields.size() != 2) {
      return absl::InvalidArgumentError(absl::StrCat(
          source, ":", line_number, ": expected 'JOINT_NAME GROUP_NAME', got ",
          fields.size(), " fields"));
    }
    std::optional<JointGroup> group = ParseJointGroup(fields[1]);
    if (!group) {
      return absl::InvalidArgumentError(absl::StrCat(
          source, ":", line_number, ": unknown group '", fields[1],
          "' (groups: root_torso neck_head left_arm left_hand right_arm "
          "right_hand left_leg right_leg)"));
    }
    map.emplace_back(std::string(fields[0]), *group);
  }
  return map;
}

absl::StatusOr<GroupMap> ReadGroupMapFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseGroupMap(buffer.str(), path);
}

absl::StatusOr<Skeleton> ApplyGroupMap(const Skeleton& skeleton,
                                       const GroupMap& map) {
  std::vector<Joint> joints = skeleton.joints();
  for (const auto& [name, group] : map) {
    std::optional<int> index = skeleton.FindJoint(name);
    if (!index) {
      return absl::InvalidArgumentError(
          absl::StrCat("group map names joint '", name,
                       "', which the skeleton does not have"));
    }
    joints[*index].group = group;
  }
  return Skeleton::Create(std::move(joints));
}

}  // namespace mocast::motion
