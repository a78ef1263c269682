#include "metrics/correlation.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <unsupported/Eigen/FFT>

namespace mocast::metrics {
namespace {

// Below this many products the direct sum is faster than the FFT.
constexpr double kDirectWorkLimit = 2e5;

size_t NextPowerOfTwo(size_t n) {
  size_t p = 1;
  while (p < n) p <<= 1;
  return p;
}

// Lag sums s(m) = sum_n x(n) x(n+m), m = 0 .. max_lag (max_lag < N).
std::vector<double> LagSums(absl::Span<const double> x, int max_lag) {
  const size_t n = x.size();
  std::vector<double> sums(max_lag + 1, 0.0);
  if (static_cast<double>(n) * (max_lag + 1) <= kDirectWorkLimit) {
    for (int m = 0; m <= max_lag; ++m) {
      double s = 0;
      for (size_t i = 0; i + m < n; ++i) s += x[i] * x[i + m];
      sums[m] = s;
    }
    return sums;
  }
  // Zero-padding to at least N + max_lag keeps the circular correlation of
  // lags 0..max_lag free of wrap-around.
  const size_t nfft = NextPowerOfTwo(n + max_lag + 1);
  std::vector<double> padded(nfft, 0.0);
  std::copy(x.begin(), x.end(), padded.begin());
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, padded);
  for (auto& c : spectrum) c = std::norm(c);
  std::vector<double> circular;
  fft.inv(circular, spectrum);
  std::copy(circular.begin(), circular.begin() + max_lag + 1, sums.begin());
  return sums;
}

std::vector<double> Normalize(std::vector<double> sums, size_t n,
                              LagNormalization normalization) {
  for (size_t m = 0; m < sums.size(); ++m) {
    const double denom = normalization == LagNormalization::kUnbiased
                             ? static_cast<double>(n - m)
                             : static_cast<double>(n);
    sums[m] /= denom;
  }
  return sums;
}

int ClampLag(size_t n, int max_lag) {
  return static_cast<int>(std::min<size_t>(max_lag, n - 1));
}

std::vector<double> Centered(absl::Span<const double> values) {
  const double ref = values[0];
  double sum = 0;
  for (double v : values) sum += v - ref;
  const double offset = sum / values.size();
  std::vector<double> centered(values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    centered[i] = (values[i] - ref) - offset;
  }
  return centered;
}

}  // namespace

std::vector<double> Autocorrelation(absl::Span<const double> values,
                                    int max_lag,
                                    LagNormalization normalization) {
  if (values.empty() || max_lag < 0) return {};
  const int lag = ClampLag(values.size(), max_lag);
  return Normalize(LagSums(values, lag), values.size(), normalization);
}

std::vector<double> Autocovariance(absl::Span<const double> values, int max_lag,
                                   LagNormalization normalization) {
  if (values.empty() || max_lag < 0) return {};
  const std::vector<double> centered = Centered(values);
  return Autocorrelation(centered, max_lag, normalization);
}

std::vector<double> NormalizedAutocovariance(absl::Span<const double> values,
                                             int max_lag) {
  std::vector<double> c = Autocovariance(values, max_lag);
  if (c.empty() || !(c[0] > 0)) return {};
  const double c0 = c[0];
  for (double& v : c) v /= c0;
  return c;
}

StationarityCheck CheckStationarity(absl::Span<const double> values,
                                    int segments, int max_lag) {
  StationarityCheck check;
  max_lag = std::max(max_lag, 1);
  const size_t min_length = 2 * static_cast<size_t>(max_lag + 1);
  while (segments >= 2 && values.size() / segments < min_length) --segments;
  if (segments < 2 || values.empty()) return check;
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  const double range = *hi - *lo;
  if (!(range > 0)) return check;

  const std::vector<double> rho = NormalizedAutocovariance(values, max_lag);
  const std::vector<double> centered = Centered(values);
  const size_t length = values.size() / segments;
  check.defined = true;
  check.segments = segments;
  for (int k = 0; k < segments; ++k) {
    const auto segment =
        absl::MakeConstSpan(values).subspan(k * length, length);
    // Segment mean relative to the whole mean, from the centred values.
    double sum = 0;
    for (size_t i = 0; i < length; ++i) sum += centered[k * length + i];
    check.mean_deviation =
        std::max(check.mean_deviation, std::abs(sum / length) / range);
    const std::vector<double> rho_k =
        NormalizedAutocovariance(segment, max_lag);
    if (rho_k.empty()) continue;
    for (int m = 1; m <= max_lag; ++m) {
      check.autocovariance_deviation =
          std::max(check.autocovariance_deviation, std::abs(rho_k[m] - rho[m]));
    }
  }
  return check;
}

double GaussianCorrelationFit::Evaluate(double m) const {
  return defined ? lambda * std::exp(-alpha * m * m) : 0.0;
}

GaussianCorrelationFit FitGaussianCorrelation(
    absl::Span<const double> normalized_autocovariance, int fit_lags) {
  GaussianCorrelationFit fit;
  const int lags = std::min<int>(fit_lags, normalized_autocovariance.size());
  // Weighted linear regression y = a + b u, u = m^2, y = log rho(m), weight
  // rho(m)^2.
  double sw = 0, su = 0, sy = 0, suu = 0, suy = 0;
  int count = 0;
  for (int m = 0; m < lags; ++m) {
    const double rho = normalized_autocovariance[m];
    if (!(rho > 0) || !std::isfinite(rho)) continue;
    const double w = rho * rho;
    const double u = static_cast<double>(m) * m;
    const double y = std::log(rho);
    sw += w;
    su += w * u;
    sy += w * y;
    suu += w * u * u;
    suy += w * u * y;
    ++count;
  }
  const double denom = sw * suu - su * su;
  if (count < 2 || !(denom > 0)) return fit;
  const double b = (sw * suy - su * sy) / denom;
  const double a = (sy - b * su) / sw;
  fit.defined = true;
  fit.lambda = std::exp(a);
  fit.alpha = -b;
  fit.points = count;
  double sq = 0;
  for (int m = 0; m < lags; ++m) {
    const double rho = normalized_autocovariance[m];
    if (!(rho > 0) || !std::isfinite(rho)) continue;
    const double r = std::log(rho) - (a + b * m * m);
    sq += r * r;
  }
  fit.rms_log_error = std::sqrt(sq / count);
  return fit;
}

}  // namespace mocast::metrics
