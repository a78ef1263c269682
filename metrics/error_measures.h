// The per-DOF error measures of the seed's section 6.1.1 and 6.2.2, offline
// (over whole sequences): for an original sequence theta(n) and an
// approximation theta'(n), n = 1..N, of one DOF,
//
//   e(n)  = theta(n) - theta'(n)  (wrapped into [-180, 180) for rotations)
//   MSE   = (1/N) sum e(n)^2                          (6-1)
//   RMSE  = sqrt(MSE)                                 (6-2)
//   NMSE  = sum e(n)^2 / sum theta(n)^2               (6-3)
//   PMSE  = MSE / R^2, R = max theta - min theta      (6-4)
//   NSNR  = -10 log10 NMSE                            (6-5)
//   PSNR  = -10 log10 PMSE                            (6-6)
//   VMSE  = (1/N) sum (sum_m alpha_m e_m(n))^2        (6-15)
//   VPMSE = VMSE / R^2                                (6-16)
//   VPSNR = -10 log10 VPMSE                           (6-17)
//
// The VMSE band split is done on the whole error sequence with one DFT (no
// window, no padding): bin k (frequency min(k, N - k) * fs / N, so mirrored
// bins share a weight) is multiplied by VmseBands::WeightAt of its frequency,
// the result transformed back, and its mean square taken. With every weight
// 1 the VMSE is the MSE to rounding. metrics/README.md gives the details.
//
// Conventions: a measure that is not defined is std::nullopt (NMSE when
// sum theta^2 = 0; PMSE, PSNR, VPMSE, VPSNR when the DOF is still, its R
// below motion::kStillRange, motion/still.h: R is then taken as 0); a ratio
// of zero gives an SNR of +infinity. The range of a rotation DOF is taken on
// the values as stored (no unwrapping).
//
// Pure functions (signals in, numbers out); thread-safe.
#ifndef MOCAST_METRICS_ERROR_MEASURES_H_
#define MOCAST_METRICS_ERROR_MEASURES_H_

#include <optional>
#include <span>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "metrics/vmse_bands.h"
#include "motion/skeleton.h"
#include "motion/still.h"

namespace mocast::metrics {

// How theta(n) - theta'(n) is taken: rotations (degrees) with
// motion::WrappedDifference, translations with plain subtraction.
enum class DofKind { kRotation, kTranslation };

inline DofKind KindOf(motion::ChannelType type) {
  return motion::IsRotation(type) ? DofKind::kRotation : DofKind::kTranslation;
}

// theta - theta' for one sample of a DOF of kind `kind`.
double DofDifference(double original, double approx, DofKind kind);

// OK when both sequences are non-empty, of equal length and finite;
// otherwise InvalidArgument naming the problem (and the first bad index).
absl::Status ValidateSignalPair(std::span<const double> original,
                                std::span<const double> approx);

// The error signal e(n) = theta(n) - theta'(n), after ValidateSignalPair.
absl::StatusOr<std::vector<double>> ErrorSignal(
    std::span<const double> original, std::span<const double> approx,
    DofKind kind);

// max - min of `x`; 0 for an empty sequence.
double Range(std::span<const double> x);

// sum x(n)^2.
double SumOfSquares(std::span<const double> x);

// (1/N) sum e(n)^2: the MSE (6-1) of an error signal; 0 for an empty one.
double MeanSquare(std::span<const double> error);

// NMSE (6-3) from its two sums; nullopt when sum_sq_original is 0.
std::optional<double> NormalizedMse(double sum_sq_error,
                                    double sum_sq_original);

// PMSE (6-4) and VPMSE (6-16): mean_square / range^2; nullopt when the
// range is still (motion::IsStill).
std::optional<double> PeakMse(double mean_square, double range);

// -10 log10(ratio): NSNR (6-5), PSNR (6-6) and VPSNR (6-17) from NMSE, PMSE
// and VPMSE. +infinity for a ratio of 0.
double SnrDb(double ratio);

// SnrDb of an optional ratio (nullopt stays nullopt).
std::optional<double> SnrDb(std::optional<double> ratio);

// OK when `bands` has edges.size() + 1 weights, edges that are finite,
// positive and strictly ascending, and finite weights.
absl::Status ValidateVmseBands(const VmseBands& bands);

// The band-weighted error signal sum_m alpha_m e_m(n) of eq. 6-15: the DFT
// of `error`, bin k times bands.WeightAt(min(k, N - k) * sample_rate_hz / N),
// inverse DFT (the result is real: the weights are mirror-symmetric).
// InvalidArgument for a bad rate or bands, an empty or non-finite error.
absl::StatusOr<std::vector<double>> BandWeightedError(
    std::span<const double> error, double sample_rate_hz,
    const VmseBands& bands = VmseBands());

// VMSE (6-15) of an error signal: MeanSquare(BandWeightedError(...)),
// computed through Parseval's theorem from the weighted spectrum (one DFT
// instead of two; equal to rounding).
absl::StatusOr<double> Vmse(std::span<const double> error,
                            double sample_rate_hz,
                            const VmseBands& bands = VmseBands());

// Every measure of one DOF.
struct DofErrors {
  int frames = 0;                  // N
  double range = 0;                // R as measured, even if still
  double sum_sq_original = 0;      // sum theta(n)^2
  double mse = 0;                  // 6-1
  double rmse = 0;                 // 6-2
  std::optional<double> nmse;      // 6-3
  std::optional<double> nsnr_db;   // 6-5
  std::optional<double> pmse;      // 6-4
  std::optional<double> psnr_db;   // 6-6
  double vmse = 0;                 // 6-15
  std::optional<double> vpmse;     // 6-16
  std::optional<double> vpsnr_db;  // 6-17
  double max_abs_error = 0;        // max |e(n)|
};

// All measures of one DOF sampled at `sample_rate_hz`. InvalidArgument as
// ValidateSignalPair, for a bad rate or bad bands.
absl::StatusOr<DofErrors> MeasureDof(std::span<const double> original,
                                     std::span<const double> approx,
                                     DofKind kind, double sample_rate_hz,
                                     const VmseBands& bands = VmseBands());

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_ERROR_MEASURES_H_
