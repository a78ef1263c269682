// The server's limits (server/limits.h), each past its bound on a real
// MocastServer on loopback: the call gets RESOURCE_EXHAUSTED (INVALID_ARGUMENT
// for a malformed value) naming the limit's flag, another stream keeps
// flowing, and mocast_rejected_total{reason} counts it.
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/frame_rate_limiter.h"
#include "server/rejections.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForStats;
using testing::WaitForSubscribers;

// A stream that keeps flowing while a test pushes another past a limit: a
// publisher thread sending the clip in batches of 10 (at most 60 s), and a
// subscriber reading it. Check() ends both and checks every frame arrived.
class Bystander {
 public:
  Bystander(v1::MotionService::Stub* stub, const motion::Clip& clip,
            const std::string& name)
      : stub_(stub),
        clip_(clip),
        name_(name),
        subscription_(stub, SubscribeTo(name, 4000)),
        publisher_(stub, testing::Header(name, clip, {4000})) {
    EXPECT_TRUE(WaitForSubscribers(stub_, name_, 1)) << name_;
    thread_ = std::thread([this] {
      // Paced at about real time (10 frames per 83 ms) so that it stays
      // under a rate limit.
      for (int first = 0; first + 10 <= clip_.num_frames(); first += 10) {
        if (stop_.load()) break;
        if (!publisher_.Send(clip_.frames, first, 10)) break;
        sent_ += 10;
        std::this_thread::sleep_for(std::chrono::milliseconds(83));
      }
    });
  }

  void Check() {
    stop_.store(true);
    thread_.join();
    const grpc::Status status = publisher_.Finish();
    EXPECT_TRUE(status.ok()) << name_ << ": " << status.error_message();
    EXPECT_EQ(publisher_.response().frames_accepted(),
              static_cast<uint64_t>(sent_));
    const testing::Received& received = subscription_.Wait();
    EXPECT_TRUE(received.status.ok()) << received.status.error_message();
    int frames = 0;
    for (const v1::Packet* p : received.packets()) {
      frames += static_cast<int>(p->last_sequence() - p->first_sequence() + 1);
    }
    EXPECT_EQ(frames, sent_) << name_;
    EXPECT_GT(sent_, 0);
  }

 private:
  v1::MotionService::Stub* stub_;
  const motion::Clip& clip_;
  std::string name_;
  Subscription subscription_;
  Publisher publisher_;
  std::atomic<bool> stop_{false};
  int sent_ = 0;
  std::thread thread_;
};

// The value of mocast_rejected_total{reason} on the metrics endpoint; -1
// when the line is missing.
double Rejected(int metrics_port, const std::string& reason) {
  const std::string text = testing::HttpGet(metrics_port, "/metrics");
  const std::string key = "mocast_rejected_total{reason=\"" + reason + "\"} ";
  const size_t at = text.find(key);
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + key.size()));
}

grpc::Status PublishHeaderOnly(v1::MotionService::Stub* stub,
                               const v1::StreamHeader& header) {
  Publisher publisher(stub, header);
  return publisher.Finish();
}

void ExpectLimit(const grpc::Status& status, const std::string& flag) {
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr(flag));
}

TEST(FrameRateLimiterTest, BurstThenTwiceTheRate) {
  using Clock = FrameRateLimiter::Clock;
  const Clock::time_point t0 = Clock::now();
  FrameRateLimiter limiter(/*sample_rate_hz=*/100, /*factor=*/2,
                           /*burst_s=*/1, t0);
  EXPECT_TRUE(limiter.Admit(100, t0));  // the whole burst
  EXPECT_FALSE(limiter.Admit(1, t0));   // nothing left
  // 0.5 s of wall time refills 1 s of stream time (factor 2): 100 frames.
  const Clock::time_point t1 = t0 + std::chrono::milliseconds(500);
  EXPECT_FALSE(limiter.Admit(101, t1));  // all or nothing
  EXPECT_TRUE(limiter.Admit(100, t1));
  // A long pause refills no more than the burst.
  const Clock::time_point t2 = t1 + std::chrono::seconds(100);
  EXPECT_FALSE(limiter.Admit(101, t2));
  EXPECT_TRUE(limiter.Admit(100, t2));
  // Factor 0: no limit.
  FrameRateLimiter off(100, 0, 1, t0);
  EXPECT_TRUE(off.Admit(1000000, t0));
}

TEST(RejectionsTest, CountsFixedReasonsAndOther) {
  Rejections rejections;
  rejections.Count("streams");
  rejections.Count("streams");
  rejections.Count("no such reason");
  EXPECT_EQ(rejections.count("streams"), 2u);
  EXPECT_EQ(rejections.count("other"), 1u);
  EXPECT_EQ(rejections.count("joints"), 0u);
  const absl::Status status = rejections.Reject(
      "unauthenticated", absl::UnauthenticatedError("no token"));
  EXPECT_TRUE(absl::IsUnauthenticated(status));
  EXPECT_EQ(rejections.count("unauthenticated"), 1u);
  EXPECT_EQ(rejections.Snapshot().size(), kRejectionReasons.size());
}

TEST(LimitsTest, StreamsSkeletonBatchAndTiers) {
  const motion::Clip clip = LoadTestClip();  // 31 joints, 96 channels
  ServerConfig config = LoopbackConfig(/*with_metrics=*/true);
  config.hub.max_streams = 3;
  config.hub.limits.max_joints = 31;
  config.hub.limits.max_channels = 96;
  config.hub.limits.max_frames_per_batch = 16;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Bystander bystander(stub.get(), clip, "bystander");

  {  // streams: two more fit, the fourth does not
    Publisher a(stub.get(), testing::Header("a", clip));
    Publisher b(stub.get(), testing::Header("b", clip));
    ASSERT_TRUE(WaitForStats(stub.get(), "b",
                             [](const v1::StreamStats&) { return true; }));
    const grpc::Status status =
        PublishHeaderOnly(stub.get(), testing::Header("c", clip));
    ExpectLimit(status, "--max-streams");
    EXPECT_TRUE(a.Finish().ok());
    EXPECT_TRUE(b.Finish().ok());
  }
  {  // joints and channels: the clip is at both limits; one more is past
    v1::StreamHeader joints = testing::Header("joints", clip);
    *joints.mutable_skeleton()->add_joints() = joints.skeleton().joints(1);
    joints.mutable_skeleton()->mutable_joints(31)->set_name("extra");
    joints.mutable_skeleton()->mutable_joints(31)->clear_channels();
    ExpectLimit(PublishHeaderOnly(stub.get(), joints), "--max-joints");

    v1::StreamHeader channels = testing::Header("channels", clip);
    v1::Joint* j = channels.mutable_skeleton()->mutable_joints(1);
    ASSERT_LT(j->channels_size(), 6);
    j->add_channels(v1::X_POSITION);
    ExpectLimit(PublishHeaderOnly(stub.get(), channels), "--max-channels");
  }
  {  // frames per batch: 16 pass, 17 do not
    Publisher publisher(stub.get(), testing::Header("batch", clip));
    EXPECT_TRUE(publisher.Send(clip.frames, 0, 16));
    EXPECT_TRUE(WaitForStats(stub.get(), "batch", [](const auto& s) {
      return s.frames_ingested() == 16;
    }));
    publisher.Send(clip.frames, 16, 17);
    const grpc::Status status = publisher.Finish();
    ExpectLimit(status, "--max-frames-per-batch");
  }
  {  // tiers: a ladder longer than --max-tiers-per-stream (4) is malformed
    const grpc::Status status = PublishHeaderOnly(
        stub.get(), testing::Header("tiers", clip, {1e3, 2e3, 3e3, 4e3, 5e3}));
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("--max-tiers-per-stream"));
  }
  bystander.Check();

  const int port = server->metrics_port();
  EXPECT_EQ(Rejected(port, "streams"), 1);
  EXPECT_EQ(Rejected(port, "joints"), 1);
  EXPECT_EQ(Rejected(port, "channels"), 1);
  EXPECT_EQ(Rejected(port, "frames_per_batch"), 1);
  EXPECT_EQ(Rejected(port, "tiers"), 1);
  EXPECT_EQ(Rejected(port, "subscribers"), 0);
}

TEST(LimitsTest, SubscribersPerStreamAndInTotal) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig(/*with_metrics=*/true);
  config.hub.limits.max_subscribers_per_stream = 2;
  config.hub.limits.max_subscribers = 4;  // the bystander's one included
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Bystander bystander(stub.get(), clip, "bystander");

  Publisher publisher(stub.get(), testing::Header("crowded", clip));
  Subscription first(stub.get(), SubscribeTo("crowded", 0));
  Subscription second(stub.get(), SubscribeTo("crowded", 0));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "crowded", 2));
  {
    Subscription third(stub.get(), SubscribeTo("crowded", 0));
    ExpectLimit(third.Wait().status, "--max-subscribers-per-stream");
  }
  // Total: 3 live; one waiting for a stream is the fourth, a fifth is past.
  Subscription waiting(stub.get(), SubscribeTo("later", 0));
  ASSERT_TRUE(
      WaitForStats(stub.get(), "crowded", [](const auto&) { return true; }));
  {
    // Polled: the waiting subscription registers asynchronously.
    grpc::Status status;
    for (int i = 0; i < 200; ++i) {
      Subscription extra(stub.get(), SubscribeTo("elsewhere", 0, v1::ENCODED,
                                                 {}, /*wait=*/false));
      status = extra.Wait().status;
      if (status.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ExpectLimit(status, "--max-subscribers");
  }
  // Their place is free again once one leaves.
  first.context().TryCancel();
  first.Wait();
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "crowded", 1));
  Subscription again(stub.get(), SubscribeTo("crowded", 0));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "crowded", 2));

  EXPECT_TRUE(publisher.SendAll(clip.frames));
  EXPECT_TRUE(publisher.Finish().ok());
  EXPECT_TRUE(second.Wait().status.ok());
  EXPECT_TRUE(again.Wait().status.ok());
  EXPECT_FALSE(again.Wait().packets().empty());
  bystander.Check();
  waiting.context().TryCancel();

  EXPECT_EQ(Rejected(server->metrics_port(), "subscribers_per_stream"), 1);
  EXPECT_GE(Rejected(server->metrics_port(), "subscribers"), 1);
}

TEST(LimitsTest, MessageSize) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.limits.max_message_bytes = 64 * 1024;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Bystander bystander(stub.get(), clip, "bystander");

  // 10 frames of 96 floats: about 4 KB; 200 frames: about 80 KB.
  Publisher publisher(stub.get(), testing::Header("big", clip));
  EXPECT_TRUE(publisher.Send(clip.frames, 0, 10));
  publisher.Send(clip.frames, 10, 200);
  const grpc::Status status = publisher.Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << status.error_message();
  bystander.Check();
}

TEST(LimitsTest, FrameRate) {
  const motion::Clip clip = LoadTestClip();  // 120 Hz
  ServerConfig config = LoopbackConfig(/*with_metrics=*/true);
  config.hub.limits.max_rate_factor = 2;
  config.hub.limits.rate_burst_s = 1;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  // The bystander sends at about its declared rate: never limited.
  Bystander bystander(stub.get(), clip, "bystander");

  // A burst of 1 s of stream time passes; 4 s more at once do not.
  Subscription subscription(stub.get(), SubscribeTo("fast", 0));
  Publisher publisher(stub.get(), testing::Header("fast", clip));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "fast", 1));
  EXPECT_TRUE(publisher.Send(clip.frames, 0, 120));
  bool refused = false;
  for (int first = 120; first + 120 <= 600 && !refused; first += 120) {
    refused = !publisher.Send(clip.frames, first, 120);
  }
  const grpc::Status status = publisher.Finish();
  ExpectLimit(status, "--max-rate-factor");
  const testing::Received& received = subscription.Wait();
  ExpectLimit(received.status, "--max-rate-factor");
  ASSERT_FALSE(received.packets().empty());
  const uint64_t last = received.packets().back()->last_sequence();
  EXPECT_GE(last, 119u);
  EXPECT_LT(last, 599u);
  bystander.Check();
  EXPECT_EQ(Rejected(server->metrics_port(), "frame_rate"), 1);
}

TEST(LimitsTest, IdlePublisherEndsItsStream) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig(/*with_metrics=*/true);
  // Well above the bystander's gaps between batches on a loaded machine.
  config.hub.limits.publisher_idle_timeout_s = 3;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Bystander bystander(stub.get(), clip, "bystander");

  Subscription subscription(stub.get(), SubscribeTo("idle", 0));
  Publisher publisher(stub.get(), testing::Header("idle", clip));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "idle", 1));
  EXPECT_TRUE(publisher.Send(clip.frames, 0, 10));
  // Nothing more: the subscriber and then the publisher learn why.
  const testing::Received& received = subscription.Wait();
  ExpectLimit(received.status, "--publisher-idle-timeout");
  EXPECT_FALSE(received.packets().empty());
  const grpc::Status status = publisher.Finish();
  ExpectLimit(status, "--publisher-idle-timeout");
  EXPECT_EQ(received.packets().back()->last_sequence(), 9u);
  bystander.Check();  // sent a batch every 83 ms: not idle
  EXPECT_EQ(Rejected(server->metrics_port(), "publisher_idle"), 1);
}

TEST(LimitsTest, IdleConnectionIsClosed) {
  ServerConfig config = LoopbackConfig();
  config.hub.limits.max_connection_idle_s = 1;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  std::shared_ptr<grpc::Channel> channel = grpc::CreateChannel(
      server->address(), grpc::InsecureChannelCredentials());
  auto stub = v1::MotionService::NewStub(channel);
  v1::StreamStats stats;
  EXPECT_EQ(testing::GetStats(stub.get(), "none", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(channel->GetState(false), GRPC_CHANNEL_READY);
  // The server's GOAWAY takes the channel out of READY (its own idle
  // timeout is 30 min); at most 30 s.
  bool left_ready = false;
  for (int i = 0; i < 300 && !left_ready; ++i) {
    channel->WaitForStateChange(
        GRPC_CHANNEL_READY,
        std::chrono::system_clock::now() + std::chrono::milliseconds(100));
    left_ready = channel->GetState(false) != GRPC_CHANNEL_READY;
  }
  EXPECT_TRUE(left_ready);
  // And a new call reconnects.
  EXPECT_EQ(testing::GetStats(stub.get(), "none", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

TEST(LimitsTest, TooFrequentPingsCloseTheConnection) {
  ServerConfig config = LoopbackConfig();  // --min-ping-interval 10 s
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_KEEPALIVE_TIME_MS, 100);
  args.SetInt(GRPC_ARG_KEEPALIVE_PERMIT_WITHOUT_CALLS, 1);
  args.SetInt(GRPC_ARG_HTTP2_MAX_PINGS_WITHOUT_DATA, 0);
  auto stub = NewStub(server->address(), args);
  // A call that stays open (waiting for a stream) until the server closes
  // the connection for the pings (GOAWAY too_many_pings).
  Subscription waiting(stub.get(), SubscribeTo("never", 0));
  const grpc::Status status = waiting.Wait().status;
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE)
      << status.error_message();
  // Other clients are served.
  grpc::ChannelArguments other_args;
  other_args.SetInt("mocast.test.connection", 2);
  auto other = NewStub(server->address(), other_args);
  v1::StreamStats stats;
  EXPECT_EQ(testing::GetStats(other.get(), "none", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

TEST(LimitsTest, ConcurrentCallsPerConnection) {
  ServerConfig config = LoopbackConfig();
  config.hub.limits.max_calls_per_connection = 2;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  v1::StreamStats stats;
  // Connected, with the server's settings known.
  EXPECT_EQ(testing::GetStats(stub.get(), "none", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
  auto first =
      std::make_unique<Subscription>(stub.get(), SubscribeTo("never", 0));
  Subscription second(stub.get(), SubscribeTo("never", 0));
  // A third call on the same connection waits for a free one: its 2 s
  // deadline passes first.
  {
    grpc::ClientContext context;
    context.set_deadline(testing::Deadline(2));
    v1::GetStreamStatsRequest request;
    request.set_stream("none");
    EXPECT_EQ(stub->GetStreamStats(&context, request, &stats).error_code(),
              grpc::StatusCode::DEADLINE_EXCEEDED);
  }
  // Another connection (channel arguments of its own) is served.
  grpc::ChannelArguments args;
  args.SetInt("mocast.test.connection", 2);
  auto other = NewStub(server->address(), args);
  EXPECT_EQ(testing::GetStats(other.get(), "none", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
  // Once a call ends, the connection takes a new one.
  first.reset();
  EXPECT_EQ(testing::GetStats(stub.get(), "none", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

TEST(LimitsTest, FlagsAndTheirValidation) {
  ServerConfig config;
  CLI::App app;
  AddServerFlags(&app, &config);
  std::vector<std::string> args = {"mocastd", "--max-subscribers-per-stream",
                                   "7",       "--max-subscribers",
                                   "70",      "--max-channels",
                                   "300",     "--max-joints",
                                   "50",      "--max-frames-per-batch",
                                   "99",      "--max-message-bytes",
                                   "65536",   "--max-rate-factor",
                                   "3",       "--rate-burst",
                                   "4",       "--publisher-idle-timeout",
                                   "5",       "--keepalive-time",
                                   "30",      "--keepalive-timeout",
                                   "6",       "--min-ping-interval",
                                   "2",       "--max-connection-idle",
                                   "60",      "--max-calls-per-connection",
                                   "8",       "--shutdown-grace",
                                   "3"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  app.parse(static_cast<int>(argv.size()), argv.data());
  const Limits& l = config.hub.limits;
  EXPECT_EQ(l.max_subscribers_per_stream, 7);
  EXPECT_EQ(l.max_subscribers, 70);
  EXPECT_EQ(l.max_channels, 300);
  EXPECT_EQ(l.max_joints, 50);
  EXPECT_EQ(l.max_frames_per_batch, 99);
  EXPECT_EQ(l.max_message_bytes, 65536);
  EXPECT_EQ(l.max_rate_factor, 3);
  EXPECT_EQ(l.rate_burst_s, 4);
  EXPECT_EQ(l.publisher_idle_timeout_s, 5);
  EXPECT_EQ(l.keepalive_time_s, 30);
  EXPECT_EQ(l.keepalive_timeout_s, 6);
  EXPECT_EQ(l.min_ping_interval_s, 2);
  EXPECT_EQ(l.max_connection_idle_s, 60);
  EXPECT_EQ(l.max_calls_per_connection, 8);
  EXPECT_EQ(config.shutdown_grace_s, 3);
  EXPECT_TRUE(ValidateServerConfig(config).ok());

  // Defaults are valid; each bad value names its flag.
  EXPECT_TRUE(ValidateServerConfig(ServerConfig()).ok());
  const double kNaN = std::nan("");
  struct Bad {
    std::function<void(ServerConfig*)> spoil;
    const char* flag;
  };
  const std::vector<Bad> bad = {
      {[](ServerConfig* c) { c->hub.limits.max_subscribers_per_stream = 0; },
       "--max-subscribers-per-stream"},
      {[](ServerConfig* c) { c->hub.limits.max_subscribers = 0; },
       "--max-subscribers"},
      {[](ServerConfig* c) { c->hub.limits.max_channels = 5000; },
       "--max-channels"},
      {[](ServerConfig* c) { c->hub.limits.max_joints = 2000; },
       "--max-joints"},
      {[](ServerConfig* c) { c->hub.limits.max_frames_per_batch = 0; },
       "--max-frames-per-batch"},
      {[](ServerConfig* c) { c->hub.limits.max_message_bytes = 10; },
       "--max-message-bytes"},
      {[](ServerConfig* c) { c->hub.limits.max_rate_factor = 0.5; },
       "--max-rate-factor"},
      {[kNaN](ServerConfig* c) { c->hub.limits.rate_burst_s = kNaN; },
       "--rate-burst"},
      {[](ServerConfig* c) { c->hub.limits.publisher_idle_timeout_s = -1; },
       "--publisher-idle-timeout"},
      {[](ServerConfig* c) { c->hub.limits.keepalive_time_s = 0; },
       "--keepalive-time"},
      {[](ServerConfig* c) { c->hub.limits.keepalive_timeout_s = 1e9; },
       "--keepalive-timeout"},
      {[](ServerConfig* c) { c->hub.limits.min_ping_interval_s = 0; },
       "--min-ping-interval"},
      {[](ServerConfig* c) { c->hub.limits.max_connection_idle_s = 0; },
       "--max-connection-idle"},
      {[](ServerConfig* c) { c->hub.limits.max_calls_per_connection = 0; },
       "--max-calls-per-connection"},
      {[](ServerConfig* c) { c->shutdown_grace_s = -1; }, "--shutdown-grace"},
  };
  for (const Bad& b : bad) {
    ServerConfig c;
    b.spoil(&c);
    const absl::Status status = ValidateServerConfig(c);
    EXPECT_TRUE(absl::IsInvalidArgument(status)) << b.flag;
    EXPECT_THAT(std::string(status.message()), HasSubstr(b.flag));
  }
  const std::string help = app.help();
  for (const char* flag :
       {"--max-subscribers-per-stream", "--max-subscribers", "--max-channels",
        "--max-joints", "--max-frames-per-batch", "--max-message-bytes",
        "--max-rate-factor", "--rate-burst", "--publisher-idle-timeout",
        "--keepalive-time", "--keepalive-timeout", "--min-ping-interval",
        "--max-connection-idle", "--max-calls-per-connection",
        "--shutdown-grace"}) {
    EXPECT_THAT(help, HasSubstr(flag));
  }
}

}  // namespace
}  // namespace mocast::server
