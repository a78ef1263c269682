#include "server/stats_watcher.h"

#include <utility>

namespace mocast::server {

StatsWatcher::StatsWatcher(std::shared_ptr<Stream> stream,
                           absl::Duration interval, StatsSink* sink)
    : stream_(std::move(stream)), interval_(interval), sink_(sink) {}

void StatsWatcher::Offer(StreamStats stats) {
  {
    absl::MutexLock lock(&mu_);
    if (final_status_.has_value()) return;
    pending_ = std::move(stats);
  }
  Kick();
}

void StatsWatcher::End(const absl::Status& status) {
  {
    absl::MutexLock lock(&mu_);
    if (!final_status_.has_value()) final_status_ = status;
    pending_.reset();
  }
  Kick();
}

bool StatsWatcher::done() const {
  absl::MutexLock lock(&mu_);
  return final_status_.has_value() || finish_called_ || sink_ == nullptr;
}

void StatsWatcher::Kick() {
  StatsSink* sink = nullptr;
  const StreamStats* stats = nullptr;
  absl::Status finish;
  {
    absl::MutexLock lock(&mu_);
    if (writing_ || finish_called_ || sink_ == nullptr) return;
    if (pending_.has_value()) {
      in_flight_ = std::move(pending_);
      pending_.reset();
      writing_ = true;
      stats = &*in_flight_;
    } else if (final_status_.has_value()) {
      finish_called_ = true;
      finish = *final_status_;
    } else {
      return;
    }
    sink = sink_;
  }
  // in_flight_ is not touched again before OnWriteDone, and the sink stays
  // alive until this write or finish completes.
  if (stats != nullptr) {
    sink->WriteStats(*stats);
  } else {
    sink->FinishCall(finish);
  }
}

void StatsWatcher::OnWriteDone(bool ok) {
  {
    absl::MutexLock lock(&mu_);
    writing_ = false;
    in_flight_.reset();
    if (!ok && !final_status_.has_value()) {
      final_status_ = absl::CancelledError("watcher went away");
      pending_.reset();
    }
  }
  Kick();
}

void StatsWatcher::OnCancel() { End(absl::CancelledError("watch cancelled")); }

void StatsWatcher::OnDone() {
  absl::MutexLock lock(&mu_);
  sink_ = nullptr;
}

}  // namespace mocast::server
