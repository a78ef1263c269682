// SyntheticSource: motion for the thesis skeleton where each DOF is an
// independent stationary Gaussian process with the mean and standard
// deviation of Table 5-2/5-3 and autocorrelation (of the zero-mean part)
// phi(m) = sigma^2 exp(-alpha m^2) (eq. 5-8), clipped to the table's min and
// max, at 30 Hz.
//
// The process is white Gaussian noise through a Gaussian FIR kernel
// h(k) ~ exp(-2 alpha k^2) (the autocorrelation of a Gaussian kernel is a
// Gaussian of twice the variance), normalised to unit energy. The noise comes
// from a fixed 64-bit generator, so a seed gives the same frames on every
// platform. Not thread-safe; one source per thread.
#ifndef MOCAST_MOTION_SYNTHETIC_H_
#define MOCAST_MOTION_SYNTHETIC_H_

#include <cstdint>
#include <vector>

#include "motion/clip.h"
#include "motion/thesis_skeleton.h"

namespace mocast::motion {

class SyntheticSource {
 public:
  static constexpr double kSampleRateHz = 30.0;

  SyntheticSource(MotionType type, uint64_t seed);
  SyntheticSource(const SyntheticSource&) = delete;
  SyntheticSource& operator=(const SyntheticSource&) = delete;

  const Skeleton& skeleton() const { return ThesisSkeleton(); }

  // Writes the next frame: skeleton().num_channels() values.
  void NextFrame(double* out);

  // The next `frames` frames as a clip.
  Clip Generate(int frames);

 private:
  double NextGaussian();

  std::vector<DofStatistics> stats_;
  std::vector<double> kernel_;   // 2K+1 taps
  std::vector<double> history_;  // channels x kernel size, ring buffer
  size_t head_ = 0;              // ring position of the newest noise
  uint64_t state_;               // splitmix64 state
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_SYNTHETIC_H_
