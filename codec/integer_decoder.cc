#include "codec/integer_decoder.h"

#include <algorithm>

namespace mocast::codec {

namespace {

// The mantissa below the leading one of a magnitude of class c, with the
// models both context types share, and the sign applied.
template <typename Context>
int32_t WithMantissa(RangeDecoder& decoder, Context& ctx, int c,
                     bool negative) {
  uint32_t m = 1;
  if (c >= 1) {
    const int hi = decoder.DecodeBit(ctx.mantissa_hi[c]);
    m = 2u | static_cast<uint32_t>(hi);
    if (c >= 2) {
      m = (m << 1) |
          static_cast<uint32_t>(decoder.DecodeBit(ctx.mantissa_lo[c][hi]));
      if (c >= 3) m = (m << (c - 2)) | decoder.DecodeUniform(c - 2);
    }
  }
  // c <= 30, so m < 2^31.
  const int32_t magnitude = static_cast<int32_t>(m);
  return negative ? -magnitude : magnitude;
}

}  // namespace

int32_t DecodeInteger(RangeDecoder& decoder, IntegerContext& ctx,
                      int selector) {
  IntegerContext::Selector& sel =
      ctx.selectors[std::clamp(selector, 0, kIntegerSelectors - 1)];
  if (decoder.DecodeBit(sel.zero) == 0) return 0;
  const bool negative = decoder.DecodeBit(sel.sign) != 0;
  int c = 0;
  while (c < kIntegerMaxClass &&
         decoder.DecodeBit(sel.more[std::min(c, kIntegerClassContexts - 1)])) {
    ++c;
  }
  return WithMantissa(decoder, ctx, c, negative);
}

int32_t DecodeWideInteger(RangeDecoder& decoder, WideIntegerContext& ctx,
                          int selector) {
  WideIntegerContext::Selector& sel =
      ctx.selectors[std::clamp(selector, 0, kIntegerSelectors - 1)];
  if (decoder.DecodeBit(sel.zero) == 0) return 0;
  const bool negative = decoder.DecodeBit(sel.sign) != 0;
  int node = 1;
  for (int bit = 0; bit < 5; ++bit) {
    node = 2 * node + decoder.DecodeBit(sel.class_tree[node]);
  }
  const int c = std::min(node - 32, kIntegerMaxClass);
  return WithMantissa(decoder, ctx, c, negative);
}

}  // namespace mocast::codec
