// PublishReactor: the state of one Publish call. The first message creates
// the stream in the hub; each later FrameBatch is validated and ingested
// (encoded and fanned out) on the reaction's thread before the next read.
// The call ends OK with the frame count when the publisher half-closes, or
// with the first error, which also ends the stream for its subscribers.
// With a CallAuth, the header's stream must be one the token may publish;
// a reload that withdraws that right ends the stream, and the call ends
// with the withdrawal's status at its next message.
//
// gRPC runs its reactions one at a time; it deletes itself in OnDone().
#ifndef MOCAST_SERVER_PUBLISH_REACTOR_H_
#define MOCAST_SERVER_PUBLISH_REACTOR_H_

#include <cstdint>
#include <memory>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/authorizer.h"
#include "server/stream.h"
#include "server/stream_hub.h"
#include "server/tier.h"

namespace mocast::server {

class PublishReactor final
    : public grpc::ServerReadReactor<v1::PublishRequest> {
 public:
  // `hub`, `context` and `response` outlive the call; `auth` null: auth
  // is off.
  PublishReactor(StreamHub* hub, grpc::CallbackServerContext* context,
                 v1::PublishResponse* response,
                 std::unique_ptr<CallAuth> auth = nullptr);

  void OnReadDone(bool ok) override;
  void OnDone() override;

 private:
  absl::Status Handle();
  void End(const absl::Status& status);

  StreamHub* const hub_;
  grpc::CallbackServerContext* const context_;
  v1::PublishResponse* const response_;
  const std::unique_ptr<CallAuth> auth_;
  v1::PublishRequest request_;
  FrameBatch batch_;  // reused
  std::shared_ptr<Stream> stream_;
  uint64_t frames_accepted_ = 0;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_PUBLISH_REACTOR_H_
