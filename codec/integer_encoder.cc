#include "codec/integer_encoder.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>

namespace mocast::codec {
namespace {

// -log2(p / 2^15) for p = 8 i + 4, i.e. sampled at the centre of each of
// 4096 buckets of the 15-bit probability.
const std::array<float, 4096>& CostTable() {
  static const std::array<float, 4096> table = [] {
    std::array<float, 4096> t{};
    for (int i = 0; i < 4096; ++i) {
      t[i] = static_cast<float>(-std::log2((8.0 * i + 4.0) / 32768.0));
    }
    return t;
  }();
  return table;
}

double BitCost(const AdaptiveBit& model, int bit) {
  const uint32_t p0 = model.p0();
  const uint32_t p = bit == 0 ? p0 : (1u << AdaptiveBit::kProbBits) - p0;
  return CostTable()[p >> 3];
}

// The bits of magnitude m (class c) below its leading one, with the models
// both context types share.
template <typename Context>
void EncodeMantissa(RangeEncoder& encoder, Context& ctx, int c, uint32_t m) {
  if (c == 0) return;
  const int hi = (m >> (c - 1)) & 1;
  encoder.EncodeBit(ctx.mantissa_hi[c], hi);
  if (c == 1) return;
  encoder.EncodeBit(ctx.mantissa_lo[c][hi], (m >> (c - 2)) & 1);
  if (c == 2) return;
  encoder.EncodeUniform(m & ((1u << (c - 2)) - 1u), c - 2);
}

}  // namespace

void EncodeInteger(RangeEncoder& encoder, IntegerContext& ctx, int selector,
                   int32_t value) {
  IntegerContext::Selector& sel =
      ctx.selectors[std::clamp(selector, 0, kIntegerSelectors - 1)];
  const uint32_t m = IntegerMagnitude(value);
  encoder.EncodeBit(sel.zero, m != 0);
  if (m == 0) return;
  encoder.EncodeBit(sel.sign, value < 0);
  const int c = std::bit_width(m) - 1;
  for (int i = 0; i < kIntegerMaxClass; ++i) {
    const int more = c > i;
    encoder.EncodeBit(sel.more[std::min(i, kIntegerClassContexts - 1)], more);
    if (!more) break;
  }
  EncodeMantissa(encoder, ctx, c, m);
}

void EncodeWideInteger(RangeEncoder& encoder, WideIntegerContext& ctx,
                       int selector, int32_t value) {
  WideIntegerContext::Selector& sel =
      ctx.selectors[std::clamp(selector, 0, kIntegerSelectors - 1)];
  const uint32_t m = IntegerMagnitude(value);
  encoder.EncodeBit(sel.zero, m != 0);
  if (m == 0) return;
  encoder.EncodeBit(sel.sign, value < 0);
  const int c = std::bit_width(m) - 1;
  int node = 1;
  for (int bit = 4; bit >= 0; --bit) {
    const int b = (c >> bit) & 1;
    encoder.EncodeBit(sel.class_tree[node], b);
    node = 2 * node + b;
  }
  EncodeMantissa(encoder, ctx, c, m);
}

double EstimateIntegerBits(const IntegerContext& ctx, int selector,
                           int32_t value) {
  const IntegerContext::Selector& sel =
      ctx.selectors[std::clamp(selector, 0, kIntegerSelectors - 1)];
  const uint32_t m = IntegerMagnitude(value);
  double bits = BitCost(sel.zero, m != 0);
  if (m == 0) return bits;
  bits += BitCost(sel.sign, value < 0);
  const int c = std::bit_width(m) - 1;
  for (int i = 0; i < kIntegerMaxClass; ++i) {
    const int more = c > i;
    bits += BitCost(sel.more[std::min(i, kIntegerClassContexts - 1)], more);
    if (!more) break;
  }
  if (c == 0) return bits;
  const int hi = (m >> (c - 1)) & 1;
  bits += BitCost(ctx.mantissa_hi[c], hi);
  if (c == 1) return bits;
  bits += BitCost(ctx.mantissa_lo[c][hi], (m >> (c - 2)) & 1);
  return bits + (c - 2);
}

}  // namespace mocast::codec
