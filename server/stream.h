// Stream: one live published stream: its description (name, skeleton,
// rate), its rate tiers (the publisher's ladder or the server default, plus
// tiers created at a subscriber's exact target up to a bound) and the
// validation of its frames. Ingest() encodes a batch in every tier on the
// caller's thread and fans the packets out; nothing waits on a subscriber.
//
// Thread-safety: Ingest() is called by the publisher, one call at a time;
// everything else may be called from any thread. Lock order: the Stream's
// mutex before a Tier's.
#ifndef MOCAST_SERVER_STREAM_H_
#define MOCAST_SERVER_STREAM_H_

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "proto/convert.h"
#include "server/latency_histogram.h"
#include "server/stream_stats.h"
#include "server/subscriber.h"
#include "server/tier.h"

namespace mocast::server {

struct StreamOptions {
  // The ladder of a publisher that names none, bit/s.
  std::vector<double> default_tiers_bps = {1000, 4000, 16000};
  // Most tiers a stream may have, its ladder included.
  int max_tiers = 4;
  TierOptions tier;
  // This node's name in a cluster (--node), every local stream's origin;
  // empty outside a cluster.
  std::string node;
};

// A tier of a relayed stream: its rate and its packets' codec header.
struct RelayedTierSpec {
  double bitrate_bps = 0;
  codec::StreamHeader header;
};

class Stream {
 public:
  // Called once, by the first End(), after the subscribers were ended.
  using EndCallback = std::function<void(const absl::Status&)>;

  // InvalidArgument when the ladder (the publisher's, or the default) has
  // more than options.max_tiers distinct rates, or from Tier::Create.
  static absl::StatusOr<std::shared_ptr<Stream>> Create(
      proto::StreamDescription description, const StreamOptions& options,
      EndCallback on_end = nullptr);

  // A proxy of a stream published at node `origin_node` of the cluster
  // (server/cluster/): its tiers are relayed (Tier::CreateRelayed), fed by
  // the cluster relay through FindTier()->Forward(); Ingest() refuses.
  // `request_intra(bitrate)` asks the origin for an intra packet of that
  // tier (Tier::CreateRelayed's contract). InvalidArgument for no tier or
  // more than options.max_tiers, and from Tier::CreateRelayed.
  static absl::StatusOr<std::shared_ptr<Stream>> CreateRelayed(
      proto::StreamDescription description, const StreamOptions& options,
      std::string origin_node, const std::vector<RelayedTierSpec>& tiers,
      std::function<void(double bitrate_bps)> request_intra,
      EndCallback on_end = nullptr);

  Stream(const Stream&) = delete;
  Stream& operator=(const Stream&) = delete;

  const std::string& name() const { return description_->name; }
  const std::shared_ptr<const proto::StreamDescription>& description() const {
    return description_;
  }
  // Groups of the skeleton that have channels.
  codec::GroupMask groups() const { return groups_; }

  bool relayed() const { return relayed_; }
  const std::string& origin_node() const { return origin_node_; }
  // The tier of exactly that rate, or null.
  std::shared_ptr<Tier> FindTier(double bitrate_bps) const;
  // Every tier, ascending rate.
  std::vector<std::shared_ptr<Tier>> Tiers() const;
  // A relayed stream: adds a tier the origin has created since (nothing if
  // one of that rate exists). InvalidArgument as CreateRelayed.
  absl::Status AddRelayedTier(const RelayedTierSpec& spec);
  // A relayed stream: the origin's statistics (frames ingested, each tier's
  // rate and quality, matched by rate), reported by Stats().
  void SetOriginStats(const StreamStats& stats);
  // A relayed stream: the origin's count of frames ingested (its beat).
  void SetOriginFramesIngested(uint64_t frames) {
    frames_ingested_.store(frames);
  }
  uint64_t frames_ingested() const { return frames_ingested_.load(); }
  // A relayed stream: called (without locks, must not block) whenever
  // Stats() is read, so that the relay fetches the origin's while they are.
  void SetStatsReadHook(std::function<void()> hook);

  // Validates the sequence numbers (strictly increasing, within the batch
  // and after the previous batch), then encodes and fans out. InvalidArgument
  // naming the frame for a sequence that does not increase; once the stream
  // has ended, the status it ended with (FailedPrecondition if that was OK).
  // Nothing is ingested on error.
  absl::Status Ingest(const FrameBatch& batch);

  // Joins `subscriber` to a tier: target 0 takes the highest; a tier at
  // exactly the target is taken; otherwise a new tier at the target is
  // created while the stream has fewer than max_tiers (never in a relayed
  // stream); otherwise the highest
  // tier at most the target (the lowest if none is). InvalidArgument when
  // none of the requested groups has channels; NotFound once the stream has
  // ended; ResourceExhausted (naming --max-subscribers-per-stream) when
  // the stream has `max_subscribers` already (0: no limit). OK also when the
  // subscriber's call was already over.
  absl::Status AddSubscriber(const std::shared_ptr<Subscriber>& subscriber,
                             int max_subscribers = 0);
  // Subscribers of every tier.
  int num_subscribers() const;

  // Ends the stream: every subscriber gets its queued messages, then
  // `status` (a subscriber that cancels drops its queue). Later calls do
  // nothing.
  void End(const absl::Status& status);
  bool ended() const;
  // The status End() gave; nullopt while live.
  std::optional<absl::Status> end_status() const;

  // When the last frame was ingested (the creation until then).
  std::chrono::steady_clock::time_point last_frame_time() const {
    return std::chrono::steady_clock::time_point(
        std::chrono::steady_clock::duration(last_frame_ticks_.load()));
  }

  // Every tier's Tier::RefreshReport().
  void RefreshStats();
  // Tier::Stats(freshness) of every tier.
  StreamStats Stats(StatsFreshness freshness = StatsFreshness::kCached) const;
  // Changes whenever a tier or a subscriber is added or removed.
  uint64_t version() const { return version_->load(); }

 private:
  Stream(std::shared_ptr<const proto::StreamDescription> description,
         const StreamOptions& options, EndCallback on_end);

  absl::StatusOr<std::shared_ptr<Tier>> NewRelayedTier(
      const RelayedTierSpec& spec) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  int NumSubscribersLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  absl::StatusOr<std::shared_ptr<Tier>> NewTier(double bitrate_bps)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const std::shared_ptr<const proto::StreamDescription> description_;
  const StreamOptions options_;
  const codec::GroupMask groups_;
  const std::shared_ptr<LatencyHistogram> send_latency_;
  const std::shared_ptr<std::atomic<uint64_t>> version_;
  std::atomic<uint64_t> frames_ingested_{0};
  std::atomic<std::chrono::steady_clock::rep> last_frame_ticks_;
  // Set once, by CreateRelayed.
  bool relayed_ = false;
  std::string origin_node_;
  std::function<void(double)> request_intra_;

  // Used by Ingest() only.
  std::optional<uint64_t> last_sequence_;

  mutable absl::Mutex mu_;
  std::vector<std::shared_ptr<Tier>> tiers_ ABSL_GUARDED_BY(mu_);  // ascending
  std::optional<absl::Status> end_status_ ABSL_GUARDED_BY(mu_);
  EndCallback on_end_ ABSL_GUARDED_BY(mu_);
  std::function<void()> stats_read_hook_ ABSL_GUARDED_BY(mu_);
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STREAM_H_
