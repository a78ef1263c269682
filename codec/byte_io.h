// Little-endian byte serialization: Put* functions that append fixed-width
// integers and LEB128 varints to a byte buffer, and ByteReader, a
// bounds-checked cursor over a byte span that reads them back and returns
// absl::Status instead of ever reading past the end.
//
// Varints are unsigned LEB128 (7 bits per byte, least significant group
// first, high bit set on every byte but the last). The reader accepts only
// the canonical (shortest) encoding, so every value has exactly one encoding.
// Signed values go through ZigZag (0, -1, 1, -2, ... -> 0, 1, 2, 3, ...).
//
// Buffers: any contiguous container of 1-byte elements with push_back
// (std::vector<uint8_t>, std::string). ByteReader borrows its span, which
// must outlive the reader and every span it returns. Nothing here is
// thread-safe; all functions are reentrant.
#ifndef MOCAST_CODEC_BYTE_IO_H_
#define MOCAST_CODEC_BYTE_IO_H_

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/types/span.h"

namespace mocast::codec {

// Maximum encoded size of a varint of a 32- / 64-bit value.
inline constexpr size_t kMaxVarint32Bytes = 5;
inline constexpr size_t kMaxVarint64Bytes = 10;

// Views the characters of `s` as bytes (no copy; `s` must outlive the span).
inline absl::Span<const uint8_t> AsBytes(std::string_view s) {
  return absl::Span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()),
                                   s.size());
}

inline uint64_t ZigZagEncode64(int64_t v) {
  return (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63);
}
inline int64_t ZigZagDecode64(uint64_t v) {
  return static_cast<int64_t>((v >> 1) ^ (0 - (v & 1)));
}

// Number of bytes PutVarint64(v) appends (1..10).
inline size_t VarintLength(uint64_t v) {
  size_t n = 1;
  while (v >= 0x80) {
    v >>= 7;
    ++n;
  }
  return n;
}

template <typename Buffer>
void PutFixed8(Buffer* out, uint8_t v) {
  out->push_back(static_cast<typename Buffer::value_type>(v));
}

template <typename Buffer>
void PutFixed16(Buffer* out, uint16_t v) {
  for (int i = 0; i < 2; ++i) PutFixed8(out, static_cast<uint8_t>(v >> 8 * i));
}

template <typename Buffer>
void PutFixed32(Buffer* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) PutFixed8(out, static_cast<uint8_t>(v >> 8 * i));
}

template <typename Buffer>
void PutFixed64(Buffer* out, uint64_t v) {
  for (int i = 0; i < 8; ++i) PutFixed8(out, static_cast<uint8_t>(v >> 8 * i));
}

template <typename Buffer>
void PutVarint64(Buffer* out, uint64_t v) {
  while (v >= 0x80) {
    PutFixed8(out, static_cast<uint8_t>(v | 0x80));
    v >>= 7;
  }
  PutFixed8(out, static_cast<uint8_t>(v));
}

template <typename Buffer>
void PutVarint32(Buffer* out, uint32_t v) {
  PutVarint64(out, v);
}

template <typename Buffer>
void PutSignedVarint64(Buffer* out, int64_t v) {
  PutVarint64(out, ZigZagEncode64(v));
}

template <typename Buffer>
void PutBytes(Buffer* out, absl::Span<const uint8_t> bytes) {
  for (uint8_t b : bytes) PutFixed8(out, b);
}

// Reads from a borrowed byte span. Every Read* either succeeds and advances,
// or fails and leaves the position unchanged:
//   OutOfRange - fewer bytes remain than the value needs (truncated input);
//   DataLoss   - a malformed varint (longer than allowed, overflowing the
//                type, or non-canonical).
// Error messages name the byte offset.
class ByteReader {
 public:
  explicit ByteReader(absl::Span<const uint8_t> data) : data_(data) {}

  size_t position() const { return pos_; }
  size_t remaining() const { return data_.size() - pos_; }
  bool AtEnd() const { return pos_ == data_.size(); }
  // The unread rest of the span.
  absl::Span<const uint8_t> Rest() const { return data_.subspan(pos_); }

  absl::StatusOr<uint8_t> ReadFixed8() {
    if (remaining() < 1) return Truncated(1);
    return data_[pos_++];
  }
  absl::StatusOr<uint16_t> ReadFixed16() {
    if (remaining() < 2) return Truncated(2);
    return static_cast<uint16_t>(LoadLittleEndian(2));
  }
  absl::StatusOr<uint32_t> ReadFixed32() {
    if (remaining() < 4) return Truncated(4);
    return static_cast<uint32_t>(LoadLittleEndian(4));
  }
  absl::StatusOr<uint64_t> ReadFixed64() {
    if (remaining() < 8) return Truncated(8);
    return LoadLittleEndian(8);
  }

  absl::StatusOr<uint64_t> ReadVarint64() { return ReadVarint(64); }
  absl::StatusOr<uint32_t> ReadVarint32() {
    absl::StatusOr<uint64_t> v = ReadVarint(32);
    if (!v.ok()) return v.status();
    return static_cast<uint32_t>(*v);
  }
  absl::StatusOr<int64_t> ReadSignedVarint64() {
    absl::StatusOr<uint64_t> v = ReadVarint(64);
    if (!v.ok()) return v.status();
    return ZigZagDecode64(*v);
  }

  // The next n bytes, as a subspan of the reader's span.
  absl::StatusOr<absl::Span<const uint8_t>> ReadBytes(size_t n) {
    if (remaining() < n) return Truncated(n);
    absl::Span<const uint8_t> bytes = data_.subspan(pos_, n);
    pos_ += n;
    return bytes;
  }

  absl::Status Skip(size_t n) {
    if (remaining() < n) return Truncated(n);
    pos_ += n;
    return absl::OkStatus();
  }

 private:
  absl::Status Truncated(size_t needed) const {
    return absl::OutOfRangeError(absl::StrCat(
        "need ", needed, " byte", needed == 1 ? "" : "s", " at offset ", pos_,
        " but only ", remaining(), " remain (truncated input)"));
  }

  // Reads n <= 8 bytes; the caller has checked remaining() >= n.
  uint64_t LoadLittleEndian(size_t n) {
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) v |= uint64_t{data_[pos_ + i]} << (8 * i);
    pos_ += n;
    return v;
  }

  absl::StatusOr<uint64_t> ReadVarint(int bits) {
    const size_t max_bytes = (bits + 6) / 7;
    uint64_t v = 0;
    for (size_t i = 0;; ++i) {
      if (i == max_bytes) {
        return absl::DataLossError(absl::StrCat("varint at offset ", pos_,
                                                " is longer than ", max_bytes,
                                                " bytes"));
      }
      if (pos_ + i >= data_.size()) return Truncated(i + 1);
      const uint8_t byte = data_[pos_ + i];
      const int shift = static_cast<int>(7 * i);
      const uint64_t group = byte & 0x7F;
      // Bits that would fall beyond `bits` make the value overflow.
      if (shift + 7 > bits && (group >> (bits - shift)) != 0) {
        return absl::DataLossError(absl::StrCat("varint at offset ", pos_,
                                                " overflows ", bits, " bits"));
      }
      v |= group << shift;
      if ((byte & 0x80) == 0) {
        if (byte == 0 && i > 0) {
          return absl::DataLossError(absl::StrCat("varint at offset ", pos_,
                                                  " is not in canonical form"));
        }
        pos_ += i + 1;
        return v;
      }
    }
  }

  absl::Span<const uint8_t> data_;
  size_t pos_ = 0;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_BYTE_IO_H_
