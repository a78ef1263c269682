// RangeDecoder: reads a stream written by RangeEncoder (codec/range_encoder.h).
// Every Decode* call must mirror the encoder's call (same kind, same model or
// probability, same bit count or total) in the same order.
//
// Robustness: the decoder reads only inside the given span. Past its end it
// reads zero bytes (a valid stream relies on this for up to 4 bytes); every
// call does a bounded amount of work and every input, however corrupt, gives
// some values without undefined behaviour. ok()/status() then tell whether
// the input was certainly damaged: reading more than 4 bytes past the end, an
// out-of-range multi-symbol target, or a decoder state that no valid stream
// produces. ok() == true does not prove integrity; frame payloads with a
// checksum (codec/container.h) for that.
//
// Lifetimes and thread-safety: the span is borrowed and must outlive the
// decoder. Not thread-safe. Cheap to construct (no heap memory).
#ifndef MOCAST_CODEC_RANGE_DECODER_H_
#define MOCAST_CODEC_RANGE_DECODER_H_

#include <cstddef>
#include <cstdint>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "codec/adaptive_bit.h"

namespace mocast::codec {

class RangeDecoder {
 public:
  // Number of zero bytes past the end that a valid stream may need.
  static constexpr size_t kMaxValidOverread = 4;

  // Starts decoding the stream held in `data` (exactly the encoder's bytes).
  explicit RangeDecoder(absl::Span<const uint8_t> data);

  RangeDecoder(const RangeDecoder&) = delete;
  RangeDecoder& operator=(const RangeDecoder&) = delete;

  // Mirrors RangeEncoder::EncodeBit: returns 0 or 1 and updates the model.
  int DecodeBit(AdaptiveBit& model) {
    const uint32_t bound = (range_ >> AdaptiveBit::kProbBits) * model.p0();
    int bit;
    if (code_ < bound) {
      range_ = bound;
      bit = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      bit = 1;
    }
    model.Update(bit);
    Normalize();
    return bit;
  }

  // Mirrors RangeEncoder::EncodeBitWithProbability (p0 in [1, 32767]; other
  // values are clamped into that range).
  int DecodeBitWithProbability(uint32_t p0) {
    if (p0 < 1) p0 = 1;
    if (p0 >= (1u << AdaptiveBit::kProbBits)) {
      p0 = (1u << AdaptiveBit::kProbBits) - 1;
    }
    const uint32_t bound = (range_ >> AdaptiveBit::kProbBits) * p0;
    int bit;
    if (code_ < bound) {
      range_ = bound;
      bit = 0;
    } else {
      code_ -= bound;
      range_ -= bound;
      bit = 1;
    }
    Normalize();
    return bit;
  }

  // Mirrors RangeEncoder::EncodeBypass: returns `num_bits` (0..32; clamped)
  // bits, the first decoded bit most significant. Any split of the encoder's
  // bits into calls works.
  uint32_t DecodeBypass(int num_bits);

  // Mirrors RangeEncoder::EncodeUniform (num_bits clamped to 0..32; the
  // same split into calls as the encoder's).
  uint32_t DecodeUniform(int num_bits) {
    num_bits = num_bits < 0 ? 0 : num_bits > 32 ? 32 : num_bits;
    uint32_t value = 0;
    while (num_bits > 0) {
      const int k = num_bits < 16 ? num_bits : 16;
      num_bits -= k;
      range_ >>= k;
      uint32_t chunk = code_ / range_;
      if ((chunk >> k) != 0) {  // only in a corrupt stream
        corrupt_ = true;
        chunk = (1u << k) - 1u;
      }
      code_ -= chunk * range_;
      value = (value << k) | chunk;
      Normalize();
    }
    return value;
  }

  // Multi-symbol decoding, in two steps mirroring RangeEncoder::EncodeSymbol:
  //   uint32_t target = dec.DecodeSymbolTarget(total_bits);
  //   ... find the symbol with cum <= target < cum + freq ...
  //   dec.ConsumeSymbol(cum, freq);
  // DecodeSymbolTarget returns a value in [0, 2^total_bits) (total_bits is
  // clamped to [1, 16]); ConsumeSymbol must follow before any other call.
  // A freq of 0 or a symbol not containing the target marks the stream
  // corrupt (the decoder stays well defined).
  uint32_t DecodeSymbolTarget(int total_bits);
  void ConsumeSymbol(uint32_t cum, uint32_t freq);

  // False when the input is certainly truncated or corrupt (see the file
  // comment). Meaningful at any point; check it after the last Decode* call.
  bool ok() const {
    return !corrupt_ && overread_ <= kMaxValidOverread && code_ < range_;
  }
  // OkStatus() if ok(), else DataLoss saying why.
  absl::Status status() const;

  // Bytes read past the end of the span so far (zeros were used instead).
  size_t overread() const { return overread_; }
  // Bytes consumed from the span so far (at most its size).
  size_t position() const { return static_cast<size_t>(next_ - begin_); }

 private:
  static constexpr uint32_t kTop = 1u << 24;

  uint8_t NextByte() {
    if (next_ != end_) return *next_++;
    ++overread_;
    return 0;
  }
  void Normalize() {
    while (range_ < kTop) {
      range_ <<= 8;
      code_ = (code_ << 8) | NextByte();
    }
  }

  const uint8_t* begin_;
  const uint8_t* next_;
  const uint8_t* end_;
  uint32_t code_ = 0;  // offset of the coded value inside the interval
  uint32_t range_ = 0xFFFFFFFFu;
  uint32_t symbol_unit_ = 0;  // range >> total_bits between the two steps
  uint32_t symbol_target_ = 0;
  uint32_t symbol_total_ = 0;
  size_t overread_ = 0;
  bool corrupt_ = false;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_RANGE_DECODER_H_
