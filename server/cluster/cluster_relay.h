// ClusterRelay: joins a node's stream hub to the other nodes of a cluster
// over NATS. The hub knows none of it: the relay is its StreamDirectory and
// one more subscriber of its streams.
//
// Local streams (a publisher at this node): Claim() takes the stream's name
// in the directory, a JetStream key-value bucket, with a lease renewed while
// the stream lives (a second publisher elsewhere gets AlreadyExists; a name
// whose origin stopped beating may be taken over at once). The relay joins
// every tier of the stream as a subscriber of all groups, encoded, and
// publishes each packet on mocast.tier.<key>.<tier>; it beats on
// mocast.beat.<key> and answers intra requests (mocast.intra.<key>.<tier>,
// served by the tier under --min-intra-gap) and stats requests
// (mocast.stats.<key>).
//
// Remote streams: the first beat of a stream published elsewhere makes a
// proxy in the hub (StreamHub::CreateRelayedStream) with the origin's tiers.
// A tier's subject is subscribed while the tier has a local subscriber, so
// one copy of a tier crosses to a node whatever the number of its
// subscribers; its packets go to the tier's Forward() unchanged. A joiner
// asks the origin for an intra packet by request/reply. The proxy's stats
// are the origin's, fetched while someone reads them. A proxy ends with the
// origin's status when the stream ends there, or UNAVAILABLE once the origin
// has not beaten for origin_timeout_s.
//
// Losing NATS: local streams go on; remote ones end after the timeout;
// connected() turns false (the health service "mocast.cluster" and the gauge
// mocast_cluster_connected say so) until nats.c has reconnected.
//
// Thread-safe. One worker thread does the blocking NATS calls (directory,
// requests); NATS' delivery threads fan packets out. The hub must outlive
// the relay; Stop() before the hub is destroyed.
#ifndef MOCAST_SERVER_CLUSTER_CLUSTER_RELAY_H_
#define MOCAST_SERVER_CLUSTER_CLUSTER_RELAY_H_

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "nats/nats.h"
#include "prometheus/collectable.h"
#include "prometheus/metric_family.h"
#include "server/cluster/cluster_options.h"
#include "server/stream_directory.h"
#include "server/stream_hub.h"

namespace mocast::server::cluster {

class RelayTap;
struct TierFeed;

// What the relay has moved, since it started.
struct ClusterCounters {
  bool connected = false;
  uint64_t in_bytes = 0;  // NATS payload bytes received (natsStatistics)
  uint64_t out_bytes = 0;
  uint64_t in_msgs = 0;
  uint64_t out_msgs = 0;
  uint64_t reconnects = 0;
  uint64_t packet_bytes_received = 0;   // of tier packets, this node's proxies
  uint64_t packet_bytes_published = 0;  // of tier packets, this node's streams
  int remote_streams = 0;
  int remote_tiers_subscribed = 0;
};

class ClusterRelay final : public StreamDirectory,
                           public prometheus::Collectable {
 public:
  // Connects (or keeps trying in the background: nats.c retries a server
  // that is down) and starts the worker. InvalidArgument for bad options
  // or files nats.c refuses (creds, CA).
  static absl::StatusOr<std::shared_ptr<ClusterRelay>> Start(
      const ClusterOptions& options, StreamHub* hub);

  // Stop()s.
  ~ClusterRelay() override;

  ClusterRelay(const ClusterRelay&) = delete;
  ClusterRelay& operator=(const ClusterRelay&) = delete;

  // Publishes the last beat of every local stream still claimed, releases
  // their names, and closes the connection. Idempotent.
  void Stop();

  const ClusterOptions& options() const { return options_; }
  bool connected() const { return connected_.load(); }
  // Called (from a NATS thread) whenever connected() changes; set before
  // the first change matters (it is also called once at once).
  void SetConnectionListener(std::function<void(bool)> listener);
  ClusterCounters Counters() const;

  // StreamDirectory.
  // The claim's id is its lease.
  absl::StatusOr<std::string> Claim(
      const proto::StreamDescription& description) override;
  void Opened(const std::shared_ptr<Stream>& stream,
              const std::string& claim) override;
  void Release(const std::string& name, const std::string& claim,
               const absl::Status& status) override;

  // prometheus::Collectable: mocast_cluster_connected and the counters.
  std::vector<prometheus::MetricFamily> Collect() const override;

 private:
  // A stream published at this node.
  struct Local {
    std::string key;
    std::string lease;
    std::string entry;  // the serialized DirectoryEntry
    uint64_t revision = 0;
    std::weak_ptr<Stream> stream;
    std::vector<std::shared_ptr<RelayTap>> taps;  // one per tier
    uint64_t tiers_version = ~uint64_t{0};
    natsSubscription* intra_sub = nullptr;
    natsSubscription* stats_sub = nullptr;
    absl::Time renewed;
  };
  // A stream published elsewhere, and its proxy in the hub.
  struct Proxy {
    std::string name;
    std::string lease;
    std::string origin;
    std::shared_ptr<Stream> stream;
    absl::Time last_beat;
    std::vector<double> rates;  // the origin's tiers, last beat
    std::map<double, natsSubscription*> subscribed;
    std::map<double, std::shared_ptr<TierFeed>> feeds;
    absl::Time stats_read;     // someone read the stats
    absl::Time stats_fetched;  // the last fetch from the origin
  };

  ClusterRelay(ClusterOptions options, StreamHub* hub);

  absl::Status Connect();
  void Run();
  void Post(std::function<void()> task);
  // The worker's periodic chores.
  void Beat();
  void RenewLeases();
  void CheckOrigins();
  void SyncInterest();
  void RefreshStats();
  void TapNewTiers();
  // Worker tasks.
  void Discover(const std::string& key, const std::string& lease);
  void AskIntra(const std::string& key, double bitrate_bps);
  void FetchStats(const std::string& key);
  void EndProxy(const std::string& key, const absl::Status& status,
                bool origin_dead);
  // Releases the local stream of that name if it is that claim's.
  void ReleaseLocal(const std::string& name, const std::string& claim,
                    const absl::Status& status);
  // Its last beat, its subscriptions closed, and its key deleted if asked
  // and still its own.
  void EndLocal(const Local& local, const absl::Status& status,
                bool delete_key);
  void OpenDirectory();

  // NATS callbacks.
  static void OnBeat(natsConnection* nc, natsSubscription* sub, natsMsg* msg,
                     void* closure);
  static void OnIntraRequest(natsConnection* nc, natsSubscription* sub,
                             natsMsg* msg, void* closure);
  static void OnStatsRequest(natsConnection* nc, natsSubscription* sub,
                             natsMsg* msg, void* closure);
  static void OnPacket(natsConnection* nc, natsSubscription* sub, natsMsg* msg,
                       void* closure);
  static void OnDisconnected(natsConnection* nc, void* closure);
  static void OnReconnected(natsConnection* nc, void* closure);

  void SetConnected(bool connected);
  void Publish(const std::string& subject, const std::string& data);
  void CountPublishedPacket(size_t bytes);

  friend class RelayTap;

  const ClusterOptions options_;
  StreamHub* const hub_;
  natsOptions* nats_options_ = nullptr;
  natsConnection* nc_ = nullptr;
  natsSubscription* beat_sub_ = nullptr;
  std::atomic<bool> connected_{false};
  std::atomic<uint64_t> packet_bytes_received_{0};
  std::atomic<uint64_t> packet_bytes_published_{0};

  absl::Mutex listener_mu_;
  std::function<void(bool)> listener_ ABSL_GUARDED_BY(listener_mu_);

  // The directory; opened by the worker once JetStream answers.
  absl::Mutex kv_mu_;
  jsCtx* js_ ABSL_GUARDED_BY(kv_mu_) = nullptr;
  kvStore* kv_ ABSL_GUARDED_BY(kv_mu_) = nullptr;

  mutable absl::Mutex mu_ ABSL_ACQUIRED_AFTER(kv_mu_);
  std::map<std::string, Local> locals_ ABSL_GUARDED_BY(mu_);   // by name
  std::map<std::string, Proxy> proxies_ ABSL_GUARDED_BY(mu_);  // by key
  std::set<std::string> discovering_ ABSL_GUARDED_BY(mu_);     // keys
  std::set<std::string> dead_leases_ ABSL_GUARDED_BY(mu_);
  // Feeds of unsubscribed tiers: NATS may still be in their callbacks.
  std::vector<std::shared_ptr<TierFeed>> retired_feeds_ ABSL_GUARDED_BY(mu_);

  absl::Mutex tasks_mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(tasks_mu_);
  bool stopping_ ABSL_GUARDED_BY(tasks_mu_) = false;
  std::thread worker_;
  std::atomic<bool> stopped_{false};
};

// The key of a stream in the directory and in subjects: its name in hex
// (names may hold any printable character; subjects and keys may not).
std::string StreamKey(const std::string& name);
// A tier in subjects: its rate with '.' as '_' ("4000", "2500_5").
std::string TierToken(double bitrate_bps);

}  // namespace mocast::server::cluster

#endif  // MOCAST_SERVER_CLUSTER_CLUSTER_RELAY_H_
