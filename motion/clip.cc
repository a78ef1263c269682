#include "motion/clip.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace mocast::motion {

absl::Status ValidateClip(const Clip& clip) {
  if (!std::isfinite(clip.sample_rate_hz) || clip.sample_rate_hz <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sample rate ", clip.sample_rate_hz, " Hz is not positive"));
  }
  if (clip.frames.cols() != clip.skeleton.num_channels()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "frames have ", clip.frames.cols(), " values; the skeleton has ",
        clip.skeleton.num_channels(), " channels"));
  }
  for (Eigen::Index f = 0; f < clip.frames.rows(); ++f) {
    for (Eigen::Index c = 0; c < clip.frames.cols(); ++c) {
      if (!std::isfinite(clip.frames(f, c))) {
        return absl::InvalidArgumentError(
            absl::StrCat("frame ", f, " channel ",
                         clip.skeleton.ChannelLabel(static_cast<int>(c)),
                         ": value is not finite"));
      }
    }
  }
  return absl::OkStatus();
}

}  // namespace mocast::motion
