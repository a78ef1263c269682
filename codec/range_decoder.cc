#include "codec/range_decoder.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace mocast::codec {

RangeDecoder::RangeDecoder(absl::Span<const uint8_t> data)
    : begin_(data.data()), next_(data.data()), end_(data.data() + data.size()) {
  for (int i = 0; i < 4; ++i) code_ = (code_ << 8) | NextByte();
}

uint32_t RangeDecoder::DecodeBypass(int num_bits) {
  num_bits = std::clamp(num_bits, 0, 32);
  uint32_t value = 0;
  for (int i = 0; i < num_bits; ++i) {
    range_ >>= 1;
    const uint32_t bit = code_ >= range_ ? 1u : 0u;
    code_ -= range_ & (0u - bit);
    value = (value << 1) | bit;
    Normalize();
  }
  return value;
}

uint32_t RangeDecoder::DecodeSymbolTarget(int total_bits) {
  total_bits = std::clamp(total_bits, 1, 16);
  symbol_unit_ = range_ >> total_bits;
  uint32_t target = code_ / symbol_unit_;
  const uint32_t total = 1u << total_bits;
  if (target >= total) {
    corrupt_ = true;
    target = total - 1;
  }
  symbol_target_ = target;
  symbol_total_ = total;
  return target;
}

void RangeDecoder::ConsumeSymbol(uint32_t cum, uint32_t freq) {
  if (symbol_unit_ == 0) {  // no DecodeSymbolTarget() before
    corrupt_ = true;
    DecodeSymbolTarget(16);
  }
  // Any inconsistency would let the range collapse to 0 (and Normalize spin)
  // or wrap: fall back to a 1-wide symbol at the target.
  if (freq == 0 || uint64_t{cum} + freq > symbol_total_ ||
      symbol_target_ < cum || symbol_target_ - cum >= freq) {
    corrupt_ = true;
    cum = symbol_target_;
    freq = 1;
  }
  code_ -= symbol_unit_ * cum;
  range_ = symbol_unit_ * freq;
  symbol_unit_ = 0;
  Normalize();
}

absl::Status RangeDecoder::status() const {
  if (ok()) return absl::OkStatus();
  if (overread_ > kMaxValidOverread) {
    return absl::DataLossError(absl::StrCat(
        "range decoder: read ", overread_, " bytes past the end of a ",
        end_ - begin_, "-byte stream (truncated or corrupt)"));
  }
  return absl::DataLossError(
      absl::StrCat("range decoder: inconsistent state after ", position(),
                   " of ", end_ - begin_, " bytes (corrupt stream)"));
}

}  // namespace mocast::codec
