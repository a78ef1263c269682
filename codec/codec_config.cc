#include "codec/codec_config.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace mocast::codec {

absl::string_view CodecModeName(CodecMode mode) {
  switch (mode) {
    case CodecMode::kLowDelay:
      return "low-delay";
    case CodecMode::kBlock:
      return "block";
    case CodecMode::kLossless:
      return "lossless";
  }
  return "unknown";
}

std::optional<CodecMode> ParseCodecMode(absl::string_view name) {
  for (CodecMode m :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    if (CodecModeName(m) == name) return m;
  }
  return std::nullopt;
}

std::optional<GroupMask> ParseGroupList(absl::string_view list,
                                        std::string* error) {
  if (list.empty() || list == "all") return kAllGroups;
  GroupMask mask = 0;
  for (absl::string_view name : absl::StrSplit(list, ',', absl::SkipEmpty())) {
    std::optional<motion::JointGroup> g = motion::ParseJointGroup(name);
    if (!g) {
      *error = absl::StrCat(
          "unknown group '", name,
          "' (groups: root_torso neck_head left_arm left_hand right_arm "
          "right_hand left_leg right_leg, or all)");
      return std::nullopt;
    }
    mask |= GroupBit(*g);
  }
  return mask;
}

}  // namespace mocast::codec
