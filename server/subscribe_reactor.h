// SubscribeReactor: the state of one Subscribe call: the Subscriber the hub
// fans packets into, and the one response being written. It is the
// Subscriber's sink (server/subscriber.h): writes start from the publisher's
// thread or from OnWriteDone, at most one at a time. With a CallAuth, a
// reload that withdraws the token's right aborts the subscription.
//
// The call is raw (MotionService serves Subscribe with ByteBuffers): the
// reactor parses the request and writes each SubscribeResponse already
// serialized, a packet's bytes shared by all its subscribers
// (SerializedMessage, server/wire_convert.h). The wire is the .proto's.
//
// Deletes itself in OnDone().
#ifndef MOCAST_SERVER_SUBSCRIBE_REACTOR_H_
#define MOCAST_SERVER_SUBSCRIBE_REACTOR_H_

#include <cstddef>
#include <memory>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/authorizer.h"
#include "server/delivery.h"
#include "server/stream_hub.h"
#include "server/subscriber.h"

namespace mocast::server {

class SubscribeReactor final
    : public grpc::ServerWriteReactor<grpc::ByteBuffer>,
      public SubscriberSink {
 public:
  // `hub` outlives the call; `auth` null: auth is off.
  SubscribeReactor(StreamHub* hub, const v1::SubscribeRequest& request,
                   std::unique_ptr<CallAuth> auth = nullptr);

  // SubscriberSink.
  size_t WriteMessage(const OutboundMessage& message) override;
  void FinishCall(const absl::Status& status) override;

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  std::shared_ptr<Subscriber> subscriber_;  // null if the request was bad
  DeliveryFormat format_ = DeliveryFormat::kEncoded;
  grpc::ByteBuffer response_;  // the write in flight
  const std::unique_ptr<CallAuth> auth_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_SUBSCRIBE_REACTOR_H_
