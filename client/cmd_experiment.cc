// `mocast experiment vmse-vs-psnr FILE.bvh [--out-dir DIR]`.
#include <cstdio>
#include <filesystem>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/commands.h"
#include "client/experiment.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/status_macros.h"

namespace mocast::client {

namespace {

struct VmseVsPsnrArgs {
  std::string path;
  std::string out_dir = ".";
  double rate_hz = 0;  // 0: the clip's own rate
};

absl::Status RunVmseVsPsnrCommand(const VmseVsPsnrArgs& args) {
  ASSIGN_OR_RETURN(motion::Clip clip, motion::ReadBvhFile(args.path));
  if (args.rate_hz != 0) {
    ASSIGN_OR_RETURN(clip, motion::Resample(clip, args.rate_hz));
  }
  ASSIGN_OR_RETURN(std::vector<VmseVsPsnrPoint> points, RunVmseVsPsnr(clip));
  std::printf(
      "%s: %d frames at %.6g Hz\nStream-level PSNR and VPSNR in dB "
      "(rotation DOFs that move, range >= 1e-4; b* = the same without the hand "
      "groups; t* = translations) under simulated errors:\n",
      args.path.c_str(), clip.num_frames(), clip.sample_rate_hz);
  std::fputs(FormatVmseVsPsnrTable(points).c_str(), stdout);
  const std::string title = absl::StrCat(
      "PSNR vs VPSNR: ", std::filesystem::path(args.path).filename().string());
  absl::StatusOr<std::string> png = PlotVmseVsPsnr(points, args.out_dir, title);
  if (png.ok()) {
    std::printf("plot: %s\n", png->c_str());
  } else if (absl::IsFailedPrecondition(png.status())) {
    // The table is the result; a missing gnuplot only loses the picture.
    std::printf("no plot: %s\n", std::string(png.status().message()).c_str());
  } else {
    return png.status();
  }
  return absl::OkStatus();
}

}  // namespace

void AddExperimentCommand(CLI::App& app) {
  auto* experiment = app.add_subcommand(
      "experiment", "Experiments that reproduce figures of the seed on data.");
  experiment->require_subcommand(1);
  auto* vmse = experiment->add_subcommand(
      "vmse-vs-psnr",
      "Figure 6-2: stream PSNR and VPSNR of FILE quantized (0.1 to 20 "
      "degrees; translations by the same fraction of 360 times their range) "
      "and delayed (1 to 16 frames). Prints a table and writes "
      "vmse_vs_psnr.{dat,gp,png} (gnuplot) into --out-dir.");
  static VmseVsPsnrArgs args;
  vmse->add_option("FILE", args.path, "BVH file")->required();
  vmse->add_option("--out-dir", args.out_dir,
                   "Directory for the plot, its data and script")
      ->capture_default_str();
  vmse->add_option("--rate", args.rate_hz,
                   "Resample the clip to this rate (Hz) first, e.g. 30 for "
                   "the seed's rate (default: the clip's own)");
  vmse->callback([] {
    if (absl::Status status = RunVmseVsPsnrCommand(args); !status.ok()) {
      std::fprintf(stderr, "mocast experiment vmse-vs-psnr: %s: %s\n",
                   args.path.c_str(), std::string(status.message()).c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
