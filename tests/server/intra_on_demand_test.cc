// Intra on demand (--intra-interval 0, the live tiers' default): a tier's
// stream has no periodic intra packets; its first packet is intra, and the
// server asks its encoder for one on every late join (whatever its group
// set) and for every subscriber that skips, honouring --min-intra-gap.
// Real MocastServer on 127.0.0.1 (ports the OS picks).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::Received;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForStats;
using testing::WaitForSubscribers;

// The sequences of the intra packets a subscription received.
std::vector<uint64_t> IntraSequences(const Received& received) {
  std::vector<uint64_t> out;
  for (const v1::Packet* p : received.packets()) {
    if (p->intra()) out.push_back(p->first_sequence());
  }
  return out;
}

// Publishes frames [first, end) of `frames` in batches of 10 and waits until
// the server has ingested them.
void PublishUpTo(Publisher& publisher, v1::MotionService::Stub* stub,
                 const std::string& stream, const motion::FrameMatrix& frames,
                 int first, int end) {
  for (int f = first; f < end; f += 10) {
    ASSERT_TRUE(publisher.Send(frames, f, std::min(10, end - f)));
  }
  ASSERT_TRUE(WaitForStats(stub, stream, [end](const v1::StreamStats& s) {
    return s.frames_ingested() == static_cast<uint64_t>(end);
  }));
}

TEST(IntraOnDemandTest, LiveTiersHaveNoPeriodicIntraByDefault) {
  EXPECT_EQ(ServerConfig().hub.stream.tier.intra_interval_s, 0);
}

TEST(IntraOnDemandTest, EveryLateJoinGetsAnIntraPacketAndNothingElseDoes) {
  const motion::Clip clip = LoadTestClip();  // 120 Hz
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Subscription early(stub.get(), SubscribeTo("od", 4000));
  Publisher publisher(stub.get(), testing::Header("od", clip, {4000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "od", 1));
  const motion::FrameMatrix frames = clip.frames.topRows(600);
  PublishUpTo(publisher, stub.get(), "od", frames, 0, 200);
  // A late joiner of every group, then one of a group subset (another group
  // set on the same tier), each between batches.
  Subscription late(stub.get(),
                    SubscribeTo("od", 4000, v1::ENCODED, {}, /*wait=*/false));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "od", 2));
  PublishUpTo(publisher, stub.get(), "od", frames, 200, 400);
  Subscription subset(stub.get(), SubscribeTo("od", 4000, v1::ENCODED,
                                              {"left_arm"}, /*wait=*/false));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "od", 3));
  PublishUpTo(publisher, stub.get(), "od", frames, 400, 600);
  ASSERT_TRUE(publisher.Finish().ok());

  const Received& e = early.Wait();
  const Received& l = late.Wait();
  const Received& g = subset.Wait();
  ASSERT_TRUE(e.status.ok()) << e.status.error_message();
  ASSERT_TRUE(l.status.ok()) << l.status.error_message();
  ASSERT_TRUE(g.status.ok()) << g.status.error_message();
  // The first packet, and one where each joiner came in: no other.
  EXPECT_EQ(IntraSequences(e), (std::vector<uint64_t>{0, 200, 400}));
  ASSERT_FALSE(l.packets().empty());
  EXPECT_EQ(l.packets().front()->first_sequence(), 200u);
  EXPECT_TRUE(l.packets().front()->intra());
  ASSERT_FALSE(g.packets().empty());
  EXPECT_EQ(g.packets().front()->first_sequence(), 400u);
  EXPECT_TRUE(g.packets().front()->intra());
}

TEST(IntraOnDemandTest, ASkippingSubscriberResumesAtAnIntraPacketItAskedFor) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.stream.tier.subscriber_queue_s = 2.0;  // 240 frames
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  // The slow subscriber's own connection with a small flow-control window,
  // so that the server's writes to it stall soon after it stops reading.
  grpc::ChannelArguments slow_args;
  slow_args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  slow_args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4096);
  slow_args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto slow_stub = NewStub(server->address(), slow_args);

  Subscription reader(stub.get(), SubscribeTo("skip", 16000));
  Subscription slow(slow_stub.get(), SubscribeTo("skip", 16000), false);
  Publisher publisher(stub.get(), testing::Header("skip", clip, {16000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "skip", 2));
  // Two passes over the clip, 12 frames every 40 ms (2.5x real time).
  const int total = 2 * clip.num_frames();
  motion::FrameMatrix frames(total, clip.num_channels());
  frames << clip.frames, clip.frames;
  for (int first = 0; first < total; first += 12) {
    ASSERT_TRUE(publisher.Send(frames, first, std::min(12, total - first)));
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  ASSERT_TRUE(publisher.Finish().ok());

  const Received& r = reader.Wait();
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  slow.ReadAll();
  const Received& s = slow.Wait();
  ASSERT_TRUE(s.status.ok()) << s.status.error_message();
  // The slow one skipped, and each gap resumed at an intra packet; with no
  // periodic intra packets those are the ones its skips asked for, which the
  // reader got too (the tier's stream), at least --min-intra-gap apart.
  ASSERT_FALSE(s.gaps().empty());
  for (size_t i = 0; i + 1 < s.messages.size(); ++i) {
    if (!s.messages[i].has_gap()) continue;
    ASSERT_TRUE(s.messages[i + 1].has_packet());
    EXPECT_TRUE(s.messages[i + 1].packet().intra());
  }
  const std::vector<uint64_t> intra = IntraSequences(r);
  ASSERT_GE(intra.size(), 2u);
  EXPECT_EQ(intra.front(), 0u);
  const double gap_frames = config.hub.stream.tier.min_intra_gap_s * 120;
  for (size_t i = 1; i < intra.size(); ++i) {
    EXPECT_GE(static_cast<double>(intra[i] - intra[i - 1]), gap_frames);
  }
  for (const v1::SubscribeResponse& m : s.messages) {
    if (!m.has_gap()) continue;
    EXPECT_TRUE(std::binary_search(intra.begin(), intra.end(),
                                   m.gap().resume_sequence()))
        << m.gap().resume_sequence();
  }
}

}  // namespace
}  // namespace mocast::server
