// The pre-serialized path (SerializedMessage): a packet is serialized once
// and shared, and its bytes are exactly those of the per-subscriber path
// (MessageToProto, then SerializeAsString).
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "mocast/v1/mocast.pb.h"
#include "server/delivery.h"
#include "server/wire_convert.h"

namespace mocast::server {
namespace {

std::string PerSubscriber(const OutboundMessage& message,
                          DeliveryFormat format) {
  v1::SubscribeResponse response;
  MessageToProto(message, format, &response);
  return response.SerializeAsString();
}

std::string ToString(const grpc::Slice& slice) {
  return std::string(reinterpret_cast<const char*>(slice.begin()),
                     slice.size());
}

std::shared_ptr<OutboundPacket> MakePacket(int frames, int channels) {
  auto packet = std::make_shared<OutboundPacket>();
  packet->intra = true;
  packet->data = std::string("\x00\x01\xff\x7f some codec bytes", 22);
  packet->frames.resize(frames, channels);
  for (int i = 0; i < frames; ++i) {
    packet->sequences.push_back(1000 + i);
    packet->capture_times_us.push_back(1767000000000000 + 33333 * i);
    for (int c = 0; c < channels; ++c) packet->frames(i, c) = i * 0.5 - c;
  }
  packet->server_time_us = 1767000000123456;
  return packet;
}

TEST(WireFormTest, EncodedPacketBytesAreThePerSubscriberOnes) {
  OutboundMessage message;
  message.packet = MakePacket(1, 3);
  const std::string expected = PerSubscriber(message, DeliveryFormat::kEncoded);
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(ToString(SerializedMessage(message, DeliveryFormat::kEncoded)),
            expected);
  // The second subscriber gets the shared bytes: the same slice.
  const grpc::Slice first =
      SerializedMessage(message, DeliveryFormat::kEncoded);
  const grpc::Slice second =
      SerializedMessage(message, DeliveryFormat::kEncoded);
  EXPECT_EQ(ToString(second), expected);
  EXPECT_EQ(first.begin(), second.begin());
}

TEST(WireFormTest, DecodedPacketBytesAreThePerSubscriberOnes) {
  OutboundMessage message;
  message.packet = MakePacket(4, 7);
  const std::string expected = PerSubscriber(message, DeliveryFormat::kDecoded);
  v1::SubscribeResponse parsed;
  ASSERT_TRUE(parsed.ParseFromString(expected));
  ASSERT_EQ(parsed.frames().frames_size(), 4);
  EXPECT_EQ(ToString(SerializedMessage(message, DeliveryFormat::kDecoded)),
            expected);
}

TEST(WireFormTest, ConcurrentFirstWritesAllGetTheSameBytes) {
  OutboundMessage message;
  message.packet = MakePacket(1, 5);
  const std::string expected = PerSubscriber(message, DeliveryFormat::kEncoded);
  std::vector<std::string> got(8);
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) {
    threads.emplace_back([&, t] {
      got[t] = ToString(SerializedMessage(message, DeliveryFormat::kEncoded));
    });
  }
  for (std::thread& t : threads) t.join();
  for (const std::string& g : got) EXPECT_EQ(g, expected);
}

TEST(WireFormTest, StartAndGapAreSerializedPerSubscriber) {
  auto stream = std::make_shared<proto::StreamDescription>();
  stream->name = "s";
  stream->sample_rate_hz = 30;
  auto start = std::make_shared<SubscriptionStartInfo>();
  start->stream = stream;
  start->tier_bitrate_bps = 4000;
  start->codec_header = "header";
  start->groups = codec::kAllGroups;
  start->first_sequence = 17;
  OutboundMessage message;
  message.kind = OutboundMessage::Kind::kStart;
  message.start = start;
  EXPECT_EQ(ToString(SerializedMessage(message, DeliveryFormat::kEncoded)),
            PerSubscriber(message, DeliveryFormat::kEncoded));

  OutboundMessage gap;
  gap.kind = OutboundMessage::Kind::kGap;
  gap.gap = {12, 40};
  const std::string expected = PerSubscriber(gap, DeliveryFormat::kEncoded);
  v1::SubscribeResponse parsed;
  ASSERT_TRUE(parsed.ParseFromString(expected));
  EXPECT_EQ(parsed.gap().frames_skipped(), 12u);
  EXPECT_EQ(ToString(SerializedMessage(gap, DeliveryFormat::kEncoded)),
            expected);
}

}  // namespace
}  // namespace mocast::server
