#include "server/idle_reaper.h"

#include <chrono>

namespace mocast::server {

IdleReaper::IdleReaper(StreamHub* hub, absl::Duration period)
    : hub_(hub), period_(period), thread_([this] { Run(); }) {}

IdleReaper::~IdleReaper() { Stop(); }

void IdleReaper::Stop() {
  {
    absl::MutexLock lock(&mu_);
    stopped_ = true;
  }
  if (thread_.joinable()) thread_.join();
}

void IdleReaper::Run() {
  absl::MutexLock lock(&mu_);
  while (!stopped_) {
    mu_.AwaitWithTimeout(absl::Condition(&stopped_), period_);
    if (stopped_) break;
    mu_.Unlock();
    hub_->EndIdleStreams(std::chrono::steady_clock::now());
    mu_.Lock();
  }
}

}  // namespace mocast::server
