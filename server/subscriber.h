// Subscriber: one subscription's state between the stream hub and the RPC
// that writes it: its request, its bounded queue (server/subscriber_queue.h)
// and the write state machine that keeps at most one write in flight.
//
// The fan-out (the publisher's thread) calls Push() and then Kick() with no
// lock held; Kick() starts a write if none is in flight. The RPC reports each
// completed write with OnWriteDone(), which starts the next one. End() ends
// the subscription after the queued messages, Abort() at once; either way
// SubscriberSink::FinishCall() is called exactly once, with no write in
// flight. Calls into the sink are made without any lock held.
//
// Thread-safe. The sink must stay alive until OnDone(), after which the
// Subscriber never calls it again.
#ifndef MOCAST_SERVER_SUBSCRIBER_H_
#define MOCAST_SERVER_SUBSCRIBER_H_

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/functional/function_ref.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "codec/codec_config.h"
#include "server/delivery.h"
#include "server/latency_histogram.h"
#include "server/subscriber_queue.h"

namespace mocast::server {

// What a subscription asks for (validated by the service's conversion).
struct SubscribeOptions {
  std::string stream;
  double target_bitrate_bps = 0;  // 0: the highest tier
  codec::GroupMask groups = codec::kAllGroups;
  DeliveryFormat format = DeliveryFormat::kEncoded;
  bool wait_for_stream = false;
  // The cluster relay's subscription to a tier (server/cluster/): served
  // like any other, not counted among the stream's subscribers.
  bool relay = false;
  // Batched delivery: packets are held while their frames are younger
  // than this (from ingest), then sent together as one kBatch message.
  // 0: every packet at once.
  int max_delay_ms = 0;
};

// What batched delivery keeps in hand: a packet is due kFlushMargin before
// its max_delay_ms is up (the write still has to reach the wire); a kick
// within kFlushTolerance of that already sends it.
inline constexpr std::chrono::milliseconds kFlushMargin{5};
inline constexpr std::chrono::milliseconds kFlushTolerance{2};
// The most packets of one batch.
inline constexpr int kMaxBatchPackets = 256;

// Counters of a tier's deliveries, shared by the tier and its subscribers.
struct DeliveryCounters {
  std::atomic<uint64_t> packets_sent{0};
  std::atomic<uint64_t> bytes_sent{0};
  std::atomic<uint64_t> frames_skipped{0};
  std::shared_ptr<LatencyHistogram> send_latency;  // the stream's
};

// The writing end of a subscription: the service's reactor.
class SubscriberSink {
 public:
  virtual ~SubscriberSink() = default;
  // Starts writing `message`; returns the bytes it puts on the wire. Called
  // again only after Subscriber::OnWriteDone.
  virtual size_t WriteMessage(const OutboundMessage& message) = 0;
  // Ends the call. Called once, with no write in flight.
  virtual void FinishCall(const absl::Status& status) = 0;
};

class Subscriber {
 public:
  Subscriber(SubscribeOptions options, SubscriberSink* sink);

  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  const SubscribeOptions& options() const { return options_; }

  // Called by the hub when the subscription joins a tier (or waits for its
  // stream: queue and counters null). `leave` is called once, from OnDone(),
  // to take the subscriber out of wherever it was attached. False if the
  // call is already over (nothing is attached then).
  bool Attach(std::unique_ptr<SubscriberQueue> queue,
              std::shared_ptr<DeliveryCounters> counters,
              std::function<void()> leave);

  // Fan-out. Push() queues a packet (ignored once ending or before a queue
  // is attached) and counts the frames it skips.
  SubscriberQueue::PushResult Push(
      std::shared_ptr<const OutboundPacket> packet);
  // Starts a write or the finish if there is one to do and none in flight.
  // With max_delay_ms, packets are held until the oldest is due (its
  // ingest + max_delay_ms - kFlushMargin): whoever fans out to a batching
  // subscriber must Kick() it again then (Tier's flush alarm does).
  void Kick();

  // For a sink that writes several messages of the subscription at once
  // (SubscribeMany): while a write is in flight, takes up to `max` queued
  // messages, in order, to go with it: `write` puts each one in that write
  // and returns its bytes, and each is counted as sent, as Kick() counts
  // its message. Not for a subscription with max_delay_ms. `write` is
  // called with no lock of the Subscriber held.
  void WriteQueued(int max,
                   absl::FunctionRef<size_t(const OutboundMessage&)> write);

  // Ends after the queued messages are written. The first of End/Abort
  // decides the status, except that Abort drops what is queued.
  void End(const absl::Status& status);
  void Abort(const absl::Status& status);

  // The RPC's reactions.
  void OnWriteDone(bool ok);
  void OnCancel();
  void OnDone();

 private:
  // Counts a message written with `bytes` into the tier's counters.
  static void CountSent(DeliveryCounters* counters, OutboundMessage message,
                        size_t bytes);

  const SubscribeOptions options_;
  absl::Mutex mu_;
  SubscriberSink* sink_ ABSL_GUARDED_BY(mu_);  // null after OnDone
  std::unique_ptr<SubscriberQueue> queue_ ABSL_GUARDED_BY(mu_);
  std::shared_ptr<DeliveryCounters> counters_ ABSL_GUARDED_BY(mu_);
  std::function<void()> leave_ ABSL_GUARDED_BY(mu_);
  std::optional<absl::Status> final_status_ ABSL_GUARDED_BY(mu_);
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool finish_called_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_SUBSCRIBER_H_
