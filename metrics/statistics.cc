#include "metrics/statistics.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "motion/angle.h"
#include "motion/still.h"

namespace mocast::metrics {

DofSummary Summarize(absl::Span<const double> values) {
  DofSummary s;
  if (values.empty()) return s;
  s.count = static_cast<int>(values.size());
  const double ref = values[0];
  double sum = 0;
  s.min = s.max = ref;
  for (double v : values) {
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
    sum += v - ref;
  }
  const double offset = sum / s.count;
  s.mean = ref + offset;
  double sq = 0;
  for (double v : values) {
    const double d = (v - ref) - offset;
    sq += d * d;
  }
  s.range = s.max - s.min;
  s.stddev = std::sqrt(sq / s.count);
  return s;
}

absl::Status ValidateResolutionParams(const ResolutionParams& params) {
  const std::pair<const char*, double> sigmas[] = {
      {"angle sigma", params.angle_sigma_deg},
      {"position sigma", params.position_sigma},
      {"glove sigma", params.glove_sigma_deg}};
  for (const auto& [name, sigma] : sigmas) {
    if (!std::isfinite(sigma) || sigma <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(name, " must be finite and positive, got ", sigma));
    }
  }
  for (int bits : {params.body_bits, params.glove_bits}) {
    if (bits < 1 || bits > 64) {
      return absl::InvalidArgumentError(
          absl::StrCat("hardware bits must be in [1, 64], got ", bits));
    }
  }
  return absl::OkStatus();
}

bool IsGloveGroup(motion::JointGroup group) {
  return group == motion::JointGroup::kLeftHand ||
         group == motion::JointGroup::kRightHand;
}

double NoiseSigma(const ResolutionParams& params, motion::ChannelType type,
                  motion::JointGroup group) {
  if (!motion::IsRotation(type)) return params.position_sigma;
  return IsGloveGroup(group) ? params.glove_sigma_deg : params.angle_sigma_deg;
}

int HardwareBits(const ResolutionParams& params, motion::JointGroup group) {
  return IsGloveGroup(group) ? params.glove_bits : params.body_bits;
}

double ResolutionBits(double range, double noise_sigma, int hardware_bits) {
  if (motion::IsStill(range)) return 0.0;
  if (!(noise_sigma > 0)) return hardware_bits;
  const double bits = std::log2(range / noise_sigma);
  return std::clamp(bits, 0.0, static_cast<double>(hardware_bits));
}

std::vector<double> FirstDifferences(absl::Span<const double> values,
                                     bool rotation) {
  std::vector<double> d;
  if (values.size() < 2) return d;
  d.reserve(values.size() - 1);
  for (size_t n = 1; n < values.size(); ++n) {
    d.push_back(rotation ? motion::WrappedDifference(values[n], values[n - 1])
                         : values[n] - values[n - 1]);
  }
  return d;
}

}  // namespace mocast::metrics
