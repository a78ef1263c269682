// Second-order temporal statistics of one DOF (seed 5.2.3): the
// autocorrelation r(m) (eq. 5-7), the autocovariance c(m) (eq. 5-9, eq. 5-7
// applied to theta - mean), the normalised autocovariance rho(m) =
// c(m) / c(0), a wide-sense-stationarity (WSS) check over several time
// origins, and the fit of the Gaussian ("second order Markov") model of
// eq. 5-8.
//
// Eq. 5-8 is printed as phi(m) = lambda exp(-alpha^2 m^2), but the seed's
// values (alpha = 2.5e-4 conversational, 0.015 dance, with lambda = 1) only
// match its figures read as phi(m) = lambda exp(-alpha m^2); that is the model
// here (and of motion::SyntheticSource).
//
// The signal passed in must already be continuous: rotation DOFs should be
// unwrapped first (see client/analyze.h), since a 360 degree wrap is not
// motion. All functions are pure and thread-compatible.
#ifndef MOCAST_METRICS_CORRELATION_H_
#define MOCAST_METRICS_CORRELATION_H_

#include <vector>

#include "absl/types/span.h"

namespace mocast::metrics {

// How the lag-m sum of N - m products is scaled.
enum class LagNormalization {
  kUnbiased,  // 1 / (N - m): eq. 5-7 as printed
  kBiased,    // 1 / N: the "autocorrelation method" estimate, a positive
              // semi-definite sequence (used for PSDs and AR models)
};

// r(m) = 1/(N-m) sum_{n=0}^{N-1-m} x(n) x(n+m) (or 1/N), for m = 0 ..
// min(max_lag, N - 1). Empty for an empty input or a negative max_lag. Long
// lag ranges are computed by FFT (exact to rounding).
std::vector<double> Autocorrelation(
    absl::Span<const double> values, int max_lag,
    LagNormalization normalization = LagNormalization::kUnbiased);

// c(m): Autocorrelation of values - mean. The mean is accumulated relative to
// the first value, so a constant signal gives exactly 0 at every lag.
std::vector<double> Autocovariance(
    absl::Span<const double> values, int max_lag,
    LagNormalization normalization = LagNormalization::kUnbiased);

// rho(m) = c(m) / c(0) (unbiased c), m = 0 .. min(max_lag, N - 1). Empty when
// c(0) is 0 (a constant or empty signal): rho is not defined.
std::vector<double> NormalizedAutocovariance(absl::Span<const double> values,
                                             int max_lag);

// Wide-sense stationarity: the sequence is cut into `segments`
// non-overlapping segments of equal length (the last frames that do not fill
// a segment are dropped); the mean and rho(m) for m = 1 .. max_lag of each
// segment are compared with those of the whole sequence.
struct StationarityCheck {
  bool defined = false;  // false: too short, or constant (range 0)
  int segments = 0;      // segments used
  // max over segments of |segment mean - mean| / range.
  double mean_deviation = 0;
  // max over segments and lags 1..max_lag of |rho_segment(m) - rho(m)|;
  // segments that are constant on their own are skipped.
  double autocovariance_deviation = 0;
};

// `segments` is reduced while a segment would be shorter than 2 (max_lag + 1)
// frames; fewer than 2 segments gives defined = false. max_lag is at least 1.
StationarityCheck CheckStationarity(absl::Span<const double> values,
                                    int segments = 4, int max_lag = 9);

// Fit of rho(m) = lambda exp(-alpha m^2) over the lags m = 0 .. fit_lags - 1
// (the seed compares "for m < 10") by weighted linear least squares on the
// log: log rho(m) = log lambda - alpha m^2 with weights rho(m)^2. The weights
// make it a first-order equivalent of the nonlinear least-squares fit on rho
// itself (an error e in rho is an error e / rho in log rho), so lags where
// rho is near 0, and its log mostly noise, do not dominate. Lags with
// rho(m) <= 0 have no log and are left out.
struct GaussianCorrelationFit {
  bool defined = false;  // false: fewer than 2 usable lags
  double lambda = 0;
  double alpha = 0;
  int points = 0;            // lags used
  double rms_log_error = 0;  // RMS residual of the fit in log rho

  // lambda exp(-alpha m^2); 0 when not defined.
  double Evaluate(double m) const;
};

GaussianCorrelationFit FitGaussianCorrelation(
    absl::Span<const double> normalized_autocovariance, int fit_lags = 10);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_CORRELATION_H_
