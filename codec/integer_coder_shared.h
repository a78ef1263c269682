// IntegerContext: the adaptive models behind EncodeInteger/DecodeInteger
// (codec/integer_encoder.h, codec/integer_decoder.h), and the binarization
// they share.
//
// A signed integer v, |v| < 2^31, is coded as
//   zero flag        v == 0 ?                      model zero[s]
//   sign             v < 0 ?                       model sign[s]
//   magnitude class  c = floor(log2 |v|) in 0..30, unary: "c > i" for
//                    i = 0, 1, ... (no terminator after class 30),
//                    model more[s][min(i, kIntegerClassContexts - 1)]
//   mantissa         the c bits of |v| below its leading one, most
//                    significant first: the first with mantissa_hi[c], the
//                    second with mantissa_lo[c][first bit], the rest bypass.
// where s is the caller's context selector in [0, kIntegerSelectors): a small
// number the caller derives from data the decoder already has (typically
// IntegerMagnitudeBucket() of the previous residual of the same channel, or a
// neighbour's), so the statistics can be conditioned on recent activity. The
// zero, sign and class models are per selector; the mantissa models are
// shared by all selectors of one context.
//
// Which IntegerContext codes which values is the caller's choice (one per
// channel, per transform coefficient index, ...): each holds ~1.6 KB of
// models. Encoder and decoder must make the same choices and start from the
// same state (a default-constructed or Reset() context).
//
// A plain value type: copy it to snapshot (e.g. for trial encodes), Reset()
// to restart adaptation (e.g. at an intra frame). Not thread-safe.
#ifndef MOCAST_CODEC_INTEGER_CODER_SHARED_H_
#define MOCAST_CODEC_INTEGER_CODER_SHARED_H_

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>

#include "codec/adaptive_bit.h"

namespace mocast::codec {

// Number of context selectors of an IntegerContext.
inline constexpr int kIntegerSelectors = 8;
// Largest magnitude class: magnitudes up to 2^31 - 1.
inline constexpr int kIntegerMaxClass = 30;
// Largest magnitude the integer coder represents (encoders clamp to it).
inline constexpr int32_t kIntegerMaxMagnitude = 0x7FFFFFFF;
// Unary class decisions i >= kIntegerClassContexts - 1 share one model.
inline constexpr int kIntegerClassContexts = 20;

struct IntegerContext {
  struct Selector {
    AdaptiveBit zero;
    AdaptiveBit sign;
    std::array<AdaptiveBit, kIntegerClassContexts> more;
    friend bool operator==(const Selector&, const Selector&) = default;
  };
  std::array<Selector, kIntegerSelectors> selectors;
  std::array<AdaptiveBit, kIntegerMaxClass + 1> mantissa_hi;
  std::array<std::array<AdaptiveBit, 2>, kIntegerMaxClass + 1> mantissa_lo;

  void Reset() { *this = IntegerContext(); }
  friend bool operator==(const IntegerContext&,
                         const IntegerContext&) = default;
};

// WideIntegerContext: the same integers for values whose magnitude class is
// usually large (lossless mode: differences of float32 bit patterns, often
// 2^10 to 2^20). The class is coded as 5 bits, most significant first, on a
// binary tree of adaptive models (node 1 the root, node 2 n + b the child
// for bit b; classes 0..30, so 31 is never coded) instead of in unary: five
// decisions instead of c + 1, and any class distribution can be learned.
// Zero flag, sign and mantissa as in IntegerContext.
struct WideIntegerContext {
  struct Selector {
    AdaptiveBit zero;
    AdaptiveBit sign;
    std::array<AdaptiveBit, 32> class_tree;  // node 0 unused
    friend bool operator==(const Selector&, const Selector&) = default;
  };
  std::array<Selector, kIntegerSelectors> selectors;
  std::array<AdaptiveBit, kIntegerMaxClass + 1> mantissa_hi;
  std::array<std::array<AdaptiveBit, 2>, kIntegerMaxClass + 1> mantissa_lo;

  void Reset() { *this = WideIntegerContext(); }
  friend bool operator==(const WideIntegerContext&,
                         const WideIntegerContext&) = default;
};

// A ready-made selector: min(bit_width(magnitude), kIntegerSelectors - 1),
// i.e. 0 for 0, 1 for 1, 2 for 2..3, 3 for 4..7, ..., 7 for >= 64.
inline int IntegerMagnitudeBucket(uint32_t magnitude) {
  return std::min(static_cast<int>(std::bit_width(magnitude)),
                  kIntegerSelectors - 1);
}

// |v| as an unsigned number, clamped to kIntegerMaxMagnitude (so INT32_MIN
// maps to 2^31 - 1). Defined for every int32_t.
inline uint32_t IntegerMagnitude(int32_t v) {
  const uint32_t m =
      v < 0 ? 0u - static_cast<uint32_t>(v) : static_cast<uint32_t>(v);
  return std::min(m, static_cast<uint32_t>(kIntegerMaxMagnitude));
}

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_INTEGER_CODER_SHARED_H_
