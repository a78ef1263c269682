// codec_oracle: where the rate controller's loss goes, for one clip and
// mode. Codes the clip at every fourth fixed quantizer index and records per
// calendar second the packet bits and the second's share of the stream's
// VMSE (the band-weighted error signal of each rotation DOF, eq. 6-15,
// squared and summed over the second's frames, over N). An intra frame
// starts every second and the models restart there, so the seconds are
// nearly independent and can be mixed: one index per second. Then, per
// target, the rate relative to the fixed-quantizer curve at the same stream
// VPSNR (log-rate interpolation; 1 = no loss) of
//  - oracle:   one index per second, chosen knowing every second in advance
//              (minimum distortion + lambda * bits with every second after
//              the first two within +-25 % of the target, lambda setting the
//              mean after the first second on the target);
//  - free:     the same without the 25 % rule;
//  - previous: one index per second, the one at which the previous second
//              would have spent this one's budget (the best a per-second
//              plan from the last second can do), and how many seconds it
//              leaves outside 25 %;
//  - encoder:  mocast's rate control;
//  - its seconds: one index per second spending the encoder's bits of that
//              second (distortion interpolated on log bits between grid
//              indices): encoder / its seconds is what the index moving
//              within seconds costs.
//   codec_oracle CLIP.bvh MODE [--resample HZ] TARGET...
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "bench/mocast_codec_runner.h"
#include "codec/group_coder_shared.h"
#include "metrics/error_measures.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/still.h"

namespace mocast {
namespace {

// One fixed-quantizer run.
struct Point {
  std::vector<double> bits;  // per second
  std::vector<double> dist;  // per second
  double bps = 0;
  double vpsnr = 0;
};

class Seconds {
 public:
  Seconds(int frames, double hz) : hz_(hz) {
    const double duration = frames / hz;
    count_ = std::max(1, static_cast<int>(std::ceil(duration - 1e-9)));
    length_.assign(count_, 1.0);
    length_.back() = duration - (count_ - 1);
    duration_ = duration;
  }
  int count() const { return count_; }
  double length(int s) const { return length_[s]; }
  double duration() const { return duration_; }
  int Of(int frame) const {
    return std::min(count_ - 1,
                    static_cast<int>(std::floor(frame / hz_ + 1e-9)));
  }
  // Seconds that hold the +-25 % promise: whole ones after the first two.
  bool Promised(int s) const { return s >= 2 && length_[s] > 0.999; }

 private:
  double hz_;
  int count_ = 0;
  double duration_ = 0;
  std::vector<double> length_;
};

double Vpsnr(double dist, double sum_sq_range) {
  return dist > 0 ? 10 * std::log10(sum_sq_range / dist)
                  : std::numeric_limits<double>::infinity();
}

// The fixed-quantizer rate at `vpsnr` (log-rate interpolation), or nan.
double RateAt(const std::vector<Point>& curve, double vpsnr) {
  for (size_t i = 0; i + 1 < curve.size(); ++i) {
    const Point& a = curve[i];
    const Point& b = curve[i + 1];
    if (vpsnr < std::min(a.vpsnr, b.vpsnr) ||
        vpsnr > std::max(a.vpsnr, b.vpsnr) || a.vpsnr == b.vpsnr) {
      continue;
    }
    const double t = (vpsnr - a.vpsnr) / (b.vpsnr - a.vpsnr);
    return std::exp(std::log(a.bps) + t * (std::log(b.bps) - std::log(a.bps)));
  }
  return std::nan("");
}

struct Mix {
  double bits = 0;
  double bits_after_1s = 0;
  double dist = 0;
  int outside = 0;  // promised seconds outside +-25 %
  int promised = 0;
  bool feasible = true;
};

void Add(const Point& p, int s, double target, const Seconds& seconds,
         Mix* mix) {
  mix->bits += p.bits[s];
  if (s >= 1) mix->bits_after_1s += p.bits[s];
  mix->dist += p.dist[s];
  if (seconds.Promised(s)) {
    ++mix->promised;
    if (std::abs(p.bits[s] / target - 1) > 0.25) ++mix->outside;
  }
}

// Per second the index minimising dist + lambda * bits (within 25 % of the
// target where promised, if `constrained` and some index is).
Mix Choose(const std::vector<Point>& curve, const Seconds& seconds,
           double target, double lambda, bool constrained) {
  Mix mix;
  for (int s = 0; s < seconds.count(); ++s) {
    const double want = target * seconds.length(s);
    int best = -1;
    double best_cost = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < curve.size(); ++i) {
      const double b = curve[i].bits[s];
      if (constrained && seconds.Promised(s) &&
          (b < 0.75 * want || b > 1.25 * want)) {
        continue;
      }
      const double cost = curve[i].dist[s] + lambda * b;
      if (cost < best_cost) best_cost = cost, best = static_cast<int>(i);
    }
    if (best < 0) {  // nothing within 25 %: the nearest in rate
      mix.feasible = false;
      double nearest = std::numeric_limits<double>::infinity();
      for (size_t i = 0; i < curve.size(); ++i) {
        const double d =
            std::abs(std::log(std::max(curve[i].bits[s], 1.0) / want));
        if (d < nearest) nearest = d, best = static_cast<int>(i);
      }
    }
    Add(curve[best], s, target, seconds, &mix);
  }
  return mix;
}

// Choose with lambda set (bisection on log lambda) so that the mean after
// the first second is the target.
Mix Oracle(const std::vector<Point>& curve, const Seconds& seconds,
           double target, bool constrained) {
  double lo = -40, hi = 10;
  Mix mix;
  for (int it = 0; it < 80; ++it) {
    const double mid = 0.5 * (lo + hi);
    mix = Choose(curve, seconds, target, std::exp(mid), constrained);
    const double mean =
        mix.bits_after_1s / std::max(1e-9, seconds.duration() - 1);
    (mean > target ? lo : hi) = mid;
  }
  return mix;
}

// Per second the index at which the previous second (the first: itself)
// would have spent this second's budget, less half the overspend so far.
Mix FromPrevious(const std::vector<Point>& curve, const Seconds& seconds,
                 double target) {
  Mix mix;
  double debt = 0;
  for (int s = 0; s < seconds.count(); ++s) {
    const int ref = std::max(s - 1, 0);
    const double want =
        std::max(0.2 * target, target * seconds.length(s) - 0.5 * debt);
    size_t best = 0;
    double nearest = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < curve.size(); ++i) {
      const double b =
          curve[i].bits[ref] / seconds.length(ref) * seconds.length(s);
      const double d = std::abs(std::log(std::max(b, 1.0) / want));
      if (d < nearest) nearest = d, best = i;
    }
    Add(curve[best], s, target, seconds, &mix);
    if (s >= 1) debt += curve[best].bits[s] - target * seconds.length(s);
  }
  return mix;
}

// The distortion of second s at one index spending `bits` there.
double DistAtBits(const std::vector<Point>& curve, int s, double bits) {
  std::vector<std::pair<double, double>> points;
  for (const Point& p : curve) points.push_back({p.bits[s], p.dist[s]});
  std::sort(points.begin(), points.end());
  if (bits <= points.front().first) return points.front().second;
  if (bits >= points.back().first) return points.back().second;
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const auto [b0, d0] = points[i];
    const auto [b1, d1] = points[i + 1];
    if (bits > b1 || b1 <= b0) continue;
    const double t = (std::log(bits) - std::log(std::max(b0, 1.0))) /
                     (std::log(b1) - std::log(std::max(b0, 1.0)));
    if (d0 <= 0 || d1 <= 0) return d0 + std::clamp(t, 0.0, 1.0) * (d1 - d0);
    return std::exp(std::log(d0) +
                    std::clamp(t, 0.0, 1.0) * (std::log(d1) - std::log(d0)));
  }
  return points.back().second;
}

int Main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: codec_oracle CLIP MODE [--resample HZ] TARGET...\n"
                 "(see the comment at the top of bench/codec_oracle.cc)\n");
    return 2;
  }
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(argv[1]);
  if (!clip.ok()) {
    std::fprintf(stderr, "%s\n", std::string(clip.status().message()).c_str());
    return 1;
  }
  std::optional<codec::CodecMode> mode = codec::ParseCodecMode(argv[2]);
  if (!mode || *mode == codec::CodecMode::kLossless) {
    std::fprintf(stderr, "MODE: low-delay or block\n");
    return 2;
  }
  int arg = 3;
  if (std::string(argv[arg]) == "--resample") {
    if (arg + 1 >= argc) {
      std::fprintf(stderr, "--resample needs a rate in Hz\n");
      return 2;
    }
    clip = motion::Resample(*clip, std::atof(argv[arg + 1]));
    if (!clip.ok()) {
      std::fprintf(stderr, "%s\n",
                   std::string(clip.status().message()).c_str());
      return 1;
    }
    arg += 2;
  }
  const int frames = clip->num_frames();
  const double hz = clip->sample_rate_hz;
  const Seconds seconds(frames, hz);

  // The rotation DOFs that move, and the stream VPSNR's normaliser.
  double sum_sq_range = 0;
  std::vector<int> rotations;
  std::vector<double> column(frames);
  for (int c = 0; c < clip->num_channels(); ++c) {
    if (!motion::IsRotation(clip->skeleton.channel(c).type)) continue;
    for (int n = 0; n < frames; ++n) column[n] = clip->frames(n, c);
    const double r = metrics::Range(column);
    if (!motion::IsStill(r)) rotations.push_back(c), sum_sq_range += r * r;
  }

  std::vector<Point> curve;
  for (int index = 40; index <= codec::kMaxStepIndex; index += 4) {
    codec::EncoderConfig config;
    config.mode = *mode;
    config.fixed_step_index = index;
    config.target_bps = 1;
    absl::StatusOr<bench::CodecRun> run = bench::RunMocastCodec(*clip, config);
    if (!run.ok()) {
      std::fprintf(stderr, "%s\n", std::string(run.status().message()).c_str());
      return 1;
    }
    Point p;
    p.bits = run->bits_per_second;
    p.bits.resize(seconds.count(), 0);
    p.dist.assign(seconds.count(), 0);
    p.bps = run->bps;
    std::vector<double> error(frames);
    for (int c : rotations) {
      const metrics::DofKind kind =
          metrics::KindOf(clip->skeleton.channel(c).type);
      for (int n = 0; n < frames; ++n) {
        error[n] = metrics::DofDifference(clip->frames(n, c),
                                          run->decoded.frames(n, c), kind);
      }
      absl::StatusOr<std::vector<double>> weighted =
          metrics::BandWeightedError(error, hz);
      if (!weighted.ok()) {
        std::fprintf(stderr, "%s\n",
                     std::string(weighted.status().message()).c_str());
        return 1;
      }
      for (int n = 0; n < frames; ++n) {
        p.dist[seconds.Of(n)] += (*weighted)[n] * (*weighted)[n] / frames;
      }
    }
    double total = 0;
    for (double d : p.dist) total += d;
    p.vpsnr = Vpsnr(total, sum_sq_range);
    curve.push_back(std::move(p));
  }
  std::sort(curve.begin(), curve.end(),
            [](const Point& a, const Point& b) { return a.bps < b.bps; });

  std::printf("%8s  %-20s %-8s %-16s %-20s %s\n", "target", "oracle", "free",
              "previous", "encoder", "its seconds");
  const auto ratio = [&](const Mix& mix) {
    return mix.bits / seconds.duration() /
           RateAt(curve, Vpsnr(mix.dist, sum_sq_range));
  };
  for (; arg < argc; ++arg) {
    const double target = std::atof(argv[arg]);
    if (!(target > 0)) {
      std::fprintf(stderr, "bad target %s\n", argv[arg]);
      return 2;
    }
    const Mix oracle = Oracle(curve, seconds, target, /*constrained=*/true);
    const Mix free = Oracle(curve, seconds, target, /*constrained=*/false);
    const Mix previous = FromPrevious(curve, seconds, target);

    codec::EncoderConfig config;
    config.mode = *mode;
    config.target_bps = target;
    absl::StatusOr<bench::CodecRun> run = bench::RunMocastCodec(*clip, config);
    if (!run.ok()) {
      std::fprintf(stderr, "%s\n", std::string(run.status().message()).c_str());
      return 1;
    }
    Mix own;
    for (int s = 0; s < seconds.count(); ++s) {
      const double bits = s < static_cast<int>(run->bits_per_second.size())
                              ? run->bits_per_second[s]
                              : 0.0;
      own.bits += bits;
      own.dist += DistAtBits(curve, s, bits);
    }
    std::printf(
        "%8.0f  %.3f (%5.1f dB)%s %.3f    %.3f (%2d/%2d out)  "
        "%.3f (%5.1f dB)     %.3f%s\n",
        target, ratio(oracle), Vpsnr(oracle.dist, sum_sq_range),
        oracle.feasible ? " " : "*", ratio(free), ratio(previous),
        previous.outside, previous.promised,
        run->bps / RateAt(curve, run->vpsnr_db), run->vpsnr_db, ratio(own),
        run->rate_warning.empty() ? "" : "  (out of reach)");
  }
  return 0;
}

}  // namespace
}  // namespace mocast

int main(int argc, char** argv) { return mocast::Main(argc, argv); }
