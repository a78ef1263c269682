// The natural-movement check of the seed's section 6.2.1: a frame of the
// approximation is unnatural for a DOF when the approximation's first or
// second difference there is larger in magnitude than `factor` times the
// largest first or second difference (in magnitude) of the original over the
// whole sequence of that DOF.
//
// Differences, for a DOF x(n), n = 0..N-1:
//   d1(n) = x(n) - x(n-1)      for n >= 1 (wrapped for rotations),
//   d2(n) = d1(n) - d1(n-1)    for n >= 2 (a difference of rates: plain),
// each attributed to frame n, the latest frame it uses. Frame n is flagged
// when |d1'(n)| > factor * max|d1| + tolerance or |d2'(n)| > factor *
// max|d2| + tolerance. The tolerance (in the DOF's units) keeps rounding
// noise on a constant original from counting; frame 0 is never flagged.
//
// Pure functions; thread-safe.
#ifndef MOCAST_METRICS_NATURAL_MOVEMENT_H_
#define MOCAST_METRICS_NATURAL_MOVEMENT_H_

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "metrics/error_measures.h"

namespace mocast::metrics {

struct NaturalMovementOptions {
  double factor = 1.5;
  double tolerance = 1e-9;
};

// The largest |d1| and |d2| of a sequence (0 when there is none).
struct DifferenceBounds {
  double max_first = 0;
  double max_second = 0;
};
DifferenceBounds MaxDifferences(std::span<const double> x, DofKind kind);

// Per frame of one DOF: true where the approximation is unnatural. Also
// InvalidArgument as ValidateSignalPair, or for a factor or tolerance that is
// negative or not finite.
absl::StatusOr<std::vector<bool>> UnnaturalFrames(
    std::span<const double> original, std::span<const double> approx,
    DofKind kind, const NaturalMovementOptions& options = {});

// ORs the flags of one DOF into `any` (resized to flags.size() if empty).
void MergeUnnaturalFrames(const std::vector<bool>& flags,
                          std::vector<bool>* any);

// The number of true flags.
int CountFrames(const std::vector<bool>& flags);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_NATURAL_MOVEMENT_H_
