// `mocast compare ORIGINAL.bvh APPROX.bvh [--json] [--group-map FILE]`.
#include <cstdio>
#include <string>

#include "client/commands.h"
#include "client/compare.h"
#include "metrics/clip_quality.h"
#include "motion/bvh.h"
#include "motion/group_mapping.h"
#include "motion/status_macros.h"

namespace mocast::client {

namespace {

struct CompareArgs {
  std::string original;
  std::string approx;
  std::string group_map;
  bool json = false;
};

absl::StatusOr<motion::Clip> ReadClip(const std::string& path,
                                      const motion::GroupMap* map) {
  ASSIGN_OR_RETURN(motion::Clip clip, motion::ReadBvhFile(path));
  if (map != nullptr) {
    ASSIGN_OR_RETURN(clip.skeleton, motion::ApplyGroupMap(clip.skeleton, *map));
  }
  return clip;
}

absl::Status RunCompare(const CompareArgs& args) {
  std::optional<motion::GroupMap> map;
  if (!args.group_map.empty()) {
    ASSIGN_OR_RETURN(map, motion::ReadGroupMapFile(args.group_map));
  }
  const motion::GroupMap* map_ptr = map.has_value() ? &*map : nullptr;
  ASSIGN_OR_RETURN(motion::Clip original, ReadClip(args.original, map_ptr));
  ASSIGN_OR_RETURN(motion::Clip approx, ReadClip(args.approx, map_ptr));
  ASSIGN_OR_RETURN(metrics::ClipQuality quality,
                   metrics::MeasureClipQuality(original, approx));
  if (args.json) {
    std::printf("%s\n",
                ClipQualityJson(quality, original.skeleton).dump(2).c_str());
  } else {
    std::printf("original:      %s\napproximation: %s\n", args.original.c_str(),
                args.approx.c_str());
    std::fputs(FormatClipQualityTable(quality, original.skeleton).c_str(),
               stdout);
  }
  return absl::OkStatus();
}

}  // namespace

void AddCompareCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "compare",
      "Error measures of chapter 6 (MSE, PSNR, VMSE, VPSNR per DOF, per joint "
      "group and for the stream; vector, joint position and natural-movement "
      "errors) of APPROX against ORIGINAL. Both must have the same skeleton "
      "and frame count. See metrics/README.md for the definitions.");
  static CompareArgs args;
  cmd->add_option("ORIGINAL", args.original, "Original BVH file")->required();
  cmd->add_option("APPROX", args.approx, "Approximation BVH file")->required();
  cmd->add_flag("--json", args.json,
                "Print JSON (undefined measures are null, infinite ones "
                "\"inf\")");
  cmd->add_option("--group-map", args.group_map,
                  "Text file of 'JOINT_NAME GROUP' lines overriding the group "
                  "inferred from joint names (applied to both clips)");
  cmd->callback([] {
    if (absl::Status status = RunCompare(args); !status.ok()) {
      std::fprintf(stderr, "mocast compare: %s vs %s: %s\n",
                   args.original.c_str(), args.approx.c_str(),
                   std::string(status.message()).c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
