#include "client/experiment.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/plot.h"
#include "metrics/clip_quality.h"
#include "metrics/error_measures.h"
#include "motion/status_macros.h"

namespace mocast::client {

namespace {

std::string DataValue(std::optional<double> value) {
  if (!value.has_value() || !std::isfinite(*value)) return "NaN";
  return absl::StrFormat("%.6f", *value);
}

std::string TableDb(std::optional<double> value) {
  if (!value.has_value() || std::isnan(*value)) return "n/a";
  if (std::isinf(*value)) return *value > 0 ? "inf" : "-inf";
  return absl::StrFormat("%.2f", *value);
}

}  // namespace

motion::Clip QuantizeClip(const motion::Clip& clip, double step_deg) {
  motion::Clip out = clip;
  for (int c = 0; c < clip.num_channels(); ++c) {
    double step = step_deg;
    if (!motion::IsRotation(clip.skeleton.channel(c).type)) {
      const double range =
          clip.num_frames() > 0
              ? clip.frames.col(c).maxCoeff() - clip.frames.col(c).minCoeff()
              : 0.0;
      step = step_deg / 360.0 * range;
    }
    if (!(step > 0)) continue;
    for (int n = 0; n < clip.num_frames(); ++n) {
      out.frames(n, c) = step * std::round(clip.frames(n, c) / step);
    }
  }
  return out;
}

motion::Clip DelayClip(const motion::Clip& clip, int frames) {
  motion::Clip out = clip;
  for (int n = 0; n < clip.num_frames(); ++n) {
    out.frames.row(n) = clip.frames.row(std::max(n - frames, 0));
  }
  return out;
}

absl::StatusOr<std::vector<VmseVsPsnrPoint>> RunVmseVsPsnr(
    const motion::Clip& clip, const VmseVsPsnrOptions& options) {
  RETURN_IF_ERROR(motion::ValidateClip(clip));
  for (double step : options.quantizer_steps_deg) {
    if (!std::isfinite(step) || step <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("quantizer step ", step, " is not positive"));
    }
  }
  for (int delay : options.delays_frames) {
    if (delay < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("delay ", delay, " is negative"));
    }
  }
  metrics::ClipQualityOptions quality_options;
  quality_options.bands = options.bands;
  std::vector<VmseVsPsnrPoint> points;
  auto measure = [&](SimulatedError kind, double parameter,
                     const motion::Clip& approx) -> absl::Status {
    ASSIGN_OR_RETURN(
        metrics::ClipQuality quality,
        metrics::MeasureClipQuality(clip, approx, quality_options));
    VmseVsPsnrPoint point;
    point.kind = kind;
    point.parameter = parameter;
    point.psnr_db = quality.stream.rotation.psnr_db;
    point.vpsnr_db = quality.stream.rotation.vpsnr_db;
    point.translation_psnr_db = quality.stream.translation.psnr_db;
    point.translation_vpsnr_db = quality.stream.translation.vpsnr_db;
    double body_mse = 0, body_vmse = 0, body_sum_sq_range = 0;
    for (motion::JointGroup g : motion::kAllJointGroups) {
      if (g == motion::JointGroup::kLeftHand ||
          g == motion::JointGroup::kRightHand) {
        continue;
      }
      // A group of still DOFs reports their MSE but pools no range.
      if (quality.group(g).rotation.dofs == 0) continue;
      body_mse += quality.group(g).rotation.mse;
      body_vmse += quality.group(g).rotation.vmse;
      body_sum_sq_range += quality.group(g).rotation.sum_sq_range;
    }
    if (body_sum_sq_range > 0) {
      point.body_psnr_db = metrics::SnrDb(body_mse / body_sum_sq_range);
      point.body_vpsnr_db = metrics::SnrDb(body_vmse / body_sum_sq_range);
    }
    points.push_back(point);
    return absl::OkStatus();
  };
  for (double step : options.quantizer_steps_deg) {
    RETURN_IF_ERROR(
        measure(SimulatedError::kQuantization, step, QuantizeClip(clip, step)));
  }
  for (int delay : options.delays_frames) {
    RETURN_IF_ERROR(
        measure(SimulatedError::kDelay, delay, DelayClip(clip, delay)));
  }
  return points;
}

std::string FormatVmseVsPsnrTable(const std::vector<VmseVsPsnrPoint>& points) {
  std::string out;
  constexpr char kRow[] = "%-9s %9s %8s %8s %11s %8s %8s %8s %8s\n";
  absl::StrAppendFormat(&out, kRow, "error", "parameter", "PSNR", "VPSNR",
                        "VPSNR-PSNR", "bPSNR", "bVPSNR", "tPSNR", "tVPSNR");
  for (const VmseVsPsnrPoint& p : points) {
    const bool quantization = p.kind == SimulatedError::kQuantization;
    std::optional<double> gap;
    if (p.psnr_db && p.vpsnr_db && std::isfinite(*p.psnr_db) &&
        std::isfinite(*p.vpsnr_db)) {
      gap = *p.vpsnr_db - *p.psnr_db;
    }
    absl::StrAppendFormat(&out, kRow, quantization ? "quantize" : "delay",
                          quantization ? absl::StrFormat("%g deg", p.parameter)
                                       : absl::StrFormat("%g fr", p.parameter),
                          TableDb(p.psnr_db), TableDb(p.vpsnr_db), TableDb(gap),
                          TableDb(p.body_psnr_db), TableDb(p.body_vpsnr_db),
                          TableDb(p.translation_psnr_db),
                          TableDb(p.translation_vpsnr_db));
  }
  return out;
}

std::string VmseVsPsnrData(const std::vector<VmseVsPsnrPoint>& points) {
  std::string out;
  for (SimulatedError kind :
       {SimulatedError::kQuantization, SimulatedError::kDelay}) {
    absl::StrAppend(&out, kind == SimulatedError::kQuantization
                              ? "# quantization: step_deg psnr_db vpsnr_db "
                                "body_psnr_db body_vpsnr_db\n"
                              : "# delay: frames psnr_db vpsnr_db "
                                "body_psnr_db body_vpsnr_db\n");
    for (const VmseVsPsnrPoint& p : points) {
      if (p.kind != kind) continue;
      absl::StrAppend(&out, absl::StrFormat("%g", p.parameter), " ",
                      DataValue(p.psnr_db), " ", DataValue(p.vpsnr_db), " ",
                      DataValue(p.body_psnr_db), " ",
                      DataValue(p.body_vpsnr_db), "\n");
    }
    if (kind == SimulatedError::kQuantization) absl::StrAppend(&out, "\n\n");
  }
  return out;
}

std::string VmseVsPsnrGnuplotScript(const std::string& data_path,
                                    const std::string& png_path,
                                    const std::string& title) {
  const std::string data = GnuplotQuote(data_path);
  std::string out;
  absl::StrAppend(
      &out, "set terminal pngcairo noenhanced size 1200,500 font 'sans,10'\n",
      "set output ", GnuplotQuote(png_path), "\n",
      "set multiplot layout 1,2 title ", GnuplotQuote(title), "\n",
      "set grid\nset key top right\nset ylabel 'dB'\n",
      "set logscale x\nset autoscale xfix\n");
  absl::StrAppend(&out, "set title 'Amplitude error: uniform quantization'\n",
                  "set xlabel 'quantizer step (degrees)'\n", "plot ", data,
                  " index 0 using 1:2 with linespoints title 'PSNR', ", data,
                  " index 0 using 1:3 with linespoints title 'VPSNR', ", data,
                  " index 0 using 1:4 with linespoints dt 2 title 'PSNR "
                  "(no hands)', ",
                  data,
                  " index 0 using 1:5 with linespoints dt 2 title 'VPSNR "
                  "(no hands)'\n");
  absl::StrAppend(&out, "set title 'Phase error: delay'\n",
                  "set logscale x 2\n", "set xlabel 'delay (frames)'\n",
                  "plot ", data,
                  " index 1 using 1:2 with linespoints title 'PSNR', ", data,
                  " index 1 using 1:3 with linespoints title 'VPSNR', ", data,
                  " index 1 using 1:4 with linespoints dt 2 title 'PSNR "
                  "(no hands)', ",
                  data,
                  " index 1 using 1:5 with linespoints dt 2 title 'VPSNR "
                  "(no hands)'\n",
                  "unset multiplot\n");
  return out;
}

absl::StatusOr<std::string> PlotVmseVsPsnr(
    const std::vector<VmseVsPsnrPoint>& points, const std::string& out_dir,
    const std::string& title) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    return absl::InternalError(
        absl::StrCat("cannot create directory ", out_dir, ": ", ec.message()));
  }
  const std::filesystem::path dir(out_dir);
  const std::string data_path = (dir / "vmse_vs_psnr.dat").string();
  const std::string script_path = (dir / "vmse_vs_psnr.gp").string();
  const std::string png_path = (dir / "vmse_vs_psnr.png").string();
  RETURN_IF_ERROR(WriteTextFile(data_path, VmseVsPsnrData(points)));
  RETURN_IF_ERROR(WriteTextFile(
      script_path, VmseVsPsnrGnuplotScript(data_path, png_path, title)));
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
    return absl::FailedPreconditionError(absl::StrCat(
        "gnuplot is not installed; the data and script are in ", out_dir));
  }
  RETURN_IF_ERROR(RunGnuplot(script_path, (dir / "vmse_vs_psnr.log").string()));
  return png_path;
}

}  // namespace mocast::client
