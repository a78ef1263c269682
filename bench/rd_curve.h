// Rate-distortion curves of the codec benchmarks: operating points (rate,
// stream VPSNR), the sweep of a codec parameter that produces them, the
// monotone curve they define, and the rate a codec needs for a given VPSNR,
// by linear interpolation of log(rate) against VPSNR.
//
// Pure functions (SweepToBracket calls the caller's evaluator, from the
// calling thread only); thread-safe.
#ifndef MOCAST_BENCH_RD_CURVE_H_
#define MOCAST_BENCH_RD_CURVE_H_

#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "absl/status/statusor.h"

namespace mocast::bench {

struct RdPoint {
  double bps = 0;       // bit/s
  double vpsnr_db = 0;  // stream VPSNR; +inf for an exact reconstruction

  friend bool operator==(const RdPoint&, const RdPoint&) = default;
};

// The monotone curve of `points`: for each VPSNR reached, the lowest rate
// reaching at least it. Points whose rate is not finite and positive, or
// whose VPSNR is NaN, are dropped. The result is sorted by VPSNR and rate,
// both strictly increasing: a point that another reaches at no more rate
// with at least its VPSNR is left out.
std::vector<RdPoint> MonotoneRdCurve(std::span<const RdPoint> points);

// The rate needed for `target_db` on the monotone curve of `points`:
// between the two consecutive points with v0 < target_db <= v1,
//   log r = log r0 + (target_db - v0) / (v1 - v0) * (log r1 - log r0),
// the rate of the point itself when one has exactly target_db, and r1 when
// v1 is +inf (no interpolation possible, so the rate that surely reaches
// the target). nullopt when the target is not bracketed (below the lowest or
// above the highest VPSNR of the curve) or not finite.
std::optional<double> RateForVpsnr(std::span<const RdPoint> points,
                                   double target_db);

// One evaluated operating point of a sweep: the codec's parameter (a
// quantizer step, a target rate) and the point it gave.
struct SweepPoint {
  double parameter = 0;
  RdPoint point;
};

// Evaluates a one-parameter codec along `grid` (parameter values ordered
// from low to high quality) only as far as needed to bracket
// [low_db, high_db]: grid[start], grid[start + 1], ... until a VPSNR above
// high_db, then grid[start - 1], grid[start - 2], ... until one below low_db
// (each walk also ends at the grid's end). `start` is clamped into the grid.
// Returns the evaluated points in grid order; the first error of `evaluate`
// as it is.
absl::StatusOr<std::vector<SweepPoint>> SweepToBracket(
    std::span<const double> grid, int start, double low_db, double high_db,
    const std::function<absl::StatusOr<RdPoint>(double)>& evaluate);

// The RdPoints of a sweep.
std::vector<RdPoint> PointsOf(std::span<const SweepPoint> sweep);

// n values from lo to hi (both included), equally spaced in log; {lo} when
// n == 1, empty when n < 1. Requires 0 < lo, 0 < hi.
std::vector<double> LogSpaced(double lo, double hi, int n);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_RD_CURVE_H_
