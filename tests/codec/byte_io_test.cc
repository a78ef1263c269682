#include "codec/byte_io.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::codec {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::vector<uint8_t> Varint(uint64_t v) {
  std::vector<uint8_t> out;
  PutVarint64(&out, v);
  return out;
}

TEST(ByteIoTest, VarintEncodingsByHand) {
  EXPECT_THAT(Varint(0), ElementsAre(0x00));
  EXPECT_THAT(Varint(1), ElementsAre(0x01));
  EXPECT_THAT(Varint(127), ElementsAre(0x7F));
  EXPECT_THAT(Varint(128), ElementsAre(0x80, 0x01));
  EXPECT_THAT(Varint(300), ElementsAre(0xAC, 0x02));
  EXPECT_THAT(Varint(16383), ElementsAre(0xFF, 0x7F));
  EXPECT_THAT(Varint(16384), ElementsAre(0x80, 0x80, 0x01));
  EXPECT_THAT(Varint(0xFFFFFFFFu), ElementsAre(0xFF, 0xFF, 0xFF, 0xFF, 0x0F));
  EXPECT_THAT(
      Varint(std::numeric_limits<uint64_t>::max()),
      ElementsAre(0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x01));
}

TEST(ByteIoTest, VarintLengthMatchesEncoding) {
  for (uint64_t v : {uint64_t{0}, uint64_t{127}, uint64_t{128},
                     uint64_t{1} << 35, std::numeric_limits<uint64_t>::max()}) {
    EXPECT_EQ(VarintLength(v), Varint(v).size()) << v;
  }
  EXPECT_EQ(VarintLength(std::numeric_limits<uint64_t>::max()),
            kMaxVarint64Bytes);
  EXPECT_EQ(VarintLength(0xFFFFFFFFu), kMaxVarint32Bytes);
}

TEST(ByteIoTest, FixedWidthIsLittleEndian) {
  std::vector<uint8_t> out;
  PutFixed8(&out, 0xAB);
  PutFixed16(&out, 0x1234);
  PutFixed32(&out, 0x89ABCDEFu);
  PutFixed64(&out, 0x0102030405060708ull);
  EXPECT_THAT(out, ElementsAre(0xAB, 0x34, 0x12, 0xEF, 0xCD, 0xAB, 0x89, 0x08,
                               0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01));
  ByteReader reader(out);
  EXPECT_EQ(*reader.ReadFixed8(), 0xAB);
  EXPECT_EQ(*reader.ReadFixed16(), 0x1234);
  EXPECT_EQ(*reader.ReadFixed32(), 0x89ABCDEFu);
  EXPECT_EQ(*reader.ReadFixed64(), 0x0102030405060708ull);
  EXPECT_TRUE(reader.AtEnd());
}

TEST(ByteIoTest, WritesIntoStringsToo) {
  std::string out = "x";
  PutVarint32(&out, 300);
  PutFixed16(&out, 0x0102);
  EXPECT_EQ(out, std::string("x\xAC\x02\x02\x01", 5));
  ByteReader reader(AsBytes(out));
  EXPECT_EQ(*reader.ReadFixed8(), 'x');
  EXPECT_EQ(*reader.ReadVarint32(), 300u);
  EXPECT_EQ(*reader.ReadFixed16(), 0x0102);
}

TEST(ByteIoTest, ZigZag) {
  EXPECT_EQ(ZigZagEncode64(0), 0u);
  EXPECT_EQ(ZigZagEncode64(-1), 1u);
  EXPECT_EQ(ZigZagEncode64(1), 2u);
  EXPECT_EQ(ZigZagEncode64(-2), 3u);
  EXPECT_EQ(ZigZagEncode64(std::numeric_limits<int64_t>::max()),
            std::numeric_limits<uint64_t>::max() - 1);
  EXPECT_EQ(ZigZagEncode64(std::numeric_limits<int64_t>::min()),
            std::numeric_limits<uint64_t>::max());
  for (int64_t v : {int64_t{0}, int64_t{-1}, int64_t{5}, int64_t{-123456789},
                    std::numeric_limits<int64_t>::min(),
                    std::numeric_limits<int64_t>::max()}) {
    EXPECT_EQ(ZigZagDecode64(ZigZagEncode64(v)), v);
  }
  std::vector<uint8_t> out;
  PutSignedVarint64(&out, -3);
  EXPECT_THAT(out, ElementsAre(0x05));
  ByteReader reader(out);
  EXPECT_EQ(*reader.ReadSignedVarint64(), -3);
}

TEST(ByteIoTest, VarintRoundTrip) {
  std::vector<uint8_t> out;
  std::vector<uint64_t> values;
  for (int shift = 0; shift < 64; ++shift) {
    values.push_back(uint64_t{1} << shift);
    values.push_back((uint64_t{1} << shift) - 1);
  }
  for (uint64_t v : values) PutVarint64(&out, v);
  ByteReader reader(out);
  for (uint64_t v : values) {
    absl::StatusOr<uint64_t> got = reader.ReadVarint64();
    ASSERT_TRUE(got.ok()) << got.status();
    EXPECT_EQ(*got, v);
  }
  EXPECT_TRUE(reader.AtEnd());
}

TEST(ByteIoTest, TruncationIsOutOfRangeAndDoesNotAdvance) {
  const std::vector<uint8_t> data = {0x01, 0x02, 0x03};
  ByteReader reader(data);
  ASSERT_TRUE(reader.Skip(1).ok());
  absl::StatusOr<uint32_t> v = reader.ReadFixed32();
  EXPECT_EQ(v.status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_THAT(v.status().message(), HasSubstr("offset 1"));
  EXPECT_EQ(reader.position(), 1u);
  EXPECT_EQ(reader.ReadFixed64().status().code(),
            absl::StatusCode::kOutOfRange);
  EXPECT_EQ(reader.ReadBytes(3).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(reader.Skip(3).code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(reader.position(), 1u);
  absl::StatusOr<absl::Span<const uint8_t>> bytes = reader.ReadBytes(2);
  ASSERT_TRUE(bytes.ok());
  EXPECT_THAT(*bytes, ElementsAre(0x02, 0x03));
  EXPECT_TRUE(reader.AtEnd());
  EXPECT_EQ(reader.ReadFixed8().status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(reader.ReadFixed16().status().code(),
            absl::StatusCode::kOutOfRange);
  EXPECT_TRUE(reader.ReadBytes(0).ok());
}

TEST(ByteIoTest, EmptySpan) {
  ByteReader reader(absl::Span<const uint8_t>{});
  EXPECT_TRUE(reader.AtEnd());
  EXPECT_EQ(reader.ReadVarint64().status().code(),
            absl::StatusCode::kOutOfRange);
  EXPECT_EQ(reader.ReadFixed8().status().code(), absl::StatusCode::kOutOfRange);
}

absl::StatusCode VarintError(std::vector<uint8_t> bytes, bool as32 = false) {
  ByteReader reader(bytes);
  absl::Status status =
      as32 ? reader.ReadVarint32().status() : reader.ReadVarint64().status();
  if (!status.ok()) {
    EXPECT_EQ(reader.position(), 0u) << status;
  }
  return status.code();
}

TEST(ByteIoTest, MalformedVarints) {
  // Continuation bit on the last available byte.
  EXPECT_EQ(VarintError({0x80}), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(VarintError({0xFF, 0xFF}), absl::StatusCode::kOutOfRange);
  // Eleven bytes.
  EXPECT_EQ(VarintError({0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80,
                         0x80, 0x00}),
            absl::StatusCode::kDataLoss);
  // 2^64 does not fit.
  EXPECT_EQ(
      VarintError({0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x02}),
      absl::StatusCode::kDataLoss);
  // 2^32 does not fit a 32-bit varint, but does a 64-bit one.
  EXPECT_EQ(VarintError({0x80, 0x80, 0x80, 0x80, 0x10}, /*as32=*/true),
            absl::StatusCode::kDataLoss);
  EXPECT_EQ(VarintError({0x80, 0x80, 0x80, 0x80, 0x10}), absl::StatusCode::kOk);
  EXPECT_EQ(VarintError({0xFF, 0xFF, 0xFF, 0xFF, 0x0F}, /*as32=*/true),
            absl::StatusCode::kOk);
  EXPECT_EQ(VarintError({0x80, 0x80, 0x80, 0x80, 0x80, 0x01}, /*as32=*/true),
            absl::StatusCode::kDataLoss);
  // Non-canonical: a zero final group after a continuation.
  EXPECT_EQ(VarintError({0x80, 0x00}), absl::StatusCode::kDataLoss);
  EXPECT_EQ(VarintError({0x81, 0x80, 0x00}), absl::StatusCode::kDataLoss);
  EXPECT_EQ(VarintError({0x00}), absl::StatusCode::kOk);
}

TEST(ByteIoTest, RestIsTheUnreadPart) {
  const std::vector<uint8_t> data = {1, 2, 3, 4};
  ByteReader reader(data);
  ASSERT_TRUE(reader.Skip(3).ok());
  EXPECT_THAT(reader.Rest(), ElementsAre(4));
  EXPECT_EQ(reader.remaining(), 1u);
}

}  // namespace
}  // namespace mocast::codec
