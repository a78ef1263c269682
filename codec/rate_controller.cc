#include "codec/rate_controller.h"

#include <algorithm>
#include <cmath>

#include "codec/group_coder_shared.h"

namespace mocast::codec {

namespace {
// Index units per doubling of the rate the controller corrects, at least
// and at most (the gain follows the bits per channel-sample).
constexpr double kMinGain = 6.0;
constexpr double kMaxGain = 64.0;
// The guard holds each calendar second within this fraction of the target
// (inside the promised 25 %), moving the index by at most these many units
// per packet: a jump in the motion (a clip looping, tracking lost and found)
// costs one frame many bits, and slamming the quantizer to the coarsest for
// the rest of the second cost 4 dB PSNR on the bundled clip looped at
// 16 kbit/s (39.6 instead of 43.9 dB).
constexpr double kGuardBand = 0.18;
constexpr double kGuardCoarserStep = 4.0;
constexpr double kGuardFinerStep = 2.0;
// Start at a 1 degree step: 180 * 2^((i - 228) / 8) = 1.
constexpr int kInitialIndex = 168;
}  // namespace

RateControllerTiming RateControllerTiming::LowDelay() {
  return {.average_s = 0.05, .correct_s = 0.3, .drain_s = 2.0};
}

RateControllerTiming RateControllerTiming::Block() {
  return {.average_s = 0.2, .correct_s = 0.1, .drain_s = 2.0};
}

RateController::RateController(double target_bps, double sample_rate_hz,
                               int frames_per_intra, int channels,
                               RateControllerTiming timing)
    : timing_(timing),
      target_bps_(target_bps),
      sample_rate_hz_(sample_rate_hz),
      frames_per_intra_(std::max(frames_per_intra, 1)),
      channels_(std::max(channels, 1)),
      wanted_bits_per_frame_(target_bps / sample_rate_hz),
      index_f_(kInitialIndex),
      index_(kInitialIndex) {}

double RateController::measured_bps() const {
  return total_frames_ > 0 ? total_bits_ * sample_rate_hz_ / total_frames_
                           : 0.0;
}

void RateController::SetIndex(int index) {
  index_ = std::clamp(index, 0, kMaxStepIndex);
  index_f_ = index_;
}

int64_t RateController::FirstFrameOfSecond(int64_t second) const {
  return static_cast<int64_t>(std::ceil(second * sample_rate_hz_ - 1e-9));
}

void RateController::Guard(int64_t bits, int frames, double inter,
                           double gain) {
  const int64_t second = static_cast<int64_t>(
      std::floor((total_frames_ - frames + 1e-9) / sample_rate_hz_));
  if (second != second_) {
    second_ = second;
    second_bits_ = 0;
  }
  second_bits_ += static_cast<double>(bits);
  const int64_t end = FirstFrameOfSecond(second_ + 1);
  const int64_t left = end - total_frames_;
  if (second_ < 1 || left <= 0) return;
  const double budget = target_bps_ / sample_rate_hz_ *
                        static_cast<double>(end - FirstFrameOfSecond(second_));
  // The rest of the second: its predicted frames, and the intra packets due
  // in it (every frames_per_intra_ frames after the last one).
  int64_t intras = 0;
  if (last_intra_frame_ >= 0) {
    const int64_t after = total_frames_ - last_intra_frame_;  // >= 1
    const int64_t next = last_intra_frame_ + (after + frames_per_intra_ - 1) /
                                                 frames_per_intra_ *
                                                 frames_per_intra_;
    if (next < end) intras = (end - 1 - next) / frames_per_intra_ + 1;
  }
  const double rest =
      inter * (left - intras) + std::max(intra_bits_, 0.0) * intras;
  const double high = (1 + kGuardBand) * budget - second_bits_;
  const double low = (1 - kGuardBand) * budget - second_bits_;
  // The index i at which the rest would cost an edge's bits e, by the model
  // rest 2^(-(i - index_) / gain) = e. Only coarser for the upper edge, by at
  // most kGuardCoarserStep per packet; only finer for the lower, by at most
  // kGuardFinerStep (where almost nothing is coded the model says little,
  // and a jump would overshoot).
  const double coarser = high <= 0  ? static_cast<double>(kMaxStepIndex)
                         : rest > 0 ? index_ + gain * std::log2(rest / high)
                                    : index_f_;
  if (coarser > index_f_) {
    index_f_ =
        std::min(coarser, std::max(index_f_, static_cast<double>(index_)) +
                              kGuardCoarserStep);
  }
  if (low > 0 && rest > 0) {
    const double finer = index_ + gain * std::log2(rest / low);
    if (finer < index_f_)
      index_f_ = std::max(finer, index_f_ - kGuardFinerStep);
  }
}

void RateController::Update(int64_t bits, int frames, bool intra) {
  if (frames <= 0) return;
  const int coded_at = index_;
  if (intra) last_intra_frame_ = total_frames_;
  const bool warming_up = total_frames_ < sample_rate_hz_;
  total_bits_ += bits;
  total_frames_ += frames;
  const double target_per_frame = target_bps_ / sample_rate_hz_;
  bucket_bits_ += bits - target_per_frame * frames;
  // The first second finds the operating point; its over- or underspend is
  // not paid back afterwards (that would only swing the next seconds).
  if (warming_up && total_frames_ >= sample_rate_hz_) bucket_bits_ = 0;
  const double seconds = frames / sample_rate_hz_;
  // In the first second adapt three times faster.
  const double warmup = total_frames_ < sample_rate_hz_ ? 3.0 : 1.0;

  if (intra) {
    intra_bits_ = intra_bits_ < 0 ? bits : 0.5 * intra_bits_ + 0.5 * bits;
    if (inter_bits_per_frame_ < 0 && frames > 1) {
      inter_bits_per_frame_ = static_cast<double>(bits) / frames;
    }
  } else {
    const double per_frame = static_cast<double>(bits) / frames;
    const double a = 1.0 - std::exp(-seconds * warmup / timing_.average_s);
    inter_bits_per_frame_ =
        inter_bits_per_frame_ < 0
            ? per_frame
            : inter_bits_per_frame_ + a * (per_frame - inter_bits_per_frame_);
  }
  const double inter = std::max(inter_bits_per_frame_, 0.0);
  const double intra_share =
      intra_bits_ < 0 ? 0.0 : intra_bits_ / frames_per_intra_;
  const double expected =
      std::max(inter * (1.0 - 1.0 / frames_per_intra_) + intra_share, 1e-3);
  const double wanted =
      target_per_frame *
      std::clamp(1.0 - bucket_bits_ / (target_per_frame * sample_rate_hz_ *
                                       timing_.drain_s),
                 0.25, 4.0);
  wanted_bits_per_frame_ = wanted;
  const double gain =
      std::clamp(8.0 * expected / channels_, kMinGain, kMaxGain);
  index_f_ += gain * std::log2(expected / wanted) *
              std::min(1.0, seconds * warmup / timing_.correct_s);
  Guard(bits, frames, inter, gain);
  index_f_ = std::clamp(index_f_, 0.0, static_cast<double>(kMaxStepIndex));
  index_ = static_cast<int>(std::lround(index_f_));

  // Out of reach: over 2 s the packets, coded at (or within 4 steps of, as
  // the guard nudges) the coarsest quantizer on average, still spent over
  // 5 % more than the target.
  if (!warming_up) {
    window_s_ += seconds;
    window_bits_ += static_cast<double>(bits);
    window_index_s_ += coded_at * seconds;
    if (window_s_ >= 2.0) {
      if (window_index_s_ / window_s_ >= kMaxStepIndex - 4 &&
          window_bits_ > 1.05 * target_bps_ * window_s_) {
        out_of_reach_ = true;
      }
      window_s_ = window_bits_ = window_index_s_ = 0;
    }
  }
}

}  // namespace mocast::codec
