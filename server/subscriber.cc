#include "server/subscriber.h"

#include <chrono>
#include <utility>
#include <vector>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace mocast::server {

Subscriber::Subscriber(SubscribeOptions options, SubscriberSink* sink)
    : options_(std::move(options)), sink_(sink) {}

bool Subscriber::Attach(std::unique_ptr<SubscriberQueue> queue,
                        std::shared_ptr<DeliveryCounters> counters,
                        std::function<void()> leave) {
  absl::MutexLock lock(&mu_);
  if (sink_ == nullptr || finish_called_ || final_status_.has_value()) {
    return false;
  }
  if (queue != nullptr) queue_ = std::move(queue);
  if (counters != nullptr) counters_ = std::move(counters);
  leave_ = std::move(leave);
  return true;
}

SubscriberQueue::PushResult Subscriber::Push(
    std::shared_ptr<const OutboundPacket> packet) {
  absl::MutexLock lock(&mu_);
  if (queue_ == nullptr || final_status_.has_value() || finish_called_) {
    return {};
  }
  SubscriberQueue::PushResult result = queue_->Push(std::move(packet));
  if (result.frames_skipped > 0 && counters_ != nullptr) {
    counters_->frames_skipped.fetch_add(
        static_cast<uint64_t>(result.frames_skipped),
        std::memory_order_relaxed);
  }
  return result;
}

void Subscriber::Kick() {
  SubscriberSink* sink = nullptr;
  std::shared_ptr<DeliveryCounters> counters;
  OutboundMessage message;
  absl::Status finish;
  bool write = false;
  {
    absl::MutexLock lock(&mu_);
    if (writing_ || finish_called_ || sink_ == nullptr) return;
    if (queue_ != nullptr && !queue_->empty()) {
      const OutboundMessage& front = queue_->front();
      if (options_.max_delay_ms > 0 &&
          front.kind == OutboundMessage::Kind::kPacket) {
        const auto due = front.packet->ingested +
                         std::chrono::milliseconds(options_.max_delay_ms) -
                         kFlushMargin;
        // Held until due, unless the call is ending.
        if (!final_status_.has_value() &&
            std::chrono::steady_clock::now() + kFlushTolerance < due) {
          return;
        }
        message = queue_->PopBatch(kMaxBatchPackets);
        message.batch_time_us = absl::ToUnixMicros(absl::Now());
      } else {
        message = queue_->Pop();
      }
      writing_ = true;
      write = true;
      counters = counters_;
    } else if (final_status_.has_value()) {
      finish_called_ = true;
      finish = *final_status_;
    } else {
      return;
    }
    sink = sink_;
  }
  // The sink stays alive: OnDone() cannot come before this write completes
  // or before this finish.
  if (!write) {
    sink->FinishCall(finish);
    return;
  }
  const size_t bytes = sink->WriteMessage(message);
  if (counters != nullptr) CountSent(counters.get(), std::move(message), bytes);
}

void Subscriber::WriteQueued(
    int max, absl::FunctionRef<size_t(const OutboundMessage&)> write) {
  std::vector<OutboundMessage> messages;
  std::shared_ptr<DeliveryCounters> counters;
  {
    absl::MutexLock lock(&mu_);
    if (!writing_ || finish_called_ || queue_ == nullptr) return;
    while (!queue_->empty() && static_cast<int>(messages.size()) < max) {
      messages.push_back(queue_->Pop());
    }
    counters = counters_;
  }
  for (OutboundMessage& message : messages) {
    const size_t bytes = write(message);
    if (counters != nullptr)
      CountSent(counters.get(), std::move(message), bytes);
  }
}

void Subscriber::CountSent(DeliveryCounters* counters, OutboundMessage message,
                           size_t bytes) {
  if (message.kind == OutboundMessage::Kind::kPacket) {
    message.batch.push_back(message.packet);
  } else if (message.kind != OutboundMessage::Kind::kBatch) {
    return;
  }
  counters->packets_sent.fetch_add(message.batch.size(),
                                   std::memory_order_relaxed);
  counters->bytes_sent.fetch_add(bytes, std::memory_order_relaxed);
  if (counters->send_latency != nullptr) {
    const auto now = std::chrono::steady_clock::now();
    for (const auto& packet : message.batch) {
      const std::chrono::duration<double> latency = now - packet->ingested;
      counters->send_latency->Record(latency.count());
    }
  }
}

void Subscriber::End(const absl::Status& status) {
  {
    absl::MutexLock lock(&mu_);
    if (!final_status_.has_value()) final_status_ = status;
  }
  Kick();
}

void Subscriber::Abort(const absl::Status& status) {
  {
    absl::MutexLock lock(&mu_);
    final_status_ = status;
    if (queue_ != nullptr) queue_->Clear();
  }
  Kick();
}

void Subscriber::OnWriteDone(bool ok) {
  if (!ok) {
    // The call is broken (cancelled or the peer went away): finish it.
    SubscriberSink* sink = nullptr;
    absl::Status status;
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      if (queue_ != nullptr) queue_->Clear();
      if (!final_status_.has_value()) {
        final_status_ = absl::CancelledError("subscriber went away");
      }
      if (finish_called_ || sink_ == nullptr) return;
      finish_called_ = true;
      status = *final_status_;
      sink = sink_;
    }
    sink->FinishCall(status);
    return;
  }
  {
    absl::MutexLock lock(&mu_);
    writing_ = false;
  }
  Kick();
}

void Subscriber::OnCancel() {
  Abort(absl::CancelledError("subscription cancelled"));
}

void Subscriber::OnDone() {
  std::function<void()> leave;
  {
    absl::MutexLock lock(&mu_);
    sink_ = nullptr;
    leave = std::move(leave_);
    leave_ = nullptr;
    if (queue_ != nullptr) queue_->Clear();
  }
  if (leave) leave();
}

}  // namespace mocast::server
