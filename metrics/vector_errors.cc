#include "metrics/vector_errors.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace mocast::metrics {

double InstantaneousDistance(double original, double approx, DofKind kind) {
  return std::abs(DofDifference(original, approx, kind));
}

double InstantaneousSquaredDistance(double original, double approx,
                                    DofKind kind) {
  const double e = DofDifference(original, approx, kind);
  return e * e;
}

double WeightedVectorError(std::span<const double> differences,
                           std::span<const double> a,
                           std::span<const double> b) {
  assert(differences.size() == a.size() && differences.size() == b.size());
  if (differences.empty()) return 0.0;
  double sum = 0.0;
  for (size_t j = 0; j < differences.size(); ++j) {
    const double normalised = differences[j] / b[j];
    sum += a[j] * normalised * normalised;
  }
  return sum / static_cast<double>(differences.size());
}

double MaxWeightedError(std::span<const double> differences,
                        std::span<const double> a, std::span<const double> b) {
  assert(differences.size() == a.size() && differences.size() == b.size());
  double max = 0.0;
  for (size_t j = 0; j < differences.size(); ++j) {
    max = std::max(max, a[j] * std::abs(differences[j]) / b[j]);
  }
  return max;
}

double JointPositionError(std::span<const Eigen::Vector3d> original,
                          std::span<const Eigen::Vector3d> approx,
                          std::span<const double> a,
                          std::span<const double> b) {
  assert(original.size() == approx.size() && original.size() == a.size() &&
         original.size() == b.size());
  if (original.empty()) return 0.0;
  double sum = 0.0;
  for (size_t j = 0; j < original.size(); ++j) {
    sum += a[j] * (original[j] - approx[j]).norm() / b[j];
  }
  return sum / static_cast<double>(original.size());
}

double SequenceMean(std::span<const double> per_sample) {
  if (per_sample.empty()) return 0.0;
  double sum = 0.0;
  for (double value : per_sample) sum += value;
  return sum / static_cast<double>(per_sample.size());
}

}  // namespace mocast::metrics
