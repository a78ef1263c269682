#include "codec/rate_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "codec/group_coder_shared.h"

namespace mocast::codec {

namespace {
// Index units per doubling of the rate the loop corrects, at least and at
// most (the gain follows the bits per channel-sample).
constexpr double kMinGain = 6.0;
constexpr double kMaxGain = 64.0;
// The bit averages span at least this many packets that carry bits: at low
// rates most predicted packets send nothing, and an average of bursts and
// empty frames swings between zero and the last burst.
constexpr double kSparsePackets = 4.0;
// A live stream's anchor follows its debt over this many seconds: an old
// over- or underspend (a held pose at the finest quantizer) is forgotten,
// and the mean still lands within 5 % over 30 s.
constexpr double kLiveMemoryS = 30.0;
// Above this fraction of R x S the bucket's fullness is the loop's error
// when it is the larger: room for an intra packet on demand and a burst.
constexpr double kHighFullness = 0.75;
// The wanted rate stays within these multiples of the target.
constexpr double kMinWanted = 0.25;
constexpr double kMaxWanted = 4.0;
// The first index, from the target's bits per channel-sample b: kBaseIndex
// (a 1 degree step) at b = 1, kIndexPerDoubling finer per doubling of b
// (fitted on fixed-quantizer runs of the development clips; the loop closes
// the clips' spread of about +-20 units in the first second, where it
// adapts three times faster).
constexpr double kBaseIndex = 168.0;
constexpr double kIndexPerDoubling = 14.0;

double InitialIndex(double target_bps, double sample_rate_hz, int channels) {
  const double bits = target_bps / (sample_rate_hz * std::max(channels, 1));
  if (!(bits > 0) || !std::isfinite(bits)) return kBaseIndex;
  return std::clamp(kBaseIndex - kIndexPerDoubling * std::log2(bits), 0.0,
                    static_cast<double>(kMaxStepIndex));
}

double Gain(double bits, int channels) {
  return std::clamp(8.0 * std::max(bits, 0.0) / channels, kMinGain, kMaxGain);
}

// `bits` (over `channels` channels) moved `delta` index units along the rate
// curve whose gain is 8 x the bits per channel-sample u (kMinGain..kMaxGain):
// d log2(bits) / d index = -1 / gain(u). Between the clamps u falls linearly
// (ln 2 / 8 a unit), beyond them exponentially. Unlike a scale by the gain
// at the start, a move there and back returns the same bits.
double AlongCurve(double bits, double delta, int channels) {
  constexpr double kLow = kMinGain / 8.0, kHigh = kMaxGain / 8.0;
  constexpr double kSlope = std::numbers::ln2 / 8.0;  // u per unit, between
  double u = bits / channels;
  if (!(u > 0)) return bits;
  // Coarser (delta > 0) lowers u; each region takes what it can.
  double left = delta;
  while (left != 0) {
    const bool coarser = left > 0;
    const double d = std::abs(left);
    double room;  // units to the region's edge in this direction
    if (u > kHigh || (u == kHigh && !coarser)) {
      room = coarser ? kMaxGain * std::log2(u / kHigh)
                     : std::numeric_limits<double>::infinity();
      if (d <= room) {
        u *= std::exp2(-left / kMaxGain);
        break;
      }
      u = kHigh;
    } else if (u > kLow || (u == kLow && !coarser)) {
      room = (coarser ? u - kLow : kHigh - u) / kSlope;
      if (d <= room) {
        u -= left * kSlope;
        break;
      }
      u = coarser ? kLow : kHigh;
    } else {
      room = coarser ? std::numeric_limits<double>::infinity()
                     : kMinGain * std::log2(kLow / u);
      if (d <= room) {
        u *= std::exp2(-left / kMinGain);
        break;
      }
      u = kLow;
    }
    left -= coarser ? room : -room;
  }
  return u * channels;
}
}  // namespace

int64_t FirstFrameOfSecond(int64_t second, double sample_rate_hz) {
  return static_cast<int64_t>(std::ceil(second * sample_rate_hz - 1e-9));
}

int64_t SecondOfFrame(int64_t frame, double sample_rate_hz) {
  return static_cast<int64_t>(std::floor((frame + 1e-9) / sample_rate_hz));
}

int NearestIndexWithin(int anchor, BitsWindow window,
                       const std::function<double(int)>& bits_at) {
  anchor = std::clamp(anchor, 0, kMaxStepIndex);
  const double at_anchor = bits_at(anchor);
  auto inside = [&](double bits) {
    return bits >= window.lo && bits <= window.hi;
  };
  if (inside(at_anchor)) return anchor;
  const bool over = at_anchor > window.hi;
  const int direction = over ? 1 : -1;  // coarser when over
  const double edge = std::max(over ? window.hi : window.lo, 1.0);
  auto beyond = [&](double bits) {
    return over ? bits < window.lo : bits > window.hi;
  };
  // `near`: outside on the anchor's side; `far`: inside or beyond.
  int near = anchor;
  double near_bits = at_anchor;
  int far = -1;
  double far_bits = 0;
  // Steps to the edge on a rate curve log2(bits) = a - slope * index,
  // slope 1/8 at first (the bits halving as the step doubles), then as
  // measured between the trials.
  double slope = 1.0 / 8;
  while (far < 0) {
    const double halvings =
        std::abs(std::log2(std::max(near_bits, 1.0) / edge));
    const int step =
        static_cast<int>(std::clamp(std::ceil(halvings / slope), 1.0, 64.0));
    const int index = std::clamp(near + direction * step, 0, kMaxStepIndex);
    if (index == near) return near;  // the end of the range
    const double bits = bits_at(index);
    if (inside(bits) || beyond(bits)) {
      far = index;
      far_bits = bits;
      break;
    }
    slope = std::max(
        std::abs(std::log2(std::max(near_bits, 1.0) / std::max(bits, 1.0))) /
            std::abs(index - near),
        1.0 / 64);
    near = index;
    near_bits = bits;
  }
  // Bracketed: bisection down to the index next to the outside one.
  while (std::abs(far - near) > 1) {
    const int mid = (near + far) / 2;
    const double bits = bits_at(mid);
    if (inside(bits) || beyond(bits)) {
      far = mid;
      far_bits = bits;
    } else {
      near = mid;
      near_bits = bits;
    }
  }
  if (inside(far_bits)) return far;
  // Nothing inside: the nearer of the two sizes around the window.
  const double miss_near = over ? near_bits - window.hi : window.lo - near_bits;
  const double miss_far = over ? window.lo - far_bits : far_bits - window.hi;
  return miss_near <= miss_far ? near : far;
}

RateControllerTiming RateControllerTiming::LowDelay() {
  return {.average_s = 0.05, .correct_s = 0.3};
}

RateControllerTiming RateControllerTiming::Block() {
  return {.average_s = 0.2, .correct_s = 0.1};
}

RateController::RateController(double target_bps, double sample_rate_hz,
                               int frames_per_intra, int channels,
                               double buffer_s, RateControllerTiming timing)
    : timing_(timing),
      target_bps_(target_bps),
      sample_rate_hz_(sample_rate_hz),
      buffer_s_(std::clamp(buffer_s, kMinRateBufferS, kMaxRateBufferS)),
      frames_per_intra_(std::max(frames_per_intra, 1)),
      channels_(std::max(channels, 1)),
      gain_channels_(channels_),
      wanted_bits_per_frame_(target_bps / sample_rate_hz),
      index_f_(InitialIndex(target_bps, sample_rate_hz, channels)),
      index_(static_cast<int>(std::lround(index_f_))) {}

void RateController::SetGainChannels(int channels) {
  gain_channels_ = std::max(channels, 1);
}

void RateController::SetEndFrame(int64_t end_frame) {
  end_frame_ = end_frame > 0 ? end_frame : -1;
}

double RateController::CapBits(int frames) const {
  return target_bps_ * (buffer_s_ + frames / sample_rate_hz_) - fullness_;
}

void RateController::CodeNextAt(int index) {
  Rescale(std::clamp(index, 0, kMaxStepIndex));
}

double RateController::mean_after_buffer_bps() const {
  return frames_after_buffer_ > 0
             ? static_cast<double>(bits_after_buffer_) * sample_rate_hz_ /
                   static_cast<double>(frames_after_buffer_)
             : 0.0;
}

double RateController::measured_bps() const {
  if (frames_after_first_ > 0) {
    return static_cast<double>(bits_after_first_) * sample_rate_hz_ /
           static_cast<double>(frames_after_first_);
  }
  return total_frames_ > 0 ? total_bits_ * sample_rate_hz_ / total_frames_
                           : 0.0;
}

void RateController::Rescale(int index) {
  const int delta = index - index_;
  if (delta == 0) return;
  if (inter_bits_ > 0) {
    inter_bits_ = AlongCurve(inter_bits_, delta, gain_channels_);
  }
  if (intra_bits_ > 0) intra_bits_ = AlongCurve(intra_bits_, delta, channels_);
  index_ = index;
}

void RateController::UpdateWanted() {
  double horizon_s = buffer_s_;
  if (end_frame_ > 0 && total_frames_ < end_frame_) {
    horizon_s =
        std::min(horizon_s, static_cast<double>(end_frame_ - total_frames_) /
                                sample_rate_hz_);
  }
  const double error =
      std::max(debt_bits_ - anchor_bits_,
               fullness_ - kHighFullness * target_bps_ * buffer_s_);
  wanted_bits_per_frame_ = target_bps_ / sample_rate_hz_ *
                           std::clamp(1.0 - error / (target_bps_ * horizon_s),
                                      kMinWanted, kMaxWanted);
}

void RateController::UpdateModel(int64_t bits, int frames, bool intra_model) {
  const double seconds = frames / sample_rate_hz_;
  const double warmup = total_frames_ < sample_rate_hz_ ? 3.0 : 1.0;
  if (intra_model) {
    // An intra packet's bits over its frames at the predicted rate.
    const double extra = std::max(
        static_cast<double>(bits) - std::max(inter_bits_, 0.0) * frames, 0.0);
    intra_bits_ = intra_bits_ < 0 ? extra : 0.5 * intra_bits_ + 0.5 * extra;
    if (inter_bits_ < 0 && frames > 1) inter_bits_ = bits / double(frames);
    return;
  }
  occupancy_ +=
      (1.0 - std::exp(-seconds)) * ((bits > 0 ? 1.0 : 0.0) - occupancy_);
  const double sparse_s =
      kSparsePackets / (std::max(occupancy_, 0.02) * sample_rate_hz_);
  const double a =
      1.0 - std::exp(-seconds * warmup / std::max(timing_.average_s, sparse_s));
  const double per_frame = static_cast<double>(bits) / frames;
  inter_bits_ =
      inter_bits_ < 0 ? per_frame : inter_bits_ + a * (per_frame - inter_bits_);
}

void RateController::Update(int64_t bits, int frames, bool intra, bool still) {
  if (frames <= 0) return;
  const int coded_at = index_;
  const double seconds = frames / sample_rate_hz_;
  const double budget = target_bps_ * seconds;
  // The bucket, the debt, and its anchor: a file's is the debt after the
  // first S seconds (the mean after them lands), a live stream's follows it.
  if (static_cast<double>(bits) > CapBits(frames) + 1e-6) {
    // Only the coarsest quantizer goes over (the encoder codes coarser
    // otherwise): out of reach.
    overflowed_ = true;
    reach_ = Reach::kBelowCoarsest;
    edge_bps_ = static_cast<double>(bits) / seconds;
    edge_window_s_ = seconds;
  }
  fullness_ = std::max(0.0, fullness_ + static_cast<double>(bits) - budget);
  debt_bits_ += static_cast<double>(bits) - budget;
  const bool counted = total_frames_ + frames >
                       FirstFrameOfSecond(1, sample_rate_hz_ * buffer_s_);
  if (total_frames_ >= FirstFrameOfSecond(1, sample_rate_hz_ * buffer_s_)) {
    bits_after_buffer_ += bits;
    frames_after_buffer_ += frames;
  }
  if (still) {
    // A held pose cannot spend: its underspend is not paid back.
    anchor_bits_ += static_cast<double>(bits) - budget;
  } else if (end_frame_ <= 0) {
    anchor_bits_ +=
        (debt_bits_ - anchor_bits_) * (1.0 - std::exp(-seconds / kLiveMemoryS));
  } else if (!counted_) {
    counted_ = counted;
    if (counted)
      anchor_bits_ = debt_bits_ - (static_cast<double>(bits) - budget);
  }
  const bool warming_up = total_frames_ < sample_rate_hz_;
  const bool intra_model = intra && (seen_intra_ || !first_intra_is_reference_);
  seen_intra_ |= intra;
  if (!still || intra_model) UpdateModel(bits, frames, intra_model);
  total_bits_ += bits;
  total_frames_ += frames;
  if (!warming_up) {
    bits_after_first_ += bits;
    frames_after_first_ += frames;
    if (still) still_frames_after_first_ += frames;
  }
  UpdateWanted();
  if (!still) {
    // The loop: towards the index at which the model spends the rate wanted.
    const double inter = std::max(inter_bits_, 0.0);
    const double expected =
        std::max(inter + std::max(intra_bits_, 0.0) / frames_per_intra_, 1e-3);
    const double aim =
        index_ + Gain(expected, gain_channels_) *
                     std::log2(expected / wanted_bits_per_frame_);
    const double warmup = warming_up ? 3.0 : 1.0;  // the first second
    index_f_ +=
        (aim - index_f_) * std::min(1.0, seconds * warmup / timing_.correct_s);
    index_f_ = std::clamp(index_f_, 0.0, static_cast<double>(kMaxStepIndex));
  }
  Rescale(static_cast<int>(std::lround(index_f_)));
  if (!warming_up && !still) UpdateReach(bits, seconds, coded_at);
}

void RateController::UpdateReach(int64_t bits, double seconds, int coded_at) {
  for (ReachWindow& w : windows_) {
    if (w.s < -1e-9) {
      w.s += seconds;  // not open yet
      if (w.s > -1e-9) w.s = 0;
      continue;
    }
    w.s += seconds;
    w.bits += static_cast<double>(bits);
    w.index_s += coded_at * seconds;
    if (w.s >= 1.0) JudgeReach(w, w.bits / w.s);
    if (w.s >= 2.0) w = ReachWindow{};
  }
}

void RateController::JudgeReach(const ReachWindow& w, double bps) {
  const double mean_index = w.index_s / w.s;
  const bool below =
      mean_index >= kMaxStepIndex - 4 && bps > 1.05 * target_bps_;
  const bool above = mean_index <= 4 && bps < 0.95 * target_bps_;
  if (!below && !above) return;
  reach_ = below ? Reach::kBelowCoarsest : Reach::kAboveFinest;
  edge_bps_ = bps;
  edge_window_s_ = w.s;
}

void RateController::EndOfStream() {
  for (const ReachWindow& w : windows_) {
    if (w.s >= kLastReachWindowS && w.s < 1.0) JudgeReach(w, w.bits / w.s);
  }
  if (frames_after_first_ == 0) return;
  const double mean = static_cast<double>(bits_after_first_) * sample_rate_hz_ /
                      frames_after_first_;
  if (reach_ == Reach::kWithin) {
    // A window at the edge of the range and a mean that missed: out of
    // reach, though no window's own rate said so.
    for (const ReachWindow& w : windows_) {
      if (w.s >= kLastReachWindowS) JudgeReach(w, mean);
    }
    const double still_share =
        static_cast<double>(still_frames_after_first_) / frames_after_first_;
    if (reach_ == Reach::kWithin && mean < 0.95 * target_bps_ &&
        mean / target_bps_ + still_share >= 0.95) {
      reach_ = Reach::kHeldStill;
    }
  }
  // The mean kept or not: a file's after the first S seconds, where that
  // part is at least S long; else the mean after the first second.
  const double counted_s =
      static_cast<double>(frames_after_buffer_) / sample_rate_hz_;
  const bool judged = end_frame_ > 0 && counted_s >= buffer_s_;
  const double judged_mean = judged ? mean_after_buffer_bps() : mean;
  const bool mean_kept = std::abs(judged_mean / target_bps_ - 1.0) <= 0.05;
  if (reach_ == Reach::kWithin && judged && !mean_kept) {
    reach_ = Reach::kMissed;  // no other reason given
    edge_bps_ = judged_mean;
    edge_window_s_ = counted_s;
  }
  // The promise was kept after all: within reach.
  if (reach_ != Reach::kWithin && !overflowed_ && mean_kept) {
    reach_ = Reach::kWithin;
  }
}

}  // namespace mocast::codec
