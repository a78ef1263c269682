#include "server/publish_reactor.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "motion/status_macros.h"
#include "proto/convert.h"
#include "server/message_size.h"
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
      auth_(std::move(auth)),
      gate_(std::make_shared<Gate>()) {
  {
    absl::MutexLock lock(&gate_->mu);
    gate_->reactor = this;
  }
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
  // Under the gate, so that the stream's end cannot Finish() between the
  // check and the read.
  absl::MutexLock lock(&gate_->mu);
  if (!gate_->finished) StartRead(&request_);
}

absl::Status PublishReactor::CheckHeader(const v1::StreamHeader& header) {
  int channels = 0;
  for (const v1::Joint& joint : header.skeleton().joints()) {
    channels += joint.channels_size();
  }
  return hub_->CheckSkeletonSize(header.stream(),
                                 header.skeleton().joints_size(), channels);
}

absl::Status PublishReactor::CheckBatch(const v1::FrameBatch& batch) {
  const Limits& limits = hub_->options().limits;
  const int frames = batch.frames_size();
  if (frames > limits.max_frames_per_batch) {
    return hub_->rejections().Reject(
        "frames_per_batch",
        absl::ResourceExhaustedError(absl::StrCat(
            "stream \"", stream_->name(), "\": a batch of ", frames,
            " frames, more than the limit of ", limits.max_frames_per_batch,
            " (--max-frames-per-batch)")));
  }
  if (!rate_limiter_->Admit(frames, FrameRateLimiter::Clock::now())) {
    const double rate = stream_->description()->sample_rate_hz;
    return hub_->rejections().Reject(
        "frame_rate",
        absl::ResourceExhaustedError(absl::StrCat(
            "stream \"", stream_->name(), "\": frames faster than ",
            limits.max_rate_factor, " times the declared ", rate,
            " Hz after a burst of ", limits.rate_burst_s,
            " s, the rate limit (--max-rate-factor, --rate-burst)")));
  }
  return absl::OkStatus();
}

absl::Status PublishReactor::Handle() {
  RETURN_IF_ERROR(CheckMessageSize("PublishRequest", request_.ByteSizeLong(),
                                   hub_->options().limits, hub_->rejections()));
  if (stream_ == nullptr) {
    if (!request_.has_header()) {
      return hub_->rejections().Reject(
          "malformed", absl::InvalidArgumentError(
                           "the first publish message must be the stream "
                           "header"));
    }
    RETURN_IF_ERROR(CheckHeader(request_.header()));
    absl::StatusOr<proto::StreamDescription> description =
        proto::StreamHeaderFromProto(request_.header());
    if (!description.ok()) {
      return hub_->rejections().Reject("malformed", description.status());
    }
    if (auth_ != nullptr) {
      RETURN_IF_ERROR(auth_->Permit(Role::kPublish, description->name));
    }
    std::weak_ptr<Gate> gate = gate_;
    ASSIGN_OR_RETURN(stream_, hub_->CreateStream(
                                  *std::move(description),
                                  [gate](const absl::Status& status) {
                                    if (std::shared_ptr<Gate> g = gate.lock()) {
                                      FinishOnce(g.get(), status);
                                    }
                                  }));
    if (auth_ != nullptr) {
      auth_->Track(Role::kPublish, stream_->name(),
                   [hub = hub_, stream = stream_](const absl::Status&) {
                     hub->EndStream(stream, absl::CancelledError(absl::StrCat(
                                                "stream \"", stream->name(),
                                                "\" ended: its publisher's "
                                                "token was withdrawn")));
                   });
    }
    const Limits& limits = hub_->options().limits;
    rate_limiter_.emplace(stream_->description()->sample_rate_hz,
                          limits.max_rate_factor, limits.rate_burst_s,
                          FrameRateLimiter::Clock::now());
    return absl::OkStatus();
  }
  if (!request_.has_frames()) {
    return hub_->rejections().Reject(
        "malformed",
        absl::InvalidArgumentError(absl::StrCat(
            "stream \"", stream_->name(),
            "\": after the header, every publish message must be a frame "
            "batch")));
  }
  RETURN_IF_ERROR(CheckBatch(request_.frames()));
  if (absl::Status status = FrameBatchFromProto(
          request_.frames(), stream_->description()->skeleton.num_channels(),
          &batch_);
      !status.ok()) {
    return hub_->rejections().Reject("malformed", status);
  }
  if (absl::Status status = stream_->Ingest(batch_); !status.ok()) {
    if (absl::IsInvalidArgument(status)) hub_->rejections().Count("malformed");
    return status;
  }
  frames_accepted_.fetch_add(static_cast<uint64_t>(batch_.num_frames()));
  return absl::OkStatus();
}

void PublishReactor::End(const absl::Status& status) {
  // Ends the stream first: its end callback may finish the call with the
  // stream's own status when the hub ended it.
  if (stream_ != nullptr) hub_->EndStream(stream_, status);
  FinishOnce(gate_.get(), status);
}

void PublishReactor::FinishOnce(Gate* gate, const absl::Status& status) {
  PublishReactor* reactor;
  {
    absl::MutexLock lock(&gate->mu);
    if (gate->finished) return;
    gate->finished = true;
    reactor = gate->reactor;
  }
  // Without the lock: from a thread outside gRPC, Finish() may run the
  // call's pending reactions before it returns. The reactor lives until
  // OnDone(), which comes after Finish().
  reactor->response_->set_frames_accepted(reactor->frames_accepted_.load());
  // A publisher whose token a reload withdrew ends with the withdrawal's
  // status (its stream ended for its subscribers with CANCELLED).
  const absl::Status withdrawn = reactor->auth_ != nullptr
                                     ? reactor->auth_->withdrawn()
                                     : absl::OkStatus();
  reactor->Finish(ToGrpcStatus(withdrawn.ok() ? status : withdrawn));
}

void PublishReactor::OnDone() {
  {
    absl::MutexLock lock(&gate_->mu);
    gate_->reactor = nullptr;
  }
  delete this;
}

}  // namespace mocast::server
