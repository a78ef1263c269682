// Probability density estimates of seed 5.2.3: the histogram of a DOF's
// values (Figure 5-6), of first differences pooled over a group (Figure 5-7)
// with its maximum-likelihood Laplace fit, and the joint histogram of two
// DOFs (Figures 5-9 to 5-11).
//
// Bins are equal-width over [lo, hi]; bin i covers [lo + i w, lo + (i+1) w),
// the last bin also takes values equal to hi; values outside [lo, hi] (and
// NaN) are counted in `outside` and in no bin. Densities are counts divided
// by (total samples x bin width), so the bins of a histogram whose range
// holds every value integrate to 1.
//
// All functions are pure and thread-compatible.
#ifndef MOCAST_METRICS_HISTOGRAM_H_
#define MOCAST_METRICS_HISTOGRAM_H_

#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace mocast::metrics {

struct Histogram {
  double lo = 0;
  double hi = 0;
  std::vector<int> counts;
  int total = 0;    // all samples, inside and outside [lo, hi]
  int outside = 0;  // samples in no bin

  int bins() const { return static_cast<int>(counts.size()); }
  double bin_width() const { return (hi - lo) / counts.size(); }
  double BinCenter(int i) const { return lo + (i + 0.5) * bin_width(); }
  // counts[i] / (total * bin_width); 0 when there are no samples.
  double Density(int i) const;
};

// InvalidArgument unless bins >= 1 and lo < hi are finite.
absl::StatusOr<Histogram> MakeHistogram(absl::Span<const double> values,
                                        int bins, double lo, double hi);

// A histogram over [min, max] of the values. A constant (or single) value v
// gets the range [v - 0.5, v + 0.5] so the one bin holding it has a width.
// InvalidArgument for an empty input, bins < 1 or a non-finite value.
absl::StatusOr<Histogram> MakeHistogram(absl::Span<const double> values,
                                        int bins);

// Joint histogram of pairs (x[n], y[n]); counts are row-major with x the
// column: counts[iy * x_bins + ix]. A pair outside either range is outside.
struct Histogram2D {
  double x_lo = 0, x_hi = 0, y_lo = 0, y_hi = 0;
  int x_bins = 0, y_bins = 0;
  std::vector<int> counts;
  int total = 0;
  int outside = 0;

  int Count(int ix, int iy) const { return counts[iy * x_bins + ix]; }
  // Count / (total * bin area); 0 when there are no samples.
  double Density(int ix, int iy) const;
};

// InvalidArgument when x and y differ in length, a bin count is < 1 or a
// range is empty or not finite.
absl::StatusOr<Histogram2D> MakeHistogram2D(absl::Span<const double> x,
                                            absl::Span<const double> y,
                                            int x_bins, int y_bins, double x_lo,
                                            double x_hi, double y_lo,
                                            double y_hi);

// The median (the mean of the two middle values for an even count). NaN for
// an empty input.
double Median(absl::Span<const double> values);

// Maximum-likelihood Laplace fit p(x) = exp(-|x - location| / scale) / (2
// scale): location = the median, scale b = mean |x - median|.
struct LaplaceFit {
  bool defined = false;  // false: no samples, or all equal (b = 0)
  double location = 0;
  double scale = 0;

  // The fitted density at x; 0 when not defined.
  double Density(double x) const;
};

LaplaceFit FitLaplace(absl::Span<const double> values);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_HISTOGRAM_H_
