#include "server/motion_service.h"

#include <memory>

#include "absl/strings/str_cat.h"
#include "server/publish_reactor.h"
#include "server/status_convert.h"
#include "server/subscribe_reactor.h"
#include "server/watch_stats_reactor.h"
#include "server/wire_convert.h"

namespace mocast::server {

grpc::ServerReadReactor<v1::PublishRequest>* MotionService::Publish(
    grpc::CallbackServerContext* context, v1::PublishResponse* response) {
  return new PublishReactor(hub_, context, response);
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* MotionService::Subscribe(
    grpc::CallbackServerContext* /*context*/, const grpc::ByteBuffer* request) {
  return new SubscribeReactor(hub_, *request);
}

grpc::ServerUnaryReactor* MotionService::ListStreams(
    grpc::CallbackServerContext* context,
    const v1::ListStreamsRequest* /*request*/,
    v1::ListStreamsResponse* response) {
  for (const std::shared_ptr<Stream>& stream : hub_->Streams()) {
    StatsToProto(stream->Stats(), response->add_streams());
  }
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* MotionService::GetStreamStats(
    grpc::CallbackServerContext* context,
    const v1::GetStreamStatsRequest* request, v1::StreamStats* response) {
  absl::Status status;
  if (std::shared_ptr<Stream> stream = hub_->Find(request->stream())) {
    StatsToProto(stream->Stats(), response);
  } else {
    status = absl::NotFoundError(
        absl::StrCat("no live stream \"", request->stream(), "\""));
  }
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

grpc::ServerWriteReactor<v1::StreamStats>* MotionService::WatchStats(
    grpc::CallbackServerContext* /*context*/,
    const v1::WatchStatsRequest* request) {
  return new WatchStatsReactor(hub_, ticker_, *request);
}

}  // namespace mocast::server
