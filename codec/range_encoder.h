// RangeEncoder: the arithmetic (range) encoder under every entropy-coded
// payload of mocast. It codes adaptive binary decisions (AdaptiveBit), raw
// "bypass" bits and symbols of a multi-symbol alphabet given as
// (cumulative frequency, frequency, total = 2^total_bits), and appends the
// bytes to a caller-owned std::vector<uint8_t>. RangeDecoder
// (codec/range_decoder.h) reads them back.
//
// The coder is an LZMA-style carry-propagating range coder with a 32-bit range
// kept in [2^24, 2^32) and only integer arithmetic, so the output is identical
// on every platform. Two details keep small payloads small:
//  - LZMA's always-zero first byte is not written;
//  - Finish() writes the shortest tail that still decodes correctly when the
//    decoder reads zeros past the end, and drops up to 4 trailing zero bytes.
//    An empty stream is 0 bytes; one fair bit costs at most 1 byte.
// The decoder therefore needs the exact byte count of the stream (the caller
// frames it, e.g. as the rest of a packet or with a length prefix).
//
// Usage:
//   std::vector<uint8_t> bytes;
//   RangeEncoder enc(&bytes);
//   enc.EncodeBit(model, 1);
//   enc.EncodeSymbol(cum, freq, 15);
//   size_t size = enc.Finish();  // bytes ends with the complete stream
//
// Lifetimes and thread-safety: `out` is borrowed and must outlive the encoder
// (or the next Reset()); bytes before the encoder's start position are never
// touched. Not thread-safe. The object holds no heap memory of its own: make
// one per stream or reuse it with Reset().
#ifndef MOCAST_CODEC_RANGE_ENCODER_H_
#define MOCAST_CODEC_RANGE_ENCODER_H_

#include <algorithm>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "codec/adaptive_bit.h"

namespace mocast::codec {

// The models an encoder updated, each with its state before the update, in
// order: what UndoModels needs to take a trial encoding back.
using ModelJournal = std::vector<std::pair<AdaptiveBit*, AdaptiveBit>>;

// Restores the models of the journal's entries past the first `keep` to
// their recorded states, last first, and drops those entries. With `redo`,
// each model's state before it is restored is appended there first, for
// RedoModels.
inline void UndoModels(ModelJournal& journal, size_t keep = 0,
                       ModelJournal* redo = nullptr) {
  while (journal.size() > keep) {
    auto& [model, state] = journal.back();
    if (redo != nullptr) redo->emplace_back(model, *model);
    *model = state;
    journal.pop_back();
  }
}

// Takes the models forward again by the last `count` entries of `redo`
// (from UndoModels: the earliest undone first) and drops them, recording
// in `journal` what it changes, so that UndoModels can take them back once
// more.
inline void RedoModels(ModelJournal& redo, size_t count,
                       ModelJournal& journal) {
  for (; count > 0 && !redo.empty(); --count) {
    auto& [model, state] = redo.back();
    journal.emplace_back(model, *model);
    *model = state;
    redo.pop_back();
  }
}

class RangeEncoder {
 public:
  // The state of a stream between two calls, with the bytes written by
  // then: what it takes to code the rest of the stream again differently.
  struct Snapshot {
    uint64_t low = 0;
    uint32_t range = 0;
    uint64_t pending_ff = 0;
    uint8_t cache = 0;
    bool has_cache = false;
    uint64_t shifts = 0;
    size_t written = 0;  // bytes_written()
  };

  // Starts a stream that appends to *out.
  explicit RangeEncoder(std::vector<uint8_t>* out) { Reset(out); }
  // Continues a stream from `from`: *out must hold the stream's first
  // from.written bytes, as written by then, and nothing after them.
  RangeEncoder(std::vector<uint8_t>* out, const Snapshot& from);

  Snapshot snapshot() const {
    return {low_,       range_,  pending_ff_,    cache_,
            has_cache_, shifts_, bytes_written()};
  }

  RangeEncoder(const RangeEncoder&) = delete;
  RangeEncoder& operator=(const RangeEncoder&) = delete;

  // Abandons the current stream (bytes already appended stay) and starts a new
  // one appending to *out.
  void Reset(std::vector<uint8_t>* out);

  // Codes `bit` (0 or 1; nonzero counts as 1) with the model's probability,
  // then updates the model.
  void EncodeBit(AdaptiveBit& model, int bit) {
    if (journal_ != nullptr) journal_->emplace_back(&model, model);
    const uint32_t bound = (range_ >> AdaptiveBit::kProbBits) * model.p0();
    if (bit == 0) {
      range_ = bound;
    } else {
      low_ += bound;
      range_ -= bound;
    }
    model.Update(bit);
    Normalize();
  }

  // Records every model EncodeBit updates from now on in *journal (null:
  // none, the default; Reset() keeps the journal).
  void set_journal(ModelJournal* journal) { journal_ = journal; }

  // Codes `bit` with a fixed probability P(0) = p0 / 2^15, p0 in [1, 32767]
  // (other values are clamped into that range, as the decoder does).
  void EncodeBitWithProbability(uint32_t p0, int bit) {
    p0 = std::clamp(p0, 1u, (1u << AdaptiveBit::kProbBits) - 1);
    const uint32_t bound = (range_ >> AdaptiveBit::kProbBits) * p0;
    if (bit == 0) {
      range_ = bound;
    } else {
      low_ += bound;
      range_ -= bound;
    }
    Normalize();
  }

  // Codes the low `num_bits` bits of `value` (num_bits clamped to 0..32), most
  // significant first, each with probability 1/2 (no model). Bits are coded
  // one by one, so EncodeBypass(v, 5) may be read back as DecodeBypass(2)
  // then DecodeBypass(3).
  void EncodeBypass(uint32_t value, int num_bits);

  // The low `num_bits` (0..32) bits of `value` as uniform symbols: the top
  // min(num_bits, 16) bits first, then the next up to 16, each chunk c of k
  // bits as range >>= k, low += range * c (EncodeSymbol(c, 1, k)). One
  // division per chunk in the decoder instead of a step per bit. Unlike
  // EncodeBypass, the split into calls is part of what is coded.
  void EncodeUniform(uint32_t value, int num_bits) {
    assert(num_bits >= 0 && num_bits <= 32);
    num_bits = std::clamp(num_bits, 0, 32);
    while (num_bits > 0) {
      const int k = num_bits < 16 ? num_bits : 16;
      num_bits -= k;
      const uint32_t chunk = (value >> num_bits) & ((1u << k) - 1u);
      range_ >>= k;
      low_ += uint64_t{range_} * chunk;
      Normalize();
    }
  }

  // Codes a symbol occupying [cum, cum + freq) of an alphabet whose
  // frequencies sum to 2^total_bits. Requires 1 <= total_bits <= 16,
  // freq >= 1 and cum + freq <= 2^total_bits (asserted; in release builds
  // out-of-range arguments are clamped so the coder never hangs, but the
  // symbol is then not decodable).
  void EncodeSymbol(uint32_t cum, uint32_t freq, int total_bits) {
    assert(total_bits >= 1 && total_bits <= 16);
    assert(freq >= 1 && uint64_t{cum} + freq <= (1u << total_bits));
    total_bits = std::clamp(total_bits, 1, 16);
    const uint32_t total = 1u << total_bits;
    cum = std::min(cum, total - 1);
    freq = std::clamp(freq, 1u, total - cum);
    const uint32_t r = range_ >> total_bits;
    low_ += uint64_t{r} * cum;
    range_ = r * freq;
    Normalize();
  }

  // Flushes the stream into *out and returns its size in bytes. Afterwards
  // the encoder is ready for a new, independent stream appended after this
  // one (the decoder of each stream must be given exactly that stream's
  // bytes).
  size_t Finish();
  // Finish(), but a stream whose bytes would all be dropped (under 8 bits,
  // every symbol at the bottom of its interval) is written as one zero
  // byte, which its decoder reads the same. Every group payload ends so,
  // since a packet takes an empty payload for a group that sent nothing
  // (low-delay and block intra payloads open with 8 bits of step index and
  // keep a byte anyway; a lossless one of zeros did not). Returns the size,
  // >= 1.
  size_t FinishAtLeastOneByte();

  // Bytes of the current stream appended to *out so far (some more may be
  // held back waiting for a carry; Finish() writes them).
  size_t bytes_written() const { return out_->size() - start_; }

  // Information coded into the current stream so far, in bits, to within one
  // bit (the finished stream is at most about 1 byte longer than this / 8,
  // rounded up). For rate control. O(1).
  uint64_t BitsSoFar() const;

 private:
  static constexpr uint32_t kTop = 1u << 24;

  void Normalize() {
    while (range_ < kTop) {
      range_ <<= 8;
      ShiftLow();
    }
  }
  void ShiftLow();

  std::vector<uint8_t>* out_ = nullptr;
  size_t start_ = 0;
  uint64_t low_ = 0;         // 32 bits of interval start, plus a carry bit
  uint32_t range_ = 0;       // interval width, in [2^24, 2^32) between calls
  uint64_t pending_ff_ = 0;  // 0xFF bytes waiting for a possible carry
  uint8_t cache_ = 0;        // the byte before the pending 0xFF run
  bool has_cache_ = false;   // false until the (dropped) first byte passed
  uint64_t shifts_ = 0;      // bytes shifted out of the window so far
  ModelJournal* journal_ = nullptr;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_RANGE_ENCODER_H_
