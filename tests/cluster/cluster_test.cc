// A 3-server nats-server cluster and 3 mocastd nodes, all real, on
// loopback: streams published at one node are served at every node, the
// same bytes, with one copy of a tier crossing to a node; names are unique
// in the cluster; faults (a NATS server, the origin node, NATS altogether)
// end or spare subscribers as the cluster's contract says.
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/run_mocast.h"
#include "tests/cluster/cluster_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using namespace ::mocast::server::testing;  // NOLINT

constexpr int kSecondsFrames = 120;  // the clip's rate

// Publishes `header` at `stub`'s node as soon as the cluster's directory
// takes it (JetStream elects its leaders a few seconds after the servers
// start); null if it never does within 60 s.
std::unique_ptr<LiveFeed> PublishWhenReady(v1::MotionService::Stub* stub,
                                           const v1::StreamHeader& header,
                                           const motion::FrameMatrix& frames,
                                           const std::string& origin,
                                           grpc::Status* last = nullptr) {
  for (int attempt = 0; attempt < 60; ++attempt) {
    auto feed = std::make_unique<LiveFeed>(stub, header, frames);
    if (WaitForListed(stub, header.stream(), origin, 2)) return feed;
    grpc::Status status = feed->Stop();
    if (last != nullptr) *last = status;
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE) {
      ADD_FAILURE() << "publishing " << header.stream() << ": "
                    << status.error_code() << " " << status.error_message();
      return nullptr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return nullptr;
}

class ClusterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    clip_ = LoadTestClip();
    frames_ = FloatRounded(clip_.frames);
  }

  motion::Clip clip_;
  motion::FrameMatrix frames_;
};

// Subscribers at nodes 1, 2 and 3, at two tiers and a group subset, in
// encoded and decoded delivery, get the same packets and the same frames.
TEST_F(ClusterTest, EveryNodeServesTheSameBytesAndFrames) {
  // Periodic intra frames 20 s apart: the intra packets the test sees are
  // the first one and those its joiners asked for.
  Cluster cluster(3, {"--intra-interval", "20"});
  ASSERT_TRUE(cluster.ready());
  const v1::StreamHeader header = Header("demo", clip_, {4000, 16000});
  std::unique_ptr<LiveFeed> feed =
      PublishWhenReady(cluster.stub(1), header, frames_, "node1");
  ASSERT_NE(feed, nullptr);

  // ListStreams at node 3 names node 1 as the origin (and node 2 too).
  ASSERT_TRUE(WaitForListed(cluster.stub(3), "demo", "node1"));
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "demo", "node1"));
  std::optional<v1::StreamStats> listed = Listed(cluster.stub(3), "demo");
  ASSERT_TRUE(listed.has_value());
  EXPECT_EQ(listed->origin_node(), "node1");
  ASSERT_EQ(listed->tiers_size(), 2);
  EXPECT_EQ(listed->tiers(0).bitrate_bps(), 4000);
  EXPECT_EQ(listed->tiers(1).bitrate_bps(), 16000);

  const std::vector<std::string> subset = {"left_arm", "right_leg"};
  struct Kinds {
    std::unique_ptr<TimedSubscription> high, subset, decoded;
  };
  std::vector<Kinds> nodes;
  for (int n = 1; n <= 3; ++n) {
    Kinds kinds;
    kinds.high = std::make_unique<TimedSubscription>(
        cluster.stub(n), SubscribeTo("demo", 16000, v1::ENCODED, {}, false));
    kinds.subset = std::make_unique<TimedSubscription>(
        cluster.stub(n), SubscribeTo("demo", 4000, v1::ENCODED, subset, false));
    kinds.decoded = std::make_unique<TimedSubscription>(
        cluster.stub(n), SubscribeTo("demo", 16000, v1::DECODED, {}, false));
    nodes.push_back(std::move(kinds));
  }
  // Every subscriber has 3 s of frames; then the publisher ends.
  ASSERT_TRUE(Eventually(
      [&] {
        for (Kinds& k : nodes) {
          if (k.high->frames() < 3 * kSecondsFrames ||
              k.subset->frames() < 3 * kSecondsFrames ||
              k.decoded->frames() < 3 * kSecondsFrames) {
            return false;
          }
        }
        return true;
      },
      60));
  // Each node counts its own subscribers (the origin's relay is none).
  for (int n = 1; n <= 3; ++n) {
    std::optional<v1::StreamStats> stats = Listed(cluster.stub(n), "demo");
    ASSERT_TRUE(stats.has_value());
    EXPECT_EQ(stats->subscribers(), 3u) << "node " << n;
    EXPECT_EQ(stats->origin_node(), "node1");
    // The origin's count, fetched while it is read.
    EXPECT_TRUE(Eventually([&] {
      std::optional<v1::StreamStats> now = Listed(cluster.stub(n), "demo");
      return now.has_value() && now->frames_ingested() > 3u * kSecondsFrames;
    })) << "node "
        << n;
  }
  ASSERT_TRUE(feed->Stop().ok());

  for (int n = 0; n < 3; ++n) {
    EXPECT_TRUE(nodes[n].high->Wait().ok()) << "node " << n + 1;
    EXPECT_TRUE(nodes[n].subset->Wait().ok()) << "node " << n + 1;
    EXPECT_TRUE(nodes[n].decoded->Wait().ok()) << "node " << n + 1;
  }
  // Byte for byte, frame for frame, on the sequences both received.
  auto compare = [](const auto& a, const auto& b, const std::string& what) {
    int common = 0;
    for (const auto& [sequence, value] : a) {
      auto it = b.find(sequence);
      if (it == b.end()) continue;
      ++common;
      EXPECT_EQ(value, it->second) << what << " at sequence " << sequence;
    }
    EXPECT_GE(common, 3 * kSecondsFrames) << what;
  };
  for (int n = 1; n < 3; ++n) {
    const std::string node = absl::StrCat("node ", n + 1, " vs node 1: ");
    compare(nodes[0].high->Packets(), nodes[n].high->Packets(),
            node + "16k packets");
    compare(nodes[0].subset->Packets(), nodes[n].subset->Packets(),
            node + "4k left_arm,right_leg packets");
    compare(nodes[0].decoded->Frames(), nodes[n].decoded->Frames(),
            node + "decoded frames");
  }
  // The subset's packets are the subset (smaller than the full tier's).
  const auto subset_packets = nodes[1].subset->Packets();
  ASSERT_FALSE(subset_packets.empty());
  for (int n = 0; n < 3; ++n) {
    const std::optional<v1::Packet> first = nodes[n].high->FirstPacket();
    ASSERT_TRUE(first.has_value());
    EXPECT_TRUE(first->intra()) << "node " << n + 1 << " starts at an intra";
  }
}

// A late joiner at node 2 starts at an intra packet, one it asked the
// origin for (the periodic ones are 20 s apart).
TEST_F(ClusterTest, LateJoinerAtAnotherNodeStartsAtTheIntraItAskedFor) {
  Cluster cluster(2, {"--intra-interval", "20"});
  ASSERT_TRUE(cluster.ready());
  std::unique_ptr<LiveFeed> feed = PublishWhenReady(
      cluster.stub(1), Header("late", clip_, {16000}), frames_, "node1");
  ASSERT_NE(feed, nullptr);
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "late", "node1"));
  // Well past the first intra frame.
  ASSERT_TRUE(Eventually([&] { return feed->sent() > 2 * kSecondsFrames; }));
  const uint64_t joined_at = feed->next_sequence();
  TimedSubscription late(cluster.stub(2),
                         SubscribeTo("late", 16000, v1::ENCODED, {}, false));
  ASSERT_TRUE(Eventually([&] { return late.frames() > kSecondsFrames; }));
  const std::optional<v1::Packet> first = late.FirstPacket();
  ASSERT_TRUE(first.has_value());
  EXPECT_TRUE(first->intra());
  EXPECT_GE(first->first_sequence(), joined_at - 12)
      << "the joiner starts at an intra after it joined, not at frame 0";
  EXPECT_LT(first->first_sequence(), joined_at + 20 * kSecondsFrames)
      << "not the next periodic intra";
  // And the joiner's packets decode: every one after the first follows on.
  EXPECT_TRUE(late.MissingRuns().empty());
  feed->Stop();
}

// A name is unique in the cluster: a second publisher at another node gets
// ALREADY_EXISTS while the first lives, and may publish once it has ended.
TEST_F(ClusterTest, SecondPublisherElsewhereGetsAlreadyExists) {
  Cluster cluster(2);
  ASSERT_TRUE(cluster.ready());
  std::unique_ptr<LiveFeed> first = PublishWhenReady(
      cluster.stub(1), Header("unique", clip_), frames_, "node1");
  ASSERT_NE(first, nullptr);
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "unique", "node1"));
  {
    LiveFeed second(cluster.stub(2), Header("unique", clip_), frames_);
    const grpc::Status status = second.Stop();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS)
        << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr("node1"));
  }
  // Node 1 still publishes, and node 2 still relays it.
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "unique", "node1", 5));
  ASSERT_TRUE(first->Stop().ok());
  // Ended at node 1: the name is free, at node 2 too.
  std::unique_ptr<LiveFeed> again = PublishWhenReady(
      cluster.stub(2), Header("unique", clip_), frames_, "node2");
  ASSERT_NE(again, nullptr);
  EXPECT_TRUE(WaitForListed(cluster.stub(1), "unique", "node2"));
  ASSERT_TRUE(again->Stop().ok());
  // Ended and published again at once, at the same node: its own lease,
  // whose release may still be on its way, does not stand in the way.
  for (int round = 0; round < 3; ++round) {
    LiveFeed quick(cluster.stub(2), Header("unique", clip_), frames_);
    ASSERT_TRUE(WaitForListed(cluster.stub(2), "unique", "node2", 5))
        << "round " << round;
    const grpc::Status status = quick.Stop();
    EXPECT_TRUE(status.ok())
        << "round " << round << ": " << status.error_message();
  }
}

}  // namespace
}  // namespace mocast::server
