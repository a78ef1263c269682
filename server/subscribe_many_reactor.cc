#include "server/subscribe_many_reactor.h"

#include <utility>

#include "server/status_convert.h"
#include "server/wire_convert.h"

namespace mocast::server {

size_t SubscribeManyReactor::EntrySink::WriteMessage(
    const OutboundMessage& message) {
  return call_->AddMessage(index_, message);
}

void SubscribeManyReactor::EntrySink::FinishCall(const absl::Status& status) {
  call_->EndEntry(index_, status);
}

SubscribeManyReactor::SubscribeManyReactor(
    StreamHub* hub, std::vector<SubscribeOptions> streams, int max_delay_ms,
    std::vector<std::unique_ptr<CallAuth>> auths)
    : max_delay_(max_delay_ms) {
  // Every entry exists before any stream can call its sink.
  entries_.reserve(streams.size());
  for (size_t i = 0; i < streams.size(); ++i) {
    Entry entry;
    entry.sink = std::make_unique<EntrySink>(this, static_cast<uint32_t>(i));
    entry.format = streams[i].format;
    entry.subscriber =
        std::make_shared<Subscriber>(std::move(streams[i]), entry.sink.get());
    if (!auths.empty()) entry.auth = std::move(auths[i]);
    entries_.push_back(std::move(entry));
  }
  {
    absl::MutexLock lock(&mu_);
    open_entries_ = static_cast<int>(entries_.size());
  }
  for (Entry& entry : entries_) {
    const std::shared_ptr<Subscriber>& subscriber = entry.subscriber;
    if (absl::Status status = hub->Subscribe(subscriber); !status.ok()) {
      subscriber->End(status);
    }
    if (entry.auth != nullptr) {
      entry.auth->Track(Role::kSubscribe, subscriber->options().stream,
                        [subscriber](const absl::Status& status) {
                          subscriber->Abort(status);
                        });
    }
  }
  Action action;
  {
    absl::MutexLock lock(&mu_);
    started_ = true;
    action = Next();
  }
  Run(action);
}

size_t SubscribeManyReactor::AddMessage(uint32_t index,
                                        const OutboundMessage& message) {
  Pending pending{index, SerializedMessage(message, entries_[index].format),
                  false, std::chrono::steady_clock::now()};
  const size_t size = pending.bytes.size();
  if (max_delay_.count() > 0) {
    const OutboundPacket* packet = nullptr;
    if (message.kind == OutboundMessage::Kind::kPacket) {
      packet = message.packet.get();
    } else if (message.kind == OutboundMessage::Kind::kBatch &&
               !message.batch.empty()) {
      packet = message.batch.front().get();
    }
    if (packet != nullptr) {
      pending.due = packet->ingested + max_delay_ - kFlushMargin;
    }
  }
  Action action = Action::kNone;
  bool dropped = false;
  {
    absl::MutexLock lock(&mu_);
    if (abort_.has_value()) {
      dropped = true;
    } else {
      AddPending(std::move(pending));
      action = Next();
    }
  }
  if (dropped) {
    // The call is ending: the stream's write fails, which ends it.
    entries_[index].subscriber->OnWriteDone(false);
    return 0;
  }
  Run(action);
  return size;
}

void SubscribeManyReactor::EndEntry(uint32_t index,
                                    const absl::Status& status) {
  const grpc::Status wire = ToGrpcStatus(status);
  Pending pending{
      index, StreamEndMessage(index, wire.error_code(), wire.error_message()),
      true, std::chrono::steady_clock::now()};
  Action action;
  {
    absl::MutexLock lock(&mu_);
    --open_entries_;
    if (!abort_.has_value()) AddPending(std::move(pending));
    action = Next();
  }
  // The Subscriber calls its sink no more: it leaves its tier now, not when
  // the call ends.
  entries_[index].subscriber->OnDone();
  Run(action);
}

void SubscribeManyReactor::AddPending(Pending pending) {
  if (pending_.empty() || pending.due < pending_due_) {
    pending_due_ = pending.due;
  }
  pending_.push_back(std::move(pending));
}

SubscribeManyReactor::Action SubscribeManyReactor::Next() {
  if (!started_ || writing_ || aborting_ || finish_called_) {
    return Action::kNone;
  }
  if (abort_.has_value() || pending_.empty()) {
    // Finish only once no stream can call its sink again.
    if (open_entries_ > 0) return Action::kNone;
    finish_called_ = true;
    finish_status_ = abort_.value_or(absl::OkStatus());
    return Action::kFinish;
  }
  if (max_delay_.count() > 0 &&
      std::chrono::steady_clock::now() + kFlushTolerance < pending_due_) {
    if (!alarm_armed_ || pending_due_ < alarm_at_) ArmAlarm(pending_due_);
    return Action::kNone;
  }
  std::vector<grpc::Slice> slices;
  slices.reserve(2 * pending_.size());
  for (Pending& p : pending_) {
    if (p.end) {
      slices.push_back(std::move(p.bytes));
      continue;
    }
    AppendStreamMessage(p.index, p.bytes, &slices);
    in_flight_.push_back(p.index);
    // And whatever else the stream has queued: a stream's messages keep
    // up with it however few writes the call gets.
    const Entry& entry = entries_[p.index];
    entry.subscriber->WriteQueued(
        kMaxBatchPackets, [&](const OutboundMessage& message) {
          return AppendStreamMessage(
              p.index, SerializedMessage(message, entry.format), &slices);
        });
  }
  pending_.clear();
  response_ = grpc::ByteBuffer(slices.data(), slices.size());
  writing_ = true;
  return Action::kWrite;
}

void SubscribeManyReactor::Run(Action action) {
  // Neither may be followed by a use of `this`: the call may be over.
  switch (action) {
    case Action::kNone:
      return;
    case Action::kWrite:
      StartWrite(&response_);
      return;
    case Action::kFinish:
      Finish(ToGrpcStatus(finish_status_));
      return;
  }
}

void SubscribeManyReactor::ArmAlarm(std::chrono::steady_clock::time_point due) {
  alarm_ = std::make_unique<grpc::Alarm>();
  alarm_armed_ = true;
  alarm_at_ = due;
  ++alarm_callbacks_due_;
  const uint64_t generation = ++alarm_generation_;
  alarm_->Set(std::chrono::system_clock::now() +
                  (due - std::chrono::steady_clock::now()),
              [this, generation](bool /*fired*/) { OnAlarm(generation); });
}

void SubscribeManyReactor::OnAlarm(uint64_t generation) {
  Action action = Action::kNone;
  bool destroy = false;
  {
    absl::MutexLock lock(&mu_);
    --alarm_callbacks_due_;
    if (generation == alarm_generation_) alarm_armed_ = false;
    if (done_) {
      destroy = alarm_callbacks_due_ == 0;
    } else {
      action = Next();
    }
  }
  if (destroy) {
    delete this;
    return;
  }
  Run(action);
}

void SubscribeManyReactor::AbortAll(const absl::Status& status) {
  std::vector<uint32_t> dropped;
  {
    absl::MutexLock lock(&mu_);
    if (abort_.has_value()) return;
    abort_ = status;
    aborting_ = true;
    for (const Pending& p : pending_) {
      if (!p.end) dropped.push_back(p.index);
    }
    pending_.clear();
  }
  for (Entry& entry : entries_) entry.subscriber->Abort(status);
  // Their writes never happen: that ends them.
  for (uint32_t index : dropped) {
    entries_[index].subscriber->OnWriteDone(false);
  }
  Action action;
  {
    absl::MutexLock lock(&mu_);
    aborting_ = false;
    action = Next();
  }
  Run(action);
}

void SubscribeManyReactor::OnWriteDone(bool ok) {
  std::vector<uint32_t> written;
  {
    absl::MutexLock lock(&mu_);
    written.swap(in_flight_);
  }
  if (!ok) AbortAll(absl::CancelledError("subscriber went away"));
  // writing_ is still set: the streams' next messages wait in pending_.
  for (uint32_t index : written) entries_[index].subscriber->OnWriteDone(ok);
  Action action;
  {
    absl::MutexLock lock(&mu_);
    writing_ = false;
    action = Next();
  }
  Run(action);
}

void SubscribeManyReactor::OnCancel() {
  AbortAll(absl::CancelledError("subscription cancelled"));
}

void SubscribeManyReactor::OnDone() {
  for (Entry& entry : entries_) entry.subscriber->OnDone();
  bool destroy = false;
  {
    absl::MutexLock lock(&mu_);
    done_ = true;
    destroy = alarm_callbacks_due_ == 0;
    if (!destroy) alarm_->Cancel();
  }
  if (destroy) delete this;
}

}  // namespace mocast::server
