// PublishReactor: the state of one Publish call. The first message creates
// the stream in the hub; each later FrameBatch is validated and ingested
// (encoded and fanned out) on the reaction's thread before the next read.
// The call ends OK with the frame count when the publisher half-closes, or
// with the first error, which also ends the stream for its subscribers.
// With a CallAuth, the header's stream must be one the token may publish;
// a reload that withdraws that right ends the stream, and the call ends
// with the withdrawal's status at its next message.
// the stream in the hub; each later FrameBatch is checked against the
// server's limits (frames per batch, the frame rate: server/limits.h),
// validated and ingested (encoded and fanned out) on the reaction's thread
// before the next read. The call ends OK with the frame count when the
// publisher half-closes, or with the first error, which also ends the
// stream for its subscribers; when the hub ends the stream (an idle
// publisher, shutdown) the call ends at once with the stream's status.
//
// gRPC runs its reactions one at a time; the end of the stream may come on
// another thread, so a shared gate makes Finish() happen once and never
// before a read it would race with. It deletes itself in OnDone().
#ifndef MOCAST_SERVER_PUBLISH_REACTOR_H_
#define MOCAST_SERVER_PUBLISH_REACTOR_H_

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/authorizer.h"
#include "server/frame_rate_limiter.h"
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
  // Shared with the stream's end callback, which may outlive the reactor:
  // `finished` says whether Finish() was called (after which `reactor` is
  // not used).
  struct Gate {
    absl::Mutex mu;
    bool finished ABSL_GUARDED_BY(mu) = false;
    PublishReactor* reactor ABSL_GUARDED_BY(mu);
  };

  absl::Status Handle();
  absl::Status CheckHeader(const v1::StreamHeader& header);
  absl::Status CheckBatch(const v1::FrameBatch& batch);
  void End(const absl::Status& status);
  // Finishes the call unless it is finished (any thread).
  static void FinishOnce(Gate* gate, const absl::Status& status);

  StreamHub* const hub_;
  grpc::CallbackServerContext* const context_;
  v1::PublishResponse* const response_;
  const std::unique_ptr<CallAuth> auth_;
  const std::shared_ptr<Gate> gate_;
  v1::PublishRequest request_;
  FrameBatch batch_;  // reused
  std::shared_ptr<Stream> stream_;
  std::optional<FrameRateLimiter> rate_limiter_;
  std::atomic<uint64_t> frames_accepted_{0};
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_PUBLISH_REACTOR_H_
