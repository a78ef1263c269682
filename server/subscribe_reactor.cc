#include "server/subscribe_reactor.h"

#include <utility>

#include "server/status_convert.h"
#include "server/wire_convert.h"

namespace mocast::server {

SubscribeReactor::SubscribeReactor(StreamHub* hub,
                                   const v1::SubscribeRequest& request,
                                   std::unique_ptr<CallAuth> auth)
    : auth_(std::move(auth)) {
  absl::StatusOr<SubscribeOptions> options = SubscribeOptionsFromProto(request);
  if (!options.ok()) {
    Finish(ToGrpcStatus(options.status()));
    return;
  }
  format_ = options->format;
  subscriber_ = std::make_shared<Subscriber>(*std::move(options), this);
  if (absl::Status status = hub->Subscribe(subscriber_); !status.ok()) {
    subscriber_->End(status);
  }
  if (auth_ != nullptr) {
    auth_->Track(Role::kSubscribe, request.stream(),
                 [subscriber = subscriber_](const absl::Status& status) {
                   subscriber->Abort(status);
                 });
  }
}

size_t SubscribeReactor::WriteMessage(const OutboundMessage& message) {
  grpc::Slice bytes = SerializedMessage(message, format_);
  const size_t size = bytes.size();
  response_ = grpc::ByteBuffer(&bytes, 1);
  StartWrite(&response_);
  return size;
}

void SubscribeReactor::FinishCall(const absl::Status& status) {
  Finish(ToGrpcStatus(status));
}

void SubscribeReactor::OnWriteDone(bool ok) {
  if (subscriber_ != nullptr) subscriber_->OnWriteDone(ok);
}

void SubscribeReactor::OnCancel() {
  if (subscriber_ != nullptr) subscriber_->OnCancel();
}

void SubscribeReactor::OnDone() {
  if (subscriber_ != nullptr) subscriber_->OnDone();
  delete this;
}

}  // namespace mocast::server
