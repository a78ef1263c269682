// MotionService: the gRPC service mocast.v1.MotionService, a thin adapter
// over the stream hub: each streaming RPC gets its reactor
// (server/publish_reactor.h, server/subscribe_reactor.h,
// server/watch_stats_reactor.h); the unary ones answer from the hub's
// statistics. Errors reach the wire through ToGrpcStatus only.
//
// Thread-safe; `hub` and `ticker` must outlive the service.
#ifndef MOCAST_SERVER_MOTION_SERVICE_H_
#define MOCAST_SERVER_MOTION_SERVICE_H_

#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/stats_ticker.h"
#include "server/stream_hub.h"

namespace mocast::server {

// Subscribe is raw: its reactor writes pre-serialized responses.
class MotionService final
    : public v1::MotionService::WithRawCallbackMethod_Subscribe<
          v1::MotionService::CallbackService> {
 public:
  MotionService(StreamHub* hub, StatsTicker* ticker)
      : hub_(hub), ticker_(ticker) {}

  grpc::ServerReadReactor<v1::PublishRequest>* Publish(
      grpc::CallbackServerContext* context,
      v1::PublishResponse* response) override;

  grpc::ServerWriteReactor<grpc::ByteBuffer>* Subscribe(
      grpc::CallbackServerContext* context,
      const grpc::ByteBuffer* request) override;

  grpc::ServerUnaryReactor* ListStreams(
      grpc::CallbackServerContext* context,
      const v1::ListStreamsRequest* request,
      v1::ListStreamsResponse* response) override;

  grpc::ServerUnaryReactor* GetStreamStats(
      grpc::CallbackServerContext* context,
      const v1::GetStreamStatsRequest* request,
      v1::StreamStats* response) override;

  grpc::ServerWriteReactor<v1::StreamStats>* WatchStats(
      grpc::CallbackServerContext* context,
      const v1::WatchStatsRequest* request) override;

 private:
  StreamHub* const hub_;
  StatsTicker* const ticker_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_MOTION_SERVICE_H_
