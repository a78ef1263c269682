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
// Time constants in seconds: rate average, correction, bucket drain.
// The index loop (average and correction) is several times faster than the
// bucket loop, which keeps the cascade from oscillating.
constexpr double kAverageS = 0.2;
constexpr double kCorrectS = 0.1;
constexpr double kDrainS = 2.0;
// Start at a 1 degree step: 180 * 2^((i - 228) / 8) = 1.
constexpr int kInitialIndex = 168;
}  // namespace

RateController::RateController(double target_bps, double sample_rate_hz,
                               int frames_per_intra, int channels)
    : target_bps_(target_bps),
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

void RateController::Update(int64_t bits, int frames, bool intra) {
  if (frames <= 0) return;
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
    const double a = 1.0 - std::exp(-seconds * warmup / kAverageS);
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
      std::clamp(
          1.0 - bucket_bits_ / (target_per_frame * sample_rate_hz_ * kDrainS),
          0.25, 4.0);
  wanted_bits_per_frame_ = wanted;
  const double gain =
      std::clamp(8.0 * expected / channels_, kMinGain, kMaxGain);
  index_f_ += gain * std::log2(expected / wanted) *
              std::min(1.0, seconds * warmup / kCorrectS);
  index_f_ = std::clamp(index_f_, 0.0, static_cast<double>(kMaxStepIndex));
  index_ = static_cast<int>(std::lround(index_f_));

  if (index_ == kMaxStepIndex && expected > 1.05 * target_per_frame) {
    saturated_s_ += seconds;
    if (saturated_s_ >= 2.0) out_of_reach_ = true;
  } else {
    saturated_s_ = 0;
  }
}

}  // namespace mocast::codec
