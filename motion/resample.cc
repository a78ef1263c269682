#include "motion/resample.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "motion/angle.h"

namespace mocast::motion {

absl::StatusOr<Clip> Resample(const Clip& clip, double rate_hz) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("resample rate ", rate_hz, " Hz is not positive"));
  }
  if (clip.num_frames() == 0 || clip.sample_rate_hz <= 0) {
    return absl::InvalidArgumentError("cannot resample an empty clip");
  }
  const double span_s = (clip.num_frames() - 1) / clip.sample_rate_hz;
  // A small tolerance keeps the last frame when the span is a whole number
  // of output periods up to rounding.
  const int64_t out_frames =
      static_cast<int64_t>(std::floor(span_s * rate_hz + 1e-9)) + 1;
  Clip out;
  out.skeleton = clip.skeleton;
  out.sample_rate_hz = rate_hz;
  out.frames.resize(out_frames, clip.num_channels());
  const int last = clip.num_frames() - 1;
  for (int64_t k = 0; k < out_frames; ++k) {
    const double position = k * clip.sample_rate_hz / rate_hz;
    int i = static_cast<int>(std::floor(position));
    if (i >= last) i = std::max(last - 1, 0);
    const double t = last == 0 ? 0.0 : std::min(position - i, 1.0);
    const int j = std::min(i + 1, last);
    for (int c = 0; c < clip.num_channels(); ++c) {
      const double a = clip.frames(i, c);
      const double b = clip.frames(j, c);
      const double delta = IsRotation(clip.skeleton.channel(c).type)
                               ? WrappedDifference(b, a)
                               : b - a;
      out.frames(k, c) = a + t * delta;
    }
  }
  return out;
}

}  // namespace mocast::motion
