// StatsTicker: the one thread behind WatchStats. Every period it gives each
// registered watcher its stream's statistics when the watcher's interval has
// passed or the stream's tiers or subscribers changed, and ends watchers
// whose stream has ended (OK) or whose call is over. Before that, a tick
// runs `refresh` (the server's: every stream's Stream::RefreshStats) once
// per `refresh_period`, so that the statistics' quality reports are
// computed here, at a bounded rate, and not on the threads that read them
// (a metrics scrape, a unary call, each watcher).
//
// Thread-safe; Add() never waits for a tick.
#ifndef MOCAST_SERVER_STATS_TICKER_H_
#define MOCAST_SERVER_STATS_TICKER_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/stats_watcher.h"

namespace mocast::server {

class StatsTicker {
 public:
  explicit StatsTicker(absl::Duration period = absl::Milliseconds(100),
                       std::function<void()> refresh = nullptr,
                       absl::Duration refresh_period = absl::Milliseconds(500));
  // Stop()s.
  ~StatsTicker();

  StatsTicker(const StatsTicker&) = delete;
  StatsTicker& operator=(const StatsTicker&) = delete;

  // Starts the thread (once).
  void Start();
  // The watcher gets its first statistics at the next tick. Unavailable
  // after Stop().
  absl::Status Add(std::shared_ptr<StatsWatcher> watcher);
  // Ends every watcher with UNAVAILABLE and joins the thread. Idempotent.
  void Stop();

 private:
  struct Entry {
    std::shared_ptr<StatsWatcher> watcher;
    absl::Time next_due = absl::InfinitePast();
    uint64_t last_version = 0;
  };

  void Run();
  void Tick(absl::Time now);

  const absl::Duration period_;
  const std::function<void()> refresh_;
  const absl::Duration refresh_period_;
  absl::Mutex mu_;
  std::vector<std::shared_ptr<StatsWatcher>> added_ ABSL_GUARDED_BY(mu_);
  bool stopped_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
  // The ticker thread's.
  std::vector<Entry> entries_;
  absl::Time next_refresh_ = absl::InfinitePast();
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STATS_TICKER_H_
