#include "codec/container.h"

#include <algorithm>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "motion/status_macros.h"
#include "zlib.h"

namespace mocast::codec {
namespace {

constexpr size_t kPreambleBytes = 8;  // magic, major, minor, flags (u16)

// zlib's CRC-32 continued over `bytes` (crc32_z returns the *initial* value
// for a null buffer, so empty spans must not reach it).
uint32_t Crc32(uint32_t crc, absl::Span<const uint8_t> bytes) {
  if (bytes.empty()) return crc;
  return static_cast<uint32_t>(crc32_z(crc, bytes.data(), bytes.size()));
}

std::string Hex32(uint32_t v) {
  return absl::StrCat("0x", absl::Hex(v, absl::kZeroPad8));
}

std::string MagicString(absl::Span<const uint8_t> bytes) {
  std::string s;
  for (size_t i = 0; i < bytes.size() && i < 4; ++i) {
    absl::StrAppend(&s, i ? " " : "", absl::Hex(bytes[i], absl::kZeroPad2));
  }
  return s;
}

}  // namespace

ContainerWriter::ContainerWriter(std::string* out) : out_(out) {}
ContainerWriter::ContainerWriter(std::vector<uint8_t>* out) : out_(out) {}
ContainerWriter::ContainerWriter(std::ostream* out) : out_(out) {}

absl::Status ContainerWriter::Append(absl::Span<const uint8_t> bytes) {
  if (bytes.empty()) return absl::OkStatus();
  if (auto* s = std::get_if<std::string*>(&out_)) {
    (*s)->append(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  } else if (auto* v = std::get_if<std::vector<uint8_t>*>(&out_)) {
    (*v)->insert((*v)->end(), bytes.begin(), bytes.end());
  } else {
    std::ostream* os = std::get<std::ostream*>(out_);
    os->write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    if (!*os) {
      return absl::InternalError(absl::StrCat(
          "container: writing ", bytes.size(), " bytes to the stream failed"));
    }
  }
  return absl::OkStatus();
}

absl::Status ContainerWriter::WriteHeader(absl::Span<const uint8_t> blob,
                                          uint16_t flags) {
  if (state_ != State::kStart) {
    return absl::FailedPreconditionError("container: WriteHeader called twice");
  }
  if (blob.size() > kContainerMaxBlobBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("container: header blob of ", blob.size(),
                     " bytes exceeds the limit of ", kContainerMaxBlobBytes));
  }
  scratch_.clear();
  PutBytes(&scratch_, kContainerMagic);
  PutFixed8(&scratch_, kContainerMajorVersion);
  PutFixed8(&scratch_, kContainerMinorVersion);
  PutFixed16(&scratch_, flags);
  PutVarint64(&scratch_, blob.size());
  const uint32_t crc = Crc32(Crc32(0, scratch_), blob);
  RETURN_IF_ERROR(Append(scratch_));
  RETURN_IF_ERROR(Append(blob));
  scratch_.clear();
  PutFixed32(&scratch_, crc);
  RETURN_IF_ERROR(Append(scratch_));
  state_ = State::kPackets;
  return absl::OkStatus();
}

absl::Status ContainerWriter::WritePacket(absl::Span<const uint8_t> payload) {
  if (state_ != State::kPackets) {
    return absl::FailedPreconditionError(
        state_ == State::kStart ? "container: WritePacket before WriteHeader"
                                : "container: WritePacket after Finish");
  }
  if (payload.empty()) {
    return absl::InvalidArgumentError(
        "container: empty packet payloads are not allowed");
  }
  if (payload.size() > kContainerMaxBlobBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("container: packet payload of ", payload.size(),
                     " bytes exceeds the limit of ", kContainerMaxBlobBytes));
  }
  scratch_.clear();
  PutVarint64(&scratch_, payload.size());
  const uint32_t crc = Crc32(Crc32(0, scratch_), payload);
  RETURN_IF_ERROR(Append(scratch_));
  RETURN_IF_ERROR(Append(payload));
  scratch_.clear();
  PutFixed32(&scratch_, crc);
  RETURN_IF_ERROR(Append(scratch_));
  ++packets_written_;
  return absl::OkStatus();
}

absl::Status ContainerWriter::Finish() {
  if (state_ != State::kPackets) {
    return absl::FailedPreconditionError(
        state_ == State::kStart ? "container: Finish before WriteHeader"
                                : "container: Finish called twice");
  }
  scratch_.clear();
  PutVarint64(&scratch_, 0);
  PutVarint64(&scratch_, static_cast<uint64_t>(packets_written_));
  PutFixed32(&scratch_, Crc32(0, scratch_));
  RETURN_IF_ERROR(Append(scratch_));
  state_ = State::kFinished;
  return absl::OkStatus();
}

ContainerReader::ContainerReader(absl::Span<const uint8_t> file,
                                 Options options)
    : file_(file), options_(options) {}

absl::StatusOr<ContainerHeader> ContainerReader::ReadHeader() {
  if (header_read_) {
    return absl::FailedPreconditionError("container: ReadHeader called twice");
  }
  if (file_.empty()) {
    return absl::DataLossError(
        "container: file is empty (truncated before the preamble)");
  }
  const size_t magic_bytes = std::min(file_.size(), sizeof(kContainerMagic));
  if (std::memcmp(file_.data(), kContainerMagic, magic_bytes) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("container: not a mocast container file (magic is ",
                     MagicString(file_), ", expected 4d 43 53 1a)"));
  }
  if (file_.size() < kPreambleBytes) {
    // Either empty or a prefix of a valid preamble: a truncated file. The
    // major version is still checked first if it is there.
    if (file_.size() > 4 && file_[4] != kContainerMajorVersion) {
      return absl::UnimplementedError(absl::StrCat(
          "container: format major version ", static_cast<int>(file_[4]),
          " is not supported (this reader reads version ",
          static_cast<int>(kContainerMajorVersion), ")"));
    }
    return absl::DataLossError(absl::StrCat(
        "container: file is ", file_.size(), " bytes long, shorter than the ",
        kPreambleBytes, "-byte preamble (truncated)"));
  }
  ByteReader reader(file_);
  RETURN_IF_ERROR(reader.Skip(sizeof(kContainerMagic)));
  ContainerHeader header;
  header.major_version = *reader.ReadFixed8();
  header.minor_version = *reader.ReadFixed8();
  header.flags = *reader.ReadFixed16();
  if (header.major_version != kContainerMajorVersion) {
    return absl::UnimplementedError(
        absl::StrCat("container: format major version ",
                     static_cast<int>(header.major_version),
                     " is not supported (this reader reads version ",
                     static_cast<int>(kContainerMajorVersion), ")"));
  }
  absl::StatusOr<uint64_t> length = reader.ReadVarint64();
  if (!length.ok()) {
    return absl::DataLossError(
        absl::StrCat("container: header length at byte offset ",
                     reader.position(), ": ", length.status().message()));
  }
  if (*length > options_.max_blob_bytes) {
    return absl::DataLossError(
        absl::StrCat("container: header length ", *length, " at byte offset ",
                     kPreambleBytes, " exceeds the limit of ",
                     options_.max_blob_bytes, " (corrupt)"));
  }
  const size_t blob_offset = reader.position();
  if (reader.remaining() < *length + 4) {
    return absl::DataLossError(absl::StrCat(
        "container: header blob of ", *length, " bytes at byte offset ",
        blob_offset, " needs ", *length + 4, " bytes with its CRC, only ",
        reader.remaining(), " remain (truncated)"));
  }
  header.blob = *reader.ReadBytes(*length);
  const uint32_t stored = *reader.ReadFixed32();
  const uint32_t computed =
      Crc32(0, file_.subspan(0, blob_offset + header.blob.size()));
  if (stored != computed) {
    return absl::DataLossError(
        absl::StrCat("container: header CRC mismatch at byte offset ",
                     blob_offset + header.blob.size(), " (stored ",
                     Hex32(stored), ", computed ", Hex32(computed), ")"));
  }
  pos_ = reader.position();
  header_read_ = true;
  return header;
}

absl::StatusOr<std::optional<absl::Span<const uint8_t>>>
ContainerReader::NextPacket() {
  if (!header_read_) {
    return absl::FailedPreconditionError(
        "container: NextPacket before a successful ReadHeader");
  }
  if (!sticky_error_.ok()) return sticky_error_;
  if (at_end_) return std::nullopt;

  const size_t start = pos_;
  const int64_t index = packets_read_;
  auto fail = [&](const std::string& what) {
    sticky_error_ = absl::DataLossError(
        absl::StrCat("container: packet ", index, " at byte offset ", start,
                     ": ", what, " (", index, " good packets before it)"));
    return sticky_error_;
  };

  ByteReader reader(file_.subspan(start));
  if (reader.AtEnd()) {
    return fail("file ends without the end marker (truncated)");
  }
  absl::StatusOr<uint64_t> length = reader.ReadVarint64();
  if (!length.ok()) {
    return fail(absl::StrCat("bad length: ", length.status().message()));
  }
  if (*length == 0) {  // the end marker
    absl::StatusOr<uint64_t> count = reader.ReadVarint64();
    if (!count.ok()) {
      return fail(absl::StrCat("bad end marker: ", count.status().message()));
    }
    const size_t crc_offset = reader.position();
    absl::StatusOr<uint32_t> stored = reader.ReadFixed32();
    if (!stored.ok()) {
      return fail(
          absl::StrCat("end marker truncated: ", stored.status().message()));
    }
    const uint32_t computed = Crc32(0, file_.subspan(start, crc_offset));
    if (*stored != computed) {
      return fail(absl::StrCat("end marker CRC mismatch (stored ",
                               Hex32(*stored), ", computed ", Hex32(computed),
                               ")"));
    }
    if (*count != static_cast<uint64_t>(packets_read_)) {
      return fail(absl::StrCat("end marker counts ", *count,
                               " packets but the file holds ", packets_read_));
    }
    if (!reader.AtEnd()) {
      return fail(absl::StrCat(reader.remaining(),
                               " unexpected bytes after the end marker"));
    }
    pos_ = start + reader.position();
    at_end_ = true;
    return std::nullopt;
  }
  if (*length > options_.max_blob_bytes) {
    return fail(absl::StrCat("length ", *length, " exceeds the limit of ",
                             options_.max_blob_bytes, " (corrupt)"));
  }
  const size_t length_bytes = reader.position();
  if (reader.remaining() < *length + 4) {
    return fail(absl::StrCat("payload of ", *length, " bytes needs ",
                             *length + 4, " bytes with its CRC, only ",
                             reader.remaining(), " remain (truncated)"));
  }
  absl::Span<const uint8_t> payload = *reader.ReadBytes(*length);
  const uint32_t stored = *reader.ReadFixed32();
  const uint32_t computed =
      Crc32(0, file_.subspan(start, length_bytes + payload.size()));
  if (stored != computed) {
    return fail(absl::StrCat("CRC mismatch (stored ", Hex32(stored),
                             ", computed ", Hex32(computed), ")"));
  }
  pos_ = start + reader.position();
  ++packets_read_;
  return payload;
}

}  // namespace mocast::codec
