#include "metrics/psd.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <unsupported/Eigen/FFT>

#include "absl/strings/str_cat.h"
#include "metrics/correlation.h"

namespace mocast::metrics {
namespace {

absl::Status CheckRate(double sample_rate_hz) {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sample rate must be finite and positive, got ", sample_rate_hz));
  }
  return absl::OkStatus();
}

bool IsPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

Psd MakeGrid(double sample_rate_hz, int fft_size) {
  Psd psd;
  psd.sample_rate_hz = sample_rate_hz;
  const int bins = fft_size / 2 + 1;
  psd.frequency_hz.resize(bins);
  for (int k = 0; k < bins; ++k) {
    psd.frequency_hz[k] = k * sample_rate_hz / fft_size;
  }
  psd.power.assign(bins, 0.0);
  return psd;
}

}  // namespace

std::string_view LagWindowName(LagWindow window) {
  switch (window) {
    case LagWindow::kBartlett:
      return "bartlett";
    case LagWindow::kHann:
      return "hann";
    case LagWindow::kParzen:
      return "parzen";
  }
  return "unknown";
}

double LagWindowWeight(LagWindow window, int m, int max_lag) {
  m = std::abs(m);
  if (max_lag < 0 || m > max_lag) return 0.0;
  const double x = static_cast<double>(m) / (max_lag + 1);
  switch (window) {
    case LagWindow::kBartlett:
      return 1.0 - x;
    case LagWindow::kHann:
      return 0.5 * (1.0 + std::cos(std::numbers::pi * x));
    case LagWindow::kParzen:
      if (x <= 0.5) return 1.0 - 6.0 * x * x + 6.0 * x * x * x;
      return 2.0 * (1.0 - x) * (1.0 - x) * (1.0 - x);
  }
  return 0.0;
}

int Psd::PeakIndex() const {
  if (power.empty()) return -1;
  return static_cast<int>(std::max_element(power.begin(), power.end()) -
                          power.begin());
}

std::vector<double> DecibelsBelowPeak(const Psd& psd, double floor_db) {
  std::vector<double> db(psd.power.size(), floor_db);
  const int peak = psd.PeakIndex();
  if (peak < 0 || !(psd.power[peak] > 0)) return db;
  const double ref = psd.power[peak];
  for (size_t k = 0; k < db.size(); ++k) {
    if (psd.power[k] > 0) {
      db[k] = std::max(floor_db, 10.0 * std::log10(psd.power[k] / ref));
    }
  }
  return db;
}

int ResolvedFftSize(const BlackmanTukeyOptions& options) {
  if (options.fft_size != 0) return options.fft_size;
  const int want = std::max(512, 4 * (std::max(options.max_lag, 0) + 1));
  int size = 1;
  while (size < want) size <<= 1;
  return size;
}

absl::StatusOr<Psd> BlackmanTukeyFromAutocovariance(
    absl::Span<const double> autocovariance, double sample_rate_hz,
    const BlackmanTukeyOptions& options) {
  if (absl::Status s = CheckRate(sample_rate_hz); !s.ok()) return s;
  if (autocovariance.empty()) {
    return absl::InvalidArgumentError("PSD of an empty autocovariance");
  }
  if (options.max_lag < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max lag must not be negative, got ", options.max_lag));
  }
  const int fft_size = ResolvedFftSize(options);
  if (!IsPowerOfTwo(fft_size) || fft_size <= 2 * options.max_lag) {
    return absl::InvalidArgumentError(
        absl::StrCat("FFT size ", fft_size, " must be a power of two larger ",
                     "than twice the max lag ", options.max_lag));
  }
  const int lags = std::min<int>(options.max_lag,
                                 static_cast<int>(autocovariance.size()) - 1);
  std::vector<double> windowed(fft_size, 0.0);
  for (int m = 0; m <= lags; ++m) {
    const double v =
        autocovariance[m] * LagWindowWeight(options.window, m, options.max_lag);
    windowed[m] = v;
    if (m > 0) windowed[fft_size - m] = v;
  }
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, windowed);
  Psd psd = MakeGrid(sample_rate_hz, fft_size);
  for (int k = 0; k < psd.bins(); ++k) {
    psd.power[k] = spectrum[k].real() / sample_rate_hz;
  }
  return psd;
}

absl::StatusOr<Psd> BlackmanTukeyPsd(absl::Span<const double> values,
                                     double sample_rate_hz,
                                     const BlackmanTukeyOptions& options) {
  if (values.empty()) return absl::InvalidArgumentError("PSD of no samples");
  if (options.max_lag < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max lag must not be negative, got ", options.max_lag));
  }
  const std::vector<double> c =
      Autocovariance(values, options.max_lag, LagNormalization::kBiased);
  return BlackmanTukeyFromAutocovariance(c, sample_rate_hz, options);
}

absl::StatusOr<ArModel> LevinsonDurbin(absl::Span<const double> autocorrelation,
                                       int order) {
  if (order < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("AR order must not be negative, got ", order));
  }
  if (autocorrelation.size() < static_cast<size_t>(order) + 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("AR(", order, ") needs ", order + 1,
                     " autocorrelation values, got ", autocorrelation.size()));
  }
  for (int m = 0; m <= order; ++m) {
    if (!std::isfinite(autocorrelation[m])) {
      return absl::InvalidArgumentError(
          absl::StrCat("autocorrelation r(", m, ") is not finite"));
    }
  }
  const double r0 = autocorrelation[0];
  if (!(r0 > 0)) {
    return absl::FailedPreconditionError(absl::StrCat(
        "r(0) = ", r0, ": a signal without power has no AR model"));
  }
  ArModel model;
  model.coefficients.assign(order, 0.0);
  model.reflection.assign(order, 0.0);
  std::vector<double>& a = model.coefficients;
  std::vector<double> previous(order, 0.0);
  double error = r0;
  // Relative floor below which the prediction is treated as perfect.
  const double perfect = r0 * 1e-14;
  for (int i = 1; i <= order; ++i) {
    if (error <= perfect) break;
    double acc = autocorrelation[i];
    for (int k = 1; k < i; ++k) acc -= a[k - 1] * autocorrelation[i - k];
    const double k_i = acc / error;
    if (std::abs(k_i) > 1.0 + 1e-12) {
      return absl::InvalidArgumentError(
          absl::StrCat("autocorrelation is not positive definite: reflection "
                       "coefficient k_",
                       i, " = ", k_i));
    }
    std::copy(a.begin(), a.begin() + i - 1, previous.begin());
    for (int k = 1; k < i; ++k)
      a[k - 1] = previous[k - 1] - k_i * previous[i - k - 1];
    a[i - 1] = k_i;
    model.reflection[i - 1] = k_i;
    error = std::max(0.0, error * (1.0 - k_i * k_i));
  }
  model.error_power = error;
  return model;
}

absl::StatusOr<ArModel> FitAr(absl::Span<const double> values, int order) {
  if (order < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("AR order must not be negative, got ", order));
  }
  if (values.size() <= static_cast<size_t>(order)) {
    return absl::InvalidArgumentError(
        absl::StrCat("AR(", order, ") needs more than ", order,
                     " samples, got ", values.size()));
  }
  const std::vector<double> r =
      Autocovariance(values, order, LagNormalization::kBiased);
  return LevinsonDurbin(r, order);
}

absl::StatusOr<Psd> ArPsd(const ArModel& model, double sample_rate_hz,
                          int fft_size) {
  if (absl::Status s = CheckRate(sample_rate_hz); !s.ok()) return s;
  const int order = static_cast<int>(model.coefficients.size());
  if (!IsPowerOfTwo(fft_size) || fft_size <= order || fft_size < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat("FFT size ", fft_size, " must be a power of two larger ",
                     "than the AR order ", order));
  }
  if (!std::isfinite(model.error_power) || model.error_power < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "AR error power ", model.error_power, " is not finite and >= 0"));
  }
  std::vector<double> polynomial(fft_size, 0.0);
  polynomial[0] = 1.0;
  for (int k = 0; k < order; ++k) polynomial[k + 1] = -model.coefficients[k];
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, polynomial);
  Psd psd = MakeGrid(sample_rate_hz, fft_size);
  for (int k = 0; k < psd.bins(); ++k) {
    const double gain =
        std::max(std::norm(spectrum[k]), std::numeric_limits<double>::min());
    psd.power[k] = model.error_power / sample_rate_hz / gain;
  }
  return psd;
}

absl::StatusOr<Psd> AveragePsd(absl::Span<const Psd> psds) {
  if (psds.empty()) return absl::InvalidArgumentError("average of no PSDs");
  Psd mean = psds[0];
  for (size_t i = 1; i < psds.size(); ++i) {
    if (psds[i].bins() != mean.bins() ||
        psds[i].sample_rate_hz != mean.sample_rate_hz) {
      return absl::InvalidArgumentError(
          absl::StrCat("PSD ", i, " has ", psds[i].bins(), " bins at ",
                       psds[i].sample_rate_hz, " Hz; PSD 0 has ", mean.bins(),
                       " bins at ", mean.sample_rate_hz, " Hz"));
    }
    for (int k = 0; k < mean.bins(); ++k) mean.power[k] += psds[i].power[k];
  }
  for (double& p : mean.power) p /= static_cast<double>(psds.size());
  return mean;
}

std::optional<double> CutoffFrequency(const Psd& psd, double db_below_peak) {
  const int peak = psd.PeakIndex();
  if (peak < 0 || !(psd.power[peak] > 0) || !std::isfinite(psd.power[peak])) {
    return std::nullopt;
  }
  const double threshold =
      psd.power[peak] * std::pow(10.0, -db_below_peak / 10);
  int j = psd.bins() - 1;
  while (j > peak && !(psd.power[j] >= threshold)) --j;
  if (j == psd.bins() - 1) return std::nullopt;
  const double p_j = psd.power[j];
  const double p_next = psd.power[j + 1];
  const double f_j = psd.frequency_hz[j];
  const double f_next = psd.frequency_hz[j + 1];
  if (!(p_next > 0)) return f_next;
  const double db_j = 10 * std::log10(p_j);
  const double db_next = 10 * std::log10(p_next);
  const double db_t = 10 * std::log10(threshold);
  if (!(db_j > db_next)) return f_j;
  const double t = std::clamp((db_j - db_t) / (db_j - db_next), 0.0, 1.0);
  return f_j + t * (f_next - f_j);
}

absl::StatusOr<Spectrogram> ShortTermPsd(absl::Span<const double> values,
                                         double sample_rate_hz,
                                         int segment_frames,
                                         const BlackmanTukeyOptions& options) {
  if (absl::Status s = CheckRate(sample_rate_hz); !s.ok()) return s;
  if (segment_frames < 2 ||
      static_cast<size_t>(segment_frames) > values.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("segment of ", segment_frames, " frames for a signal of ",
                     values.size(), " frames (need 2 .. the signal length)"));
  }
  if (options.max_lag < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max lag must not be negative, got ", options.max_lag));
  }
  BlackmanTukeyOptions segment_options = options;
  segment_options.fft_size = ResolvedFftSize(options);
  segment_options.max_lag = std::min(options.max_lag, segment_frames - 1);
  Spectrogram spectrogram;
  spectrogram.segment_duration_s = segment_frames / sample_rate_hz;
  const size_t count = values.size() / segment_frames;
  for (size_t s = 0; s < count; ++s) {
    auto psd =
        BlackmanTukeyPsd(values.subspan(s * segment_frames, segment_frames),
                         sample_rate_hz, segment_options);
    if (!psd.ok()) return psd.status();
    spectrogram.segment_start_s.push_back(s * segment_frames / sample_rate_hz);
    spectrogram.segments.push_back(*std::move(psd));
  }
  return spectrogram;
}

}  // namespace mocast::metrics
