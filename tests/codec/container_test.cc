#include "codec/container.h"

#include <cstdint>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "zlib.h"

namespace mocast::codec {
namespace {

using ::testing::ElementsAre;
using ::testing::ElementsAreArray;
using ::testing::HasSubstr;

using Bytes = std::vector<uint8_t>;

uint32_t Crc(const Bytes& bytes) {
  return static_cast<uint32_t>(crc32(0, bytes.data(), bytes.size()));
}

Bytes Blob(const std::string& s) { return Bytes(s.begin(), s.end()); }

// A file with a header blob and the given packets.
Bytes MakeFile(const Bytes& header, const std::vector<Bytes>& packets,
               uint16_t flags = 0, bool finish = true) {
  Bytes file;
  ContainerWriter writer(&file);
  EXPECT_TRUE(writer.WriteHeader(header, flags).ok());
  for (const Bytes& p : packets) EXPECT_TRUE(writer.WritePacket(p).ok());
  if (finish) {
    EXPECT_TRUE(writer.Finish().ok());
  }
  return file;
}

std::vector<Bytes> SamplePackets() {
  std::vector<Bytes> packets;
  for (int i = 0; i < 6; ++i) {
    Bytes p(1 + i * 37);
    for (size_t k = 0; k < p.size(); ++k)
      p[k] = static_cast<uint8_t>(k * 7 + i);
    packets.push_back(p);
  }
  packets.push_back(Bytes(300, 0xAB));  // a two-byte length
  return packets;
}

// Everything a reader gets from `file`: the packets before the first error
// or the end, and the final status (OK for a clean end).
struct ReadResult {
  absl::Status header_status;
  ContainerHeader header;
  std::vector<Bytes> packets;
  absl::Status end_status;
};

ReadResult ReadAll(const Bytes& file) {
  ReadResult r;
  ContainerReader reader(file);
  absl::StatusOr<ContainerHeader> header = reader.ReadHeader();
  r.header_status = header.status();
  if (!header.ok()) return r;
  r.header = *header;
  for (size_t guard = 0; guard <= file.size(); ++guard) {
    absl::StatusOr<std::optional<absl::Span<const uint8_t>>> packet =
        reader.NextPacket();
    if (!packet.ok()) {
      r.end_status = packet.status();
      return r;
    }
    if (!packet->has_value()) return r;
    r.packets.emplace_back((*packet)->begin(), (*packet)->end());
  }
  ADD_FAILURE() << "reader did not terminate";
  return r;
}

TEST(ContainerTest, Crc32IsTheStandardOne) {
  EXPECT_EQ(Crc(Blob("123456789")), 0xCBF43926u);
}

TEST(ContainerTest, LayoutByHand) {
  const Bytes file = MakeFile(Blob("hi"), {Blob("abc")}, /*flags=*/0x0102);
  Bytes expected = {'M', 'C', 'S', 0x1A, 1, 0, 0x02, 0x01, 2, 'h', 'i'};
  const uint32_t header_crc = Crc(expected);
  PutFixed32(&expected, header_crc);
  const Bytes packet = {3, 'a', 'b', 'c'};
  expected.insert(expected.end(), packet.begin(), packet.end());
  PutFixed32(&expected, Crc(packet));
  const Bytes end_marker = {0, 1};  // length 0, then the packet count
  expected.insert(expected.end(), end_marker.begin(), end_marker.end());
  PutFixed32(&expected, Crc(end_marker));
  EXPECT_THAT(file, ElementsAreArray(expected));
}

TEST(ContainerTest, EmptyHeaderAndNoPackets) {
  const Bytes file = MakeFile({}, {});
  Bytes expected = {'M', 'C', 'S', 0x1A, 1, 0, 0, 0, 0};
  const uint32_t crc = Crc(expected);
  PutFixed32(&expected, crc);
  expected.push_back(0);
  expected.push_back(0);
  PutFixed32(&expected, Crc({0, 0}));
  EXPECT_THAT(file, ElementsAreArray(expected));
  const ReadResult r = ReadAll(file);
  ASSERT_TRUE(r.header_status.ok()) << r.header_status;
  EXPECT_TRUE(r.header.blob.empty());
  EXPECT_TRUE(r.packets.empty());
  EXPECT_TRUE(r.end_status.ok());
}

TEST(ContainerTest, RoundTrip) {
  const std::vector<Bytes> packets = SamplePackets();
  const Bytes file = MakeFile(Blob("stream header"), packets, 0xBEEF);
  const ReadResult r = ReadAll(file);
  ASSERT_TRUE(r.header_status.ok()) << r.header_status;
  EXPECT_EQ(r.header.major_version, kContainerMajorVersion);
  EXPECT_EQ(r.header.minor_version, kContainerMinorVersion);
  EXPECT_EQ(r.header.flags, 0xBEEF);
  EXPECT_EQ(Bytes(r.header.blob.begin(), r.header.blob.end()),
            Blob("stream header"));
  EXPECT_EQ(r.packets, packets);
  EXPECT_TRUE(r.end_status.ok()) << r.end_status;
}

TEST(ContainerTest, StringVectorAndStreamSinksAgree) {
  const std::vector<Bytes> packets = SamplePackets();
  const Bytes from_vector = MakeFile(Blob("h"), packets);
  std::string from_string = "prefix";
  {
    ContainerWriter writer(&from_string);
    ASSERT_TRUE(writer.WriteHeader(Blob("h")).ok());
    for (const Bytes& p : packets) ASSERT_TRUE(writer.WritePacket(p).ok());
    ASSERT_TRUE(writer.Finish().ok());
    EXPECT_EQ(writer.packets_written(), static_cast<int64_t>(packets.size()));
  }
  std::ostringstream stream;
  {
    ContainerWriter writer(&stream);
    ASSERT_TRUE(writer.WriteHeader(Blob("h")).ok());
    for (const Bytes& p : packets) ASSERT_TRUE(writer.WritePacket(p).ok());
    ASSERT_TRUE(writer.Finish().ok());
  }
  EXPECT_EQ(from_string.substr(0, 6), "prefix");
  EXPECT_EQ(Blob(from_string.substr(6)), from_vector);
  EXPECT_EQ(Blob(stream.str()), from_vector);
}

TEST(ContainerTest, FailedStreamWriteIsInternal) {
  std::ostringstream stream;
  stream.setstate(std::ios::badbit);
  ContainerWriter writer(&stream);
  EXPECT_EQ(writer.WriteHeader(Blob("h")).code(), absl::StatusCode::kInternal);
}

TEST(ContainerTest, WriterMisuse) {
  Bytes file;
  ContainerWriter writer(&file);
  EXPECT_EQ(writer.WritePacket(Blob("x")).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(writer.Finish().code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(writer.WriteHeader({}).ok());
  EXPECT_EQ(writer.WriteHeader({}).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(writer.WritePacket({}).code(), absl::StatusCode::kInvalidArgument);
  ASSERT_TRUE(writer.Finish().ok());
  EXPECT_EQ(writer.WritePacket(Blob("x")).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(writer.Finish().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(writer.packets_written(), 0);
}

TEST(ContainerTest, ReaderMisuse) {
  const Bytes file = MakeFile(Blob("h"), {Blob("p")});
  ContainerReader reader(file);
  EXPECT_EQ(reader.NextPacket().status().code(),
            absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(reader.ReadHeader().ok());
  EXPECT_EQ(reader.ReadHeader().status().code(),
            absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(reader.NextPacket().ok());
  // After the clean end, nullopt again and again.
  for (int i = 0; i < 3; ++i) {
    absl::StatusOr<std::optional<absl::Span<const uint8_t>>> p =
        reader.NextPacket();
    ASSERT_TRUE(p.ok());
    EXPECT_FALSE(p->has_value());
  }
  EXPECT_EQ(reader.packets_read(), 1);
  EXPECT_EQ(reader.offset(), file.size());
}

TEST(ContainerTest, BadMagicIsInvalidArgument) {
  Bytes file = MakeFile(Blob("h"), {});
  file[1] = 'X';
  const ReadResult r = ReadAll(file);
  EXPECT_EQ(r.header_status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.header_status.message(), HasSubstr("not a mocast container"));
  EXPECT_EQ(ReadAll(Blob("BVH HIERARCHY")).header_status.code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadAll(Blob("M")).header_status.code(),
            absl::StatusCode::kDataLoss);  // a prefix of the magic: truncated
  EXPECT_EQ(ReadAll(Blob("X")).header_status.code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadAll({}).header_status.code(), absl::StatusCode::kDataLoss);
}

TEST(ContainerTest, UnknownMajorIsUnimplementedHigherMinorIsAccepted) {
  Bytes file = MakeFile(Blob("h"), {Blob("p")});
  Bytes major = file;
  major[4] = 2;
  const ReadResult r = ReadAll(major);
  EXPECT_EQ(r.header_status.code(), absl::StatusCode::kUnimplemented);
  EXPECT_THAT(r.header_status.message(), HasSubstr("major version 2"));
  major[4] = 0;
  EXPECT_EQ(ReadAll(major).header_status.code(),
            absl::StatusCode::kUnimplemented);
  // Even a truncated preamble says so, once the version byte is there.
  EXPECT_EQ(
      ReadAll(Bytes(major.begin(), major.begin() + 5)).header_status.code(),
      absl::StatusCode::kUnimplemented);

  // A higher minor (with the header CRC recomputed, as a newer writer would).
  Bytes minor = file;
  minor[5] = 7;
  const size_t crc_offset = 8 + 1 + 1;  // preamble, length byte, 'h'
  const uint32_t crc =
      static_cast<uint32_t>(crc32(0, minor.data(), crc_offset));
  for (int i = 0; i < 4; ++i) minor[crc_offset + i] = (crc >> (8 * i)) & 0xFF;
  const ReadResult m = ReadAll(minor);
  ASSERT_TRUE(m.header_status.ok()) << m.header_status;
  EXPECT_EQ(m.header.minor_version, 7);
  EXPECT_EQ(m.packets.size(), 1u);
  EXPECT_TRUE(m.end_status.ok());
}

// Every prefix of a file: the header fails with DataLoss until it is
// complete; after that exactly the complete packets come back, then
// DataLoss naming the next packet; only the whole file ends cleanly.
TEST(ContainerTest, EveryTruncationYieldsTheCompletePackets) {
  const std::vector<Bytes> packets = SamplePackets();
  const Bytes file = MakeFile(Blob("header blob"), packets);
  // Record boundaries: end of header, end of each packet.
  std::vector<size_t> ends;
  size_t pos = 8 + 1 + 11 + 4;
  ends.push_back(pos);
  for (const Bytes& p : packets) {
    pos += VarintLength(p.size()) + p.size() + 4;
    ends.push_back(pos);
  }
  ASSERT_EQ(pos + 6, file.size());  // the end marker: 0, count, CRC
  for (size_t len = 0; len < file.size(); ++len) {
    SCOPED_TRACE(len);
    const ReadResult r = ReadAll(Bytes(file.begin(), file.begin() + len));
    if (len < ends[0]) {
      EXPECT_EQ(r.header_status.code(), absl::StatusCode::kDataLoss)
          << r.header_status;
      continue;
    }
    ASSERT_TRUE(r.header_status.ok()) << r.header_status;
    size_t complete = 0;
    while (complete < packets.size() && ends[complete + 1] <= len) ++complete;
    EXPECT_EQ(r.packets,
              std::vector<Bytes>(packets.begin(), packets.begin() + complete));
    EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
    EXPECT_THAT(r.end_status.message(),
                HasSubstr(absl::StrCat("packet ", complete, " at byte offset ",
                                       ends[complete])));
  }
  EXPECT_TRUE(ReadAll(file).end_status.ok());
}

TEST(ContainerTest, MissingEndMarkerIsReportedAfterAllPackets) {
  const std::vector<Bytes> packets = SamplePackets();
  const ReadResult r =
      ReadAll(MakeFile(Blob("h"), packets, 0, /*finish=*/false));
  EXPECT_EQ(r.packets, packets);
  EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(r.end_status.message(), HasSubstr("without the end marker"));
}

TEST(ContainerTest, FlippedPayloadByteStopsAtThatPacket) {
  const std::vector<Bytes> packets = SamplePackets();
  const Bytes file = MakeFile(Blob("h"), packets);
  // The third packet (index 2) starts after the header and two packets.
  size_t start = 8 + 1 + 1 + 4;
  for (int i = 0; i < 2; ++i) start += 1 + packets[i].size() + 4;
  Bytes damaged = file;
  damaged[start + 1 + 10] ^= 0x04;  // a byte inside packet 2's payload
  const ReadResult r = ReadAll(damaged);
  ASSERT_TRUE(r.header_status.ok());
  EXPECT_EQ(r.packets,
            std::vector<Bytes>(packets.begin(), packets.begin() + 2));
  EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(r.end_status.message(),
              HasSubstr(absl::StrCat("packet 2 at byte offset ", start)));
  EXPECT_THAT(r.end_status.message(), HasSubstr("CRC mismatch"));
}

// Any single damaged byte anywhere is detected: the reader never returns a
// clean end with altered contents.
TEST(ContainerTest, EverySingleByteCorruptionIsDetected) {
  const std::vector<Bytes> packets = SamplePackets();
  const Bytes file = MakeFile(Blob("header blob"), packets, 0x0003);
  for (size_t i = 0; i < file.size(); ++i) {
    for (uint8_t mask : {0x01, 0x80, 0xFF}) {
      Bytes damaged = file;
      damaged[i] ^= mask;
      const ReadResult r = ReadAll(damaged);
      const bool clean = r.header_status.ok() && r.end_status.ok();
      EXPECT_FALSE(clean) << "byte " << i << " mask " << int{mask};
      // Whatever came back before the error is a prefix of the truth.
      ASSERT_LE(r.packets.size(), packets.size());
      for (size_t k = 0; k < r.packets.size(); ++k) {
        EXPECT_EQ(r.packets[k], packets[k]) << "byte " << i;
      }
    }
  }
}

TEST(ContainerTest, AbsurdLengthsAreDataLoss) {
  // A packet claiming 2^40 bytes.
  Bytes file = MakeFile(Blob("h"), {}, 0, /*finish=*/false);
  PutVarint64(&file, uint64_t{1} << 40);
  file.insert(file.end(), 16, 0);
  ReadResult r = ReadAll(file);
  EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(r.end_status.message(), HasSubstr("exceeds the limit"));
  // An 11-byte varint.
  Bytes bad_varint = MakeFile(Blob("h"), {}, 0, /*finish=*/false);
  bad_varint.insert(bad_varint.end(), 11, 0x80);
  r = ReadAll(bad_varint);
  EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(r.end_status.message(), HasSubstr("bad length"));
  // A header length over a custom limit.
  const Bytes big_header = MakeFile(Bytes(100, 1), {});
  ContainerReader::Options options;
  options.max_blob_bytes = 99;
  ContainerReader reader(big_header, options);
  absl::StatusOr<ContainerHeader> header = reader.ReadHeader();
  EXPECT_EQ(header.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(header.status().message(), HasSubstr("exceeds the limit"));
}

TEST(ContainerTest, EndMarkerChecks) {
  const std::vector<Bytes> packets = {Blob("a"), Blob("b")};
  const Bytes file = MakeFile(Blob("h"), packets);
  // Trailing bytes after the end marker.
  Bytes trailing = file;
  trailing.push_back(0);
  ReadResult r = ReadAll(trailing);
  EXPECT_EQ(r.packets, packets);
  EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(r.end_status.message(), HasSubstr("after the end marker"));
  // A wrong packet count (with a valid CRC): a packet went missing.
  Bytes wrong_count = MakeFile(Blob("h"), packets, 0, /*finish=*/false);
  const Bytes marker = {0, 5};
  wrong_count.insert(wrong_count.end(), marker.begin(), marker.end());
  PutFixed32(&wrong_count, Crc(marker));
  r = ReadAll(wrong_count);
  EXPECT_EQ(r.packets, packets);
  EXPECT_EQ(r.end_status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(r.end_status.message(), HasSubstr("counts 5 packets"));
}

TEST(ContainerTest, ErrorsAreSticky) {
  Bytes file = MakeFile(Blob("h"), {Blob("abc"), Blob("def")});
  file[8 + 1 + 1 + 4 + 1] ^= 1;  // first payload byte of packet 0
  ContainerReader reader(file);
  ASSERT_TRUE(reader.ReadHeader().ok());
  const absl::Status first = reader.NextPacket().status();
  EXPECT_EQ(first.code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(reader.NextPacket().status(), first);
  EXPECT_EQ(reader.packets_read(), 0);
}

TEST(ContainerTest, HeaderDamage) {
  const Bytes file = MakeFile(Blob("header"), {});
  Bytes flags = file;
  flags[6] ^= 1;  // the flags are covered by the header CRC
  EXPECT_EQ(ReadAll(flags).header_status.code(), absl::StatusCode::kDataLoss);
  Bytes blob = file;
  blob[10] ^= 1;
  const absl::Status status = ReadAll(blob).header_status;
  EXPECT_EQ(status.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(status.message(), HasSubstr("header CRC mismatch"));
}

}  // namespace
}  // namespace mocast::codec
