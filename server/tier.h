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
// A relayed tier (CreateRelayed) is a proxy's: its packets come already
// encoded from the tier of the same rate at the stream's origin node
// (server/cluster/), through Forward(); it has no encoder and no meter, asks
// the origin for intra packets through a callback, decodes only for its
// decoded-delivery members, and reports the origin's statistics.
//
// Stats() reads the quality report that the last RefreshReport() computed
// (the stats ticker's thread calls it twice a second), so that a cheap
// reader (a metrics scrape on civetweb's small thread stack) does no solve
// of the quality meter's filter; StatsFreshness::kCurrent computes it now.
//
// Thread-safety: Encode() (or Forward()) is called by one thread at a time;
// everything else may be called from any thread. Lock order: a Tier's
// mutex before a Subscriber's; sink calls are made with no lock held.
#ifndef MOCAST_SERVER_TIER_H_
#define MOCAST_SERVER_TIER_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/types/span.h"
#include "codec/stream_decoder.h"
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
  // Seconds between periodic intra frames; 0: none, intra frames only where
  // asked for (the first packet, joins, skips).
  double intra_interval_s = 0;
  // Least stream time between two intra frames asked for by joiners or
  // skipping subscribers.
  double min_intra_gap_s = 0.25;
  // The encoders' rate buffer (codec::EncoderConfig::rate_buffer_s).
  double rate_buffer_s = 2.0;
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

// One packet of a relayed tier, all the tier's groups, as the origin sent it.
struct RelayedPacket {
  std::string data;  // the codec packet
  bool intra = false;
  std::vector<uint64_t> sequences;        // one per frame
  std::vector<int64_t> capture_times_us;  // one per frame
  std::chrono::steady_clock::time_point received;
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

  // A proxy's tier of rate `bitrate_bps` whose packets (codec stream header
  // `header`, every group) come through Forward(). `request_intra` asks the
  // origin for an intra packet; it is called with the tier's lock held and
  // must not block or call back into the tier. InvalidArgument for a header
  // whose decoder cannot be made.
  static absl::StatusOr<std::shared_ptr<Tier>> CreateRelayed(
      std::shared_ptr<const proto::StreamDescription> stream,
      double bitrate_bps, const codec::StreamHeader& header,
      const TierOptions& options,
      std::shared_ptr<LatencyHistogram> send_latency,
      std::shared_ptr<std::atomic<uint64_t>> version,
      std::function<void()> request_intra);

  Tier(const Tier&) = delete;
  Tier& operator=(const Tier&) = delete;

  double bitrate_bps() const { return bitrate_bps_; }
  // Groups with channels that the tier's packets carry.
  codec::GroupMask groups() const { return header_.groups; }

  // Encodes the batch, measures it and fans the packets out.
  absl::Status Encode(const FrameBatch& batch);

  bool relayed() const { return encoder_ == nullptr; }
  // The codec stream header of the tier's packets, every group.
  const codec::StreamHeader& header() const { return header_; }
  // A relayed tier: fans out a packet from the origin (decoding it first
  // while a member takes decoded frames). DataLoss for a packet the decoder
  // rejects (its encoded members still get it).
  absl::Status Forward(const RelayedPacket& packet);
  // A relayed tier: the origin's measures (rate, quality, skipped frames),
  // which Stats() reports with this node's subscribers and sent counts.
  void SetOriginStats(const TierStats& stats);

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
  // (kCurrent, which refreshes the report). A relayed tier's rate and
  // quality are the origin's.
  TierStats Stats(StatsFreshness freshness = StatsFreshness::kCached) const;
  // Subscribers but the cluster relay (SubscribeOptions::relay).
  int num_subscribers() const;

  // Asks the encoder for an intra packet (served at most one per
  // min_intra_gap_s); a relayed tier asks its origin.
  void RequestIntra() {
    if (request_intra_) {
      request_intra_();
    } else {
      intra_requests_.fetch_add(1, std::memory_order_relaxed);
    }
  }

 private:
  struct Member {
    std::shared_ptr<Subscriber> subscriber;
    codec::GroupMask groups;
    DeliveryFormat format;
    int max_delay_ms;
  };

  Tier(std::shared_ptr<const proto::StreamDescription> stream,
       double bitrate_bps, const TierOptions& options,
       codec::StreamHeader header,
       std::unique_ptr<codec::StreamEncoder> encoder,
       metrics::QualityMeter meter,
       std::shared_ptr<LatencyHistogram> send_latency,
       std::shared_ptr<std::atomic<uint64_t>> version,
       std::function<void()> request_intra = nullptr);

  // A packet as FanOut() serves it; `frames` (the decoded frames) may be
  // null, and its decoded-delivery members then get nothing.
  struct Outgoing {
    const std::string& bytes;
    bool intra;
    const motion::FrameMatrix* frames;
    absl::Span<const uint64_t> sequences;
    absl::Span<const int64_t> capture_times_us;
    std::chrono::steady_clock::time_point received;
  };

  absl::Status FanOut(const std::vector<Member>& members,
                      const Outgoing& packet);
  int CountSubscribersLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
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
  // Relayed tiers only (null otherwise).
  const std::function<void()> request_intra_;

  // Used by Encode() only.
  std::unique_ptr<codec::StreamEncoder> encoder_;
  std::vector<codec::EncodedPacket> packets_;  // scratch
  uint64_t intra_requests_served_ = 0;
  int64_t last_intra_frame_;
  // Encoder frame index of the current batch's first row.
  int64_t batch_first_frame_ = 0;
  std::string encoder_warning_;  // the encoder's last rate_warning()
  // Used by Forward() only: the relayed tier's decoder and its output.
  std::unique_ptr<codec::StreamDecoder> decoder_;
  motion::FrameMatrix decoded_;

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
  std::optional<TierStats> origin_stats_ ABSL_GUARDED_BY(mu_);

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
