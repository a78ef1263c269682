// StreamHub: the server's streams by name, and the subscriptions waiting for
// a stream to appear. A publisher creates its stream (one live publisher per
// name) and ends it; a subscriber joins a live stream (or waits for it); the
// hub's Shutdown() ends every subscription with UNAVAILABLE.
//
// Plain C++: the gRPC service is a thin adapter over it. Thread-safe. Lock
// order: the hub's mutex before a Stream's; subscriptions are attached and
// ended with the hub's mutex released.
#ifndef MOCAST_SERVER_STREAM_HUB_H_
#define MOCAST_SERVER_STREAM_HUB_H_

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "proto/convert.h"
#include "server/limits.h"
#include "server/rejections.h"
#include "server/stream.h"
#include "server/stream_directory.h"
#include "server/subscriber.h"

namespace mocast::server {

struct HubOptions {
  StreamOptions stream;
  // Most live streams (bounds the metrics' label sets too).
  int max_streams = 64;
  // Most subscriptions waiting for a stream that does not exist yet.
  int max_waiting = 1024;
  Limits limits;
};

class StreamHub {
 public:
  explicit StreamHub(HubOptions options);

  StreamHub(const StreamHub&) = delete;
  StreamHub& operator=(const StreamHub&) = delete;

  const HubOptions& options() const { return options_; }
  // What the hub and the service refused; counted by both.
  Rejections& rejections() { return rejections_; }
  const Rejections& rejections() const { return rejections_; }

  // ResourceExhausted naming the flag when `joints` or `channels` pass
  // limits.max_joints / max_channels (counted); checked before a header is
  // converted, so that a huge skeleton costs nothing.
  absl::Status CheckSkeletonSize(absl::string_view stream, int joints,
                                 int channels);

  // Registers a new stream and attaches the subscriptions waiting for its
  // name. AlreadyExists if a live stream has the name; ResourceExhausted at
  // max_streams or past limits.max_joints / max_channels; Unavailable after
  // Shutdown(); the errors of Stream::Create. `on_end` as Stream::Create's.
  absl::StatusOr<std::shared_ptr<Stream>> CreateStream(
      proto::StreamDescription description,
      Stream::EndCallback on_end = nullptr);

  // In a cluster: local streams claim their names in `directory` (which
  // must outlive the hub) before they open, and a relayed stream of the
  // name is replaced once the claim succeeds. Set before the first stream.
  void SetDirectory(StreamDirectory* directory);

  // Registers a proxy of a stream published at another node
  // (Stream::CreateRelayed), attaching the subscriptions waiting for its
  // name. AlreadyExists if a stream has the name; Unavailable after
  // Shutdown(); the errors of Stream::CreateRelayed.
  absl::StatusOr<std::shared_ptr<Stream>> CreateRelayedStream(
      proto::StreamDescription description, std::string origin_node,
      const std::vector<RelayedTierSpec>& tiers,
      std::function<void(double bitrate_bps)> request_intra);

  // Unregisters `stream` (its name is free again at once) and ends it with
  // `status` for its subscribers.
  void EndStream(const std::shared_ptr<Stream>& stream,
                 const absl::Status& status);

  // Joins the subscription to its stream, or queues it until the stream
  // appears (options().wait_for_stream). InvalidArgument for a target that
  // is not finite and non-negative and the errors of Stream::AddSubscriber;
  // NotFound for an unknown stream; ResourceExhausted when too many wait
  // or past limits.max_subscribers(_per_stream); Unavailable after
  // Shutdown().
  absl::Status Subscribe(const std::shared_ptr<Subscriber>& subscriber);

  // The live stream of that name, or null.
  std::shared_ptr<Stream> Find(const std::string& name) const;
  // Every live stream, by name.
  std::vector<std::shared_ptr<Stream>> Streams() const;

  // Ends (RESOURCE_EXHAUSTED naming --publisher-idle-timeout) every stream
  // that has ingested no frame for limits.publisher_idle_timeout_s before
  // `now`; the number ended. Nothing while the timeout is 0.
  int EndIdleStreams(std::chrono::steady_clock::time_point now);

  // Ends every stream with UNAVAILABLE after each subscriber's queued
  // messages (Stream::End), and every waiting subscription; later
  // publishers and subscribers get UNAVAILABLE. Idempotent.
  void Shutdown();
  bool shut_down() const;

 private:
  void RemoveWaiter(const Subscriber* subscriber);
  // Registers the stream `create` makes under the lock, replacing a
  // relayed stream of the name when `replace_relayed`; attaches waiters.
  absl::StatusOr<std::shared_ptr<Stream>> Register(
      const std::string& name, bool replace_relayed,
      const std::function<absl::StatusOr<std::shared_ptr<Stream>>()>& create);

  const HubOptions options_;
  Rejections rejections_;
  mutable absl::Mutex mu_;
  std::map<std::string, std::shared_ptr<Stream>> streams_ ABSL_GUARDED_BY(mu_);
  std::multimap<std::string, std::shared_ptr<Subscriber>> waiting_
      ABSL_GUARDED_BY(mu_);
  bool shut_down_ ABSL_GUARDED_BY(mu_) = false;
  StreamDirectory* directory_ = nullptr;
  // Subscriptions past the --max-subscribers check and not yet in a tier.
  int joining_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STREAM_HUB_H_
