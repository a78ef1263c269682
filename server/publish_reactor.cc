#include "server/publish_reactor.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "motion/status_macros.h"
#include "proto/convert.h"
#include "server/status_convert.h"
#include "server/wire_convert.h"

namespace mocast::server {

PublishReactor::PublishReactor(StreamHub* hub,
                               grpc::CallbackServerContext* context,
                               v1::PublishResponse* response,
                               std::unique_ptr<CallAuth> auth)
    : hub_(hub),
      context_(context),
      response_(response),
      auth_(std::move(auth)) {
  StartRead(&request_);
}

void PublishReactor::OnReadDone(bool ok) {
  if (!ok) {
    if (context_->IsCancelled()) {
      End(absl::CancelledError(absl::StrCat("the publisher of stream \"",
                                            stream_ ? stream_->name() : "",
                                            "\" went away")));
    } else if (stream_ == nullptr) {
      End(absl::InvalidArgumentError(
          "the publish call ended before its header"));
    } else {
      // A stream the server ended (shutdown) does not end OK.
      const std::optional<absl::Status> ended = stream_->end_status();
      End(ended.has_value() ? *ended : absl::OkStatus());
    }
    return;
  }
  if (absl::Status status = Handle(); !status.ok()) {
    End(status);
    return;
  }
  StartRead(&request_);
}

absl::Status PublishReactor::Handle() {
  if (stream_ == nullptr) {
    if (!request_.has_header()) {
      return absl::InvalidArgumentError(
          "the first publish message must be the stream header");
    }
    ASSIGN_OR_RETURN(proto::StreamDescription description,
                     proto::StreamHeaderFromProto(request_.header()));
    if (auth_ != nullptr) {
      RETURN_IF_ERROR(auth_->Permit(Role::kPublish, description.name));
    }
    ASSIGN_OR_RETURN(stream_, hub_->CreateStream(std::move(description)));
    if (auth_ != nullptr) {
      auth_->Track(Role::kPublish, stream_->name(),
                   [hub = hub_, stream = stream_](const absl::Status&) {
                     hub->EndStream(stream, absl::CancelledError(absl::StrCat(
                                                "stream \"", stream->name(),
                                                "\" ended: its publisher's "
                                                "token was withdrawn")));
                   });
    }
    return absl::OkStatus();
  }
  if (!request_.has_frames()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "stream \"", stream_->name(),
        "\": after the header, every publish message must be a frame batch"));
  }
  RETURN_IF_ERROR(FrameBatchFromProto(
      request_.frames(), stream_->description()->skeleton.num_channels(),
      &batch_));
  RETURN_IF_ERROR(stream_->Ingest(batch_));
  frames_accepted_ += static_cast<uint64_t>(batch_.num_frames());
  return absl::OkStatus();
}

void PublishReactor::End(const absl::Status& status) {
  if (stream_ != nullptr) hub_->EndStream(stream_, status);
  response_->set_frames_accepted(frames_accepted_);
  const absl::Status withdrawn =
      auth_ != nullptr ? auth_->withdrawn() : absl::OkStatus();
  Finish(ToGrpcStatus(withdrawn.ok() ? status : withdrawn));
}

void PublishReactor::OnDone() { delete this; }

}  // namespace mocast::server
