#include "server/motion_service.h"

#include <memory>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "motion/status_macros.h"
#include "server/message_size.h"
#include "server/publish_reactor.h"
#include "server/status_convert.h"
#include "server/subscribe_many_reactor.h"
#include "server/subscribe_reactor.h"
#include "server/watch_stats_reactor.h"
#include "server/wire_convert.h"

namespace mocast::server {
namespace {

// A streaming call refused before its reactor: finishes with `status`.
template <class Reactor>
class RefusedReactor final : public Reactor {
 public:
  explicit RefusedReactor(const absl::Status& status) {
    this->Finish(ToGrpcStatus(status));
  }
  void OnDone() override { delete this; }
};

std::vector<absl::string_view> AuthorizationValues(
    const grpc::CallbackServerContext& context) {
  std::vector<absl::string_view> values;
  const auto [first, last] =
      context.client_metadata().equal_range("authorization");
  for (auto it = first; it != last; ++it) {
    values.emplace_back(it->second.data(), it->second.size());
  }
  return values;
}

}  // namespace

absl::Status MotionService::CheckRequestSize(absl::string_view what,
                                             size_t bytes) const {
  return CheckMessageSize(what, bytes, hub_->options().limits,
                          hub_->rejections());
}

absl::StatusOr<std::unique_ptr<CallAuth>> MotionService::Authenticate(
    grpc::CallbackServerContext* context) const {
  if (authorizer_ == nullptr) return std::unique_ptr<CallAuth>();
  ASSIGN_OR_RETURN(Identity identity,
                   authorizer_->Authenticate(AuthorizationValues(*context)));
  return std::make_unique<CallAuth>(authorizer_, std::move(identity));
}

absl::StatusOr<std::unique_ptr<CallAuth>> MotionService::Admit(
    grpc::CallbackServerContext* context, Role role,
    absl::string_view stream) const {
  ASSIGN_OR_RETURN(std::unique_ptr<CallAuth> auth, Authenticate(context));
  if (auth != nullptr) RETURN_IF_ERROR(auth->Permit(role, stream));
  return auth;
}

grpc::ServerReadReactor<v1::PublishRequest>* MotionService::Publish(
    grpc::CallbackServerContext* context, v1::PublishResponse* response) {
  // The stream and so the permission come with the header.
  absl::StatusOr<std::unique_ptr<CallAuth>> auth = Authenticate(context);
  if (!auth.ok()) {
    return new RefusedReactor<grpc::ServerReadReactor<v1::PublishRequest>>(
        auth.status());
  }
  return new PublishReactor(hub_, context, response, *std::move(auth));
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* MotionService::Subscribe(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* serialized) {
  // A raw method (its responses are serialized once per packet and shared:
  // server/wire_convert.h), so the request is parsed here.
  using Refused = RefusedReactor<grpc::ServerWriteReactor<grpc::ByteBuffer>>;
  if (absl::Status size =
          CheckRequestSize("SubscribeRequest", serialized->Length());
      !size.ok()) {
    return new Refused(size);
  }
  v1::SubscribeRequest request;
  grpc::ByteBuffer buffer(*serialized);  // shares the slices
  if (!grpc::SerializationTraits<v1::SubscribeRequest>::Deserialize(&buffer,
                                                                    &request)
           .ok()) {
    return new Refused(
        absl::InvalidArgumentError("the SubscribeRequest does not parse"));
  }
  absl::StatusOr<std::unique_ptr<CallAuth>> auth =
      Admit(context, Role::kSubscribe, request.stream());
  if (!auth.ok()) return new Refused(auth.status());
  return new SubscribeReactor(hub_, request, *std::move(auth));
}

grpc::ServerWriteReactor<grpc::ByteBuffer>* MotionService::SubscribeMany(
    grpc::CallbackServerContext* context, const grpc::ByteBuffer* serialized) {
  using Refused = RefusedReactor<grpc::ServerWriteReactor<grpc::ByteBuffer>>;
  v1::SubscribeManyRequest request;
  grpc::ByteBuffer buffer(*serialized);  // shares the slices
  if (!grpc::SerializationTraits<v1::SubscribeManyRequest>::Deserialize(
           &buffer, &request)
           .ok()) {
    return new Refused(
        absl::InvalidArgumentError("the SubscribeManyRequest does not parse"));
  }
  absl::StatusOr<std::unique_ptr<CallAuth>> auth = Authenticate(context);
  if (!auth.ok()) return new Refused(auth.status());
  absl::StatusOr<std::vector<SubscribeOptions>> streams =
      SubscribeManyOptionsFromProto(request);
  if (!streams.ok()) return new Refused(streams.status());
  // One CallAuth per stream: each is tracked, and withdrawn, on its own.
  std::vector<std::unique_ptr<CallAuth>> auths;
  if (*auth != nullptr) {
    for (const SubscribeOptions& stream : *streams) {
      if (absl::Status status =
              (*auth)->Permit(Role::kSubscribe, stream.stream);
          !status.ok()) {
        return new Refused(status);
      }
      auths.push_back(
          std::make_unique<CallAuth>(authorizer_, (*auth)->identity()));
    }
  }
  return new SubscribeManyReactor(hub_, *std::move(streams),
                                  static_cast<int>(request.max_delay_ms()),
                                  std::move(auths));
}

grpc::ServerUnaryReactor* MotionService::ListStreams(
    grpc::CallbackServerContext* context, const v1::ListStreamsRequest* request,
    v1::ListStreamsResponse* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (absl::Status size =
          CheckRequestSize("ListStreamsRequest", request->ByteSizeLong());
      !size.ok()) {
    reactor->Finish(ToGrpcStatus(size));
    return reactor;
  }
  absl::StatusOr<std::unique_ptr<CallAuth>> auth = Authenticate(context);
  if (!auth.ok()) {
    reactor->Finish(ToGrpcStatus(auth.status()));
    return reactor;
  }
  for (const std::shared_ptr<Stream>& stream : hub_->Streams()) {
    // A token sees only the streams it may subscribe to.
    if (*auth != nullptr &&
        !(*auth)->identity().May(Role::kSubscribe, stream->name())) {
      continue;
    }
    StatsToProto(stream->Stats(StatsFreshness::kCurrent),
                 response->add_streams());
  }
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* MotionService::GetStreamStats(
    grpc::CallbackServerContext* context,
    const v1::GetStreamStatsRequest* request, v1::StreamStats* response) {
  absl::Status status =
      CheckRequestSize("GetStreamStatsRequest", request->ByteSizeLong());
  if (status.ok()) {
    status = Admit(context, Role::kSubscribe, request->stream()).status();
  }
  if (!status.ok()) {
    // Refused before the lookup: a token learns nothing of other streams.
  } else if (std::shared_ptr<Stream> stream = hub_->Find(request->stream())) {
    StatsToProto(stream->Stats(StatsFreshness::kCurrent), response);
  } else {
    status = absl::NotFoundError(
        absl::StrCat("no live stream \"", request->stream(), "\""));
  }
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  reactor->Finish(ToGrpcStatus(status));
  return reactor;
}

grpc::ServerWriteReactor<v1::StreamStats>* MotionService::WatchStats(
    grpc::CallbackServerContext* context,
    const v1::WatchStatsRequest* request) {
  if (absl::Status size =
          CheckRequestSize("WatchStatsRequest", request->ByteSizeLong());
      !size.ok()) {
    return new RefusedReactor<grpc::ServerWriteReactor<v1::StreamStats>>(size);
  }
  absl::StatusOr<std::unique_ptr<CallAuth>> auth =
      Admit(context, Role::kSubscribe, request->stream());
  if (!auth.ok()) {
    return new RefusedReactor<grpc::ServerWriteReactor<v1::StreamStats>>(
        auth.status());
  }
  return new WatchStatsReactor(hub_, ticker_, *request, *std::move(auth));
}

}  // namespace mocast::server
