// WatchStatsReactor: the state of one WatchStats call: its StatsWatcher,
// which the stats ticker feeds, and the one message being written. It is the
// watcher's sink (server/stats_watcher.h).
//
// Deletes itself in OnDone().
#ifndef MOCAST_SERVER_WATCH_STATS_REACTOR_H_
#define MOCAST_SERVER_WATCH_STATS_REACTOR_H_

#include <memory>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/stats_ticker.h"
#include "server/stats_watcher.h"
#include "server/stream_hub.h"

namespace mocast::server {

class WatchStatsReactor final
    : public grpc::ServerWriteReactor<v1::StreamStats>,
      public StatsSink {
 public:
  // `hub` and `ticker` outlive the call.
  WatchStatsReactor(const StreamHub* hub, StatsTicker* ticker,
                    const v1::WatchStatsRequest& request);

  // StatsSink.
  void WriteStats(const StreamStats& stats) override;
  void FinishCall(const absl::Status& status) override;

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  std::shared_ptr<StatsWatcher> watcher_;  // null if the request failed
  v1::StreamStats response_;               // the write in flight
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_WATCH_STATS_REACTOR_H_
