#include "server/subscriber_queue.h"

#include <algorithm>
#include <utility>

namespace mocast::server {

SubscriberQueue::SubscriberQueue(
    int64_t capacity_frames, std::shared_ptr<const SubscriptionStartInfo> start)
    : capacity_frames_(std::max<int64_t>(1, capacity_frames)),
      start_(std::move(start)) {}

void SubscriberQueue::Enqueue(std::shared_ptr<const OutboundPacket> packet) {
  queued_frames_ += packet->num_frames();
  OutboundMessage message;
  message.kind = OutboundMessage::Kind::kPacket;
  message.packet = std::move(packet);
  messages_.push_back(std::move(message));
}

SubscriberQueue::PushResult SubscriberQueue::Push(
    std::shared_ptr<const OutboundPacket> packet) {
  PushResult result;
  const int64_t frames = packet->num_frames();
  if (!started_) {
    if (!packet->intra) return result;  // not joined yet: nothing skipped
    auto start = std::make_shared<SubscriptionStartInfo>(*start_);
    start->first_sequence = packet->first_sequence();
    OutboundMessage message;
    message.kind = OutboundMessage::Kind::kStart;
    message.start = std::move(start);
    messages_.push_back(std::move(message));
    started_ = true;
    Enqueue(std::move(packet));
    return result;
  }
  if (!skipping_ && queued_frames_ > 0 &&
      queued_frames_ + frames > capacity_frames_) {
    // Overflow: drop the queued packets (and fold queued gaps into the next
    // one); a start message not yet written stays.
    std::deque<OutboundMessage> kept;
    for (OutboundMessage& message : messages_) {
      switch (message.kind) {
        case OutboundMessage::Kind::kStart:
          kept.push_back(std::move(message));
          break;
        case OutboundMessage::Kind::kGap:
          pending_skipped_ += message.gap.frames_skipped;
          break;
        case OutboundMessage::Kind::kPacket:
        case OutboundMessage::Kind::kBatch:  // never queued
          break;
      }
    }
    messages_ = std::move(kept);
    result.frames_skipped += queued_frames_;
    pending_skipped_ += static_cast<uint64_t>(queued_frames_);
    queued_frames_ = 0;
    skipping_ = true;
  }
  if (skipping_) {
    if (!packet->intra) {
      result.frames_skipped += frames;
      pending_skipped_ += static_cast<uint64_t>(frames);
      result.wants_intra = true;
      return result;
    }
    OutboundMessage gap;
    gap.kind = OutboundMessage::Kind::kGap;
    gap.gap.frames_skipped = pending_skipped_;
    gap.gap.resume_sequence = packet->first_sequence();
    messages_.push_back(std::move(gap));
    pending_skipped_ = 0;
    skipping_ = false;
  }
  Enqueue(std::move(packet));
  return result;
}

OutboundMessage SubscriberQueue::Pop() {
  OutboundMessage message = std::move(messages_.front());
  messages_.pop_front();
  if (message.kind == OutboundMessage::Kind::kPacket) {
    queued_frames_ -= message.packet->num_frames();
  }
  return message;
}

OutboundMessage SubscriberQueue::PopBatch(int max_packets) {
  OutboundMessage batch;
  batch.kind = OutboundMessage::Kind::kBatch;
  while (!messages_.empty() &&
         messages_.front().kind == OutboundMessage::Kind::kPacket &&
         static_cast<int>(batch.batch.size()) < max_packets &&
         (batch.batch.empty() || messages_.front().packet->first_sequence() ==
                                     batch.batch.back()->last_sequence() + 1)) {
    batch.batch.push_back(Pop().packet);
  }
  return batch;
}

void SubscriberQueue::Clear() {
  messages_.clear();
  queued_frames_ = 0;
}

}  // namespace mocast::server
