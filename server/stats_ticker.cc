#include "server/stats_ticker.h"

#include <utility>

#include "absl/time/clock.h"

namespace mocast::server {

StatsTicker::StatsTicker(absl::Duration period, std::function<void()> refresh,
                         absl::Duration refresh_period)
    : period_(period),
      refresh_(std::move(refresh)),
      refresh_period_(refresh_period) {}

StatsTicker::~StatsTicker() { Stop(); }

void StatsTicker::Start() {
  absl::MutexLock lock(&mu_);
  if (thread_.joinable() || stopped_) return;
  thread_ = std::thread([this] { Run(); });
}

absl::Status StatsTicker::Add(std::shared_ptr<StatsWatcher> watcher) {
  absl::MutexLock lock(&mu_);
  if (stopped_) return absl::UnavailableError("the server is shutting down");
  added_.push_back(std::move(watcher));
  return absl::OkStatus();
}

void StatsTicker::Stop() {
  std::vector<std::shared_ptr<StatsWatcher>> added;
  {
    absl::MutexLock lock(&mu_);
    if (stopped_ && !thread_.joinable()) return;
    stopped_ = true;
    added.swap(added_);
  }
  if (thread_.joinable()) thread_.join();
  const absl::Status status =
      absl::UnavailableError("the server is shutting down");
  for (const auto& watcher : added) watcher->End(status);
  for (const Entry& entry : entries_) entry.watcher->End(status);
  entries_.clear();
}

void StatsTicker::Run() {
  while (true) {
    std::vector<std::shared_ptr<StatsWatcher>> added;
    {
      absl::MutexLock lock(&mu_);
      // Wakes early only to stop.
      mu_.AwaitWithTimeout(absl::Condition(&stopped_), period_);
      if (stopped_) return;
      added.swap(added_);
    }
    for (auto& watcher : added) entries_.push_back({std::move(watcher)});
    Tick(absl::Now());
  }
}

void StatsTicker::Tick(absl::Time now) {
  if (refresh_ != nullptr && now >= next_refresh_) {
    next_refresh_ = now + refresh_period_;
    refresh_();
  }
  std::vector<Entry> kept;
  for (Entry& entry : entries_) {
    StatsWatcher& watcher = *entry.watcher;
    if (watcher.done()) continue;
    if (watcher.stream()->ended()) {
      watcher.End(absl::OkStatus());
      continue;
    }
    const uint64_t version = watcher.stream()->version();
    if (now >= entry.next_due || version != entry.last_version) {
      entry.next_due = now + watcher.interval();
      entry.last_version = version;
      watcher.Offer(watcher.stream()->Stats());
    }
    kept.push_back(std::move(entry));
  }
  entries_ = std::move(kept);
}

}  // namespace mocast::server
