// SubscriberQueue: the bounded queue of one subscriber's messages, and the
// policy that keeps a slow subscriber from slowing anyone else.
//
// The subscription starts at an intra packet: packets before the first one
// are not queued (a late joiner waits for the intra frame its tier was asked
// for), and the start message, carrying the first sequence number, is queued
// with it. The queue holds at most `capacity_frames` frames (one packet may
// exceed it when the queue is empty). On overflow it drops the packets it
// holds and every later packet up to the next intra packet, then queues a
// gap (frames skipped, resume sequence) before that intra packet; gaps that
// were still queued are merged into the new one.
//
// Not thread-safe: the owning Subscriber serialises access.
#ifndef MOCAST_SERVER_SUBSCRIBER_QUEUE_H_
#define MOCAST_SERVER_SUBSCRIBER_QUEUE_H_

#include <cstdint>
#include <deque>
#include <memory>

#include "server/delivery.h"

namespace mocast::server {

class SubscriberQueue {
 public:
  struct PushResult {
    // Frames this push dropped (queued ones on overflow, and the pushed
    // packet itself while skipping).
    int64_t frames_skipped = 0;
    // The queue is skipping: an intra frame would let it resume sooner.
    bool wants_intra = false;
  };

  // `capacity_frames` is at least 1; `start` is the subscription's start
  // message without its first_sequence.
  SubscriberQueue(int64_t capacity_frames,
                  std::shared_ptr<const SubscriptionStartInfo> start);

  SubscriberQueue(const SubscriberQueue&) = delete;
  SubscriberQueue& operator=(const SubscriberQueue&) = delete;

  PushResult Push(std::shared_ptr<const OutboundPacket> packet);

  bool empty() const { return messages_.empty(); }
  // The oldest message; the queue must not be empty.
  const OutboundMessage& front() const { return messages_.front(); }
  // Removes and returns the oldest message; the queue must not be empty.
  OutboundMessage Pop();
  // Removes the packets at the front, at most `max_packets`, as long as each
  // starts at the frame after the previous one's last, and returns them as
  // one kBatch message. The front must be a packet.
  OutboundMessage PopBatch(int max_packets);
  // Drops every queued message (the end of a subscription).
  void Clear();

  int64_t capacity_frames() const { return capacity_frames_; }
  int64_t queued_frames() const { return queued_frames_; }
  // True once the start message was queued.
  bool started() const { return started_; }
  // True while packets are dropped until the next intra packet.
  bool skipping() const { return skipping_; }

 private:
  void Enqueue(std::shared_ptr<const OutboundPacket> packet);

  const int64_t capacity_frames_;
  std::shared_ptr<const SubscriptionStartInfo> start_;
  std::deque<OutboundMessage> messages_;
  int64_t queued_frames_ = 0;  // frames of the queued packets
  bool started_ = false;
  bool skipping_ = false;
  uint64_t pending_skipped_ = 0;  // frames the next gap reports
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_SUBSCRIBER_QUEUE_H_
