// LatencyHistogram: counts of ingest-to-send latencies (seconds) in fixed
// buckets, for the metrics endpoint. Record() is lock-free and may be called
// from any thread; Snapshot() reads a consistent-enough copy (each bucket is
// read atomically; a concurrent Record may be seen partially, as Prometheus
// client libraries accept).
#ifndef MOCAST_SERVER_LATENCY_HISTOGRAM_H_
#define MOCAST_SERVER_LATENCY_HISTOGRAM_H_

#include <array>
#include <atomic>
#include <cstdint>

namespace mocast::server {

class LatencyHistogram {
 public:
  // Upper bounds in seconds of the finite buckets; a last bucket is +Inf.
  static constexpr std::array<double, 14> kBounds = {
      0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01,
      0.025,  0.05,    0.1,    0.25,  0.5,    1.0,   2.5};

  struct Snapshot {
    // Non-cumulative counts: counts[i] for kBounds[i], the last for +Inf.
    std::array<uint64_t, kBounds.size() + 1> counts{};
    uint64_t count = 0;
    double sum_s = 0;
  };

  LatencyHistogram() = default;
  LatencyHistogram(const LatencyHistogram&) = delete;
  LatencyHistogram& operator=(const LatencyHistogram&) = delete;

  // A negative latency (clock adjustments) counts as 0.
  void Record(double seconds);
  Snapshot Read() const;

 private:
  std::array<std::atomic<uint64_t>, kBounds.size() + 1> counts_{};
  // Sum in nanoseconds, so that it can be an atomic integer.
  std::atomic<uint64_t> sum_ns_{0};
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_LATENCY_HISTOGRAM_H_
