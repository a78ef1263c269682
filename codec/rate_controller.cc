#include "codec/rate_controller.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "codec/group_coder_shared.h"

namespace mocast::codec {

namespace {
// Index units per doubling of the rate the controller corrects, at least
// and at most (the gain follows the bits per channel-sample).
constexpr double kMinGain = 6.0;
constexpr double kMaxGain = 64.0;
// The guard holds each calendar second within this fraction of the target
// (inside the promised 25 %). The index moves by at most these many units
// per packet (guard or rate loop): a jump in the motion (a clip looping,
// tracking lost and found) costs one frame many bits, and slamming the
// quantizer to the coarsest for the rest of the second cost 4 dB PSNR on the
// bundled clip looped at 16 kbit/s (39.6 instead of 43.9 dB).
constexpr double kGuardBand = 0.18;
constexpr double kMaxCoarserStep = 4.0;
constexpr double kMaxFinerStep = 3.0;
// The speed limit gives way when even at full speed the second would end
// outside this band. Without it, at 24 and 25 Hz (fewer packets to turn a
// second around in) a burst late in a second, or a second that began at a
// coarse index after a busy one, ended 26 to 29 % off (10 of 2900 seconds
// of bench/rate_control_loss.py low-delay at RATES=24,25,30,60,native; 0
// with it and the finer limit raised from 2 to 3, whose rate / fixed-
// quantizer rate went 1.341 -> 1.352). 0.22 until bitstream 7, where one
// second of the Bandai Namco dance at 25 Hz and 3000 bit/s ended 25.1 %
// under; at 0.21 (lengths known): seconds outside 25 % at five rates 1 -> 0
// of 2900, at 500-1000 bit/s 0 -> 0 of 1705 (ratio 1.486 -> 1.482), at 10
// and 15 Hz 6 -> 3 of 977; the default set 0 of 1160 and ratio 1.300 both.
constexpr double kRescueBand = 0.21;
// The low-delay encoder recodes a predicted packet coarser rather than end
// its second beyond this.
constexpr double kCapBand = 0.23;
// The bit averages span at least this many packets that carry bits
// (measured: 2, 4 and 8 give 1.466, 1.462 and 1.489 in
// bench/rate_control_loss.py low-delay, 0, 0 and 4 of 1160 seconds outside
// 25 %; without it a synthetic dance at 500 bit/s, where three frames in four
// send nothing, had a second 26 % over).
constexpr double kSparsePackets = 4.0;
// The guard and the rescue estimate the predicted packets of the rest of a
// second from the model scaled by what the second's predicted packets spent
// against it, with a prior of this many packets at the model. From the model
// alone, a second that went still after sparse seconds (the model averages
// over kSparsePackets packets with bits, slowly when most are empty) looked
// on budget while its packets sent nothing: with the predictor's velocity
// damped after zero levels (bitstream 6), the bundled clip at 24 Hz and 750
// bit/s ended such a second 25.3 % under. Measured with
// bench/rate_control_loss.py low-delay, lengths known, before the rule for a
// second's first packet below (seconds outside 25 %, means outside 5 %; rate
// / fixed-quantizer rate): from the model alone 0 of
// 1160 / 2 of 90 / 1.282, at 500-1000 bit/s and five rates 3 of 1705 / 12 of
// 130 / 1.486, at five rates 1 of 2900 / 4 of 225 / 1.264; with a prior of 4
// packets 0 / 1 / 1.295, 0 / 6 / 1.504, 1 / 2 / 1.275; of 8 packets 0 / 2 /
// 1.293, 0 / 8 / 1.480, 0 / 4 / 1.272. Block mode measured the same with or
// without it (1.199, 0 of 1160, 0 of 90).
constexpr double kMismatchPackets = 8.0;
// The packet that opens a calendar second may move the index by this many
// units towards the loop's index (Update). Unlimited, the jump rescaled the bit
// model along a gain fitted near the old index: cmu_01_01 at 10 Hz and 1500
// bit/s jumped 29 units finer, the model grew 28-fold, the loop went to the
// coarsest index and every second after opened there (VPSNR 27.4 dB, 2 of 21
// seconds outside 25 %). Measured with rate_control_loss.py low-delay (seconds
// outside 25 %, rate / fixed-quantizer rate): RATES=10,15 with the length known
// 4 of 976 / 1.249 unlimited, 2 of 977 / 1.236 at 16 units, 2 / 1.238 at 8; at
// 500-1000 bit/s 18 of 699 / 1.411, 14 / 1.400, 20 / 1.415; the 1.5-24
// kbit/s sets and 500-1000 bit/s at 24 to 120 Hz within 0.004 and 0
// seconds outside. Walking back at the speed limit itself: 1 of 1705
// seconds outside at 500-1000 bit/s (1.478) against 0 (1.463).
constexpr double kSecondStartStep = 16.0;
// The first index, from the target's bits per channel-sample b: kBaseIndex
// (a 1 degree step: 180 * 2^((i - 228) / 8) = 1) at b = 1, kIndexPerDoubling
// finer per doubling of b. Fitted on fixed-quantizer runs of the development
// clips (9 clips at 30 Hz and at their own rates, indices 128..208): the
// median clip spends 1 bit per channel-sample at index 168, and around it a
// doubling of the bits takes 14 to 18 index units. The clips spread about
// +-20 units around this line, which the rate loop closes in the first second
// (from a fixed 168, the high-rate runs spent that second far under target
// and the short clips lost their VPSNR to it).
constexpr double kBaseIndex = 168.0;
constexpr double kIndexPerDoubling = 14.0;

double InitialIndex(double target_bps, double sample_rate_hz, int channels) {
  const double bits = target_bps / (sample_rate_hz * std::max(channels, 1));
  if (!(bits > 0) || !std::isfinite(bits)) return kBaseIndex;
  return std::clamp(kBaseIndex - kIndexPerDoubling * std::log2(bits), 0.0,
                    static_cast<double>(kMaxStepIndex));
}

// exp2(-delta / gain): how the bits of a packet scale when the index moves
// by delta units.
double Scale(double delta, double gain) { return std::exp2(-delta / gain); }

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

RateControllerTiming RateControllerTiming::LowDelay() {
  return {.average_s = 0.05,
          .correct_s = 0.3,
          .drain_s = 2.0,
          .rescue = true,
          .drain_to_end = false};
}

RateControllerTiming RateControllerTiming::Block() {
  return {.average_s = 0.2,
          .correct_s = 0.1,
          .drain_s = 2.0,
          .rescue = false,
          .drain_to_end = true};
}

RateController::RateController(double target_bps, double sample_rate_hz,
                               int frames_per_intra, int channels,
                               RateControllerTiming timing)
    : timing_(timing),
      target_bps_(target_bps),
      sample_rate_hz_(sample_rate_hz),
      frames_per_intra_(std::max(frames_per_intra, 1)),
      channels_(std::max(channels, 1)),
      gain_channels_(channels_),
      wanted_bits_per_frame_(target_bps / sample_rate_hz),
      index_f_(InitialIndex(target_bps, sample_rate_hz, channels)),
      index_(static_cast<int>(std::lround(index_f_))) {}

double RateController::measured_bps() const {
  if (frames_after_first_ > 0) {
    return static_cast<double>(bits_after_first_) * sample_rate_hz_ /
           static_cast<double>(frames_after_first_);
  }
  return total_frames_ > 0 ? total_bits_ * sample_rate_hz_ / total_frames_
                           : 0.0;
}

int64_t SecondOfFrame(int64_t frame, double sample_rate_hz) {
  return static_cast<int64_t>(std::floor((frame + 1e-9) / sample_rate_hz));
}

int64_t RateController::SecondOf(int64_t frame) const {
  return SecondOfFrame(frame, sample_rate_hz_);
}

void RateController::SetEndFrame(int64_t end_frame) {
  end_frame_ = end_frame > 0 ? end_frame : -1;
}

int64_t RateController::EndOfSecond(int64_t second) const {
  const int64_t next = FirstFrameOfSecond(second + 1, sample_rate_hz_);
  // Past a known end (a stream longer than it said) seconds are whole again.
  return end_frame_ > 0 && total_frames_ < end_frame_
             ? std::min(next, end_frame_)
             : next;
}

bool RateController::IsLastPartialSecond(int64_t second) const {
  return EndOfSecond(second) < FirstFrameOfSecond(second + 1, sample_rate_hz_);
}

double RateController::SecondBudget(int64_t second) const {
  return target_bps_ / sample_rate_hz_ *
         static_cast<double>(std::max<int64_t>(
             EndOfSecond(second) - FirstFrameOfSecond(second, sample_rate_hz_),
             0));
}

double RateController::SpentIn(int64_t second) const {
  return second == second_ ? second_bits_ : 0.0;
}

double RateController::CapBits(int64_t frame) const {
  const int64_t second = SecondOf(frame);
  if (second < 1) return std::numeric_limits<double>::infinity();
  if (IsLastPartialSecond(second)) {
    // The rest of the stream may take its mean after the first second to
    // kEndCapBand over the target, not further.
    return MeanLandingBits(frame) + kEndCapBand * CountedBudget();
  }
  return (1 + kCapBand) * SecondBudget(second) - SpentIn(second);
}

BitsWindow RateController::LastBlockWindow(int64_t first_frame,
                                           int frames) const {
  const int64_t second = SecondOf(first_frame);
  const double per_frame = target_bps_ / sample_rate_hz_;
  const double budget = SecondBudget(second);
  const double spent = SpentIn(second);
  // The bucket holds this second's earlier packets already: the second ends
  // with the bucket empty if this block spends its own budget less the
  // bucket.
  const double zero = per_frame * frames - bucket_bits_ + spent;
  auto in_guard = [&](double total) {
    return std::clamp(total, (1 - kGuardBand) * budget,
                      (1 + kGuardBand) * budget) -
           spent;
  };
  return {std::max(in_guard(zero - kLastBlockBand * budget), 0.0),
          std::max(in_guard(zero + kLastBlockBand * budget), 0.0)};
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

void RateController::CodeNextAt(int index) {
  Rescale(std::clamp(index, 0, kMaxStepIndex));
}

void RateController::SetIndex(int index) {
  Rescale(std::clamp(index, 0, kMaxStepIndex));
  index_f_ = index_;
}

void RateController::Rescale(int index) {
  const int delta = index - index_;
  if (delta == 0) return;
  // Per-group low-delay targets keep the scale by the gain at the start
  // (SetSparseRescale): along the curve, their intra models measured worse
  // (group_rate_accuracy.py low-delay, LENGTH=1: 2 -> 4 of 310 means outside
  // 5 %, on the 54 variants 98 -> 102 of 1980).
  if (sparse_rescale_) {
    const double scale = Scale(delta, inter_gain_);
    if (inter_long_ > 0) {
      inter_long_ *= std::pow(scale, std::max(occupancy_, kSparseRescaleFloor));
    }
    if (intra_bits_ > 0) intra_bits_ *= Scale(delta, IntraGain());
  } else {
    if (inter_long_ > 0) {
      inter_long_ = AlongCurve(inter_long_, delta, gain_channels_);
    }
    if (intra_bits_ > 0) {
      intra_bits_ = AlongCurve(intra_bits_, delta, channels_);
    }
  }
  index_ = index;
}

double RateController::IntraGain() const {
  return std::clamp(8.0 * std::max(intra_bits_, 0.0) / channels_, kMinGain,
                    kMaxGain);
}

int64_t RateController::IntrasDueBefore(int64_t end) const {
  // Every frames_per_intra_ frames after the last one.
  if (last_intra_frame_ < 0) return 0;
  const int64_t after = total_frames_ - last_intra_frame_;  // >= 1
  const int64_t next = last_intra_frame_ + (after + frames_per_intra_ - 1) /
                                               frames_per_intra_ *
                                               frames_per_intra_;
  return next < end ? (end - 1 - next) / frames_per_intra_ + 1 : 0;
}

bool RateController::RestOfSecond(SecondRest* rest) const {
  const int64_t end = EndOfSecond(second_);
  const int64_t left = end - total_frames_;
  if (second_ < 1 || left <= 0) return false;
  rest->frames = left;
  rest->budget = SecondBudget(second_);
  rest->intras = IntrasDueBefore(end);
  return true;
}

bool RateController::OnCourse(double fraction) const {
  SecondRest rest;
  if (!RestOfSecond(&rest)) return true;
  return second_bits_ + RestBits(rest, index_) >= fraction * rest.budget;
}

double RateController::RestBits(const SecondRest& rest, double index) const {
  // The models are at index_.
  return std::max(inter_long_, 0.0) * rest_inter_scale_ *
             static_cast<double>(rest.frames - rest.intras) *
             Scale(index - index_, inter_gain_) +
         std::max(intra_bits_, 0.0) * static_cast<double>(rest.intras) *
             Scale(index - index_, IntraGain());
}

double RateController::RampedRestBits(const SecondRest& rest,
                                      double per_packet) const {
  // One packet per frame (low delay). The index of packet k (1..frames) is
  // index_ + k * per_packet until it reaches the end of the range: a geometric
  // series, then a constant.
  const double limit = per_packet > 0 ? kMaxStepIndex : 0.0;
  const double room = std::abs(limit - index_);
  const int64_t ramp = std::min<int64_t>(
      rest.frames,
      static_cast<int64_t>(std::floor(room / std::abs(per_packet))));
  const double r = Scale(per_packet, inter_gain_);
  double inter =
      r == 1.0 ? static_cast<double>(ramp)
               : r * (1 - std::pow(r, static_cast<double>(ramp))) / (1 - r);
  inter += static_cast<double>(rest.frames - ramp) *
           Scale(limit - index_, inter_gain_);
  const double first =
      std::clamp(index_ + per_packet, 0.0, static_cast<double>(kMaxStepIndex));
  // The intra packets, where they fall, are not known to the frame: the
  // predicted frames take the mean scale, an intra packet the first one.
  return std::max(inter_long_, 0.0) * rest_inter_scale_ * inter *
             static_cast<double>(rest.frames - rest.intras) /
             static_cast<double>(rest.frames) +
         std::max(intra_bits_, 0.0) * static_cast<double>(rest.intras) *
             Scale(first - index_, IntraGain());
}

double RateController::IndexForRestBits(const SecondRest& rest,
                                        double bits) const {
  double lo = 0, hi = kMaxStepIndex;  // RestBits(lo) >= RestBits(hi)
  for (int k = 0; k < 30; ++k) {
    const double mid = 0.5 * (lo + hi);
    (RestBits(rest, mid) > bits ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double RateController::IndexWithin(const SecondRest& rest, double index,
                                   double low, double high) const {
  if (high <= 0) return kMaxStepIndex;
  if (RestBits(rest, index) > high) return IndexForRestBits(rest, high);
  if (low > 0 && RestBits(rest, index) < low) {
    return IndexForRestBits(rest, low);
  }
  return index;
}

double RateController::GuardIndex(double index) const {
  SecondRest rest;
  if (!RestOfSecond(&rest)) return index;
  if (IsLastPartialSecond(second_)) return index;  // the end guard's
  return IndexWithin(rest, index, (1 - kGuardBand) * rest.budget - second_bits_,
                     (1 + kGuardBand) * rest.budget - second_bits_);
}

double RateController::EndGuardIndex(double index) const {
  const int64_t first_counted = FirstFrameOfSecond(1, sample_rate_hz_);
  const int64_t left = end_frame_ - total_frames_;
  if (end_frame_ <= 0 || left <= 0 || total_frames_ < first_counted ||
      left >= timing_.drain_s * sample_rate_hz_) {
    return index;
  }
  SecondRest rest;
  rest.frames = left;
  rest.intras = IntrasDueBefore(end_frame_);
  const double zero = MeanLandingBits(total_frames_);
  const double band = kEndBand * CountedBudget();
  return IndexWithin(rest, index, zero - band, zero + band);
}

double RateController::MeanLandingBits(int64_t frame) const {
  // The bucket counts from the first second on (it is emptied there): the
  // mean lands on the target if the rest spends its frames' share less the
  // bucket.
  return target_bps_ / sample_rate_hz_ *
             static_cast<double>(end_frame_ - frame) -
         bucket_bits_;
}

double RateController::CountedBudget() const {
  return target_bps_ / sample_rate_hz_ *
         static_cast<double>(end_frame_ -
                             FirstFrameOfSecond(1, sample_rate_hz_));
}

double RateController::RescueIndex(double index) const {
  SecondRest rest;
  if (!RestOfSecond(&rest)) return index;
  const double high = (1 + kRescueBand) * rest.budget - second_bits_;
  const double low = (1 - kRescueBand) * rest.budget - second_bits_;
  // A last, partial second may spend over its share (the end guard keeps
  // the mean), not under it.
  if (!IsLastPartialSecond(second_) &&
      RampedRestBits(rest, kMaxCoarserStep) > high) {
    return std::max(index, IndexForRestBits(rest, std::max(high, 0.0)));
  }
  if (low > 0 && RampedRestBits(rest, -kMaxFinerStep) < low) {
    return std::min(index, IndexForRestBits(rest, low));
  }
  return index;
}

void RateController::Account(int64_t bits, int frames, bool intra) {
  const int64_t first_frame = total_frames_;
  if (intra) last_intra_frame_ = total_frames_;
  const bool warming_up = total_frames_ < sample_rate_hz_;
  total_bits_ += bits;
  if (!warming_up) {
    bits_after_first_ += bits;
    frames_after_first_ += frames;
  }
  total_frames_ += frames;
  bucket_bits_ += bits - target_bps_ / sample_rate_hz_ * frames;
  // The first second finds the operating point; its over- or underspend is
  // not paid back afterwards (that would only swing the next seconds).
  if (warming_up && total_frames_ >= sample_rate_hz_) bucket_bits_ = 0;
  const int64_t second = SecondOf(first_frame);
  if (second != second_) {
    // The second just ended, if it is one the promise covers.
    if (second_ >= 2) {
      const double budget = SecondBudget(second_);
      seconds_outside_ += std::abs(second_bits_ - budget) > 0.25 * budget;
    }
    second_ = second;
    second_bits_ = 0;
    second_inter_bits_ = second_inter_model_ = 0;
  }
  second_bits_ += static_cast<double>(bits);
}

double RateController::UpdateWanted(bool warming_up) {
  const double target_per_frame = target_bps_ / sample_rate_hz_;
  double drain_s = timing_.drain_s;
  if (timing_.drain_to_end && end_frame_ > 0 && total_frames_ < end_frame_ &&
      !warming_up) {
    drain_s =
        std::min(drain_s, static_cast<double>(end_frame_ - total_frames_) /
                              sample_rate_hz_);
  }
  wanted_bits_per_frame_ =
      target_per_frame *
      std::clamp(
          1.0 - bucket_bits_ / (target_per_frame * sample_rate_hz_ * drain_s),
          0.25, 4.0);
  return wanted_bits_per_frame_;
}

void RateController::UpdateStill(int64_t bits, int frames, bool intra_model,
                                 bool warming_up) {
  const double wanted = UpdateWanted(warming_up);
  const double seconds = frames / sample_rate_hz_;
  if (!warming_up) still_frames_after_first_ += frames;
  still_s_ += seconds;
  if (!intra_model) return;
  // The intra packet is the still stretch's whole rate: if it spends over
  // the bits wanted for the stretch at this index, the loop moves coarser
  // with the weight of the stretch so far; never finer.
  intra_bits_ = intra_bits_ < 0 ? bits : 0.5 * intra_bits_ + 0.5 * bits;
  const double share = intra_bits_ / frames_per_intra_;
  if (share <= wanted) return;
  const double aim = index_ + IntraGain() * std::log2(share / wanted);
  const double weight = std::min(1.0, still_s_ / timing_.correct_s);
  still_s_ = 0;
  if (aim <= index_f_) return;
  index_f_ += (aim - index_f_) * weight;
  index_f_ = std::min(index_f_, static_cast<double>(kMaxStepIndex));
  Rescale(std::max(index_, static_cast<int>(std::lround(index_f_))));
}

void RateController::Update(int64_t bits, int frames, bool intra, bool still) {
  if (frames <= 0) return;
  const int coded_at = index_;
  // Whether the packet teaches the intra model (SetFirstIntraIsReference).
  const bool intra_model =
      intra && !(first_intra_is_reference_ && last_intra_frame_ < 0);
  const bool warming_up = total_frames_ < sample_rate_hz_;
  Account(bits, frames, intra);
  if (still) {
    UpdateStill(bits, frames, intra_model, warming_up);
    return;
  }
  still_s_ = 0;
  const double seconds = frames / sample_rate_hz_;
  // In the first second adapt three times faster.
  const double warmup = total_frames_ < sample_rate_hz_ ? 3.0 : 1.0;

  if (!intra && inter_long_ >= 0) {
    second_inter_bits_ += static_cast<double>(bits);
    second_inter_model_ += inter_long_ * frames;
  }

  if (intra_model) {
    intra_bits_ = intra_bits_ < 0 ? bits : 0.5 * intra_bits_ + 0.5 * bits;
    if (inter_long_ < 0 && frames > 1) {
      inter_long_ = static_cast<double>(bits) / frames;
    }
  } else {
    const double per_frame = static_cast<double>(bits) / frames;
    // Sparse packets (at low rates most frames send nothing): average over
    // at least kSparsePackets packets that carry bits, or an average of
    // bursts and empty frames swings between zero and the last burst.
    occupancy_ +=
        (1.0 - std::exp(-seconds)) * ((bits > 0 ? 1.0 : 0.0) - occupancy_);
    const double sparse_s =
        kSparsePackets / (std::max(occupancy_, 0.02) * sample_rate_hz_);
    const double a = 1.0 - std::exp(-seconds * warmup /
                                    std::max(timing_.average_s, sparse_s));
    inter_long_ = inter_long_ < 0 ? per_frame
                                  : inter_long_ + a * (per_frame - inter_long_);
  }
  const double inter = std::max(inter_long_, 0.0);
  // The guard's estimate of the rest of this second: the model scaled by
  // what the second's predicted packets spent against it, with a prior of
  // kMismatchPackets packets at the model.
  const double prior = kMismatchPackets * std::max(inter_long_, 0.0);
  rest_inter_scale_ =
      prior > 0 ? (second_inter_bits_ + prior) / (second_inter_model_ + prior)
                : 1.0;
  const double intra_share =
      intra_bits_ < 0 ? 0.0 : intra_bits_ / frames_per_intra_;
  const double expected =
      std::max(inter * (1.0 - 1.0 / frames_per_intra_) + intra_share, 1e-3);
  const double wanted = UpdateWanted(warming_up);
  inter_gain_ = std::clamp(8.0 * expected / gain_channels_, kMinGain, kMaxGain);
  // The slow loop: towards the index at which the model spends `wanted`.
  const double aim = index_ + inter_gain_ * std::log2(expected / wanted);
  index_f_ +=
      (aim - index_f_) * std::min(1.0, seconds * warmup / timing_.correct_s);
  index_f_ = std::clamp(index_f_, 0.0, static_cast<double>(kMaxStepIndex));
  // The guard bends the slow loop's index for the rest of this second only.
  // The guard on the stream's mean first: the second's guard has the last
  // word (its promise is the stricter one).
  double next = GuardIndex(EndGuardIndex(index_f_));
  // The speed limit holds within a second. The packet opening a new one
  // goes back towards the loop's index by up to kSecondStartStep units: the
  // guard bent the index for the second just ended only, and walking back
  // from there at the limit coded the new second's intra packet and first
  // frames at the bent index (the bundled clip at 24 Hz and 750 bit/s: a
  // second ending at the coarsest index opened the next with an intra
  // packet of half the usual bits, which then ended 25.3 % under).
  const bool opens_second = SecondOf(total_frames_) != second_;
  next = std::clamp(
      next, index_ - (opens_second ? kSecondStartStep : kMaxFinerStep),
      index_ + (opens_second ? kSecondStartStep : kMaxCoarserStep));
  if (timing_.rescue) next = RescueIndex(next);
  next = std::clamp(next, 0.0, static_cast<double>(kMaxStepIndex));
  Rescale(static_cast<int>(std::lround(next)));

  // Out of reach: over windows of 2 s (judged from 1 s on, so that a clip
  // of 2 or 3 s is judged too), the packets, coded at (or within 4 steps of,
  // as the guard nudges) the coarsest quantizer on average, still spent
  // over 5 % more than the target, or at the finest over 5 % less.
  if (!warming_up) UpdateReach(bits, seconds, coded_at);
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
  // A window is judged from 1 s on: the last one, if shorter, now.
  for (const ReachWindow& w : windows_) {
    if (w.s >= kLastReachWindowS && w.s < 1.0) JudgeReach(w, w.bits / w.s);
  }
  // The mean after the first second missed by over 5 % while the last
  // packets sat at the edge of the range: out of reach, though no window
  // said so (each window of a short clip can open with an intra packet that
  // lifts its bits over 95 % of the target: the Bandai Namco guide clip, 2.9
  // s, at 15 Hz and 24 kbit/s ended 11.4 % under at the finest quantizer
  // without a report).
  if (reach_ == Reach::kWithin && frames_after_first_ > 0) {
    const double mean = static_cast<double>(bits_after_first_) *
                        sample_rate_hz_ / frames_after_first_;
    for (const ReachWindow& w : windows_) {
      if (w.s >= kLastReachWindowS) JudgeReach(w, mean);
    }
    // A held pose spends only its intra packets: a mean over 5 % under the
    // target, with no other report, is the held pose's if its frames,
    // spending the target, would have landed it (not a frame repeated here
    // and there: a capture's dropped frames).
    const double still_share =
        static_cast<double>(still_frames_after_first_) / frames_after_first_;
    if (reach_ == Reach::kWithin && mean < 0.95 * target_bps_ &&
        mean / target_bps_ + still_share >= 0.95) {
      reach_ = Reach::kHeldStill;
    }
  }
  // A window at the edge of the range spent over (or under) the target, but
  // the promise was kept after all (the mean after the first second within
  // 5 % of the target, every whole second after the first two within 25 %):
  // within reach.
  if (reach_ != Reach::kWithin && frames_after_first_ > 0 &&
      seconds_outside_ == 0) {
    const double mean = static_cast<double>(bits_after_first_) *
                        sample_rate_hz_ / frames_after_first_;
    if (std::abs(mean / target_bps_ - 1.0) <= 0.05) reach_ = Reach::kWithin;
  }
}

}  // namespace mocast::codec
