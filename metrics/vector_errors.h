// The instantaneous and vector errors of the seed's sections 6.1.2 to 6.1.4,
// for one sample n:
//
//   d(n)    = |theta(n) - theta'(n)|                               (6-7)
//   d2(n)   = (theta(n) - theta'(n))^2                             (6-8)
//   w_i(n)  = (1/K) sum_j a_j (theta_j(n) - theta'_j(n))^2 / b_j^2  (6-9)
//   m_i(n)  = max_j a_j |theta_j(n) - theta'_j(n)| / b_j            (6-10)
//   W_i     = (1/N) sum_n w_i(n)                                   (6-11)
//   p_i(n)  = (1/K) sum_j a_j ||u_j(n) - u'_j(n)|| / b_j            (6-12)
//   eps_i(n)= (1/K) sum_j a_j (c_j(n) - c'_j(n))^2 / b_j^2          (6-14)
//
// over the K DOFs (6-9, 6-10), joints (6-12) or configuration vector
// components (6-14) of a group i. The functions take the already-formed
// differences (use DofDifference of error_measures.h, so rotation DOFs are
// wrapped), the weights a and the normalisers b; the clip-level defaults
// (a = 1, b = the DOF's range; b = 1 for positions) live in clip_quality.h.
//
// Pure functions; thread-safe. Preconditions (checked with a debug assert
// only, as these run per frame): the spans have equal sizes and every b is
// positive. An empty vector gives 0.
#ifndef MOCAST_METRICS_VECTOR_ERRORS_H_
#define MOCAST_METRICS_VECTOR_ERRORS_H_

#include <span>

#include "Eigen/Core"
#include "metrics/error_measures.h"

namespace mocast::metrics {

// Eq. 6-7: |theta - theta'| (wrapped for rotations).
double InstantaneousDistance(double original, double approx, DofKind kind);

// Eq. 6-8: (theta - theta')^2 (wrapped for rotations).
double InstantaneousSquaredDistance(double original, double approx,
                                    DofKind kind);

// Eq. 6-9 (and 6-14, whose form is the same over a configuration vector):
// (1/K) sum_j a_j e_j^2 / b_j^2 for the differences e_j.
double WeightedVectorError(std::span<const double> differences,
                           std::span<const double> a,
                           std::span<const double> b);

// Eq. 6-10: max_j a_j |e_j| / b_j.
double MaxWeightedError(std::span<const double> differences,
                        std::span<const double> a, std::span<const double> b);

// Eq. 6-12: (1/K) sum_j a_j ||u_j - u'_j|| / b_j over K joint positions.
double JointPositionError(std::span<const Eigen::Vector3d> original,
                          std::span<const Eigen::Vector3d> approx,
                          std::span<const double> a, std::span<const double> b);

// Eq. 6-11 (and the sequence forms of the others): the mean of per-sample
// values; 0 for an empty sequence.
double SequenceMean(std::span<const double> per_sample);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_VECTOR_ERRORS_H_
