// StatsWatcher: one WatchStats call's state between the stats ticker and the
// RPC that writes it: the latest statistics not yet written (a newer one
// replaces it: a slow watcher gets fewer, fresher messages) and the write
// state machine that keeps at most one write in flight.
//
// Thread-safe. The sink must stay alive until OnDone(), after which the
// watcher never calls it again; sink calls are made with no lock held.
#ifndef MOCAST_SERVER_STATS_WATCHER_H_
#define MOCAST_SERVER_STATS_WATCHER_H_

#include <memory>
#include <optional>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/stream.h"
#include "server/stream_stats.h"

namespace mocast::server {

// The writing end of a WatchStats call: the service's reactor.
class StatsSink {
 public:
  virtual ~StatsSink() = default;
  // Starts writing `stats`; called again only after OnWriteDone.
  virtual void WriteStats(const StreamStats& stats) = 0;
  // Ends the call. Called once, with no write in flight.
  virtual void FinishCall(const absl::Status& status) = 0;
};

class StatsWatcher {
 public:
  StatsWatcher(std::shared_ptr<Stream> stream, absl::Duration interval,
               StatsSink* sink);

  StatsWatcher(const StatsWatcher&) = delete;
  StatsWatcher& operator=(const StatsWatcher&) = delete;

  const std::shared_ptr<Stream>& stream() const { return stream_; }
  absl::Duration interval() const { return interval_; }

  // Writes `stats` now, or when the write in flight is done.
  void Offer(StreamStats stats);
  // Drops what is pending and ends the call with `status` (the first End
  // wins).
  void End(const absl::Status& status);
  // True once the call is finishing or over.
  bool done() const;

  // The RPC's reactions.
  void OnWriteDone(bool ok);
  void OnCancel();
  void OnDone();

 private:
  void Kick();

  const std::shared_ptr<Stream> stream_;
  const absl::Duration interval_;
  mutable absl::Mutex mu_;
  StatsSink* sink_ ABSL_GUARDED_BY(mu_);
  std::optional<StreamStats> pending_ ABSL_GUARDED_BY(mu_);
  std::optional<StreamStats> in_flight_ ABSL_GUARDED_BY(mu_);
  std::optional<absl::Status> final_status_ ABSL_GUARDED_BY(mu_);
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool finish_called_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STATS_WATCHER_H_
