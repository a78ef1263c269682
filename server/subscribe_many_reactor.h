// SubscribeManyReactor: the state of one SubscribeMany call, several
// streams on one call. Each stream is a Subscriber of its own (its queue,
// skips, late join, limits and auth as a Subscribe call's), whose sink is
// this call: a message a Subscriber writes waits in the call until the
// call's next response, which also takes the rest of that stream's queue
// (Subscriber::WriteQueued), and the Subscriber hears that its write is
// done when that response is. So one response carries whatever every
// stream had ready when the previous one was written: under load, a tick
// of every stream, and a stream keeps up however few writes the call gets.
//
// With max_delay_ms the call holds its messages until the oldest is due
// (its packet's ingest + max_delay_ms - kFlushMargin), on one grpc::Alarm.
//
// Responses are built from slices (AppendStreamMessage,
// server/wire_convert.h): a packet's serialized SubscribeResponse is shared
// by every call and Subscribe call that sends it.
//
// A stream that ends (the Subscriber's FinishCall) ends only its entry, with
// a StreamEnd; the call ends OK after the last one is written. A cancelled or
// broken call ends every stream first. Deletes itself in OnDone(), or in
// the alarm's callback if that is still to come.
#ifndef MOCAST_SERVER_SUBSCRIBE_MANY_REACTOR_H_
#define MOCAST_SERVER_SUBSCRIBE_MANY_REACTOR_H_

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "grpcpp/alarm.h"
#include "grpcpp/grpcpp.h"
#include "server/authorizer.h"
#include "server/delivery.h"
#include "server/stream_hub.h"
#include "server/subscriber.h"

namespace mocast::server {

class SubscribeManyReactor final
    : public grpc::ServerWriteReactor<grpc::ByteBuffer> {
 public:
  // `streams` validated (SubscribeManyOptionsFromProto); `auths` empty when
  // auth is off, else one per stream, each already permitted. `hub`
  // outlives the call.
  SubscribeManyReactor(StreamHub* hub, std::vector<SubscribeOptions> streams,
                       int max_delay_ms,
                       std::vector<std::unique_ptr<CallAuth>> auths);

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  // The sink of one stream's Subscriber.
  class EntrySink final : public SubscriberSink {
   public:
    EntrySink(SubscribeManyReactor* call, uint32_t index)
        : call_(call), index_(index) {}
    size_t WriteMessage(const OutboundMessage& message) override;
    void FinishCall(const absl::Status& status) override;

   private:
    SubscribeManyReactor* const call_;
    const uint32_t index_;
  };

  struct Entry {
    std::unique_ptr<EntrySink> sink;
    std::shared_ptr<Subscriber> subscriber;
    DeliveryFormat format;
    std::unique_ptr<CallAuth> auth;  // null when auth is off
  };

  // A message waiting for the next response.
  struct Pending {
    uint32_t index;
    grpc::Slice bytes;  // the serialized SubscribeResponse, or the end entry
    bool end;
    std::chrono::steady_clock::time_point due;
  };

  // What to do once the mutex is released.
  enum class Action { kNone, kWrite, kFinish };

  size_t AddMessage(uint32_t index, const OutboundMessage& message);
  void AddPending(Pending pending) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void EndEntry(uint32_t index, const absl::Status& status);
  // Decides the next step (a write of everything pending, an alarm, the
  // finish) and builds the write into response_.
  Action Next() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Run(Action action);
  void ArmAlarm(std::chrono::steady_clock::time_point due)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void OnAlarm(uint64_t generation);
  // A cancelled or broken call: every stream ends, pending messages dropped.
  void AbortAll(const absl::Status& status);

  const std::chrono::milliseconds max_delay_;
  std::vector<Entry> entries_;  // fixed after the constructor

  absl::Mutex mu_;
  std::vector<Pending> pending_ ABSL_GUARDED_BY(mu_);
  // The earliest due time in pending_ (when it is not empty).
  std::chrono::steady_clock::time_point pending_due_ ABSL_GUARDED_BY(mu_);
  // Streams whose message is in the write in flight.
  std::vector<uint32_t> in_flight_ ABSL_GUARDED_BY(mu_);
  // The write in flight: built by Next() when it sets writing_, read by
  // gRPC until OnWriteDone.
  grpc::ByteBuffer response_;
  absl::Status finish_status_;  // set by Next() when it returns kFinish
  int open_entries_ ABSL_GUARDED_BY(mu_) = 0;
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool started_ ABSL_GUARDED_BY(mu_) = false;  // the constructor is done
  // AbortAll is walking the entries: no write or finish meanwhile.
  bool aborting_ ABSL_GUARDED_BY(mu_) = false;
  std::optional<absl::Status> abort_ ABSL_GUARDED_BY(mu_);
  bool finish_called_ ABSL_GUARDED_BY(mu_) = false;
  bool done_ ABSL_GUARDED_BY(mu_) = false;
  // The alarm set at the due time of the oldest pending message; replacing
  // it cancels the one before, whose callback still runs (fired false).
  std::unique_ptr<grpc::Alarm> alarm_ ABSL_GUARDED_BY(mu_);
  std::chrono::steady_clock::time_point alarm_at_ ABSL_GUARDED_BY(mu_);
  uint64_t alarm_generation_ ABSL_GUARDED_BY(mu_) = 0;
  bool alarm_armed_ ABSL_GUARDED_BY(mu_) = false;
  int alarm_callbacks_due_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_SUBSCRIBE_MANY_REACTOR_H_
