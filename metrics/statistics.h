// Per-DOF summary statistics of the seed's chapter 5: the minimum, maximum,
// range, mean (eq. 5-4) and standard deviation (the square root of eq. 5-5)
// of Tables 5-2 and 5-3, the usable resolution in bits of Table 5-4 (eqs. 5-1
// to 5-3), and the first-difference signal d(n) = theta(n) - theta(n-1) whose
// PDF is Figure 5-7.
//
// Resolution. Eq. 5-1 gives the usable bits of a position DOF of range R
// measured by a 16-bit sensor spanning 6 m with noise sigma:
//   N_p = 16 - (N_h + N_r)
//       = 16 - (log2(65536 sigma / 6) + log2(6 / R))
//       = 16 - (16 + log2(sigma / 6) + log2(6 / R))
//       = -log2(sigma / R) = log2(R / sigma).
// The sensor's span cancels, so eq. 5-2 (angles, 360 degree span) and eq. 5-3
// (glove, 8 bits over a 70 degree flexure, with R = 70) reduce to the same
// log2(R / sigma). The result is capped at the hardware's bits (a sensor
// cannot resolve more than it outputs: 16 for the body sensors, 8 for the
// glove) and floored at 0; a DOF with range 0 has 0 bits.
//
// All functions are pure and thread-compatible.
#ifndef MOCAST_METRICS_STATISTICS_H_
#define MOCAST_METRICS_STATISTICS_H_

#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "motion/joint_group.h"
#include "motion/skeleton.h"

namespace mocast::metrics {

// The columns of Tables 5-2 and 5-3 for one DOF.
struct DofSummary {
  int count = 0;  // number of samples N
  double min = 0;
  double max = 0;
  double range = 0;   // max - min
  double mean = 0;    // eq. 5-4
  double stddev = 0;  // sqrt of eq. 5-5, the population form (1/N)
};

// Summarises `values` as they are (rotations are not unwrapped: the tables
// report the values the device output). The mean is accumulated relative to
// the first value, so a constant signal has exactly its value as mean and a
// standard deviation of exactly 0. An empty input gives all zeros.
DofSummary Summarize(absl::Span<const double> values);

// Noise model and hardware resolution for Table 5-4.
struct ResolutionParams {
  // Noise standard deviation of a body rotation DOF, degrees (seed 5.2.2).
  double angle_sigma_deg = 0.03;
  // Noise standard deviation of a position DOF, in skeleton units: 0.5 mm
  // when the unit is the metre (as in the seed's tables); for skeletons in
  // centimetres or inches scale it accordingly.
  double position_sigma = 0.0005;
  // Noise standard deviation of a glove (finger) DOF, degrees. The seed's
  // Table 5-4 (typically 6 bits over 70 degrees) implies about 1.1 degree;
  // the default keeps the body sensors' value, so the 8-bit cap decides.
  double glove_sigma_deg = 0.03;
  int body_bits = 16;  // electromagnetic sensors
  int glove_bits = 8;  // data glove
};

// InvalidArgument unless every sigma is finite and positive and the bit
// counts are in [1, 64].
absl::Status ValidateResolutionParams(const ResolutionParams& params);

// True for the groups measured by the glove: left_hand and right_hand.
bool IsGloveGroup(motion::JointGroup group);

// The noise sigma and hardware bits that apply to a DOF of `type` in `group`.
double NoiseSigma(const ResolutionParams& params, motion::ChannelType type,
                  motion::JointGroup group);
int HardwareBits(const ResolutionParams& params, motion::JointGroup group);

// log2(range / noise_sigma) clamped to [0, hardware_bits]: fractional bits.
// 0 when the range is still (motion::IsStill: below motion::kStillRange, or
// NaN); hardware_bits when noise_sigma <= 0.
double ResolutionBits(double range, double noise_sigma, int hardware_bits);

// First differences d(n) = x(n+1) - x(n), N - 1 values (none for N <= 1).
// With `rotation` every difference is motion::WrappedDifference, so a step
// from 179 to -179 degrees is +2.
std::vector<double> FirstDifferences(absl::Span<const double> values,
                                     bool rotation);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_STATISTICS_H_
