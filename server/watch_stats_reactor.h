// WatchStatsReactor: the state of one WatchStats call: its StatsWatcher,
// which the stats ticker feeds, and the one message being written. It is the
// watcher's sink (server/stats_watcher.h). With a CallAuth, a reload that
// withdraws the token's right ends the call.
//
// Deletes itself in OnDone().
#ifndef MOCAST_SERVER_WATCH_STATS_REACTOR_H_
#define MOCAST_SERVER_WATCH_STATS_REACTOR_H_

#include <memory>

#include "absl/status/status.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "server/authorizer.h"
#include "server/stats_ticker.h"
#include "server/stats_watcher.h"
#include "server/stream_hub.h"

namespace mocast::server {

class WatchStatsReactor final
    : public grpc::ServerWriteReactor<v1::StreamStats>,
      public StatsSink {
 public:
  // `hub` and `ticker` outlive the call; `auth` null: auth is off.
  WatchStatsReactor(const StreamHub* hub, StatsTicker* ticker,
                    const v1::WatchStatsRequest& request,
                    std::unique_ptr<CallAuth> auth = nullptr);

  // StatsSink.
  void WriteStats(const StreamStats& stats) override;
  void FinishCall(const absl::Status& status) override;

  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override;

 private:
  std::shared_ptr<StatsWatcher> watcher_;  // null if the request failed
  v1::StreamStats response_;               // the write in flight
  const std::unique_ptr<CallAuth> auth_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_WATCH_STATS_REACTOR_H_
