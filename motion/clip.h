// Clip: a skeleton, a sample rate and its frames (one row per frame, one
// column per channel in skeleton order; positions in skeleton units,
// rotations in degrees). A plain value type.
#ifndef MOCAST_MOTION_CLIP_H_
#define MOCAST_MOTION_CLIP_H_

#include "Eigen/Core"
#include "absl/status/status.h"
#include "motion/skeleton.h"

namespace mocast::motion {

using FrameMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Clip {
  Skeleton skeleton;
  double sample_rate_hz = 0.0;
  FrameMatrix frames;  // num_frames x skeleton.num_channels()

  int num_frames() const { return static_cast<int>(frames.rows()); }
  int num_channels() const { return skeleton.num_channels(); }
  double duration_s() const {
    return sample_rate_hz > 0 ? num_frames() / sample_rate_hz : 0.0;
  }
};

// InvalidArgument unless the rate is finite and positive, the column count is
// the channel count and every value is finite (naming the first bad frame and
// channel).
absl::Status ValidateClip(const Clip& clip);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_CLIP_H_
