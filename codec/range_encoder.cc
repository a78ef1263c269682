#include "codec/range_encoder.h"

#include <algorithm>
#include <bit>

namespace mocast::codec {

void RangeEncoder::Reset(std::vector<uint8_t>* out) {
  out_ = out;
  start_ = out->size();
  low_ = 0;
  range_ = 0xFFFFFFFFu;
  pending_ff_ = 0;
  cache_ = 0;
  has_cache_ = false;
  shifts_ = 0;
}

RangeEncoder::RangeEncoder(std::vector<uint8_t>* out, const Snapshot& from) {
  assert(out->size() >= from.written);
  out_ = out;
  start_ = out->size() - from.written;
  low_ = from.low;
  range_ = from.range;
  pending_ff_ = from.pending_ff;
  cache_ = from.cache;
  has_cache_ = from.has_cache;
  shifts_ = from.shifts;
}

void RangeEncoder::ShiftLow() {
  ++shifts_;
  // A top byte of 0xFF may still receive a carry: hold it back until a byte
  // below 0xFF (or the carry itself) arrives.
  if (static_cast<uint32_t>(low_) < 0xFF000000u || (low_ >> 32) != 0) {
    const uint8_t carry = static_cast<uint8_t>(low_ >> 32);
    // The interval starts inside [0, 2^32), so the dropped first byte of the
    // stream (LZMA's "cache" at start) never receives a carry: it is 0.
    if (has_cache_) out_->push_back(static_cast<uint8_t>(cache_ + carry));
    for (; pending_ff_ > 0; --pending_ff_) {
      out_->push_back(static_cast<uint8_t>(0xFF + carry));
    }
    cache_ = static_cast<uint8_t>(low_ >> 24);
    has_cache_ = true;
  } else {
    ++pending_ff_;
  }
  low_ = (low_ & 0x00FFFFFFu) << 8;
}

void RangeEncoder::EncodeBypass(uint32_t value, int num_bits) {
  assert(num_bits >= 0 && num_bits <= 32);
  num_bits = std::clamp(num_bits, 0, 32);
  // One bit at a time (LZMA's "direct bits"): no division in the decoder,
  // and any split of a bit string into calls codes the same.
  for (int i = num_bits - 1; i >= 0; --i) {
    range_ >>= 1;
    if ((value >> i) & 1) low_ += range_;
    Normalize();
  }
}

size_t RangeEncoder::Finish() {
  // Pick the value in [low, low + range) with the most trailing zero bits
  // (a multiple of 2^32, 2^24, ... ; 2^24 always fits since range >= 2^24):
  // the decoder reads zeros past the end, so those bytes need not be written.
  for (int shift = 32; shift >= 0; shift -= 8) {
    const uint64_t mask = (uint64_t{1} << shift) - 1;
    const uint64_t rounded = (low_ + mask) & ~mask;
    if (rounded < low_ + range_) {
      low_ = rounded;
      break;
    }
  }
  const size_t tail_start = out_->size();
  for (int i = 0; i < 5; ++i) ShiftLow();
  // Drop trailing zeros, at most 4 (bounding how far a valid stream makes the
  // decoder read past its end, which RangeDecoder::ok() checks), and only
  // bytes written by this flush.
  size_t end = out_->size();
  const size_t min_end = std::max(tail_start, end >= 4 ? end - 4 : size_t{0});
  while (end > min_end && (*out_)[end - 1] == 0) --end;
  out_->resize(end);
  const size_t size = out_->size() - start_;
  Reset(out_);
  return size;
}

size_t RangeEncoder::FinishAtLeastOneByte() {
  const size_t size = Finish();
  if (size > 0) return size;
  out_->push_back(0);
  Reset(out_);  // a next stream starts after the byte
  return 1;
}

uint64_t RangeEncoder::BitsSoFar() const {
  // 8 bits per byte shifted out of the window, plus the bits the window has
  // consumed (32 - log2(range)).
  return 8 * shifts_ + static_cast<uint64_t>(std::countl_zero(range_));
}

}  // namespace mocast::codec
