// LaplaceModel: an adaptive multi-symbol model of signed integer residuals,
// for the MPEG-4-style baseline coders ("an adaptive arithmetic coder with a
// Laplacian model per channel whose scale tracks the running mean of
// |residual|"), coded with RangeEncoder / RangeDecoder.
//
// The model: integer k has the probability of a Laplacian of scale b over
// [k - 0.5, k + 0.5]. Values with |k| <= K(b) are symbols of one alphabet
// (frequencies summing to 2^kLaplaceTotalBits, each >= 1); larger ones are a
// signed escape symbol followed by |k| - K(b) - 1 as an Exp-Golomb code (of
// order ~log2 b) in bypass bits. K(b) is the largest |k| whose ideal
// frequency is >= 1, at most kLaplaceMaxDirect.
//
// The scale is one of kLaplaceScaleCount log-spaced values b_j = 2^((j-30)/6)
// (1/32 .. ~1825; the smallest is the floor). The model tracks the running
// mean of |k| in fixed point (during the first samples a true running mean
// including the prior, then exponential forgetting with rate
// 2^-adaptation_shift) and codes each value with the scale whose expected
// |k| is nearest (in ratio) to that mean. The tables are built once, on
// first use, by deterministic code (IEEE double +, -, *, /, sqrt and ldexp
// only, without contraction), so encoder and decoder agree on every platform.
//
// Thread-safety: the tables are immutable and shared (their lazy
// construction is thread-safe); a LaplaceModel is a small value type owned by
// one coder at a time. Encode/Decode borrow the coder only for the call.
#ifndef MOCAST_CODEC_LAPLACE_MODEL_H_
#define MOCAST_CODEC_LAPLACE_MODEL_H_

#include <cstdint>

#include "absl/types/span.h"

namespace mocast::codec {

class RangeEncoder;
class RangeDecoder;

inline constexpr int kLaplaceScaleCount = 96;
inline constexpr int kLaplaceTotalBits = 16;
inline constexpr int kLaplaceMaxDirect = 2047;

// One immutable frequency table. Symbol s in [0, 2K + 3) occupies
// [cum[s], cum[s + 1]): s = 0 is the negative escape, s = 1 .. 2K + 1 the
// values -K .. K, s = 2K + 2 the positive escape.
struct LaplaceTable {
  double scale = 0;                // b
  int max_direct = 0;              // K
  int escape_order = 0;            // Exp-Golomb order of the escaped excess
  uint64_t mean_q16 = 0;           // expected |k| under the model, times 2^16
  absl::Span<const uint32_t> cum;  // 2K + 4 entries, cum.back() == 2^16
};

// The table of scale index j (clamped to [0, kLaplaceScaleCount)).
const LaplaceTable& GetLaplaceTable(int scale_index);

// The scale index a running mean of |k| (times 2^16) selects.
int LaplaceScaleIndexForMean(uint64_t mean_q16);

class LaplaceModel {
 public:
  struct Options {
    // After the warm-up, the running mean moves by 2^-adaptation_shift of
    // the difference per value (clamped to [0, 16]; 4: a memory of ~16
    // values).
    int adaptation_shift = 4;
    // Prior running mean of |residual|, counted as one observation.
    double initial_mean = 1.0;
  };

  LaplaceModel() : LaplaceModel(Options()) {}
  explicit LaplaceModel(const Options& options);

  // Codes `value` (|value| clamped to 2^31 - 1) and adapts.
  void Encode(RangeEncoder& encoder, int32_t value);
  // Mirrors Encode. On corrupt input returns some value in
  // [-(2^31 - 1), 2^31 - 1] after bounded work; see RangeDecoder::ok().
  int32_t Decode(RangeDecoder& decoder);

  // Cost in bits Encode(value) would have now (not bit-exact; for analysis).
  double EstimateBits(int32_t value) const;

  // Back to the state after construction.
  void Reset();

  int scale_index() const { return scale_index_; }
  double scale() const { return GetLaplaceTable(scale_index_).scale; }
  // The running mean of |k| times 2^16.
  uint64_t mean_q16() const { return static_cast<uint64_t>(mean_q16_); }

 private:
  void Update(uint32_t magnitude);

  int adaptation_shift_;
  int64_t initial_mean_q16_;
  int64_t mean_q16_;
  uint32_t count_;  // observations including the prior, saturating
  int scale_index_;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_LAPLACE_MODEL_H_
