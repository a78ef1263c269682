// EncodeInteger: writes one signed integer with the adaptive, context-modelled
// binarization described in codec/integer_coder_shared.h. DecodeInteger
// (codec/integer_decoder.h) reads it back.
//
// Thread-safety: none; the encoder and the context are the caller's, and both
// are modified. No allocation besides the encoder's output vector growing.
#ifndef MOCAST_CODEC_INTEGER_ENCODER_H_
#define MOCAST_CODEC_INTEGER_ENCODER_H_

#include <cstdint>

#include "codec/integer_coder_shared.h"
#include "codec/range_encoder.h"

namespace mocast::codec {

// Codes `value` in `ctx` under context selector `selector` (clamped to
// [0, kIntegerSelectors)), updating the models. |value| is clamped to
// kIntegerMaxMagnitude (only INT32_MIN is affected).
void EncodeInteger(RangeEncoder& encoder, IntegerContext& ctx, int selector,
                   int32_t value);

// The same with the class on a binary tree (WideIntegerContext).
void EncodeWideInteger(RangeEncoder& encoder, WideIntegerContext& ctx,
                       int selector, int32_t value);

// Cost in bits that EncodeInteger(…, ctx, selector, value) would have right
// now, from the current model probabilities, without changing anything. For
// rate control and rate-distortion decisions; accurate to ~0.01 bit per
// adaptive decision. Not bit-exact across platforms (floating point) and not
// needed to decode.
double EstimateIntegerBits(const IntegerContext& ctx, int selector,
                           int32_t value);

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_INTEGER_ENCODER_H_
