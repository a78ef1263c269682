// libFuzzer target for the entropy coders. Two checks per input:
//  1. Decoding: the bytes are fed to RangeDecoder-based integer and Laplace
//     decoding and to raw binary/bypass/symbol decoding; nothing may crash,
//     read out of bounds or loop, and every value must be in range.
//  2. Round trip: the bytes are read as (selector, value) pairs, coded with
//     EncodeInteger and LaplaceModel, and must decode back exactly with
//     ok() decoders.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "absl/types/span.h"
#include "codec/adaptive_bit.h"
#include "codec/integer_coder_shared.h"
#include "codec/integer_decoder.h"
#include "codec/integer_encoder.h"
#include "codec/laplace_model.h"
#include "codec/range_decoder.h"
#include "codec/range_encoder.h"

namespace {

using namespace mocast::codec;  // NOLINT: a fuzz driver

constexpr int32_t kMin = -kIntegerMaxMagnitude;

void DecodeGarbage(absl::Span<const uint8_t> bytes) {
  const size_t n = 4 * bytes.size() + 16;
  {
    RangeDecoder dec(bytes);
    IntegerContext ctx;
    int selector = 0;
    for (size_t i = 0; i < n; ++i) {
      const int32_t v = DecodeInteger(dec, ctx, selector);
      if (v < kMin) abort();
      selector = IntegerMagnitudeBucket(IntegerMagnitude(v));
    }
    if (dec.position() > bytes.size()) abort();
    (void)dec.status();
  }
  {
    RangeDecoder dec(bytes);
    LaplaceModel model;
    for (size_t i = 0; i < n; ++i) {
      if (model.Decode(dec) < kMin) abort();
    }
    if (dec.position() > bytes.size()) abort();
  }
  {
    RangeDecoder dec(bytes);
    AdaptiveBit bits[3];
    for (size_t i = 0; i < n; ++i) {
      switch (i % 5) {
        case 0:
          dec.DecodeBit(bits[i % 3]);
          break;
        case 1: {
          const int num_bits = static_cast<int>(i % 32);
          if (dec.DecodeBypass(num_bits) >> num_bits != 0) abort();
          break;
        }
        case 2: {
          const int total_bits = 1 + static_cast<int>(i % 16);
          const uint32_t target = dec.DecodeSymbolTarget(total_bits);
          if (target >= (1u << total_bits)) abort();
          dec.ConsumeSymbol(target, 1);
          break;
        }
        case 3:
          dec.DecodeBitWithProbability(static_cast<uint32_t>(i * 977));
          break;
        case 4: {
          const int num_bits = static_cast<int>(i % 33);
          const uint32_t v = dec.DecodeUniform(num_bits);
          if (num_bits < 32 && v >> num_bits != 0) abort();
          break;
        }
      }
    }
    if (dec.position() > bytes.size()) abort();
  }
}

void RoundTrip(absl::Span<const uint8_t> bytes) {
  std::vector<int32_t> values;
  std::vector<int> selectors;
  for (size_t i = 0; i + 5 <= bytes.size(); i += 5) {
    uint32_t raw;
    std::memcpy(&raw, bytes.data() + i + 1, 4);
    // Mostly small values, sometimes huge ones.
    const int shift = bytes[i] >> 3;
    int32_t v = static_cast<int32_t>(raw) >> (shift < 31 ? shift : 31);
    if (v < kMin) v = kMin;
    values.push_back(v);
    selectors.push_back(bytes[i] & 7);
  }
  std::vector<uint8_t> integer_stream, laplace_stream;
  {
    RangeEncoder enc(&integer_stream);
    IntegerContext ctx;
    for (size_t i = 0; i < values.size(); ++i) {
      EncodeInteger(enc, ctx, selectors[i], values[i]);
    }
    enc.Finish();
    RangeEncoder lenc(&laplace_stream);
    LaplaceModel model;
    for (int32_t v : values) model.Encode(lenc, v);
    lenc.Finish();
  }
  RangeDecoder dec(integer_stream);
  IntegerContext ctx;
  for (size_t i = 0; i < values.size(); ++i) {
    if (DecodeInteger(dec, ctx, selectors[i]) != values[i]) abort();
  }
  if (!dec.ok()) abort();
  RangeDecoder ldec(laplace_stream);
  LaplaceModel model;
  for (int32_t v : values) {
    if (model.Decode(ldec) != v) abort();
  }
  if (!ldec.ok()) abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const absl::Span<const uint8_t> bytes(data, size);
  DecodeGarbage(bytes);
  RoundTrip(bytes);
  return 0;
}
