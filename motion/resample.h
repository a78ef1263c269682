// Resampling of a clip to another frame rate by linear interpolation in time.
// Rotation channels interpolate along the wrapped (shortest) difference, so an
// angle crossing +-180 does not sweep the long way round.
#ifndef MOCAST_MOTION_RESAMPLE_H_
#define MOCAST_MOTION_RESAMPLE_H_

#include "absl/status/statusor.h"
#include "motion/clip.h"

namespace mocast::motion {

// Output frame k is at time k / rate_hz, for every k with that time within
// the input's span [0, (N-1) / input rate]. Downsampling first low-pass
// filters each channel (zero-phase windowed sinc at 90 % of the new Nyquist
// frequency) so that the input's content above it does not alias into the
// band. Output rotations are wrapped to [-180, 180). InvalidArgument for a
// rate that is not positive or an empty clip.
absl::StatusOr<Clip> Resample(const Clip& clip, double rate_hz);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_RESAMPLE_H_
