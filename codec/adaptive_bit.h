// AdaptiveBit: the probability model of one binary decision, shared by the
// range encoder and the range decoder (which must update it identically).
//
// The model keeps two estimates of P(bit == 0) in 16-bit fixed point, a fast
// one (adaptation rate 2^-kFastShift) that follows changes in the statistics
// and a slow one (2^-kSlowShift) that is precise on stationary data; the coded
// probability is their mean, in 15-bit units. During the first updates both
// rates start at 1/2 and slow down as 2^-bit_width(n + 1), so a freshly reset
// context learns almost as fast as a counting estimator.
//
// Everything is integer arithmetic, so encoder and decoder agree bit for bit
// on every platform. A plain value type (6 bytes): copy it to snapshot a
// context (e.g. for trial encodes), assign AdaptiveBit() to reset it. Not
// thread-safe; each coder owns (or borrows exclusively) its models.
#ifndef MOCAST_CODEC_ADAPTIVE_BIT_H_
#define MOCAST_CODEC_ADAPTIVE_BIT_H_

#include <algorithm>
#include <bit>
#include <cstdint>

namespace mocast::codec {

class AdaptiveBit {
 public:
  AdaptiveBit() = default;
  // A model starting at P(bit == 0) = p0_256 / 256 (1..255) as if it had
  // seen `updates` bits (0..kWarmupUpdates): a prior that the data then
  // overrides at the warm-up rates.
  static AdaptiveBit WithPrior(int p0_256, int updates) {
    AdaptiveBit b;
    b.fast_ = b.slow_ = static_cast<uint16_t>(std::clamp(p0_256, 1, 255) << 8);
    b.count_ =
        static_cast<uint16_t>(std::clamp<int>(updates, 0, kWarmupUpdates));
    return b;
  }

  // Precision of p0(): probabilities are in units of 2^-kProbBits.
  static constexpr int kProbBits = 15;
  static constexpr int kFastShift = 4;
  static constexpr int kSlowShift = 7;

  // P(bit == 0) in units of 2^-15, always in [1, 2^15 - 1].
  uint32_t p0() const { return ((uint32_t{fast_} + slow_) >> 2) | 1u; }

  // Learns from one observed bit (0 or 1; any nonzero value counts as 1).
  void Update(int bit) {
    if (count_ >= kWarmupUpdates) {  // warmed up: the fixed rates
      if (bit == 0) {
        fast_ += static_cast<uint16_t>((65536u - fast_) >> kFastShift);
        slow_ += static_cast<uint16_t>((65536u - slow_) >> kSlowShift);
      } else {
        fast_ -= static_cast<uint16_t>(fast_ >> kFastShift);
        slow_ -= static_cast<uint16_t>(slow_ >> kSlowShift);
      }
      return;
    }
    const int rate = std::bit_width(static_cast<unsigned>(count_) + 1u);
    const int fast_shift = std::min(rate, kFastShift);
    const int slow_shift = std::min(rate, kSlowShift);
    if (bit == 0) {
      fast_ += static_cast<uint16_t>((65536u - fast_) >> fast_shift);
      slow_ += static_cast<uint16_t>((65536u - slow_) >> slow_shift);
    } else {
      fast_ -= static_cast<uint16_t>(fast_ >> fast_shift);
      slow_ -= static_cast<uint16_t>(slow_ >> slow_shift);
    }
    ++count_;
  }

  // Number of updates seen, saturating at kWarmupUpdates (after which the
  // rates are fixed).
  int updates() const { return count_; }

  friend bool operator==(const AdaptiveBit&, const AdaptiveBit&) = default;

 private:
  // bit_width(kWarmupUpdates + 1) == kSlowShift: the warm-up ends when the
  // slow rate reaches its final value.
  static constexpr uint16_t kWarmupUpdates = (1 << (kSlowShift - 1)) - 1;

  // Both estimates stay in [1, 65535] (a shift of at least 1 never reaches 0
  // or 65536), hence p0() in [1, 32767].
  uint16_t fast_ = 1u << 15;
  uint16_t slow_ = 1u << 15;
  // Not a char type, so that stores to it cannot alias the coder's state
  // (which would make the compiler reload it after every update).
  uint16_t count_ = 0;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_ADAPTIVE_BIT_H_
