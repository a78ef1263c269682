#include "motion/synthetic.h"

#include <cmath>
#include <numbers>

namespace mocast::motion {

namespace {

double Phi(double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); }
double Pdf(double z) {
  return std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::numbers::pi);
}

// Mean and standard deviation of N(mu, s^2) clipped to [lo, hi].
void ClippedMoments(double mu, double s, double lo, double hi, double* mean,
                    double* stddev) {
  const double a = (lo - mu) / s;
  const double b = (hi - mu) / s;
  const double pa = Phi(a), pb = Phi(b), da = Pdf(a), db = Pdf(b);
  const double inside = pb - pa;
  const double m1 = lo * pa + hi * (1 - pb) + mu * inside + s * (da - db);
  const double m2 = lo * lo * pa + hi * hi * (1 - pb) +
                    (mu * mu + s * s) * inside + 2 * mu * s * (da - db) +
                    s * s * (a * da - b * db);
  *mean = m1;
  *stddev = std::sqrt(std::max(m2 - m1 * m1, 0.0));
}

// The unclipped mean and deviation whose clipped moments are the table's, so
// that clipping to [min, max] does not bias the generated statistics.
DofStatistics Precompensate(const DofStatistics& target) {
  DofStatistics out = target;
  if (target.stddev <= 0 || target.max <= target.min) return out;
  for (int iteration = 0; iteration < 100; ++iteration) {
    double mean = 0, stddev = 0;
    ClippedMoments(out.mean, out.stddev, target.min, target.max, &mean,
                   &stddev);
    out.mean += target.mean - mean;
    if (stddev > 0) out.stddev *= target.stddev / stddev;
    // Beyond about 3x the clipped distribution saturates; stop growing.
    out.stddev = std::min(out.stddev, 3.0 * (target.max - target.min));
  }
  return out;
}

}  // namespace

SyntheticSource::SyntheticSource(MotionType type, uint64_t seed)
    : state_(seed) {
  const double alpha = ThesisAlpha(type);
  // h(k) = exp(-2 alpha k^2) has autocorrelation ~ exp(-alpha m^2).
  const double sigma = 1.0 / (2.0 * std::sqrt(alpha));
  const int half = static_cast<int>(std::ceil(4.0 * sigma));
  double energy = 0;
  for (int k = -half; k <= half; ++k) {
    kernel_.push_back(std::exp(-2.0 * alpha * k * k));
    energy += kernel_.back() * kernel_.back();
  }
  for (double& h : kernel_) h /= std::sqrt(energy);

  for (const DofStatistics& s : ThesisStatistics(type)) {
    stats_.push_back(Precompensate(s));
    stats_.back().min = s.min;
    stats_.back().max = s.max;
  }
  history_.resize(stats_.size() * kernel_.size());
  for (double& w : history_) w = NextGaussian();
}

double SyntheticSource::NextGaussian() {
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  auto next_uniform = [this] {
    // splitmix64, then the top 53 bits as a double in (0, 1).
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
  };
  const double u1 = next_uniform();
  const double u2 = next_uniform();
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2.0 * std::numbers::pi * u2);
  has_spare_ = true;
  return r * std::cos(2.0 * std::numbers::pi * u2);
}

void SyntheticSource::NextFrame(double* out) {
  const size_t taps = kernel_.size();
  head_ = (head_ + 1) % taps;
  for (size_t c = 0; c < stats_.size(); ++c) {
    double* ring = &history_[c * taps];
    ring[head_] = NextGaussian();
    const DofStatistics& s = stats_[c];
    if (s.stddev <= 0) {
      out[c] = s.mean;
      continue;
    }
    // Convolution over the ring, newest sample first.
    double acc = 0;
    size_t i = head_;
    for (size_t k = 0; k < taps; ++k) {
      acc += kernel_[k] * ring[i];
      i = (i == 0) ? taps - 1 : i - 1;
    }
    out[c] = std::clamp(s.mean + s.stddev * acc, s.min, s.max);
  }
}

Clip SyntheticSource::Generate(int frames) {
  Clip clip;
  clip.skeleton = skeleton();
  clip.sample_rate_hz = kSampleRateHz;
  clip.frames.resize(frames, clip.skeleton.num_channels());
  for (int f = 0; f < frames; ++f) NextFrame(clip.frames.row(f).data());
  return clip;
}

}  // namespace mocast::motion
