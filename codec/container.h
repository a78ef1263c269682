// The mocast file container: a versioned preamble, one checksummed header
// blob, then length-prefixed, checksummed packets and an end marker, so that
// a damaged or truncated file still yields every packet before the damage.
// The byte layout is specified in codec/FORMAT.md ("Container"); the
// container does not interpret the header blob or the packet payloads.
//
// ContainerWriter appends a file to a caller-owned std::string,
// std::vector<uint8_t> or std::ostream. ContainerReader parses a file held in
// memory. Neither is thread-safe; both borrow their buffer or stream, which
// must outlive them (and, for the reader, every span it returned).
#ifndef MOCAST_CODEC_CONTAINER_H_
#define MOCAST_CODEC_CONTAINER_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <variant>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"

namespace mocast::codec {

// First four bytes of every container file: "MCS" and 0x1A (which stops
// text-mode tools and makes a text-mode mangled file fail early).
inline constexpr uint8_t kContainerMagic[4] = {'M', 'C', 'S', 0x1A};
// Format version written by ContainerWriter. A reader accepts exactly
// kContainerMajorVersion and any minor version (a higher minor only adds
// things older readers may ignore; see FORMAT.md).
inline constexpr uint8_t kContainerMajorVersion = 1;
inline constexpr uint8_t kContainerMinorVersion = 0;
// Largest header blob or packet payload written or accepted by default.
inline constexpr size_t kContainerMaxBlobBytes = size_t{64} << 20;  // 64 MiB

// The parsed preamble and header blob of a container file.
struct ContainerHeader {
  uint8_t major_version = 0;
  uint8_t minor_version = 0;
  uint16_t flags = 0;  // defined by the payload format, see FORMAT.md
  absl::Span<const uint8_t> blob;  // points into the reader's span
};

class ContainerWriter {
 public:
  // Appends to the borrowed *out (existing contents are kept).
  explicit ContainerWriter(std::string* out);
  explicit ContainerWriter(std::vector<uint8_t>* out);
  // Writes to the borrowed *out; a failed write returns Internal.
  explicit ContainerWriter(std::ostream* out);

  ContainerWriter(const ContainerWriter&) = delete;
  ContainerWriter& operator=(const ContainerWriter&) = delete;

  // Writes the preamble (magic, version, flags) and the header blob. Must be
  // called exactly once, first (else FailedPrecondition). InvalidArgument if
  // the blob is larger than kContainerMaxBlobBytes.
  absl::Status WriteHeader(absl::Span<const uint8_t> blob, uint16_t flags = 0);

  // Appends one packet. FailedPrecondition before WriteHeader or after
  // Finish; InvalidArgument if the payload is empty (the zero length is the
  // end marker) or larger than kContainerMaxBlobBytes.
  absl::Status WritePacket(absl::Span<const uint8_t> payload);

  // Writes the end marker (with the packet count); no packet may follow.
  // A file without it reads as truncated after its last packet.
  // FailedPrecondition before WriteHeader or when called twice.
  absl::Status Finish();

  int64_t packets_written() const { return packets_written_; }

 private:
  enum class State { kStart, kPackets, kFinished };

  absl::Status Append(absl::Span<const uint8_t> bytes);

  std::variant<std::string*, std::vector<uint8_t>*, std::ostream*> out_;
  State state_ = State::kStart;
  int64_t packets_written_ = 0;
  std::vector<uint8_t> scratch_;  // framing bytes of one record
};

class ContainerReader {
 public:
  struct Options {
    // Header blobs and packets longer than this are DataLoss (protects
    // against a corrupt length field asking for a huge allocation upstream).
    size_t max_blob_bytes = kContainerMaxBlobBytes;
  };

  // Reads the borrowed file image `file`.
  explicit ContainerReader(absl::Span<const uint8_t> file)
      : ContainerReader(file, Options()) {}
  ContainerReader(absl::Span<const uint8_t> file, Options options);

  ContainerReader(const ContainerReader&) = delete;
  ContainerReader& operator=(const ContainerReader&) = delete;

  // Parses the preamble and the header blob; call once, first.
  //   InvalidArgument  - not a container (the file does not start with the
  //                      magic; an empty file or a proper prefix of the
  //                      magic is DataLoss: truncated);
  //   Unimplemented    - a major version this reader does not know;
  //   DataLoss         - truncated or corrupt preamble/header (bad CRC,
  //                      length over the limit, file ends early);
  //   FailedPrecondition - called twice.
  absl::StatusOr<ContainerHeader> ReadHeader();

  // The next packet's payload (pointing into the file), or nullopt after the
  // last packet when the end marker is intact and nothing follows it.
  // DataLoss, naming the packet index and byte offset, on a truncated length
  // or payload, a length over the limit, a CRC mismatch, a missing or
  // corrupt end marker, or bytes after it. Every packet before the damage is
  // returned first; after an error or nullopt, every later call returns the
  // same. FailedPrecondition before a successful ReadHeader().
  absl::StatusOr<std::optional<absl::Span<const uint8_t>>> NextPacket();

  // Packets returned so far.
  int64_t packets_read() const { return packets_read_; }
  // Byte offset of the next record (the end of the last good one).
  size_t offset() const { return pos_; }

 private:
  absl::Span<const uint8_t> file_;
  Options options_;
  size_t pos_ = 0;
  int64_t packets_read_ = 0;
  bool header_read_ = false;
  bool at_end_ = false;
  absl::Status sticky_error_;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_CONTAINER_H_
