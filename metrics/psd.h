// Power spectral density estimates of seed 5.2.4 (eq. 5-10: the Fourier
// transform of the autocovariance c(m) of eq. 5-9):
//
//  - Blackman-Tukey: the biased autocovariance (1/N, positive semi-definite)
//    up to a maximum lag M, times a lag window w(m), transformed by FFT
//    (Eigen's unsupported/Eigen/FFT):
//      P(f) = (1 / fs) sum_{m=-M}^{M} w(m) c(m) exp(-j 2 pi f m / fs).
//    The default window is Parzen: its spectral window is non-negative (so P
//    is too: the estimate is a periodogram smoothed by a non-negative kernel)
//    and its sidelobes fall at 24 dB per octave from -53 dB, which the -40 and
//    -50 dB cut-offs need. Bartlett (also non-negative, but sidelobes of only
//    -26.5 dB) and Hann (-31.5 dB; its spectral window has negative lobes, so P
//    may dip below 0 far below the peak) are there for comparison.
//  - Autoregressive ("autocorrelation method"): the AR(p) model of the biased
//    autocovariance by Levinson-Durbin,
//      x(n) = sum_{k=1}^{p} a_k x(n-k) + e(n),  E[e^2] = error_power,
//      P(f) = (error_power / fs) / |1 - sum_k a_k exp(-j 2 pi f k / fs)|^2.
//  - The long-term PSD of a group (the mean of its DOF PSDs), the cut-off
//    frequency X dB below the peak, and the short-term PSD over time.
//
// Every Psd is a two-sided density in unit^2 / Hz sampled at f_k = k fs / K,
// k = 0 .. K/2 for an FFT size K: its integral over [-fs/2, fs/2] is the
// (windowed) variance. Pass continuous signals (unwrapped rotations).
//
// All functions are pure and thread-compatible.
#ifndef MOCAST_METRICS_PSD_H_
#define MOCAST_METRICS_PSD_H_

#include <optional>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace mocast::metrics {

enum class LagWindow { kBartlett, kHann, kParzen };

// "bartlett", "hann", "parzen".
std::string_view LagWindowName(LagWindow window);

// w(m) for a maximum lag M: 1 at m = 0, symmetric, reaching 0 at |m| = M + 1
// (so every lag 0..M carries weight); 0 for |m| > M. With L = M + 1:
// Bartlett 1 - |m|/L; Hann (1 + cos(pi m / L)) / 2; Parzen
// 1 - 6 (m/L)^2 + 6 (|m|/L)^3 for |m| <= L/2, 2 (1 - |m|/L)^3 beyond.
double LagWindowWeight(LagWindow window, int m, int max_lag);

struct Psd {
  double sample_rate_hz = 0;
  std::vector<double> frequency_hz;  // f_k, ascending from 0 to fs/2
  std::vector<double> power;         // P(f_k), unit^2 / Hz

  int bins() const { return static_cast<int>(power.size()); }
  // The index of the largest power (the lowest such index); -1 if empty.
  int PeakIndex() const;
};

// 10 log10(P(f_k) / peak power) for each bin, floored at floor_db (also for
// P <= 0 and an all-zero PSD). For plots.
std::vector<double> DecibelsBelowPeak(const Psd& psd, double floor_db = -120);

struct BlackmanTukeyOptions {
  int max_lag = 64;  // M; lags beyond the signal's length are not used
  LagWindow window = LagWindow::kParzen;
  // FFT size K, a power of two > 2 M; 0 picks the smallest power of two that
  // is at least max(512, 4 (M + 1)), so the grid is finer than the
  // resolution.
  int fft_size = 0;
};

// The FFT size the options resolve to (see fft_size).
int ResolvedFftSize(const BlackmanTukeyOptions& options);

// Blackman-Tukey from autocovariance values c(0), c(1), ... (lags beyond
// max_lag are ignored; a shorter sequence uses the lags it has).
// InvalidArgument for an empty sequence, a rate that is not finite and
// positive, a negative max_lag or a bad fft_size.
absl::StatusOr<Psd> BlackmanTukeyFromAutocovariance(
    absl::Span<const double> autocovariance, double sample_rate_hz,
    const BlackmanTukeyOptions& options);

// Blackman-Tukey of a signal (its biased autocovariance). A constant signal
// gives an all-zero PSD. InvalidArgument also for an empty signal.
absl::StatusOr<Psd> BlackmanTukeyPsd(absl::Span<const double> values,
                                     double sample_rate_hz,
                                     const BlackmanTukeyOptions& options);

struct ArModel {
  std::vector<double> coefficients;  // a_1 .. a_p
  std::vector<double> reflection;    // k_1 .. k_p (partial correlations)
  double error_power = 0;            // prediction error variance
};

// Levinson-Durbin recursion on r(0) .. r(order) (the Yule-Walker equations).
// When the prediction error reaches 0 (a perfectly predictable sequence) the
// recursion stops and the higher coefficients stay 0. InvalidArgument for a
// negative order, fewer than order + 1 values, a non-finite value or a
// sequence that is not positive definite (|k_i| > 1); FailedPrecondition when
// r(0) <= 0 (a signal without power has no model).
absl::StatusOr<ArModel> LevinsonDurbin(absl::Span<const double> autocorrelation,
                                       int order);

// The autocorrelation method: LevinsonDurbin on the biased autocovariance of
// `values`. Errors as LevinsonDurbin, and InvalidArgument when the signal is
// not longer than the order.
absl::StatusOr<ArModel> FitAr(absl::Span<const double> values, int order);

// The model's PSD on a grid of fft_size (a power of two > order) points.
absl::StatusOr<Psd> ArPsd(const ArModel& model, double sample_rate_hz,
                          int fft_size = 512);

// The mean of PSDs on one grid: the long-term PSD of a group of DOFs.
// InvalidArgument for an empty list or PSDs of different grids.
absl::StatusOr<Psd> AveragePsd(absl::Span<const Psd> psds);

// The cut-off X = db_below_peak dB below the peak: the lowest frequency above
// the peak beyond which the PSD stays below peak - X dB. With j the last bin
// whose power is at least the threshold, the crossing is interpolated
// linearly in dB between bins j and j + 1 (at f_{j+1} if P(f_{j+1}) <= 0).
// nullopt when not defined: an empty or all-zero PSD, or power at or above
// the threshold in the last bin (the content reaches fs/2).
std::optional<double> CutoffFrequency(const Psd& psd, double db_below_peak);

// Short-term PSD: Blackman-Tukey over consecutive non-overlapping segments of
// segment_frames frames (the last partial segment is dropped), each with
// max_lag limited to segment_frames - 1 and the same FFT size, so every
// segment is on one grid.
struct Spectrogram {
  std::vector<double> segment_start_s;  // start time of each segment
  double segment_duration_s = 0;
  std::vector<Psd> segments;
};

// InvalidArgument as BlackmanTukeyPsd, and for segment_frames < 2 or longer
// than the signal.
absl::StatusOr<Spectrogram> ShortTermPsd(absl::Span<const double> values,
                                         double sample_rate_hz,
                                         int segment_frames,
                                         const BlackmanTukeyOptions& options);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_PSD_H_
