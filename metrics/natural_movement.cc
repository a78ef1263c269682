#include "metrics/natural_movement.h"

#include <algorithm>
#include <cmath>

#include "motion/status_macros.h"

namespace mocast::metrics {

DifferenceBounds MaxDifferences(std::span<const double> x, DofKind kind) {
  DifferenceBounds bounds;
  double previous_d1 = 0.0;
  for (size_t n = 1; n < x.size(); ++n) {
    const double d1 = DofDifference(x[n], x[n - 1], kind);
    bounds.max_first = std::max(bounds.max_first, std::abs(d1));
    if (n >= 2) {
      bounds.max_second =
          std::max(bounds.max_second, std::abs(d1 - previous_d1));
    }
    previous_d1 = d1;
  }
  return bounds;
}

absl::StatusOr<std::vector<bool>> UnnaturalFrames(
    std::span<const double> original, std::span<const double> approx,
    DofKind kind, const NaturalMovementOptions& options) {
  RETURN_IF_ERROR(ValidateSignalPair(original, approx));
  if (!std::isfinite(options.factor) || options.factor < 0 ||
      !std::isfinite(options.tolerance) || options.tolerance < 0) {
    return absl::InvalidArgumentError(
        "natural movement: factor and tolerance must be finite and >= 0");
  }
  const DifferenceBounds bounds = MaxDifferences(original, kind);
  const double limit_first =
      options.factor * bounds.max_first + options.tolerance;
  const double limit_second =
      options.factor * bounds.max_second + options.tolerance;
  std::vector<bool> flags(approx.size(), false);
  double previous_d1 = 0.0;
  for (size_t n = 1; n < approx.size(); ++n) {
    const double d1 = DofDifference(approx[n], approx[n - 1], kind);
    bool unnatural = std::abs(d1) > limit_first;
    if (n >= 2 && std::abs(d1 - previous_d1) > limit_second) unnatural = true;
    flags[n] = unnatural;
    previous_d1 = d1;
  }
  return flags;
}

void MergeUnnaturalFrames(const std::vector<bool>& flags,
                          std::vector<bool>* any) {
  if (any->empty()) any->assign(flags.size(), false);
  for (size_t n = 0; n < flags.size() && n < any->size(); ++n) {
    if (flags[n]) (*any)[n] = true;
  }
}

int CountFrames(const std::vector<bool>& flags) {
  return static_cast<int>(std::count(flags.begin(), flags.end(), true));
}

}  // namespace mocast::metrics
