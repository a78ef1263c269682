// Tier: one rate tier of a stream: its encoder (low-delay mode, at the
// tier's target), the quality meter fed with the encoder's reconstruction
// against the original, and its subscribers. Every subscriber of a tier
// gets the same packets, restricted to its groups (codec::SelectGroups),
// each (group set, format) built once per packet and shared.
//
// A subscriber starts at an intra packet: joining asks the encoder for one,
// at most one extra intra frame per `min_intra_gap_s` of stream time.
//
// Batched delivery (SubscribeOptions::max_delay_ms): a subscriber holds its
// packets until the oldest is due; the tier keeps one alarm (grpc::Alarm, on
// gRPC's executor, no thread of its own) set at the next packet's due time
// for each max_delay_ms its members ask, and kicks its batching members
// when it fires.
//
// Stats() reads the quality report that the last RefreshReport() computed
// (the stats ticker's thread calls it twice a second), so that a cheap
// reader (a metrics scrape on civetweb's small thread stack) does no solve
// of the quality meter's filter; StatsFreshness::kCurrent computes it now.
//
// Thread-safety: Encode() is called by the stream's publisher, one call at a
// time; everything else may be called from any thread. Lock order: a Tier's
// mutex before a Subscriber's; sink calls are made with no lock held.
#ifndef MOCAST_SERVER_TIER_H_
#define MOCAST_SERVER_TIER_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "codec/stream_encoder.h"
#include "grpcpp/alarm.h"
#include "metrics/quality_meter.h"
#include "motion/clip.h"
#include "proto/convert.h"
#include "server/delivery.h"
#include "server/latency_histogram.h"
#include "server/stream_stats.h"
#include "server/subscriber.h"

namespace mocast::server {

struct TierOptions {
  double intra_interval_s = 1.0;
  // Least stream time between two intra frames asked for by joiners or
  // skipping subscribers.
  double min_intra_gap_s = 0.25;
  // A subscriber's queue, in seconds of frames.
  double subscriber_queue_s = 2.0;
  // Sliding window of the quality meter and the measured rate.
  double window_s = 10.0;
};

// Frames of one publish batch: validated values, one row per frame.
struct FrameBatch {
  motion::FrameMatrix values;
  std::vector<uint64_t> sequences;
  std::vector<int64_t> capture_times_us;
  std::chrono::steady_clock::time_point received;

  int num_frames() const { return static_cast<int>(sequences.size()); }
};

class Tier : public std::enable_shared_from_this<Tier> {
 public:
  // `version` is bumped whenever a subscriber joins or leaves. InvalidArgument
  // from the encoder or the meter (a rate that is not positive).
  static absl::StatusOr<std::shared_ptr<Tier>> Create(
      std::shared_ptr<const proto::StreamDescription> stream,
      double bitrate_bps, const TierOptions& options,
      std::shared_ptr<LatencyHistogram> send_latency,
      std::shared_ptr<std::atomic<uint64_t>> version);

  Tier(const Tier&) = delete;
  Tier& operator=(const Tier&) = delete;

  double bitrate_bps() const { return bitrate_bps_; }
  // Groups with channels that the tier's packets carry.
  codec::GroupMask groups() const { return header_.groups; }

  // Encodes the batch, measures it and fans the packets out.
  absl::Status Encode(const FrameBatch& batch);

  // Adds a subscriber for `groups` (non-empty, within groups()); asks for an
  // intra frame. False if the subscriber's call is already over.
  bool AddSubscriber(std::shared_ptr<Subscriber> subscriber,
                     codec::GroupMask groups, DeliveryFormat format);
  void RemoveSubscriber(const Subscriber* subscriber);
  // End() every subscriber (server/subscriber.h).
  void EndSubscribers(const absl::Status& status);

  // Computes the quality meter's report for Stats(), when frames were
  // measured since the last one.
  void RefreshReport();
  // The counters and subscribers now; the quality and frames_measured of
  // the last RefreshReport() (kCached: none before the first) or of now
  // (kCurrent, which refreshes the report).
  TierStats Stats(StatsFreshness freshness = StatsFreshness::kCached) const;
  int num_subscribers() const;

 private:
  struct Member {
    std::shared_ptr<Subscriber> subscriber;
    codec::GroupMask groups;
    DeliveryFormat format;
    int max_delay_ms;
  };

  Tier(std::shared_ptr<const proto::StreamDescription> stream,
       double bitrate_bps, const TierOptions& options,
       std::unique_ptr<codec::StreamEncoder> encoder,
       metrics::QualityMeter meter,
       std::shared_ptr<LatencyHistogram> send_latency,
       std::shared_ptr<std::atomic<uint64_t>> version);

  void RequestIntra() {
    intra_requests_.fetch_add(1, std::memory_order_relaxed);
  }
  // Measures and fans out one packet of the batch.
  absl::Status Deliver(const FrameBatch& batch, codec::EncodedPacket& packet);
  // Batched delivery: kick the batching members at `due`.
  void ScheduleFlush(std::chrono::steady_clock::time_point due);
  void ArmFlush(std::chrono::steady_clock::time_point due)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(flush_mu_);
  void OnFlushAlarm();
  std::shared_ptr<const OutboundPacket> Assemble(
      const FrameBatch& batch, const codec::EncodedPacket& packet,
      int first_row, codec::GroupMask groups, DeliveryFormat format,
      int64_t server_time_us) const;

  const std::shared_ptr<const proto::StreamDescription> stream_;
  const double bitrate_bps_;
  const codec::StreamHeader header_;  // the encoder's, for all groups
  const int64_t min_intra_gap_frames_;
  const int64_t queue_frames_;
  const int64_t window_frames_;
  const std::shared_ptr<DeliveryCounters> counters_;
  const std::shared_ptr<std::atomic<uint64_t>> version_;
  std::atomic<uint64_t> intra_requests_{0};

  // Used by Encode() only.
  std::unique_ptr<codec::StreamEncoder> encoder_;
  std::vector<codec::EncodedPacket> packets_;  // scratch
  uint64_t intra_requests_served_ = 0;
  int64_t last_intra_frame_;
  // Encoder frame index of the current batch's first row.
  int64_t batch_first_frame_ = 0;
  std::string encoder_warning_;  // the encoder's last rate_warning()

  mutable absl::Mutex mu_;
  metrics::QualityMeter meter_ ABSL_GUARDED_BY(mu_);
  // The last RefreshReport()'s (or kCurrent Stats()').
  mutable metrics::QualityReport report_ ABSL_GUARDED_BY(mu_);
  // (frames, bytes) of the packets in the last window.
  std::deque<std::pair<int, size_t>> window_packets_ ABSL_GUARDED_BY(mu_);
  int64_t window_packet_frames_ ABSL_GUARDED_BY(mu_) = 0;
  size_t window_bytes_ ABSL_GUARDED_BY(mu_) = 0;
  std::vector<Member> members_ ABSL_GUARDED_BY(mu_);
  std::string rate_warning_ ABSL_GUARDED_BY(mu_);

  // Batched delivery's flush times, and the alarm set at the first of them.
  absl::Mutex flush_mu_ ABSL_ACQUIRED_AFTER(mu_);
  std::set<std::chrono::steady_clock::time_point> flush_due_
      ABSL_GUARDED_BY(flush_mu_);
  std::unique_ptr<grpc::Alarm> flush_alarm_ ABSL_GUARDED_BY(flush_mu_);
  std::chrono::steady_clock::time_point flush_armed_at_
      ABSL_GUARDED_BY(flush_mu_);
  bool flush_armed_ ABSL_GUARDED_BY(flush_mu_) = false;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_TIER_H_
