// MetricsExporter: the stream hub's statistics as Prometheus metric
// families, built at each scrape (a prometheus::Collectable), and
// MetricsEndpoint, which serves them as text exposition over HTTP (path
// /metrics) with prometheus-cpp's Exposer.
//
// Families (labels stream, tier (its target in bit/s) and group, so their
// number is bounded by --max-streams, --max-tiers-per-stream and the eight
// groups plus "all"; a stream's series go when it ends):
//   mocast_streams                                   gauge
//   mocast_frames_ingested_total{stream}             counter
//   mocast_subscribers{stream,tier}                  gauge
//   mocast_packets_sent_total{stream,tier}           counter
//   mocast_sent_bytes_total{stream,tier}             counter
//   mocast_frames_skipped_total{stream,tier}         counter
//   mocast_tier_target_bytes_per_second{stream,tier} gauge
//   mocast_tier_measured_bytes_per_second{stream,tier}
//                                                    gauge, last window
//   mocast_psnr_decibels{stream,tier,group}          gauge, last window
//   mocast_vpsnr_decibels{stream,tier,group}         gauge, last window
//   mocast_ingest_to_send_latency_seconds{stream}    histogram
//   mocast_rejected_total{reason}                    counter, every reason
//                                                    of kRejectionReasons
// A PSNR that is not defined yet (no DOF has moved) is left out; an exact
// reconstruction is +Inf.
//
// Thread-safe (Collect() runs on the HTTP server's threads). The hub must
// outlive the exporter.
#ifndef MOCAST_SERVER_METRICS_EXPORTER_H_
#define MOCAST_SERVER_METRICS_EXPORTER_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "prometheus/collectable.h"
#include "prometheus/exposer.h"
#include "prometheus/metric_family.h"
#include "server/stream_hub.h"

namespace mocast::server {

class MetricsExporter : public prometheus::Collectable {
 public:
  explicit MetricsExporter(const StreamHub* hub) : hub_(hub) {}

  std::vector<prometheus::MetricFamily> Collect() const override;

  // The text exposition of Collect(), as the endpoint serves it.
  std::string SerializeText() const;

 private:
  const StreamHub* hub_;
};

// The label value of a tier: its target rate in bit/s, "4000" or "2500.5".
std::string TierLabel(double bitrate_bps);

class MetricsEndpoint {
 public:
  // Listens on `address` ("127.0.0.1:9464"; port 0 picks a free one).
  // Unavailable if it cannot listen there.
  static absl::StatusOr<std::unique_ptr<MetricsEndpoint>> Start(
      const std::string& address,
      std::shared_ptr<prometheus::Collectable> collectable);

  MetricsEndpoint(const MetricsEndpoint&) = delete;
  MetricsEndpoint& operator=(const MetricsEndpoint&) = delete;

  // The bound port.
  int port() const { return port_; }

  // Serves `more` families on the same path (the cluster relay's).
  void AddCollectable(std::shared_ptr<prometheus::Collectable> more);

 private:
  MetricsEndpoint(std::unique_ptr<prometheus::Exposer> exposer,
                  std::shared_ptr<prometheus::Collectable> collectable,
                  int port)
      : exposer_(std::move(exposer)),
        collectable_(std::move(collectable)),
        port_(port) {}

  std::unique_ptr<prometheus::Exposer> exposer_;
  std::shared_ptr<prometheus::Collectable> collectable_;
  std::vector<std::shared_ptr<prometheus::Collectable>> more_;
  int port_;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_METRICS_EXPORTER_H_
