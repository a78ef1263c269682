// --max-message-bytes on every method: a message past the limit gets
// RESOURCE_EXHAUSTED naming the limit and the flag and is counted in
// mocast_rejected_total{reason="message_size"}; one past gRPC's own cap
// (twice the limit, server/message_size.h) is still refused; another stream
// keeps flowing meanwhile.
#include "server/message_size.h"

#include <future>
#include <memory>
#include <string>

#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::NewStub;
using testing::Publisher;

constexpr int kLimit = 64 * 1024;

double Rejected(int metrics_port, const std::string& reason) {
  const std::string text = testing::HttpGet(metrics_port, "/metrics");
  const std::string key = "mocast_rejected_total{reason=\"" + reason + "\"} ";
  const size_t at = text.find(key);
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + key.size()));
}

void ExpectOurRefusal(const grpc::Status& status, const std::string& what) {
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
      << what << ": " << status.error_message();
  EXPECT_THAT(status.error_message(), HasSubstr(what));
  EXPECT_THAT(status.error_message(), HasSubstr("--max-message-bytes"));
  EXPECT_THAT(status.error_message(),
              HasSubstr("limit of " + std::to_string(kLimit) + " bytes"));
}

// A unary call of `method` with `bytes` as its request.
grpc::Status RawUnary(const std::string& address, const std::string& method,
                      const std::string& bytes) {
  auto channel =
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  context.set_deadline(testing::Deadline(20));
  grpc::Slice slice(bytes);
  const grpc::ByteBuffer request(&slice, 1);
  grpc::ByteBuffer response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, method, grpc::StubOptions(), &request, &response,
                 [&done](grpc::Status status) { done.set_value(status); });
  return done.get_future().get();
}

// Protobuf bytes of an unknown field 1000 (length-delimited) of `size`
// bytes: any request message parses it and keeps it.
std::string UnknownField(size_t size) {
  v1::GetStreamStatsRequest carrier;  // field 1, a string: same wire type
  carrier.set_stream(std::string(size, 'x'));
  std::string bytes = carrier.SerializeAsString();
  // Retag field 1 (0x0a) as field 1000, wire type 2: varint 8002 = c2 3e.
  bytes.replace(0, 1, "\xc2\x3e");
  return bytes;
}

TEST(MessageSizeTest, EveryMethodRefusesNamingTheFlagAndCounts) {
  const motion::Clip clip = testing::LoadTestClip();
  ServerConfig config = testing::LoopbackConfig(/*with_metrics=*/true);
  config.hub.limits.max_message_bytes = kLimit;
  auto server = testing::StartServer(config);
  ASSERT_NE(server, nullptr);
  const int port = server->metrics_port();
  auto stub = NewStub(server->address());

  // A stream that flows through all of it.
  testing::Subscription watcher(stub.get(),
                                testing::SubscribeTo("bystander", 4000));
  Publisher bystander(stub.get(), testing::Header("bystander", clip, {4000}));
  ASSERT_TRUE(testing::WaitForSubscribers(stub.get(), "bystander", 1));
  ASSERT_TRUE(bystander.Send(clip.frames, 0, 10));

  EXPECT_EQ(Rejected(port, "message_size"), 0);
  int refused = 0;
  {  // a batch of 200 frames of 96 values, about 80 KB
    Publisher publisher(stub.get(), testing::Header("big", clip));
    EXPECT_TRUE(publisher.Send(clip.frames, 0, 10));
    publisher.Send(clip.frames, 10, 200);
    ExpectOurRefusal(publisher.Finish(), "PublishRequest");
    EXPECT_EQ(Rejected(port, "message_size"), ++refused);
  }
  {  // a header over the limit
    v1::StreamHeader header = testing::Header("big_header", clip);
    header.mutable_skeleton()->mutable_joints(0)->set_name(
        std::string(kLimit, 'j'));
    Publisher publisher(stub.get(), header);
    ExpectOurRefusal(publisher.Finish(), "PublishRequest");
    EXPECT_EQ(Rejected(port, "message_size"), ++refused);
  }
  const std::string too_big = std::string(kLimit + 1000, 's');
  {
    testing::Subscription subscription(stub.get(),
                                       testing::SubscribeTo(too_big, 0));
    ExpectOurRefusal(subscription.Wait().status, "SubscribeRequest");
    EXPECT_EQ(Rejected(port, "message_size"), ++refused);
  }
  {
    v1::StreamStats stats;
    ExpectOurRefusal(testing::GetStats(stub.get(), too_big, &stats),
                     "GetStreamStatsRequest");
    EXPECT_EQ(Rejected(port, "message_size"), ++refused);
  }
  {
    grpc::ClientContext context;
    context.set_deadline(testing::Deadline(20));
    v1::WatchStatsRequest request;
    request.set_stream(too_big);
    auto reader = stub->WatchStats(&context, request);
    v1::StreamStats stats;
    while (reader->Read(&stats)) {
    }
    ExpectOurRefusal(reader->Finish(), "WatchStatsRequest");
    EXPECT_EQ(Rejected(port, "message_size"), ++refused);
  }
  ExpectOurRefusal(
      RawUnary(server->address(), "/mocast.v1.MotionService/ListStreams",
               UnknownField(kLimit + 1000)),
      "ListStreamsRequest");
  EXPECT_EQ(Rejected(port, "message_size"), ++refused);
  // At the limit: accepted.
  EXPECT_TRUE(RawUnary(server->address(),
                       "/mocast.v1.MotionService/ListStreams",
                       UnknownField(kLimit - 100))
                  .ok());
  EXPECT_EQ(Rejected(port, "message_size"), refused);
  // Past gRPC's cap (twice the limit): gRPC refuses it itself.
  {
    Publisher publisher(stub.get(), testing::Header("huge", clip));
    publisher.Send(clip.frames, 0, 600);  // about 240 KB
    const grpc::Status status = publisher.Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED)
        << status.error_message();
  }

  EXPECT_TRUE(bystander.Send(clip.frames, 10, 10));
  const grpc::Status finished = bystander.Finish();
  EXPECT_TRUE(finished.ok()) << finished.error_message();
  const testing::Received& received = watcher.Wait();
  EXPECT_TRUE(received.status.ok()) << received.status.error_message();
  EXPECT_EQ(received.packets().size() > 0
                ? received.packets().back()->last_sequence()
                : 0,
            19u);
}

TEST(MessageSizeTest, TransportCapIsTwiceTheLimit) {
  Limits limits;
  limits.max_message_bytes = 1 << 20;
  EXPECT_EQ(TransportReceiveLimit(limits), 2 << 20);
  limits.max_message_bytes = 64 << 20;
  EXPECT_EQ(TransportReceiveLimit(limits), 128 << 20);
}

}  // namespace
}  // namespace mocast::server
