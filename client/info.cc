#include "client/info.h"

#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "client/commands.h"
#include "motion/bvh.h"
#include "motion/group_mapping.h"
#include "motion/still.h"

namespace mocast::client {

int CountStaticChannels(const motion::Clip& clip) {
  int count = 0;
  for (int c = 0; c < clip.num_channels(); ++c) {
    if (clip.num_frames() == 0 ||
        motion::IsStill(clip.frames.col(c).maxCoeff() -
                        clip.frames.col(c).minCoeff())) {
      ++count;
    }
  }
  return count;
}

std::string FormatClipInfo(const motion::Clip& clip,
                           const std::string& source) {
  const motion::Skeleton& s = clip.skeleton;
  int end_sites = 0, rotations = 0;
  for (const motion::Joint& j : s.joints()) end_sites += j.end_site ? 1 : 0;
  for (const motion::ChannelInfo& c : s.channels()) {
    rotations += motion::IsRotation(c.type) ? 1 : 0;
  }
  std::string out;
  absl::StrAppendFormat(&out, "file:        %s\n", source);
  absl::StrAppendFormat(&out, "joints:      %d (root %s, %d end sites)\n",
                        s.num_joints(), s.joint(0).name, end_sites);
  absl::StrAppendFormat(&out, "channels:    %d (%d rotation, %d translation)\n",
                        s.num_channels(), rotations,
                        s.num_channels() - rotations);
  absl::StrAppendFormat(&out, "sample rate: %.6g Hz\n", clip.sample_rate_hz);
  absl::StrAppendFormat(&out, "frames:      %d\n", clip.num_frames());
  absl::StrAppendFormat(&out, "duration:    %.3f s\n", clip.duration_s());
  absl::StrAppendFormat(&out,
                        "static:      %d channels never move (range < %g)\n",
                        CountStaticChannels(clip), motion::kStillRange);
  absl::StrAppend(&out, "groups:\n");
  for (motion::JointGroup g : motion::kAllJointGroups) {
    std::vector<std::string> names;
    for (int j = 0; j < s.num_joints(); ++j) {
      if (s.joint_group(j) == g) names.push_back(s.joint(j).name);
    }
    absl::StrAppendFormat(&out, "  %-10s %3d channels, %2d joints: %s\n",
                          motion::JointGroupName(g), s.group_channels(g).size(),
                          names.size(), absl::StrJoin(names, " "));
  }
  return out;
}

void AddInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "info",
      "Summarise a BVH clip: joints, channels, joint groups (Table 5-1) with "
      "their channel counts, sample rate, frames, duration and the channels "
      "that never move.");
  static std::string path, group_map;
  cmd->add_option("FILE", path, "BVH file")->required();
  cmd->add_option("--group-map", group_map,
                  "Text file of 'JOINT_NAME GROUP' lines overriding the "
                  "group inferred from joint names");
  cmd->callback([] {
    absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(path);
    if (clip.ok() && !group_map.empty()) {
      absl::StatusOr<motion::GroupMap> map =
          motion::ReadGroupMapFile(group_map);
      absl::StatusOr<motion::Skeleton> mapped =
          map.ok() ? motion::ApplyGroupMap(clip->skeleton, *map)
                   : absl::StatusOr<motion::Skeleton>(map.status());
      if (mapped.ok()) {
        clip->skeleton = *std::move(mapped);
      } else {
        clip = mapped.status();
      }
    }
    if (!clip.ok()) {
      std::fprintf(stderr, "mocast info: %s\n",
                   std::string(clip.status().message()).c_str());
      CommandResult() = 1;
      return;
    }
    std::fputs(FormatClipInfo(*clip, path).c_str(), stdout);
  });
}

}  // namespace mocast::client
