#include "codec/codec_config.h"

#include <cmath>

#include "absl/strings/numbers.h"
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

namespace {
// "unknown group 'x' (groups: ..." without the closing parenthesis.
constexpr absl::string_view kGroupChoices =
    "groups: root_torso neck_head left_arm left_hand right_arm right_hand "
    "left_leg right_leg";

std::string UnknownGroup(absl::string_view name) {
  return absl::StrCat("unknown group '", name, "' (", kGroupChoices);
}
}  // namespace

std::optional<GroupMask> ParseGroupList(absl::string_view list,
                                        std::string* error) {
  if (list == "all") return kAllGroups;
  GroupMask mask = 0;
  for (absl::string_view name : absl::StrSplit(list, ',', absl::SkipEmpty())) {
    std::optional<motion::JointGroup> g = motion::ParseJointGroup(name);
    if (!g) {
      *error = absl::StrCat(UnknownGroup(name), ", or all)");
      return std::nullopt;
    }
    mask |= GroupBit(*g);
  }
  if (mask == 0) {
    // An empty --groups is a slip (a shell variable left unset), not "all".
    *error = absl::StrCat("the group list '", list, "' names no group (",
                          kGroupChoices, ", or all)");
    return std::nullopt;
  }
  return mask;
}

bool ParseGroupRates(absl::string_view list,
                     std::array<double, motion::kNumJointGroups>* rates,
                     std::string* error) {
  std::array<double, motion::kNumJointGroups> parsed{};
  bool any = false;
  for (absl::string_view item : absl::StrSplit(list, ',', absl::SkipEmpty())) {
    const std::vector<absl::string_view> parts = absl::StrSplit(item, '=');
    if (parts.size() != 2) {
      *error = absl::StrCat("'", item, "' is not GROUP=BPS");
      return false;
    }
    std::optional<motion::JointGroup> g = motion::ParseJointGroup(parts[0]);
    if (!g) {
      *error = absl::StrCat(UnknownGroup(parts[0]), ")");
      return false;
    }
    double bps = 0;
    if (!absl::SimpleAtod(parts[1], &bps) || !std::isfinite(bps) ||
        !(bps > 0)) {
      *error = absl::StrCat("rate '", parts[1], "' of ", parts[0],
                            " is not a positive number of bit/s");
      return false;
    }
    double& slot = parsed[static_cast<int>(*g)];
    if (slot > 0) {
      *error = absl::StrCat("group ", parts[0], " given twice");
      return false;
    }
    slot = bps;
    any = true;
  }
  if (!any) {
    *error = "no GROUP=BPS given";
    return false;
  }
  *rates = parsed;
  return true;
}

}  // namespace mocast::codec
