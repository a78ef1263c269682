#include "server/latency_histogram.h"

#include <algorithm>
#include <cmath>

namespace mocast::server {

void LatencyHistogram::Record(double seconds) {
  if (!(seconds > 0)) seconds = 0;  // also NaN
  const auto it = std::lower_bound(kBounds.begin(), kBounds.end(), seconds);
  counts_[it - kBounds.begin()].fetch_add(1, std::memory_order_relaxed);
  sum_ns_.fetch_add(
      static_cast<uint64_t>(std::llround(std::min(seconds, 1e9) * 1e9)),
      std::memory_order_relaxed);
}

LatencyHistogram::Snapshot LatencyHistogram::Read() const {
  Snapshot snapshot;
  for (size_t i = 0; i < counts_.size(); ++i) {
    snapshot.counts[i] = counts_[i].load(std::memory_order_relaxed);
    snapshot.count += snapshot.counts[i];
  }
  snapshot.sum_s = sum_ns_.load(std::memory_order_relaxed) * 1e-9;
  return snapshot;
}

}  // namespace mocast::server
