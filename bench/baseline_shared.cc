#include "bench/baseline_shared.h"

#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "metrics/clip_quality.h"
#include "motion/status_macros.h"

namespace mocast::bench {

int64_t BaselineEncoding::bytes() const {
  int64_t total = 0;
  for (const std::vector<uint8_t>& p : payloads) {
    total += static_cast<int64_t>(p.size());
  }
  return total;
}

std::vector<double> ChannelSteps(const motion::Skeleton& skeleton,
                                 double rotation_step,
                                 double translation_units_per_degree) {
  std::vector<double> steps(skeleton.num_channels());
  for (int c = 0; c < skeleton.num_channels(); ++c) {
    steps[c] = motion::IsRotation(skeleton.channel(c).type)
                   ? rotation_step
                   : rotation_step * translation_units_per_degree;
  }
  return steps;
}

absl::Status ValidateSteps(double rotation_step,
                           double translation_units_per_degree) {
  if (!std::isfinite(rotation_step) || rotation_step <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "quantizer step must be finite and positive, got ", rotation_step));
  }
  if (!std::isfinite(translation_units_per_degree) ||
      translation_units_per_degree <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "translation units per degree must be finite and positive, got ",
        translation_units_per_degree));
  }
  return absl::OkStatus();
}

int32_t QuantizeToInt(double x, double step) {
  constexpr double kMax = std::numeric_limits<int32_t>::max();
  const double k = std::round(x / step);
  if (!(k > -kMax)) return static_cast<int32_t>(-kMax);  // also NaN
  if (k > kMax) return static_cast<int32_t>(kMax);
  return static_cast<int32_t>(k);
}

absl::StatusOr<CodecRun> MeasureBaseline(const motion::Clip& clip,
                                         const BaselineEncoding& encoding,
                                         const motion::FrameMatrix& decoded) {
  if (decoded.rows() != encoding.reconstruction.rows() ||
      decoded.cols() != encoding.reconstruction.cols() ||
      (decoded.array() != encoding.reconstruction.array()).any()) {
    return absl::InternalError(
        "baseline decoder output differs from the encoder's reconstruction");
  }
  CodecRun run;
  run.bytes = encoding.bytes();
  run.bps = clip.duration_s() > 0 ? run.bytes * 8.0 / clip.duration_s() : 0;
  run.bps_after_1s = run.bps;
  run.decoded.skeleton = clip.skeleton;
  run.decoded.sample_rate_hz = clip.sample_rate_hz;
  run.decoded.frames = decoded;
  ASSIGN_OR_RETURN(metrics::ClipQuality quality,
                   metrics::MeasureClipQuality(clip, run.decoded));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  run.psnr_db = quality.stream.rotation.psnr_db.value_or(kInf);
  run.vpsnr_db = quality.stream.rotation.vpsnr_db.value_or(kInf);
  run.translation_vpsnr_db = quality.stream.translation.vpsnr_db.value_or(kInf);
  return run;
}

}  // namespace mocast::bench
