#include "metrics/histogram.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace mocast::metrics {
namespace {

absl::Status CheckRange(int bins, double lo, double hi, const char* axis) {
  if (bins < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(axis, "histogram needs at least 1 bin, got ", bins));
  }
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi)) {
    return absl::InvalidArgumentError(absl::StrCat(
        axis, "histogram range [", lo, ", ", hi, "] is empty or not finite"));
  }
  return absl::OkStatus();
}

// The bin of v in [lo, hi] (hi itself in the last bin), or -1 outside.
int BinIndex(double v, int bins, double lo, double hi) {
  if (!(v >= lo && v <= hi)) return -1;
  const int i = static_cast<int>((v - lo) / (hi - lo) * bins);
  return std::min(i, bins - 1);
}

}  // namespace

double Histogram::Density(int i) const {
  if (total == 0) return 0.0;
  return counts[i] / (static_cast<double>(total) * bin_width());
}

absl::StatusOr<Histogram> MakeHistogram(absl::Span<const double> values,
                                        int bins, double lo, double hi) {
  if (absl::Status s = CheckRange(bins, lo, hi, ""); !s.ok()) return s;
  Histogram h;
  h.lo = lo;
  h.hi = hi;
  h.counts.assign(bins, 0);
  h.total = static_cast<int>(values.size());
  for (double v : values) {
    const int i = BinIndex(v, bins, lo, hi);
    if (i < 0) {
      ++h.outside;
    } else {
      ++h.counts[i];
    }
  }
  return h;
}

absl::StatusOr<Histogram> MakeHistogram(absl::Span<const double> values,
                                        int bins) {
  if (values.empty()) {
    return absl::InvalidArgumentError("histogram of no values");
  }
  double lo = std::numeric_limits<double>::infinity();
  double hi = -lo;
  for (double v : values) {
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(
          absl::StrCat("histogram value ", v, " is not finite"));
    }
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!(lo < hi)) {
    lo -= 0.5;
    hi += 0.5;
  }
  return MakeHistogram(values, bins, lo, hi);
}

double Histogram2D::Density(int ix, int iy) const {
  if (total == 0) return 0.0;
  const double area = (x_hi - x_lo) / x_bins * ((y_hi - y_lo) / y_bins);
  return Count(ix, iy) / (static_cast<double>(total) * area);
}

absl::StatusOr<Histogram2D> MakeHistogram2D(absl::Span<const double> x,
                                            absl::Span<const double> y,
                                            int x_bins, int y_bins, double x_lo,
                                            double x_hi, double y_lo,
                                            double y_hi) {
  if (x.size() != y.size()) {
    return absl::InvalidArgumentError(absl::StrCat("joint histogram of ",
                                                   x.size(), " x values and ",
                                                   y.size(), " y values"));
  }
  if (absl::Status s = CheckRange(x_bins, x_lo, x_hi, "x "); !s.ok()) return s;
  if (absl::Status s = CheckRange(y_bins, y_lo, y_hi, "y "); !s.ok()) return s;
  Histogram2D h;
  h.x_lo = x_lo;
  h.x_hi = x_hi;
  h.y_lo = y_lo;
  h.y_hi = y_hi;
  h.x_bins = x_bins;
  h.y_bins = y_bins;
  h.counts.assign(static_cast<size_t>(x_bins) * y_bins, 0);
  h.total = static_cast<int>(x.size());
  for (size_t n = 0; n < x.size(); ++n) {
    const int ix = BinIndex(x[n], x_bins, x_lo, x_hi);
    const int iy = BinIndex(y[n], y_bins, y_lo, y_hi);
    if (ix < 0 || iy < 0) {
      ++h.outside;
    } else {
      ++h.counts[static_cast<size_t>(iy) * x_bins + ix];
    }
  }
  return h;
}

double Median(absl::Span<const double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> v(values.begin(), values.end());
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return lower + (upper - lower) / 2;
}

double LaplaceFit::Density(double x) const {
  if (!defined) return 0.0;
  return std::exp(-std::abs(x - location) / scale) / (2 * scale);
}

LaplaceFit FitLaplace(absl::Span<const double> values) {
  LaplaceFit fit;
  if (values.empty()) return fit;
  const double median = Median(values);
  double sum = 0;
  for (double v : values) sum += std::abs(v - median);
  const double scale = sum / values.size();
  if (!(scale > 0) || !std::isfinite(scale)) return fit;
  fit.defined = true;
  fit.location = median;
  fit.scale = scale;
  return fit;
}

}  // namespace mocast::metrics
