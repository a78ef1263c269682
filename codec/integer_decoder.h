// DecodeInteger: reads one signed integer written by EncodeInteger
// (codec/integer_encoder.h), with the binarization of
// codec/integer_coder_shared.h.
//
// On corrupt input it returns some value in [-(2^31 - 1), 2^31 - 1] after a
// bounded amount of work (at most 30 class decisions and 30 mantissa bits);
// the decoder's ok()/status() report the damage. Thread-safety: none; the
// decoder and the context are the caller's, and both are modified.
#ifndef MOCAST_CODEC_INTEGER_DECODER_H_
#define MOCAST_CODEC_INTEGER_DECODER_H_

#include <cstdint>

#include "codec/integer_coder_shared.h"
#include "codec/range_decoder.h"

namespace mocast::codec {

// Decodes one integer from `ctx` under `selector` (clamped to
// [0, kIntegerSelectors)), updating the models exactly as the encoder did.
int32_t DecodeInteger(RangeDecoder& decoder, IntegerContext& ctx, int selector);

// Reads what EncodeWideInteger wrote. A class of 31 (never written) is
// corrupt input: it decodes as class 30.
int32_t DecodeWideInteger(RangeDecoder& decoder, WideIntegerContext& ctx,
                          int selector);

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_INTEGER_DECODER_H_
