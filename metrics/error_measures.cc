#include "metrics/error_measures.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include "absl/strings/str_cat.h"
#include "metrics/spectrum.h"
#include "motion/angle.h"
#include "motion/status_macros.h"

namespace mocast::metrics {

namespace {

absl::Status ValidateFinite(std::span<const double> x, absl::string_view what) {
  for (size_t n = 0; n < x.size(); ++n) {
    if (!std::isfinite(x[n])) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, " sample ", n, " is not finite (", x[n], ")"));
    }
  }
  return absl::OkStatus();
}

absl::Status ValidateSampleRate(double sample_rate_hz) {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sample rate ", sample_rate_hz, " Hz is not finite and positive"));
  }
  return absl::OkStatus();
}

}  // namespace

double DofDifference(double original, double approx, DofKind kind) {
  return kind == DofKind::kRotation
             ? motion::WrappedDifference(original, approx)
             : original - approx;
}

absl::Status ValidateSignalPair(std::span<const double> original,
                                std::span<const double> approx) {
  if (original.empty()) {
    return absl::InvalidArgumentError("the original sequence is empty");
  }
  if (original.size() != approx.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the original has ", original.size(),
                     " samples, the approximation ", approx.size()));
  }
  RETURN_IF_ERROR(ValidateFinite(original, "original"));
  return ValidateFinite(approx, "approximation");
}

absl::StatusOr<std::vector<double>> ErrorSignal(
    std::span<const double> original, std::span<const double> approx,
    DofKind kind) {
  RETURN_IF_ERROR(ValidateSignalPair(original, approx));
  std::vector<double> error(original.size());
  for (size_t n = 0; n < original.size(); ++n) {
    error[n] = DofDifference(original[n], approx[n], kind);
  }
  return error;
}

double Range(std::span<const double> x) {
  if (x.empty()) return 0.0;
  const auto [lo, hi] = std::minmax_element(x.begin(), x.end());
  return *hi - *lo;
}

double SumOfSquares(std::span<const double> x) {
  double sum = 0.0;
  for (double value : x) sum += value * value;
  return sum;
}

double MeanSquare(std::span<const double> error) {
  if (error.empty()) return 0.0;
  return SumOfSquares(error) / static_cast<double>(error.size());
}

std::optional<double> NormalizedMse(double sum_sq_error,
                                    double sum_sq_original) {
  if (!(sum_sq_original > 0)) return std::nullopt;
  return sum_sq_error / sum_sq_original;
}

std::optional<double> PeakMse(double mean_square, double range) {
  if (motion::IsStill(range)) return std::nullopt;
  return mean_square / (range * range);
}

double SnrDb(double ratio) {
  if (ratio == 0.0) return std::numeric_limits<double>::infinity();
  return -10.0 * std::log10(ratio);
}

std::optional<double> SnrDb(std::optional<double> ratio) {
  if (!ratio.has_value()) return std::nullopt;
  return SnrDb(*ratio);
}

absl::Status ValidateVmseBands(const VmseBands& bands) {
  if (bands.weights.size() != bands.edges_hz.size() + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "VMSE bands: ", bands.edges_hz.size(), " edges need ",
        bands.edges_hz.size() + 1, " weights, got ", bands.weights.size()));
  }
  for (size_t i = 0; i < bands.edges_hz.size(); ++i) {
    const double edge = bands.edges_hz[i];
    if (!std::isfinite(edge) || edge <= 0 ||
        (i > 0 && edge <= bands.edges_hz[i - 1])) {
      return absl::InvalidArgumentError(
          absl::StrCat("VMSE bands: edge ", i, " (", edge,
                       " Hz) is not finite, positive and above the last"));
    }
  }
  for (size_t i = 0; i < bands.weights.size(); ++i) {
    if (!std::isfinite(bands.weights[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("VMSE bands: weight ", i, " is not finite"));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<double>> BandWeightedError(
    std::span<const double> error, double sample_rate_hz,
    const VmseBands& bands) {
  RETURN_IF_ERROR(ValidateSampleRate(sample_rate_hz));
  RETURN_IF_ERROR(ValidateVmseBands(bands));
  if (error.empty()) {
    return absl::InvalidArgumentError("the error sequence is empty");
  }
  RETURN_IF_ERROR(ValidateFinite(error, "error"));
  const size_t n = error.size();
  std::vector<std::complex<double>> spectrum = RealDft(error);
  const double bin_hz = sample_rate_hz / static_cast<double>(n);
  for (size_t k = 0; k < n; ++k) {
    const size_t mirrored = std::min(k, n - k);
    spectrum[k] *= bands.WeightAt(static_cast<double>(mirrored) * bin_hz);
  }
  const std::vector<std::complex<double>> weighted =
      Dft(spectrum, DftDirection::kInverse);
  std::vector<double> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = weighted[i].real();
  return out;
}

absl::StatusOr<double> Vmse(std::span<const double> error,
                            double sample_rate_hz, const VmseBands& bands) {
  RETURN_IF_ERROR(ValidateSampleRate(sample_rate_hz));
  RETURN_IF_ERROR(ValidateVmseBands(bands));
  if (error.empty()) {
    return absl::InvalidArgumentError("the error sequence is empty");
  }
  RETURN_IF_ERROR(ValidateFinite(error, "error"));
  // The mean square of the inverse DFT of the weighted spectrum, by
  // Parseval: (1/N) sum_n y(n)^2 = (1/N^2) sum_k |w_k E_k|^2. Same value as
  // MeanSquare(BandWeightedError(...)) to rounding, at half the cost.
  const size_t n = error.size();
  const std::vector<std::complex<double>> spectrum = RealDft(error);
  const double bin_hz = sample_rate_hz / static_cast<double>(n);
  double sum = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const double w =
        bands.WeightAt(static_cast<double>(std::min(k, n - k)) * bin_hz);
    sum += w * w * std::norm(spectrum[k]);
  }
  return sum / (static_cast<double>(n) * static_cast<double>(n));
}

absl::StatusOr<DofErrors> MeasureDof(std::span<const double> original,
                                     std::span<const double> approx,
                                     DofKind kind, double sample_rate_hz,
                                     const VmseBands& bands) {
  ASSIGN_OR_RETURN(std::vector<double> error,
                   ErrorSignal(original, approx, kind));
  DofErrors out;
  out.frames = static_cast<int>(original.size());
  out.range = Range(original);
  out.sum_sq_original = SumOfSquares(original);
  const double sum_sq_error = SumOfSquares(error);
  out.mse = sum_sq_error / static_cast<double>(error.size());
  out.rmse = std::sqrt(out.mse);
  out.nmse = NormalizedMse(sum_sq_error, out.sum_sq_original);
  out.nsnr_db = SnrDb(out.nmse);
  out.pmse = PeakMse(out.mse, out.range);
  out.psnr_db = SnrDb(out.pmse);
  ASSIGN_OR_RETURN(out.vmse, Vmse(error, sample_rate_hz, bands));
  out.vpmse = PeakMse(out.vmse, out.range);
  out.vpsnr_db = SnrDb(out.vpmse);
  for (double e : error)
    out.max_abs_error = std::max(out.max_abs_error, std::abs(e));
  return out;
}

}  // namespace mocast::metrics
