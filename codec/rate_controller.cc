#include "codec/rate_controller.h"

#include <algorithm>
#include <cmath>

#include "codec/group_coder_shared.h"

namespace mocast::codec {

namespace {
// Index units per doubling of the rate the controller corrects.
constexpr double kGain = 6.0;
// Time constants in seconds: rate average, correction, bucket drain.
constexpr double kAverageS = 0.3;
constexpr double kCorrectS = 0.3;
constexpr double kDrainS = 1.0;
// Start at a 1 degree step.
constexpr int kInitialIndex = 88;
}  // namespace

RateController::RateController(double target_bps, double sample_rate_hz,
                               int frames_per_intra)
    : target_bps_(target_bps),
      sample_rate_hz_(sample_rate_hz),
      frames_per_intra_(std::max(frames_per_intra, 1)),
      index_f_(kInitialIndex),
      index_(kInitialIndex) {}

double RateController::measured_bps() const {
  return total_frames_ > 0 ? total_bits_ * sample_rate_hz_ / total_frames_
                           : 0.0;
}

void RateController::Update(int64_t bits, int frames, bool intra) {
  if (frames <= 0) return;
  total_bits_ += bits;
  total_frames_ += frames;
  const double target_per_frame = target_bps_ / sample_rate_hz_;
  bucket_bits_ += bits - target_per_frame * frames;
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
  index_f_ += kGain * std::log2(expected / wanted) *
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
