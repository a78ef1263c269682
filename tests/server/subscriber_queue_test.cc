// Tests of server/subscriber_queue.h: starting at an intra packet, the bound,
// skipping to the next intra packet, and the gaps.
#include "server/subscriber_queue.h"

#include <memory>
#include <vector>

#include "gtest/gtest.h"

namespace mocast::server {
namespace {

using Kind = OutboundMessage::Kind;

std::shared_ptr<const OutboundPacket> Packet(uint64_t sequence, bool intra,
                                             int frames = 1) {
  auto packet = std::make_shared<OutboundPacket>();
  packet->intra = intra;
  for (int i = 0; i < frames; ++i) {
    packet->sequences.push_back(sequence + i);
    packet->capture_times_us.push_back(0);
  }
  return packet;
}

std::shared_ptr<const SubscriptionStartInfo> Start() {
  auto start = std::make_shared<SubscriptionStartInfo>();
  start->tier_bitrate_bps = 4000;
  start->codec_header = "header";
  return start;
}

// The queue's messages as text: "S10" (start at 10), "P11" (packet),
// "I12" (intra packet), "G3@17" (gap).
std::vector<std::string> Drain(SubscriberQueue* queue) {
  std::vector<std::string> out;
  while (!queue->empty()) {
    const OutboundMessage m = queue->Pop();
    switch (m.kind) {
      case Kind::kStart:
        out.push_back("S" + std::to_string(m.start->first_sequence));
        EXPECT_EQ(m.start->codec_header, "header");
        break;
      case Kind::kPacket:
        out.push_back((m.packet->intra ? "I" : "P") +
                      std::to_string(m.packet->first_sequence()));
        break;
      case Kind::kGap:
        out.push_back("G" + std::to_string(m.gap.frames_skipped) + "@" +
                      std::to_string(m.gap.resume_sequence));
        break;
      case Kind::kBatch:  // PopBatch only
        out.push_back("B");
        break;
    }
  }
  EXPECT_EQ(queue->queued_frames(), 0);
  return out;
}

using Strings = std::vector<std::string>;

TEST(SubscriberQueueTest, StartsAtTheFirstIntraPacket) {
  SubscriberQueue queue(4, Start());
  EXPECT_FALSE(queue.started());
  EXPECT_EQ(queue.Push(Packet(8, false)).frames_skipped, 0);
  EXPECT_EQ(queue.Push(Packet(9, false)).frames_skipped, 0);
  EXPECT_TRUE(queue.empty());
  queue.Push(Packet(10, true));
  queue.Push(Packet(11, false));
  EXPECT_TRUE(queue.started());
  EXPECT_EQ(queue.queued_frames(), 2);
  EXPECT_EQ(Drain(&queue), (Strings{"S10", "I10", "P11"}));
}

TEST(SubscriberQueueTest, KeepsEverythingWhileItIsReadInTime) {
  SubscriberQueue queue(2, Start());
  std::vector<std::string> all;
  for (uint64_t s = 0; s < 20; ++s) {
    const auto result = queue.Push(Packet(s, s % 7 == 0));
    EXPECT_EQ(result.frames_skipped, 0);
    EXPECT_FALSE(result.wants_intra);
    for (const std::string& m : Drain(&queue)) all.push_back(m);
  }
  ASSERT_EQ(all.size(), 21u);
  EXPECT_EQ(all[0], "S0");
  EXPECT_EQ(all[8], "I7");
  EXPECT_EQ(all[20], "P19");
}

TEST(SubscriberQueueTest, OverflowSkipsToTheNextIntraPacketAndReportsAGap) {
  SubscriberQueue queue(4, Start());
  queue.Push(Packet(10, true));
  queue.Push(Packet(11, false));
  queue.Push(Packet(12, false));
  queue.Push(Packet(13, false));
  EXPECT_EQ(queue.queued_frames(), 4);
  // The fifth frame overflows: the four queued and it are skipped.
  auto result = queue.Push(Packet(14, false));
  EXPECT_EQ(result.frames_skipped, 5);
  EXPECT_TRUE(result.wants_intra);
  EXPECT_TRUE(queue.skipping());
  EXPECT_EQ(queue.queued_frames(), 0);
  result = queue.Push(Packet(15, false));
  EXPECT_EQ(result.frames_skipped, 1);
  EXPECT_TRUE(result.wants_intra);
  result = queue.Push(Packet(16, true));
  EXPECT_EQ(result.frames_skipped, 0);
  EXPECT_FALSE(result.wants_intra);
  EXPECT_FALSE(queue.skipping());
  queue.Push(Packet(17, false));
  // The start was not written yet: it stays, first.
  EXPECT_EQ(Drain(&queue), (Strings{"S10", "G6@16", "I16", "P17"}));
}

TEST(SubscriberQueueTest, AnIntraPacketThatOverflowsResumesAtOnce) {
  SubscriberQueue queue(3, Start());
  queue.Push(Packet(0, true));
  Drain(&queue);
  queue.Push(Packet(1, false));
  queue.Push(Packet(2, false));
  queue.Push(Packet(3, false));
  const auto result = queue.Push(Packet(4, true));
  EXPECT_EQ(result.frames_skipped, 3);
  EXPECT_FALSE(result.wants_intra);
  EXPECT_FALSE(queue.skipping());
  EXPECT_EQ(Drain(&queue), (Strings{"G3@4", "I4"}));
}

TEST(SubscriberQueueTest, AQueuedGapIsMergedIntoTheNextOne) {
  SubscriberQueue queue(2, Start());
  queue.Push(Packet(0, true));
  Drain(&queue);
  queue.Push(Packet(1, false));
  queue.Push(Packet(2, false));
  queue.Push(Packet(3, false));  // overflow: 1, 2, 3 skipped
  queue.Push(Packet(4, true));   // gap 3@4, I4
  queue.Push(Packet(5, false));  // 2 frames queued
  const auto result = queue.Push(Packet(6, false));  // overflow again
  EXPECT_EQ(result.frames_skipped, 3);               // 4, 5 and 6
  queue.Push(Packet(7, true));
  EXPECT_EQ(Drain(&queue), (Strings{"G6@7", "I7"}));
}

TEST(SubscriberQueueTest, BlocksCountTheirFramesAndAnEmptyQueueTakesOneBig) {
  SubscriberQueue queue(4, Start());
  queue.Push(Packet(0, true, 6));  // larger than the bound, but alone
  EXPECT_EQ(queue.queued_frames(), 6);
  const auto result = queue.Push(Packet(6, false, 2));
  EXPECT_EQ(result.frames_skipped, 8);
  EXPECT_EQ(Drain(&queue), (Strings{"S0"}));
  queue.Push(Packet(8, true, 2));
  queue.Push(Packet(10, false, 2));
  EXPECT_EQ(queue.queued_frames(), 4);
  EXPECT_EQ(Drain(&queue), (Strings{"G8@8", "I8", "P10"}));
}

TEST(SubscriberQueueTest, ClearDropsEverythingAndCapacityIsAtLeastOne) {
  SubscriberQueue queue(0, Start());
  EXPECT_EQ(queue.capacity_frames(), 1);
  queue.Push(Packet(0, true));
  queue.Clear();
  EXPECT_TRUE(queue.empty());
  EXPECT_EQ(queue.queued_frames(), 0);
  queue.Push(Packet(1, false));
  EXPECT_EQ(Drain(&queue), (Strings{"P1"}));
}

}  // namespace
}  // namespace mocast::server
