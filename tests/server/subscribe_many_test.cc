// SubscribeMany (several streams on one call) against a real server on
// loopback: each entry gets what a Subscribe call of its stream gets, byte
// for byte; streams end, skip and are refused on their own; limits count
// every stream; auth checks every stream; max_delay_ms coalesces ticks.
// And the hand-built wire form against protobuf's own serialization.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <future>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "motion/resample.h"
#include "server/wire_convert.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::Header;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::Received;
using testing::ScratchDir;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForStats;
using testing::WaitForSubscribers;

// Everything a SubscribeMany call received, in order.
struct ManyReceived {
  std::vector<v1::SubscribeManyResponse> responses;
  std::vector<int64_t> received_us;  // when each response was read
  grpc::Status status;

  // The responses of stream `index`, in order (not its end).
  Received Stream(uint32_t index) const {
    Received out;
    for (const auto& r : responses) {
      for (const auto& m : r.messages()) {
        if (m.index() == index && m.has_response()) {
          out.messages.push_back(m.response());
        }
      }
    }
    return out;
  }
  // The ends, by index; a second end of a stream is a failure.
  std::map<uint32_t, v1::StreamEnd> Ends() const {
    std::map<uint32_t, v1::StreamEnd> out;
    for (const auto& r : responses) {
      for (const auto& m : r.messages()) {
        if (!m.has_end()) continue;
        EXPECT_FALSE(out.count(m.index())) << "stream " << m.index();
        EXPECT_FALSE(m.has_response());
        out[m.index()] = m.end();
      }
    }
    return out;
  }
};

// A SubscribeMany call; with `read_now` a thread reads every response until
// the call ends, otherwise ReadAll() does so later.
class ManySubscription {
 public:
  ManySubscription(v1::MotionService::Stub* stub,
                   const v1::SubscribeManyRequest& request,
                   bool read_now = true) {
    context_.set_deadline(testing::Deadline(90));
    reader_ = stub->SubscribeMany(&context_, request);
    if (read_now) thread_ = std::thread([this] { ReadAll(); });
  }
  ~ManySubscription() {
    context_.TryCancel();
    Join();
  }

  void ReadAll() {
    v1::SubscribeManyResponse response;
    while (reader_->Read(&response)) {
      received_.responses.push_back(response);
      received_.received_us.push_back(absl::ToUnixMicros(absl::Now()));
    }
    received_.status = reader_->Finish();
  }
  const ManyReceived& Wait() {
    Join();
    return received_;
  }
  grpc::ClientContext& context() { return context_; }

 private:
  void Join() {
    if (thread_.joinable()) thread_.join();
  }

  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReader<v1::SubscribeManyResponse>> reader_;
  std::thread thread_;
  ManyReceived received_;
};

v1::SubscribeManyRequest Many(const std::vector<v1::SubscribeRequest>& streams,
                              uint32_t max_delay_ms = 0) {
  v1::SubscribeManyRequest request;
  for (const auto& s : streams) *request.add_streams() = s;
  request.set_max_delay_ms(max_delay_ms);
  return request;
}

grpc::Status CallStatus(v1::MotionService::Stub* stub,
                        const v1::SubscribeManyRequest& request) {
  ManySubscription call(stub, request, false);
  call.ReadAll();
  return call.Wait().status;
}

// The first frames of every packet (single or batched), in order.
std::vector<uint64_t> PacketSequences(const Received& r) {
  std::vector<uint64_t> out;
  for (const auto& m : r.messages) {
    if (m.has_packet()) {
      for (uint64_t s = m.packet().first_sequence();
           s <= m.packet().last_sequence(); ++s) {
        out.push_back(s);
      }
    }
  }
  return out;
}

std::vector<uint64_t> Iota(uint64_t first, uint64_t count) {
  std::vector<uint64_t> out;
  for (uint64_t i = 0; i < count; ++i) out.push_back(first + i);
  return out;
}

void ExpectSameMessages(const Received& many, const Received& single,
                        const std::string& what) {
  ASSERT_EQ(many.messages.size(), single.messages.size()) << what;
  for (size_t i = 0; i < many.messages.size(); ++i) {
    EXPECT_EQ(many.messages[i].SerializeAsString(),
              single.messages[i].SerializeAsString())
        << what << ", message " << i;
  }
}

TEST(SubscribeManyTest, EachEntryGetsWhatItsSubscribeCallGetsByteForByte) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  // Three streams, three kinds of subscription: encoded at a low tier,
  // decoded, encoded arms only at the high tier.
  const std::vector<v1::SubscribeRequest> requests = {
      SubscribeTo("a", 4000), SubscribeTo("b", 0, v1::DECODED),
      SubscribeTo("c", 32000, v1::ENCODED, {"left_arm", "right_arm"})};
  std::vector<std::unique_ptr<Publisher>> publishers;
  for (const std::string name : {"a", "b", "c"}) {
    publishers.push_back(std::make_unique<Publisher>(
        stub.get(), Header(name, clip, {4000, 32000})));
  }
  // Both kinds of call join before the first frame, so both start at it.
  ManySubscription many(stub.get(), Many(requests));
  std::vector<std::unique_ptr<Subscription>> singles;
  for (const auto& r : requests) {
    singles.push_back(std::make_unique<Subscription>(stub.get(), r));
  }
  for (const std::string name : {"a", "b", "c"}) {
    ASSERT_TRUE(WaitForSubscribers(stub.get(), name, 2)) << name;
  }
  for (auto& p : publishers) ASSERT_TRUE(p->SendAll(clip.frames));
  for (auto& p : publishers) ASSERT_TRUE(p->Finish().ok());

  const ManyReceived& m = many.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  const std::map<uint32_t, v1::StreamEnd> ends = m.Ends();
  ASSERT_EQ(ends.size(), 3u);
  for (const auto& [index, end] : ends) {
    EXPECT_EQ(end.code(), 0) << index << ": " << end.message();
  }
  // No message of a stream after its end.
  std::map<uint32_t, bool> ended;
  for (const auto& r : m.responses) {
    for (const auto& e : r.messages()) {
      EXPECT_LT(e.index(), 3u);
      EXPECT_FALSE(ended[e.index()]) << "stream " << e.index();
      if (e.has_end()) ended[e.index()] = true;
    }
  }
  const int frames = clip.num_frames();
  for (uint32_t i = 0; i < 3; ++i) {
    const Received& single = singles[i]->Wait();
    ASSERT_TRUE(single.status.ok()) << single.status.error_message();
    const Received entry = m.Stream(i);
    ExpectSameMessages(entry, single, absl::StrCat("stream ", i));
    ASSERT_NE(entry.start(), nullptr);
    EXPECT_EQ(entry.start()->first_sequence(), 0u);
    EXPECT_TRUE(entry.gaps().empty());
    if (i == 1) {
      ASSERT_EQ(entry.frames().size(), static_cast<size_t>(frames));
      for (int f = 0; f < frames; ++f) {
        EXPECT_EQ(entry.frames()[f]->sequence(), static_cast<uint64_t>(f));
      }
    } else {
      EXPECT_EQ(PacketSequences(entry), Iota(0, frames)) << "stream " << i;
    }
  }
}

TEST(SubscribeManyTest, AStreamEndsOrIsNotFoundAloneWhileTheOthersFlow) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher early(stub.get(), Header("early", clip, {8000}));
  Publisher late(stub.get(), Header("late", clip, {8000}));
  ASSERT_TRUE(WaitForStats(stub.get(), "late",
                           [](const v1::StreamStats&) { return true; }));
  // "nobody" is not live and not waited for.
  ManySubscription many(stub.get(),
                        Many({SubscribeTo("early", 0),
                              SubscribeTo("nobody", 0, v1::ENCODED, {},
                                          /*wait=*/false),
                              SubscribeTo("late", 0)}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "early", 1));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "late", 1));
  const int half = clip.num_frames() / 2;
  ASSERT_TRUE(early.Send(clip.frames, 0, half));
  ASSERT_TRUE(late.Send(clip.frames, 0, half));
  ASSERT_TRUE(early.Finish().ok());
  // The ended stream left its tier; the call goes on with the other.
  ASSERT_TRUE(WaitForStats(stub.get(), "late", [half](const auto& s) {
    return s.frames_ingested() == static_cast<uint64_t>(half);
  }));
  ASSERT_TRUE(late.Send(clip.frames, half, clip.num_frames() - half));
  ASSERT_TRUE(late.Finish().ok());

  const ManyReceived& m = many.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  const std::map<uint32_t, v1::StreamEnd> ends = m.Ends();
  ASSERT_EQ(ends.size(), 3u);
  EXPECT_EQ(ends.at(0).code(), 0) << ends.at(0).message();
  EXPECT_EQ(ends.at(1).code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(ends.at(1).message(), HasSubstr("\"nobody\""));
  EXPECT_EQ(ends.at(2).code(), 0) << ends.at(2).message();
  EXPECT_TRUE(m.Stream(1).messages.empty());
  const Received e = m.Stream(0);
  const Received l = m.Stream(2);
  ASSERT_NE(e.start(), nullptr);
  ASSERT_NE(l.start(), nullptr);
  const std::vector<uint64_t> es = PacketSequences(e);
  const std::vector<uint64_t> ls = PacketSequences(l);
  ASSERT_FALSE(es.empty());
  ASSERT_FALSE(ls.empty());
  EXPECT_EQ(es, Iota(es.front(), half - es.front()));
  EXPECT_EQ(ls, Iota(ls.front(), clip.num_frames() - ls.front()));
  // "late"'s second half came after "early"'s end, on the same call.
  size_t early_end = 0, late_last = 0;
  for (size_t r = 0; r < m.responses.size(); ++r) {
    for (const auto& entry : m.responses[r].messages()) {
      if (entry.index() == 0 && entry.has_end()) early_end = r;
      if (entry.index() == 2 && entry.has_response()) late_last = r;
    }
  }
  EXPECT_GT(late_last, early_end);
}

TEST(SubscribeManyTest, ASlowCallSkipsPerStreamAndResumesAtIntraPackets) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.stream.tier.subscriber_queue_s = 2.0;  // 240 frames
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  // Its own connection with a small flow-control window, so that the
  // server's writes stall soon after it stops reading.
  grpc::ChannelArguments slow_args;
  slow_args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  slow_args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4096);
  slow_args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto slow_stub = NewStub(server->address(), slow_args);
  ManySubscription slow(
      slow_stub.get(),
      Many({SubscribeTo("s1", 32000), SubscribeTo("s2", 32000)}), false);
  Publisher p1(stub.get(), Header("s1", clip, {32000}));
  Publisher p2(stub.get(), Header("s2", clip, {32000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "s1", 1));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "s2", 1));
  const int passes = 3;
  const int total = passes * clip.num_frames();
  motion::FrameMatrix frames(total, clip.num_channels());
  for (int p = 0; p < passes; ++p) {
    frames.middleRows(p * clip.num_frames(), clip.num_frames()) = clip.frames;
  }
  ASSERT_TRUE(p1.SendAll(frames));
  ASSERT_TRUE(p2.SendAll(frames));
  for (const std::string name : {"s1", "s2"}) {
    ASSERT_TRUE(WaitForStats(stub.get(), name, [total](const auto& s) {
      return s.frames_ingested() == static_cast<uint64_t>(total);
    }));
    v1::StreamStats stats;
    ASSERT_TRUE(testing::GetStats(stub.get(), name, &stats).ok());
    EXPECT_GT(stats.tiers(0).frames_skipped(), 0u) << name;
  }
  ASSERT_TRUE(p1.Finish().ok());
  ASSERT_TRUE(p2.Finish().ok());

  slow.ReadAll();
  const ManyReceived& m = slow.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  for (uint32_t i = 0; i < 2; ++i) {
    const Received s = m.Stream(i);
    ASSERT_FALSE(s.gaps().empty()) << "stream " << i;
    for (size_t k = 0; k < s.messages.size(); ++k) {
      if (!s.messages[k].has_gap()) continue;
      const v1::Gap& gap = s.messages[k].gap();
      EXPECT_GT(gap.frames_skipped(), 0u);
      ASSERT_LT(k + 1, s.messages.size());
      ASSERT_TRUE(s.messages[k + 1].has_packet());
      EXPECT_TRUE(s.messages[k + 1].packet().intra());
      EXPECT_EQ(s.messages[k + 1].packet().first_sequence(),
                gap.resume_sequence());
    }
    const std::vector<uint64_t> seq = PacketSequences(s);
    ASSERT_FALSE(seq.empty());
    EXPECT_TRUE(std::is_sorted(seq.begin(), seq.end()));
    EXPECT_EQ(std::adjacent_find(seq.begin(), seq.end()), seq.end());
  }
  EXPECT_EQ(m.Ends().size(), 2u);
  // What a stream had queued while the call was stalled went in one
  // response, not one message per response.
  size_t most = 0;
  for (const auto& r : m.responses) {
    std::map<uint32_t, size_t> per_stream;
    for (const auto& e : r.messages()) {
      most = std::max(most, ++per_stream[e.index()]);
    }
  }
  EXPECT_GT(most, 1u);
}

TEST(SubscribeManyTest, BadRequestsAreRefusedNamingTheStream) {
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  struct Case {
    v1::SubscribeManyRequest request;
    std::string says;
  };
  std::vector<Case> cases;
  cases.push_back({Many({}), "no stream"});
  v1::SubscribeRequest delayed = SubscribeTo("b", 0);
  delayed.set_max_delay_ms(50);
  cases.push_back({Many({SubscribeTo("a", 0), delayed}),
                   "streams[1] (\"b\"): max_delay_ms must be 0"});
  cases.push_back(
      {Many({SubscribeTo("a", 0, v1::ENCODED, {"tail"})}), "streams[0]"});
  cases.push_back({Many({SubscribeTo("a", 0)}, 1001), "max_delay_ms 1001"});
  std::vector<v1::SubscribeRequest> too_many(kMaxStreamsPerCall + 1,
                                             SubscribeTo("a", 0));
  cases.push_back({Many(too_many), "1025 streams"});
  for (const Case& c : cases) {
    const grpc::Status status = CallStatus(stub.get(), c.request);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << c.says;
    EXPECT_THAT(status.error_message(), HasSubstr(c.says));
  }
  // Nothing was left waiting.
  grpc::ClientContext context;
  v1::ListStreamsResponse list;
  EXPECT_TRUE(
      stub->ListStreams(&context, v1::ListStreamsRequest(), &list).ok());
  EXPECT_EQ(list.streams_size(), 0);
}

// A call of `method` whose request is `bytes` as they are.
class RawCall
    : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  RawCall(grpc::GenericStub* stub, const std::string& method,
          const std::string& bytes) {
    context_.set_deadline(testing::Deadline(20));
    stub->PrepareBidiStreamingCall(&context_, method, grpc::StubOptions(),
                                   this);
    grpc::Slice slice(bytes);
    request_ = grpc::ByteBuffer(&slice, 1);
    StartWrite(&request_);
    StartRead(&response_);
    StartCall();
  }
  void OnWriteDone(bool ok) override {
    if (ok) StartWritesDone();
  }
  void OnReadDone(bool ok) override {
    if (ok) StartRead(&response_);
  }
  void OnDone(const grpc::Status& status) override { done_.set_value(status); }
  grpc::Status Wait() { return done_.get_future().get(); }

 private:
  grpc::ClientContext context_;
  grpc::ByteBuffer request_;
  grpc::ByteBuffer response_;
  std::promise<grpc::Status> done_;
};

TEST(SubscribeManyTest, MalformedBytesAreRefusedAndTheServerGoesOn) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  grpc::GenericStub generic(grpc::CreateChannel(
      server->address(), grpc::InsecureChannelCredentials()));
  // A truncated varint, a field of wire type 7 (none), a length past the
  // end, and a stream entry that is itself malformed.
  for (const std::string& bytes :
       {std::string("\x08\xff\xff\xff", 4), std::string("\x0f\x01", 2),
        std::string("\x0a\x7f\x41", 3), std::string("\x0a\x02\x0a\x7f", 4)}) {
    RawCall call(&generic, "/mocast.v1.MotionService/SubscribeMany", bytes);
    const grpc::Status status = call.Wait();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("does not parse"));
  }
  // A good call still works.
  auto stub = NewStub(server->address());
  Publisher p(stub.get(), Header("after", clip, {8000}));
  ASSERT_TRUE(
      WaitForStats(stub.get(), "after", [](const auto&) { return true; }));
  ManySubscription many(stub.get(), Many({SubscribeTo("after", 0)}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "after", 1));
  ASSERT_TRUE(p.SendAll(clip.frames));
  ASSERT_TRUE(p.Finish().ok());
  const ManyReceived& m = many.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  EXPECT_EQ(PacketSequences(m.Stream(0)), Iota(0, clip.num_frames()));
}

TEST(SubscribeManyTest, LimitsCountEveryStreamOfTheCall) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.limits.max_subscribers = 3;
  config.hub.limits.max_subscribers_per_stream = 2;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher pa(stub.get(), Header("a", clip, {8000}));
  Publisher pb(stub.get(), Header("b", clip, {8000}));
  ASSERT_TRUE(WaitForStats(stub.get(), "b", [](const auto&) { return true; }));
  // "a" three times: the third is past the per-stream limit; then "b"
  // once, the server's third subscriber; then "b" again, past the total.
  ManySubscription many(
      stub.get(),
      Many({SubscribeTo("a", 0), SubscribeTo("a", 0), SubscribeTo("a", 0),
            SubscribeTo("b", 0), SubscribeTo("b", 0)}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "a", 2));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "b", 1));
  // A plain Subscribe is past the total too.
  Subscription extra(stub.get(), SubscribeTo("b", 0));
  const Received& x = extra.Wait();
  EXPECT_EQ(x.status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  ASSERT_TRUE(pa.SendAll(clip.frames));
  ASSERT_TRUE(pb.SendAll(clip.frames));
  ASSERT_TRUE(pa.Finish().ok());
  ASSERT_TRUE(pb.Finish().ok());

  const ManyReceived& m = many.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  const std::map<uint32_t, v1::StreamEnd> ends = m.Ends();
  ASSERT_EQ(ends.size(), 5u);
  for (uint32_t i : {0u, 1u, 3u}) {
    EXPECT_EQ(ends.at(i).code(), 0) << i << ": " << ends.at(i).message();
    EXPECT_EQ(PacketSequences(m.Stream(i)), Iota(0, clip.num_frames())) << i;
  }
  for (uint32_t i : {2u, 4u}) {
    EXPECT_EQ(ends.at(i).code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << i;
    EXPECT_THAT(ends.at(i).message(), HasSubstr("--max-subscribers")) << i;
    EXPECT_TRUE(m.Stream(i).messages.empty()) << i;
  }
}

TEST(SubscribeManyTest, CancellingTheCallEndsEveryStreamOfIt) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher pa(stub.get(), Header("a", clip, {8000}));
  ASSERT_TRUE(WaitForStats(stub.get(), "a", [](const auto&) { return true; }));
  {
    // Two on "a", one waiting for "later".
    ManySubscription many(stub.get(),
                          Many({SubscribeTo("a", 0), SubscribeTo("a", 4000),
                                SubscribeTo("later", 0)}));
    ASSERT_TRUE(WaitForSubscribers(stub.get(), "a", 2));
    ASSERT_TRUE(pa.Send(clip.frames, 0, 100));
    many.context().TryCancel();
    const ManyReceived& m = many.Wait();
    EXPECT_EQ(m.status.error_code(), grpc::StatusCode::CANCELLED);
  }
  EXPECT_TRUE(WaitForSubscribers(stub.get(), "a", 0));
  // The waiting one is gone too: "later" starts with no subscriber.
  Publisher later(stub.get(), Header("later", clip, {8000}));
  ASSERT_TRUE(later.Send(clip.frames, 0, 10));
  v1::StreamStats stats;
  ASSERT_TRUE(WaitForStats(stub.get(), "later", [](const auto& s) {
    return s.frames_ingested() == 10;
  }));
  ASSERT_TRUE(testing::GetStats(stub.get(), "later", &stats).ok());
  EXPECT_EQ(stats.subscribers(), 0u);
  ASSERT_TRUE(pa.Finish().ok());
  ASSERT_TRUE(later.Finish().ok());
}

// At real rate: two streams at 30 Hz on a call with max_delay_ms: responses
// carry both streams' packets, and no packet waits past max_delay_ms (plus
// what a loaded machine adds).
TEST(SubscribeManyTest, MaxDelayCoalescesTheStreamsAndHoldsNoFrameTooLong) {
  absl::StatusOr<motion::Clip> clip = motion::Resample(LoadTestClip(), 30.0);
  ASSERT_TRUE(clip.ok()) << clip.status();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  constexpr int kFrames = 60;
  constexpr uint32_t kDelayMs = 100;
  constexpr int64_t kSlackUs = 200000;
  ManySubscription many(
      stub.get(), Many({SubscribeTo("x", 0), SubscribeTo("y", 0)}, kDelayMs));
  Publisher px(stub.get(), Header("x", *clip, {8000}));
  Publisher py(stub.get(), Header("y", *clip, {8000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "x", 1));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "y", 1));
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kFrames; ++i) {
    std::this_thread::sleep_until(start + i * std::chrono::microseconds(33333));
    for (Publisher* p : {&px, &py}) {
      v1::PublishRequest request;
      proto::FrameToProto(
          absl::MakeConstSpan(clip->frames.row(i).data(), clip->frames.cols()),
          static_cast<uint64_t>(i), absl::ToUnixMicros(absl::Now()),
          request.mutable_frames()->add_frames());
      ASSERT_TRUE(p->SendRaw(request));
    }
  }
  ASSERT_TRUE(px.Finish().ok());
  ASSERT_TRUE(py.Finish().ok());

  const ManyReceived& m = many.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  int with_packets = 0, with_both = 0, packets = 0;
  for (size_t r = 0; r < m.responses.size(); ++r) {
    bool stream_has[2] = {false, false};
    for (const auto& e : m.responses[r].messages()) {
      if (!e.response().has_packet() || e.index() > 1) continue;
      ++packets;
      stream_has[e.index()] = true;
      EXPECT_LE(m.received_us[r] - e.response().packet().capture_time_us(),
                kDelayMs * 1000 + kSlackUs)
          << "stream " << e.index() << " frame "
          << e.response().packet().first_sequence();
    }
    if (stream_has[0] || stream_has[1]) ++with_packets;
    if (stream_has[0] && stream_has[1]) ++with_both;
  }
  // The publisher sends both streams' frames together: nearly every
  // response with a packet carries both, and several ticks of them (at
  // 30 Hz and 100 ms, about 3).
  EXPECT_GT(with_both, with_packets * 3 / 4)
      << with_both << " of " << with_packets;
  EXPECT_GT(packets, 3 * with_packets) << packets << " in " << with_packets;
  for (uint32_t i = 0; i < 2; ++i) {
    const std::vector<uint64_t> seq = PacketSequences(m.Stream(i));
    ASSERT_FALSE(seq.empty());
    EXPECT_EQ(seq, Iota(seq.front(), kFrames - seq.front())) << i;
  }
}

// ------------------------------------------------------------ auth

const std::string kViewer = "viewer-token-000000001";
const std::string kPublisherToken = "publisher-token-000001";
const std::string kAdminToken = "admin-token-0000000001";  // for the stats

TEST(SubscribeManyTest, EveryStreamIsPermittedAndWithdrawnOnItsOwn) {
  const motion::Clip clip = LoadTestClip();
  ScratchDir dir("many_auth");
  ServerConfig config = LoopbackConfig();
  const std::string both = absl::StrCat(
      kAdminToken, " admin *\n", kPublisherToken, " publish *\n", kViewer,
      " subscribe room1/*\n", kViewer, " subscribe room2/*\n");
  config.auth.tokens_file = dir.Write("tokens", both);
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto publisher_stub =
      testing::NewTokenStub(server->address(), kPublisherToken);
  auto viewer = testing::NewTokenStub(server->address(), kViewer);
  auto admin = testing::NewTokenStub(server->address(), kAdminToken);
  auto nobody = testing::NewTokenStub(server->address(), "");

  const v1::SubscribeManyRequest outside =
      Many({SubscribeTo("room1/a", 0), SubscribeTo("lobby/x", 0)});
  grpc::Status status = CallStatus(viewer.get(), outside);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(status.error_message(), HasSubstr("\"lobby/x\""));
  status = CallStatus(nobody.get(), outside);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAUTHENTICATED);

  Publisher p1(publisher_stub.get(), Header("room1/a", clip, {8000}));
  Publisher p2(publisher_stub.get(), Header("room2/b", clip, {8000}));
  ManySubscription many(viewer.get(), Many({SubscribeTo("room1/a", 0),
                                            SubscribeTo("room2/b", 0)}));
  ASSERT_TRUE(WaitForSubscribers(admin.get(), "room1/a", 1));
  ASSERT_TRUE(WaitForSubscribers(admin.get(), "room2/b", 1));
  // A reload takes room2 away: that stream ends, room1's goes on.
  dir.Write("tokens",
            absl::StrCat(kAdminToken, " admin *\n", kPublisherToken,
                         " publish *\n", kViewer, " subscribe room1/*\n"));
  ASSERT_TRUE(server->ReloadAuthTokens().ok());
  ASSERT_TRUE(WaitForSubscribers(admin.get(), "room2/b", 0));
  ASSERT_TRUE(p1.SendAll(clip.frames));
  ASSERT_TRUE(p1.Finish().ok());
  ASSERT_TRUE(p2.Finish().ok());
  const ManyReceived& m = many.Wait();
  ASSERT_TRUE(m.status.ok()) << m.status.error_message();
  const std::map<uint32_t, v1::StreamEnd> ends = m.Ends();
  ASSERT_EQ(ends.size(), 2u);
  EXPECT_EQ(ends.at(0).code(), 0) << ends.at(0).message();
  EXPECT_EQ(ends.at(1).code(), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(PacketSequences(m.Stream(0)), Iota(0, clip.num_frames()));
}

// ------------------------------------------------------------ wire form

// The entries built from shared slices are byte for byte what protobuf
// serializes for the same SubscribeManyResponse, for indexes and responses
// of one- to three-byte lengths.
TEST(SubscribeManyWireTest, SlicesConcatenateToProtobufsOwnSerialization) {
  v1::SubscribeManyResponse expected;
  std::vector<grpc::Slice> slices;
  size_t counted = 0;
  const std::vector<std::pair<uint32_t, size_t>> cases = {
      {0, 0}, {1, 5}, {127, 126}, {128, 200}, {1023, 20000}, {5, 100000}};
  for (const auto& [index, data_size] : cases) {
    v1::SubscribeResponse response;
    response.mutable_packet()->set_data(std::string(data_size, 'x'));
    response.mutable_packet()->set_first_sequence(index * 7);
    const grpc::Slice bytes(response.SerializeAsString());
    counted += AppendStreamMessage(index, bytes, &slices);
    // The response is shared, not copied (gRPC copies only the few bytes
    // it keeps inline).
    if (bytes.size() > 64) {
      EXPECT_EQ(slices.back().begin(), bytes.begin());
    }
    v1::StreamMessage* entry = expected.add_messages();
    entry->set_index(index);
    *entry->mutable_response() = response;
  }
  slices.push_back(StreamEndMessage(3, 5, "no live stream \"x\""));
  v1::StreamMessage* end = expected.add_messages();
  end->set_index(3);
  end->mutable_end()->set_code(5);
  end->mutable_end()->set_message("no live stream \"x\"");

  std::string wire;
  for (const grpc::Slice& s : slices) {
    wire.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  // (Compared as a bool: the bytes are too many to print.)
  const std::string serialized = expected.SerializeAsString();
  EXPECT_TRUE(wire == serialized)
      << wire.size() << " bytes against " << serialized.size()
      << "; first difference at "
      << std::mismatch(wire.begin(), wire.end(), serialized.begin(),
                       serialized.end())
                 .first -
             wire.begin();
  EXPECT_EQ(counted + slices.back().size(), wire.size());
  v1::SubscribeManyResponse parsed;
  ASSERT_TRUE(parsed.ParseFromString(wire));
  EXPECT_EQ(parsed.messages_size(), 7);
}

// A packet's bytes in a SubscribeMany entry are its SerializedMessage, the
// very bytes a Subscribe call writes: one serialization for both.
TEST(SubscribeManyWireTest, APacketIsSerializedOnceForBothKindsOfCall) {
  auto packet = std::make_shared<OutboundPacket>();
  packet->data = std::string(100, '\x01');  // not inline in a grpc_slice
  packet->sequences = {41};
  packet->capture_times_us = {1234};
  packet->server_time_us = 5678;
  packet->intra = true;
  OutboundMessage message;
  message.packet = packet;
  const grpc::Slice single =
      SerializedMessage(message, DeliveryFormat::kEncoded);
  std::vector<grpc::Slice> slices;
  AppendStreamMessage(9, SerializedMessage(message, DeliveryFormat::kEncoded),
                      &slices);
  ASSERT_EQ(slices.size(), 2u);
  EXPECT_EQ(slices[1].begin(), single.begin());
  v1::SubscribeResponse per_subscriber;
  MessageToProto(message, DeliveryFormat::kEncoded, &per_subscriber);
  EXPECT_EQ(
      std::string(reinterpret_cast<const char*>(single.begin()), single.size()),
      per_subscriber.SerializeAsString());
}

}  // namespace
}  // namespace mocast::server
