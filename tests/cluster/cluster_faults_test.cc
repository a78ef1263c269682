// Faults of a cluster (a NATS server killed, the origin node killed, NATS
// lost altogether), the cross-node traffic of many subscribers, and
// tokens at every node; real nats-server and mocastd processes.
#include <chrono>
#include <cstdio>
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
using ::mocast::client::RunMocast;
using ::mocast::client::RunResult;
using ::mocast::client::TempDir;

constexpr int kSecondsFrames = 120;  // the clip's rate

std::unique_ptr<LiveFeed> Publish(v1::MotionService::Stub* stub,
                                  const v1::StreamHeader& header,
                                  const motion::FrameMatrix& frames,
                                  const std::string& origin,
                                  v1::MotionService::Stub* lister = nullptr) {
  for (int attempt = 0; attempt < 60; ++attempt) {
    auto feed = std::make_unique<LiveFeed>(stub, header, frames);
    if (WaitForListed(lister != nullptr ? lister : stub, header.stream(),
                      origin, 2)) {
      return feed;
    }
    grpc::Status status = feed->Stop();
    if (status.error_code() != grpc::StatusCode::UNAVAILABLE) {
      ADD_FAILURE() << "publishing " << header.stream() << ": "
                    << status.error_code() << " " << status.error_message();
      return nullptr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return nullptr;
}

double Seconds(std::chrono::steady_clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

class ClusterFaultsTest : public ::testing::Test {
 protected:
  void SetUp() override { frames_ = FloatRounded(LoadTestClip().frames); }
  v1::StreamHeader StreamHeader(const std::string& name,
                                std::vector<double> tiers = {16000}) {
    return Header(name, LoadTestClip(), std::move(tiers));
  }

  motion::FrameMatrix frames_;
};

// The NATS server the origin node uses dies: nats.c moves to another, and
// the subscribers at nodes 2 and 3 see at most one gap, within 2 s of
// frames, and go on.
TEST_F(ClusterFaultsTest, NatsServerKilledTrafficGoesOnThroughTheOthers) {
  Cluster cluster(3);
  ASSERT_TRUE(cluster.ready());
  std::unique_ptr<LiveFeed> feed =
      Publish(cluster.stub(1), StreamHeader("nats_kill"), frames_, "node1");
  ASSERT_NE(feed, nullptr);
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "nats_kill", "node1"));
  ASSERT_TRUE(WaitForListed(cluster.stub(3), "nats_kill", "node1"));
  TimedSubscription at2(
      cluster.stub(2), SubscribeTo("nats_kill", 16000, v1::ENCODED, {}, false));
  TimedSubscription at3(
      cluster.stub(3), SubscribeTo("nats_kill", 16000, v1::ENCODED, {}, false));
  ASSERT_TRUE(Eventually([&] {
    return at2.frames() > 2 * kSecondsFrames &&
           at3.frames() > 2 * kSecondsFrames;
  }));
  const auto killed = std::chrono::steady_clock::now();
  const int64_t before2 = at2.frames(), before3 = at3.frames();
  cluster.nats(1).Kill();
  // They go on: 4 s of frames more each.
  ASSERT_TRUE(Eventually(
      [&] {
        return at2.frames() > before2 + 4 * kSecondsFrames &&
               at3.frames() > before3 + 4 * kSecondsFrames;
      },
      60));
  EXPECT_FALSE(at2.done());
  EXPECT_FALSE(at3.done());
  for (TimedSubscription* at : {&at2, &at3}) {
    const std::vector<uint64_t> runs = at->MissingRuns();
    EXPECT_LE(runs.size(), 1u);
    for (uint64_t run : runs) EXPECT_LE(run, 2u * kSecondsFrames);
  }
  std::printf(
      "NATS server of node 1 killed: missing frames at node 2: %s, node 3: "
      "%s; longest silence at node 2 %.3f s, node 3 %.3f s\n",
      absl::StrJoin(at2.MissingRuns(), ",").c_str(),
      absl::StrJoin(at3.MissingRuns(), ",").c_str(),
      at2.LongestSilenceAfter(killed).count(),
      at3.LongestSilenceAfter(killed).count());

  // Then node 2's own server: its subscriptions move with it.
  const auto killed2 = std::chrono::steady_clock::now();
  const int64_t again2 = at2.frames(), again3 = at3.frames();
  cluster.nats(2).Kill();
  ASSERT_TRUE(Eventually(
      [&] {
        return at2.frames() > again2 + 4 * kSecondsFrames &&
               at3.frames() > again3 + 4 * kSecondsFrames;
      },
      60));
  EXPECT_FALSE(at2.done());
  EXPECT_FALSE(at3.done());
  for (TimedSubscription* at : {&at2, &at3}) {
    const std::vector<uint64_t> runs = at->MissingRuns();
    EXPECT_LE(runs.size(), 2u) << "at most one gap per kill";
    for (uint64_t run : runs) EXPECT_LE(run, 2u * kSecondsFrames);
  }
  std::printf(
      "then node 2's NATS server killed: missing frames at node 2: %s, node "
      "3: %s; longest silence at node 2 %.3f s, node 3 %.3f s\n",
      absl::StrJoin(at2.MissingRuns(), ",").c_str(),
      absl::StrJoin(at3.MissingRuns(), ",").c_str(),
      at2.LongestSilenceAfter(killed2).count(),
      at3.LongestSilenceAfter(killed2).count());
  feed->Stop();
}

// The origin node dies: the other nodes' subscribers end with
// UNAVAILABLE; the publisher publishes again at node 2 and a subscriber
// that waits for the stream at node 3 gets it.
TEST_F(ClusterFaultsTest, OriginKilledSubscribersEndThenRepublishResumes) {
  Cluster cluster(3);
  ASSERT_TRUE(cluster.ready());
  std::unique_ptr<LiveFeed> feed =
      Publish(cluster.stub(1), StreamHeader("origin_kill"), frames_, "node1");
  ASSERT_NE(feed, nullptr);
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "origin_kill", "node1"));
  ASSERT_TRUE(WaitForListed(cluster.stub(3), "origin_kill", "node1"));
  TimedSubscription at2(cluster.stub(2), SubscribeTo("origin_kill", 16000,
                                                     v1::ENCODED, {}, true));
  TimedSubscription at3(cluster.stub(3), SubscribeTo("origin_kill", 16000,
                                                     v1::DECODED, {}, true));
  ASSERT_TRUE(Eventually([&] {
    return at2.frames() > kSecondsFrames && at3.frames() > kSecondsFrames;
  }));
  const auto killed = std::chrono::steady_clock::now();
  cluster.node(1).process->Signal(SIGKILL);
  EXPECT_EQ(at2.Wait().error_code(), grpc::StatusCode::UNAVAILABLE)
      << at2.Wait().error_message();
  EXPECT_EQ(at3.Wait().error_code(), grpc::StatusCode::UNAVAILABLE)
      << at3.Wait().error_message();
  EXPECT_THAT(at2.Wait().error_message(), HasSubstr("node1"));
  std::printf(
      "node 1 killed: subscribers ended after %.3f s (node 2), "
      "%.3f s (node 3)\n",
      Seconds(at2.end_time() - killed), Seconds(at3.end_time() - killed));
  feed.reset();  // its call to node 1 is broken

  // A subscriber waits at node 3; the publisher comes back at node 2.
  TimedSubscription waiting(
      cluster.stub(3),
      SubscribeTo("origin_kill", 16000, v1::ENCODED, {}, true));
  std::unique_ptr<LiveFeed> again =
      Publish(cluster.stub(2), StreamHeader("origin_kill"), frames_, "node2");
  ASSERT_NE(again, nullptr);
  EXPECT_TRUE(WaitForListed(cluster.stub(3), "origin_kill", "node2"));
  EXPECT_TRUE(Eventually([&] { return waiting.frames() > kSecondsFrames; }));
  const std::optional<v1::Packet> first = waiting.FirstPacket();
  ASSERT_TRUE(first.has_value());
  EXPECT_TRUE(first->intra());
  again->Stop();
  EXPECT_TRUE(waiting.Wait().ok()) << waiting.Wait().error_message();
}

// NATS is gone: the node serves its local streams on, refuses new names
// (it cannot claim them), and says so in its health and a gauge; the
// other node's subscribers of its stream end with UNAVAILABLE.
TEST_F(ClusterFaultsTest, NatsLostLocalServingGoesOnAndHealthSaysSo) {
  Cluster cluster(2);
  ASSERT_TRUE(cluster.ready());
  std::unique_ptr<LiveFeed> feed =
      Publish(cluster.stub(1), StreamHeader("local"), frames_, "node1");
  ASSERT_NE(feed, nullptr);
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "local", "node1"));
  TimedSubscription local(cluster.stub(1),
                          SubscribeTo("local", 16000, v1::ENCODED, {}, false));
  TimedSubscription remote(cluster.stub(2),
                           SubscribeTo("local", 16000, v1::ENCODED, {}, false));
  ASSERT_TRUE(Eventually([&] {
    return local.frames() > kSecondsFrames && remote.frames() > kSecondsFrames;
  }));
  const int metrics = cluster.node(1).metrics_port;
  EXPECT_EQ(MetricValue(metrics, "mocast_cluster_connected"), 1);
  const auto health_dir = TempDir("cluster_health");
  const std::string health = "health --server " + cluster.node(1).address +
                             " --service mocast.cluster";
  RunResult serving = RunMocast(health, health_dir);
  EXPECT_EQ(serving.exit_code, 0) << serving.err;
  EXPECT_THAT(serving.out, HasSubstr("SERVING"));

  for (int i = 1; i <= 3; ++i) cluster.nats(i).Kill();
  const int64_t before = local.frames();
  ASSERT_TRUE(
      Eventually([&] { return local.frames() > before + 3 * kSecondsFrames; }));
  EXPECT_FALSE(local.done()) << "the local subscriber goes on";
  EXPECT_EQ(remote.Wait().error_code(), grpc::StatusCode::UNAVAILABLE);

  EXPECT_TRUE(Eventually(
      [&] { return MetricValue(metrics, "mocast_cluster_connected") == 0; }));
  RunResult lost = RunMocast(health, health_dir);
  EXPECT_NE(lost.exit_code, 0);
  EXPECT_THAT(lost.out, HasSubstr("NOT_SERVING"));
  // The whole server is still serving.
  RunResult whole =
      RunMocast("health --server " + cluster.node(1).address, health_dir);
  EXPECT_EQ(whole.exit_code, 0) << whole.err;

  LiveFeed refused(cluster.stub(1), StreamHeader("new_name"), frames_);
  const grpc::Status status = refused.Stop();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_THAT(status.error_message(), HasSubstr("lost the cluster"));
  EXPECT_TRUE(feed->Stop().ok());
  EXPECT_TRUE(local.Wait().ok());
}

// 50 subscribers of one tier at node 2: node 2 receives one copy of the
// tier from NATS (within 5 %), and sends 50.
TEST_F(ClusterFaultsTest, FiftySubscribersAtANodeCostOneCopyOfTheTier) {
  Cluster cluster(2);
  ASSERT_TRUE(cluster.ready());
  std::unique_ptr<LiveFeed> feed = Publish(
      cluster.stub(1), StreamHeader("fifty", {64000}), frames_, "node1");
  ASSERT_NE(feed, nullptr);
  ASSERT_TRUE(WaitForListed(cluster.stub(2), "fifty", "node1"));
  std::vector<std::unique_ptr<TimedSubscription>> subscribers;
  for (int i = 0; i < 50; ++i) {
    subscribers.push_back(std::make_unique<TimedSubscription>(
        cluster.stub(2), SubscribeTo("fifty", 64000, v1::ENCODED, {}, false)));
  }
  ASSERT_TRUE(Eventually(
      [&] {
        for (auto& s : subscribers) {
          if (s->frames() < kSecondsFrames) return false;
        }
        return true;
      },
      60));
  const int m1 = cluster.node(1).metrics_port;
  const int m2 = cluster.node(2).metrics_port;
  const double published0 =
      MetricValue(m1, "mocast_cluster_packet_published_bytes_total");
  const double received0 =
      MetricValue(m2, "mocast_cluster_received_bytes_total");
  std::vector<int64_t> frames0;
  for (auto& s : subscribers) frames0.push_back(s->frames());
  std::this_thread::sleep_for(std::chrono::seconds(10));
  const double published1 =
      MetricValue(m1, "mocast_cluster_packet_published_bytes_total");
  const double received1 =
      MetricValue(m2, "mocast_cluster_received_bytes_total");
  for (size_t i = 0; i < subscribers.size(); ++i) {
    EXPECT_GT(subscribers[i]->frames(), frames0[i] + 5 * kSecondsFrames)
        << "subscriber " << i << " is served";
  }
  const double published = published1 - published0;
  const double received = received1 - received0;
  ASSERT_GT(published, 0);
  std::printf(
      "50 subscribers at node 2, 10 s: node 1 published %.0f bytes of tier "
      "packets, node 2 received %.0f bytes from NATS (%.3f copies)\n",
      published, received, received / published);
  EXPECT_NEAR(received / published, 1.0, 0.05);
  feed->Stop();
}

// Tokens hold at every node: a remote stream needs the same subscribe
// grant as a local one.
TEST_F(ClusterFaultsTest, TokensHoldAtEveryNode) {
  ScratchDir tokens_dir("cluster_tokens");
  const std::string publisher = "cluster-publisher-token-01";
  const std::string viewer = "cluster-viewer-token-0001";
  const std::string other = "cluster-other-token-00001";
  const std::string admin = "cluster-admin-token-00001";
  const std::string tokens = tokens_dir.Write(
      "tokens", absl::StrCat(publisher, " publish room/*\n", viewer,
                             " subscribe room/*\n", other,
                             " subscribe elsewhere/*\n", admin, " admin *\n"));
  Cluster cluster(2, {"--auth-tokens", tokens});
  ASSERT_TRUE(cluster.ready());
  auto publish1 = NewTokenStub(cluster.node(1).address, publisher);
  auto admin1 = NewTokenStub(cluster.node(1).address, admin);
  auto admin2 = NewTokenStub(cluster.node(2).address, admin);
  std::unique_ptr<LiveFeed> feed = Publish(
      publish1.get(), StreamHeader("room/a"), frames_, "node1", admin1.get());
  ASSERT_NE(feed, nullptr);
  ASSERT_TRUE(WaitForListed(admin2.get(), "room/a", "node1"));

  TimedSubscription anonymous(
      cluster.stub(2), SubscribeTo("room/a", 16000, v1::ENCODED, {}, false));
  EXPECT_EQ(anonymous.Wait().error_code(), grpc::StatusCode::UNAUTHENTICATED);
  auto other2 = NewTokenStub(cluster.node(2).address, other);
  TimedSubscription denied(
      other2.get(), SubscribeTo("room/a", 16000, v1::ENCODED, {}, false));
  EXPECT_EQ(denied.Wait().error_code(), grpc::StatusCode::PERMISSION_DENIED);
  auto viewer2 = NewTokenStub(cluster.node(2).address, viewer);
  TimedSubscription allowed(
      viewer2.get(), SubscribeTo("room/a", 16000, v1::ENCODED, {}, false));
  EXPECT_TRUE(Eventually([&] { return allowed.frames() > kSecondsFrames; }));
  // A publisher's token does not let it publish at another node's name
  // space either: the grant is checked where it publishes.
  auto publish2 = NewTokenStub(cluster.node(2).address, publisher);
  LiveFeed elsewhere(publish2.get(), StreamHeader("hall/b"), frames_);
  EXPECT_EQ(elsewhere.Stop().error_code(), grpc::StatusCode::PERMISSION_DENIED);
  feed->Stop();
}

}  // namespace
}  // namespace mocast::server
