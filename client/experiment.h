// `mocast experiment vmse-vs-psnr`: figure 6-2 of the seed on real data. The
// stream-level PSNR and VPSNR (metrics/clip_quality.h) of a clip against two
// kinds of simulated error:
//   - amplitude errors: every channel uniformly quantized, rotations to a
//     step of s degrees (q(x) = s * round(x / s)), translations to a step of
//     s / 360 of the channel's range (a channel of range 0 is left as is);
//   - phase errors: the clip delayed by d frames, the first frame held
//     (x'(n) = x(max(n - d, 0))).
// Besides the stream it reports the "body": the same pooling over every
// group but the two hand groups (CMU's finger and thumb channels are not
// captured and carry Euler flips that dominate a stream-level number).
//
// Pure, thread-safe functions, except PlotVmseVsPsnr, which writes files and
// runs gnuplot.
#ifndef MOCAST_CLIENT_EXPERIMENT_H_
#define MOCAST_CLIENT_EXPERIMENT_H_

#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "metrics/vmse_bands.h"
#include "motion/clip.h"

namespace mocast::client {

// The clip with every channel quantized as above. `step_deg` > 0.
motion::Clip QuantizeClip(const motion::Clip& clip, double step_deg);

// The clip delayed by `frames` >= 0 frames, the first frame held.
motion::Clip DelayClip(const motion::Clip& clip, int frames);

struct VmseVsPsnrOptions {
  std::vector<double> quantizer_steps_deg = {0.1, 0.2, 0.5, 1, 2, 5, 10, 20};
  std::vector<int> delays_frames = {1, 2, 4, 8, 16};
  metrics::VmseBands bands;
};

enum class SimulatedError { kQuantization, kDelay };

struct VmseVsPsnrPoint {
  SimulatedError kind = SimulatedError::kQuantization;
  double parameter = 0;           // the step in degrees, or the delay in frames
  std::optional<double> psnr_db;  // stream level
  std::optional<double> vpsnr_db;  // stream level
  std::optional<double> translation_psnr_db;
  std::optional<double> translation_vpsnr_db;
  std::optional<double> body_psnr_db;   // rotations, hands left out
  std::optional<double> body_vpsnr_db;  // rotations, hands left out
};

// One point per step, then one per delay. InvalidArgument for an invalid
// clip (motion::ValidateClip), a step that is not positive or a delay that
// is negative, or bad bands.
absl::StatusOr<std::vector<VmseVsPsnrPoint>> RunVmseVsPsnr(
    const motion::Clip& clip, const VmseVsPsnrOptions& options = {});

// The table the command prints.
std::string FormatVmseVsPsnrTable(const std::vector<VmseVsPsnrPoint>& points);

// The gnuplot data file: block 0 (quantization: step psnr vpsnr body_psnr
// body_vpsnr), two blank lines, block 1 (delay: frames and the same four);
// undefined or infinite values are written as NaN, which gnuplot skips.
std::string VmseVsPsnrData(const std::vector<VmseVsPsnrPoint>& points);

// A gnuplot script plotting `data_path` into `png_path` (two panels).
std::string VmseVsPsnrGnuplotScript(const std::string& data_path,
                                    const std::string& png_path,
                                    const std::string& title);

// Writes vmse_vs_psnr.dat and vmse_vs_psnr.gp into `out_dir` (created if
// missing) and runs gnuplot on them (client/plot.h; its messages go to
// vmse_vs_psnr.log) to make vmse_vs_psnr.png. Returns the
// PNG path; FailedPrecondition when gnuplot is not installed (the data and
// script are still written); Internal when gnuplot fails or a file or the
// directory cannot be written.
absl::StatusOr<std::string> PlotVmseVsPsnr(
    const std::vector<VmseVsPsnrPoint>& points, const std::string& out_dir,
    const std::string& title);

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_EXPERIMENT_H_
