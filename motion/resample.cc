#include "motion/resample.h"

#include <cmath>
#include <numbers>
#include <vector>

#include "absl/strings/str_cat.h"
#include "motion/angle.h"

namespace mocast::motion {

namespace {

// A zero-phase low-pass FIR (windowed sinc, Hamming) with its cut-off at
// `cutoff` cycles per input sample, about 4 cut-off periods each side.
std::vector<double> LowPassKernel(double cutoff) {
  const int half = static_cast<int>(std::ceil(4.0 / cutoff));
  std::vector<double> h(2 * half + 1);
  double sum = 0;
  for (int k = -half; k <= half; ++k) {
    const double x = 2.0 * cutoff * k;
    const double sinc =
        k == 0 ? 1.0 : std::sin(std::numbers::pi * x) / (std::numbers::pi * x);
    const double window =
        0.54 + 0.46 * std::cos(std::numbers::pi * k / (half + 1));
    h[k + half] = 2.0 * cutoff * sinc * window;
    sum += h[k + half];
  }
  for (double& v : h) v /= sum;  // unit gain at 0 Hz
  return h;
}

}  // namespace

absl::StatusOr<Clip> Resample(const Clip& clip, double rate_hz) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("resample rate ", rate_hz, " Hz is not positive"));
  }
  if (clip.num_frames() == 0 || clip.sample_rate_hz <= 0) {
    return absl::InvalidArgumentError("cannot resample an empty clip");
  }
  const int n = clip.num_frames();
  const double span_s = (n - 1) / clip.sample_rate_hz;
  // A small tolerance keeps the last frame when the span is a whole number
  // of output periods up to rounding.
  const int64_t out_frames =
      static_cast<int64_t>(std::floor(span_s * rate_hz + 1e-9)) + 1;
  // Downsampling: low-pass at 90 % of the new Nyquist frequency first, so
  // that content above it does not fold into the band.
  std::vector<double> kernel;
  if (rate_hz < clip.sample_rate_hz) {
    kernel = LowPassKernel(0.45 * rate_hz / clip.sample_rate_hz);
  }
  const int half = static_cast<int>(kernel.size() / 2);

  Clip out;
  out.skeleton = clip.skeleton;
  out.sample_rate_hz = rate_hz;
  out.frames.resize(out_frames, clip.num_channels());
  std::vector<double> x(n), filtered(n);
  for (int c = 0; c < clip.num_channels(); ++c) {
    // Rotations are unwrapped (cumulative wrapped differences) so that
    // filtering and interpolation never sweep the long way round.
    const bool rotation = IsRotation(clip.skeleton.channel(c).type);
    x[0] = clip.frames(0, c);
    for (int i = 1; i < n; ++i) {
      x[i] = rotation ? x[i - 1] + WrappedDifference(clip.frames(i, c),
                                                     clip.frames(i - 1, c))
                      : clip.frames(i, c);
    }
    if (kernel.empty()) {
      filtered = x;
    } else {
      for (int i = 0; i < n; ++i) {
        double acc = 0;
        for (int k = -half; k <= half; ++k) {
          acc += kernel[k + half] * x[std::clamp(i + k, 0, n - 1)];
        }
        filtered[i] = acc;
      }
    }
    for (int64_t k = 0; k < out_frames; ++k) {
      const double position = k * clip.sample_rate_hz / rate_hz;
      const int i = std::min(static_cast<int>(std::floor(position)), n - 1);
      const int j = std::min(i + 1, n - 1);
      const double t = std::min(position - i, 1.0);
      const double v = filtered[i] + t * (filtered[j] - filtered[i]);
      out.frames(k, c) = rotation ? WrapAngle(v) : v;
    }
  }
  return out;
}

}  // namespace mocast::motion
