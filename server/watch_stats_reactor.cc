#include "server/watch_stats_reactor.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "server/status_convert.h"
#include "server/wire_convert.h"

namespace mocast::server {

WatchStatsReactor::WatchStatsReactor(const StreamHub* hub, StatsTicker* ticker,
                                     const v1::WatchStatsRequest& request,
                                     std::unique_ptr<CallAuth> auth)
    : auth_(std::move(auth)) {
  const double interval_s = request.interval_s();
  if (!(interval_s >= 0) || !std::isfinite(interval_s)) {
    Finish(ToGrpcStatus(absl::InvalidArgumentError(absl::StrCat(
        "interval ", interval_s, " s is not finite and non-negative"))));
    return;
  }
  std::shared_ptr<Stream> stream = hub->Find(request.stream());
  if (stream == nullptr) {
    Finish(ToGrpcStatus(absl::NotFoundError(
        absl::StrCat("no live stream \"", request.stream(), "\""))));
    return;
  }
  watcher_ = std::make_shared<StatsWatcher>(
      std::move(stream),
      interval_s == 0 ? absl::Seconds(1) : absl::Seconds(interval_s), this);
  if (absl::Status status = ticker->Add(watcher_); !status.ok()) {
    watcher_->End(status);
  }
  if (auth_ != nullptr) {
    auth_->Track(Role::kSubscribe, request.stream(),
                 [watcher = watcher_](const absl::Status& status) {
                   watcher->End(status);
                 });
  }
}

void WatchStatsReactor::WriteStats(const StreamStats& stats) {
  StatsToProto(stats, &response_);
  StartWrite(&response_);
}

void WatchStatsReactor::FinishCall(const absl::Status& status) {
  Finish(ToGrpcStatus(status));
}

void WatchStatsReactor::OnWriteDone(bool ok) {
  if (watcher_ != nullptr) watcher_->OnWriteDone(ok);
}

void WatchStatsReactor::OnCancel() {
  if (watcher_ != nullptr) watcher_->OnCancel();
}

void WatchStatsReactor::OnDone() {
  if (watcher_ != nullptr) watcher_->OnDone();
  delete this;
}

}  // namespace mocast::server
