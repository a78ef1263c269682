// `mocast analyze FILE.bvh [--json] [--plots DIR] [--resample HZ] ...`: the
// chapter-5 statistics of a clip (client/analyze.h).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/analyze.h"
#include "client/commands.h"
#include "motion/bvh.h"
#include "motion/group_mapping.h"
#include "motion/resample.h"
#include "motion/status_macros.h"

namespace mocast::client {
namespace {

struct AnalyzeArgs {
  std::string file;
  bool json = false;
  std::string plots;
  std::optional<double> resample;
  std::string group_map;
  int skip_frames = 0;
  AnalyzeOptions options;
};

// A progress bar on stderr, drawn only when stderr is a terminal.
class ProgressBar {
 public:
  explicit ProgressBar(std::string label)
      : label_(std::move(label)), enabled_(isatty(STDERR_FILENO) == 1) {}
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  ~ProgressBar() { Finish(); }

  void Update(double fraction) {
    if (!enabled_) return;
    const int percent = static_cast<int>(std::floor(100 * fraction));
    if (percent == last_percent_) return;
    last_percent_ = percent;
    constexpr int kWidth = 40;
    const int filled = percent * kWidth / 100;
    std::fprintf(stderr, "\r%s [%s%s] %3d%%", label_.c_str(),
                 std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, ' ').c_str(), percent);
    std::fflush(stderr);
    drawn_ = true;
  }

  // Clears the bar's line.
  void Finish() {
    if (!drawn_) return;
    std::fprintf(stderr, "\r%*s\r", static_cast<int>(label_.size()) + 48, "");
    std::fflush(stderr);
    drawn_ = false;
  }

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  int last_percent_ = -1;
};

absl::Status RunAnalyze(const AnalyzeArgs& args) {
  if (args.resample.has_value() &&
      !(std::isfinite(*args.resample) && *args.resample > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--resample must be a positive rate in Hz, got ", *args.resample));
  }
  if (args.skip_frames < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("--skip must not be negative, got ", args.skip_frames));
  }
  RETURN_IF_ERROR(ValidateAnalyzeOptions(args.options));
  ASSIGN_OR_RETURN(motion::Clip clip, motion::ReadBvhFile(args.file));
  if (args.skip_frames > 0) {
    if (args.skip_frames >= clip.num_frames()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--skip ", args.skip_frames, " leaves no frames of ",
                       clip.num_frames()));
    }
    clip.frames = motion::FrameMatrix(
        clip.frames.bottomRows(clip.num_frames() - args.skip_frames));
  }
  if (!args.group_map.empty()) {
    ASSIGN_OR_RETURN(motion::GroupMap map,
                     motion::ReadGroupMapFile(args.group_map));
    ASSIGN_OR_RETURN(clip.skeleton, motion::ApplyGroupMap(clip.skeleton, map));
  }
  if (args.resample.has_value()) {
    ASSIGN_OR_RETURN(clip, motion::Resample(clip, *args.resample));
  }
  ClipAnalysis analysis;
  {
    ProgressBar bar("analyze");
    ASSIGN_OR_RETURN(
        analysis,
        AnalyzeClip(clip, args.options, [&bar](double f) { bar.Update(f); }));
  }
  if (!args.plots.empty()) {
    ASSIGN_OR_RETURN(std::vector<std::string> written,
                     WriteAnalysisPlots(analysis, clip, args.plots));
    std::fprintf(stderr, "mocast analyze: wrote %zu plots to %s\n",
                 written.size(), args.plots.c_str());
  }
  if (args.json) {
    std::printf(
        "%s\n",
        AnalysisJson(analysis, clip.skeleton, args.file).dump(2).c_str());
  } else {
    std::fputs(FormatAnalysisTables(analysis, clip.skeleton, args.file).c_str(),
               stdout);
  }
  return absl::OkStatus();
}

}  // namespace

void AddAnalyzeCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "analyze",
      "Chapter-5 statistics of a clip: per-DOF range, mean and standard "
      "deviation (Table 5-2), resolution bits (Table 5-4), and per joint "
      "group the stationarity deviation, the eq. 5-8 autocorrelation fit, the "
      "Laplace scale of first differences and the -40/-50 dB cut-offs of the "
      "long-term PSD. See metrics/README.md, \"Statistics (chapter 5)\".");
  static AnalyzeArgs args;
  cmd->add_option("FILE", args.file, "BVH file")->required();
  cmd->add_flag("--json", args.json,
                "Print JSON instead of tables (undefined values are null)");
  cmd->add_option("--plots", args.plots,
                  "Write PNG plots (PSD, value and difference PDFs, joint PDF, "
                  "autocorrelation, short-term PSD) into DIR with gnuplot");
  cmd->add_option("--resample", args.resample,
                  "Resample to HZ first (linear interpolation, wrapped for "
                  "rotations)");
  cmd->add_option("--skip", args.skip_frames,
                  "Leave out the first N frames (before --resample), e.g. 1 "
                  "for the T-pose frame that some BVH conversions add")
      ->capture_default_str();
  cmd->add_option("--group-map", args.group_map,
                  "Text file of 'JOINT_NAME GROUP' lines overriding the group "
                  "inferred from joint names");
  cmd->add_option("--angle-sigma", args.options.resolution.angle_sigma_deg,
                  "Noise sigma of body rotation DOFs, degrees")
      ->capture_default_str();
  cmd->add_option("--glove-sigma", args.options.resolution.glove_sigma_deg,
                  "Noise sigma of finger (hand group) DOFs, degrees")
      ->capture_default_str();
  cmd->add_option("--position-sigma", args.options.resolution.position_sigma,
                  "Noise sigma of position DOFs, skeleton units (the default "
                  "is 0.5 mm for a skeleton in metres)")
      ->capture_default_str();
  cmd->add_option("--max-lag", args.options.max_lag_s,
                  "Blackman-Tukey maximum lag, seconds")
      ->capture_default_str();
  cmd->add_option("--segments", args.options.stationarity_segments,
                  "Segments (time origins) of the stationarity check")
      ->capture_default_str();
  cmd->callback([] {
    if (absl::Status status = RunAnalyze(args); !status.ok()) {
      std::fprintf(stderr, "mocast analyze: %s: %s\n", args.file.c_str(),
                   std::string(status.message()).c_str());
      CommandResult() = 1;
    }
  });
}

}  // namespace mocast::client
