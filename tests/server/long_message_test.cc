// A status message that quotes a long client string (a 64 KiB stream name)
// is cut to kMaxStatusMessageBytes: sent whole it passed gRPC's metadata
// limit, and the client's channel failed its other calls too.
#include <memory>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/status_convert.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::EndsWith;
using ::testing::StartsWith;

TEST(StatusConvertTest, CutsALongMessage) {
  const std::string name(64 * 1024, 'n');
  const grpc::Status converted =
      ToGrpcStatus(absl::NotFoundError("no live stream \"" + name + "\""));
  EXPECT_EQ(converted.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(converted.error_message().size(), kMaxStatusMessageBytes);
  EXPECT_THAT(converted.error_message(), StartsWith("no live stream \"nnn"));
  EXPECT_THAT(converted.error_message(), EndsWith("n..."));
  const std::string exact(kMaxStatusMessageBytes, 'x');
  EXPECT_EQ(ToGrpcStatus(absl::InternalError(exact)).error_message(), exact);
}

TEST(LongMessageTest, ALongStreamNameFailsOnlyItsOwnCall) {
  auto server = testing::StartServer(testing::LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = testing::NewStub(server->address());
  for (int round = 0; round < 3; ++round) {
    grpc::ClientContext context;
    context.set_deadline(testing::Deadline(10));
    v1::GetStreamStatsRequest request;
    request.set_stream(std::string(64 * 1024, 'n'));
    v1::StreamStats stats;
    const grpc::Status status = stub->GetStreamStats(&context, request, &stats);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND)
        << status.error_message();
    EXPECT_LE(status.error_message().size(), kMaxStatusMessageBytes);
    EXPECT_THAT(status.error_message(), StartsWith("no live stream"));
    // The same channel goes on serving.
    grpc::ClientContext list_context;
    list_context.set_deadline(testing::Deadline(10));
    v1::ListStreamsResponse list;
    const grpc::Status listed =
        stub->ListStreams(&list_context, v1::ListStreamsRequest(), &list);
    EXPECT_TRUE(listed.ok()) << listed.error_message();
  }
}

}  // namespace
}  // namespace mocast::server
