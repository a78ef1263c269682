// MotionService: the gRPC service mocast.v1.MotionService, a thin adapter
// over the stream hub: each streaming RPC gets its reactor
// (server/publish_reactor.h, server/subscribe_reactor.h,
// server/subscribe_many_reactor.h, server/watch_stats_reactor.h); the unary
// ones answer from the hub's statistics. Errors reach the wire through
// ToGrpcStatus only.
//
// With an authorizer, every call is authenticated first (UNAUTHENTICATED)
// and checked for its role on its stream (PERMISSION_DENIED); ListStreams
// lists the streams the token may subscribe to; the streaming calls hold a
// CallAuth that a reload of the token file can end them through.
//
// Thread-safe; `hub`, `ticker` and `authorizer` must outlive the service.
#ifndef MOCAST_SERVER_MOTION_SERVICE_H_
#define MOCAST_SERVER_MOTION_SERVICE_H_

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/authorizer.h"
#include "server/stats_ticker.h"
#include "server/stream_hub.h"

namespace mocast::server {

// Subscribe and SubscribeMany are raw: their reactors write pre-serialized
// responses.
class MotionService final
    : public v1::MotionService::WithRawCallbackMethod_SubscribeMany<
          v1::MotionService::WithRawCallbackMethod_Subscribe<
              v1::MotionService::CallbackService>> {
 public:
  // `authorizer` null: every call is let in.
  MotionService(StreamHub* hub, StatsTicker* ticker,
                Authorizer* authorizer = nullptr)
      : hub_(hub), ticker_(ticker), authorizer_(authorizer) {}

  grpc::ServerReadReactor<v1::PublishRequest>* Publish(
      grpc::CallbackServerContext* context,
      v1::PublishResponse* response) override;

  grpc::ServerWriteReactor<grpc::ByteBuffer>* Subscribe(
      grpc::CallbackServerContext* context,
      const grpc::ByteBuffer* request) override;

  // Several streams on one call (server/subscribe_many_reactor.h); each
  // stream is admitted as a Subscribe call would be.
  grpc::ServerWriteReactor<grpc::ByteBuffer>* SubscribeMany(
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
  // The call's CallAuth (null when auth is off), or why it is refused.
  absl::StatusOr<std::unique_ptr<CallAuth>> Authenticate(
      grpc::CallbackServerContext* context) const;
  // Authenticate, then Permit `role` on `stream`.
  absl::StatusOr<std::unique_ptr<CallAuth>> Admit(
      grpc::CallbackServerContext* context, Role role,
      absl::string_view stream) const;
  // server/message_size.h's CheckMessageSize for a request of `bytes`.
  absl::Status CheckRequestSize(absl::string_view what, size_t bytes) const;

  StreamHub* const hub_;
  StatsTicker* const ticker_;
  Authorizer* const authorizer_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_MOTION_SERVICE_H_
