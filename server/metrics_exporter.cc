#include "server/metrics_exporter.h"

#include <cmath>
#include <exception>
#include <optional>
#include <sstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "motion/joint_group.h"
#include "prometheus/client_metric.h"
#include "prometheus/text_serializer.h"

namespace mocast::server {
namespace {

using prometheus::ClientMetric;
using prometheus::MetricFamily;
using prometheus::MetricType;

MetricFamily Family(const char* name, const char* help, MetricType type) {
  MetricFamily family;
  family.name = name;
  family.help = help;
  family.type = type;
  return family;
}

ClientMetric Labelled(std::vector<ClientMetric::Label> labels) {
  ClientMetric metric;
  metric.label = std::move(labels);
  return metric;
}

void AddGauge(MetricFamily* family, std::vector<ClientMetric::Label> labels,
              double value) {
  ClientMetric metric = Labelled(std::move(labels));
  metric.gauge.value = value;
  family->metric.push_back(std::move(metric));
}

void AddCounter(MetricFamily* family, std::vector<ClientMetric::Label> labels,
                double value) {
  ClientMetric metric = Labelled(std::move(labels));
  metric.counter.value = value;
  family->metric.push_back(std::move(metric));
}

// The window PSNR and VPSNR of one group; no sample while one is undefined
// or the group is still (motion/still.h: a number there would mislead).
void AddQuality(MetricFamily* psnr, MetricFamily* vpsnr,
                const std::vector<ClientMetric::Label>& tier_labels,
                const std::string& group,
                const metrics::WindowedQuality& windowed) {
  if (windowed.still) return;
  const metrics::Quality& quality = windowed.window;
  std::vector<ClientMetric::Label> labels = tier_labels;
  labels.push_back({"group", group});
  if (quality.psnr_db.has_value()) AddGauge(psnr, labels, *quality.psnr_db);
  if (quality.vpsnr_db.has_value()) AddGauge(vpsnr, labels, *quality.vpsnr_db);
}

}  // namespace

std::string TierLabel(double bitrate_bps) {
  if (bitrate_bps == std::floor(bitrate_bps) && std::abs(bitrate_bps) < 1e15) {
    return absl::StrFormat("%.0f", bitrate_bps);
  }
  return absl::StrFormat("%g", bitrate_bps);
}

std::vector<MetricFamily> MetricsExporter::Collect() const {
  MetricFamily streams =
      Family("mocast_streams", "Live streams.", MetricType::Gauge);
  MetricFamily ingested =
      Family("mocast_frames_ingested_total",
             "Frames taken from the stream's publisher.", MetricType::Counter);
  MetricFamily subscribers = Family(
      "mocast_subscribers", "Subscribers of the tier.", MetricType::Gauge);
  MetricFamily packets =
      Family("mocast_packets_sent_total",
             "Packets (or decoded frame batches) written to the tier's "
             "subscribers.",
             MetricType::Counter);
  MetricFamily bytes =
      Family("mocast_sent_bytes_total",
             "Bytes of the messages written to the tier's subscribers.",
             MetricType::Counter);
  MetricFamily skipped = Family(
      "mocast_frames_skipped_total",
      "Frames skipped by the tier's slow subscribers.", MetricType::Counter);
  MetricFamily target =
      Family("mocast_tier_target_bytes_per_second",
             "The tier's target rate (the tier label gives it in bit/s).",
             MetricType::Gauge);
  MetricFamily measured =
      Family("mocast_tier_measured_bytes_per_second",
             "The rate of the tier's packets over the quality window.",
             MetricType::Gauge);
  MetricFamily unreachable =
      Family("mocast_tier_target_out_of_reach",
             "1 while the tier's encoder reports its target out of reach "
             "(below what the coarsest quantizer spends or above what the "
             "finest does: the rate promise does not hold), else 0.",
             MetricType::Gauge);
  MetricFamily psnr = Family(
      "mocast_psnr_decibels",
      "PSNR of the tier's reconstruction over the quality window, per joint "
      "group (group=\"all\": the whole skeleton); absent while undefined "
      "and for a group whose channels are all still (range < 1e-4).",
      MetricType::Gauge);
  MetricFamily vpsnr =
      Family("mocast_vpsnr_decibels",
             "Visual PSNR (VMSE-based) of the tier's reconstruction over the "
             "quality window, per joint group; absent while undefined and "
             "for a still group.",
             MetricType::Gauge);
  MetricFamily latency =
      Family("mocast_ingest_to_send_latency_seconds",
             "Time from a frame batch's arrival to the write of each of its "
             "packets to a subscriber.",
             MetricType::Histogram);

  const std::vector<std::shared_ptr<Stream>> live = hub_->Streams();
  AddGauge(&streams, {}, static_cast<double>(live.size()));
  for (const std::shared_ptr<Stream>& stream : live) {
    const StreamStats stats = stream->Stats();
    const ClientMetric::Label stream_label{"stream", stats.stream};
    AddCounter(&ingested, {stream_label},
               static_cast<double>(stats.frames_ingested));
    for (const TierStats& tier : stats.tiers) {
      const std::vector<ClientMetric::Label> labels = {
          stream_label, {"tier", TierLabel(tier.bitrate_bps)}};
      AddGauge(&subscribers, labels, tier.subscribers);
      AddCounter(&packets, labels, static_cast<double>(tier.packets_sent));
      AddCounter(&bytes, labels, static_cast<double>(tier.bytes_sent));
      AddCounter(&skipped, labels, static_cast<double>(tier.frames_skipped));
      AddGauge(&target, labels, tier.bitrate_bps / 8);
      AddGauge(&measured, labels, tier.measured_bitrate_bps / 8);
      AddGauge(&unreachable, labels, tier.rate_warning.empty() ? 0 : 1);
      for (const GroupStats& group : tier.groups) {
        AddQuality(&psnr, &vpsnr, labels,
                   std::string(motion::JointGroupName(group.group)),
                   group.quality);
      }
      AddQuality(&psnr, &vpsnr, labels, "all", tier.all);
    }
    ClientMetric histogram = Labelled({stream_label});
    uint64_t cumulative = 0;
    for (size_t i = 0; i < LatencyHistogram::kBounds.size(); ++i) {
      cumulative += stats.send_latency.counts[i];
      histogram.histogram.bucket.push_back(
          {cumulative, LatencyHistogram::kBounds[i]});
    }
    histogram.histogram.sample_count = stats.send_latency.count;
    histogram.histogram.sample_sum = stats.send_latency.sum_s;
    latency.metric.push_back(std::move(histogram));
  }

  MetricFamily rejected =
      Family("mocast_rejected_total",
             "Calls and messages the server refused, by reason (a limit of "
             "server/limits.h, \"malformed\", or an auth failure).",
             MetricType::Counter);
  for (const auto& [reason, count] : hub_->rejections().Snapshot()) {
    AddCounter(&rejected, {{"reason", std::string(reason)}},
               static_cast<double>(count));
  }

  std::vector<MetricFamily> families;
  for (MetricFamily* family :
       {&streams, &ingested, &subscribers, &packets, &bytes, &skipped, &target,
        &measured, &unreachable, &psnr, &vpsnr, &latency, &rejected}) {
    families.push_back(std::move(*family));
  }
  return families;
}

std::string MetricsExporter::SerializeText() const {
  std::ostringstream out;
  prometheus::TextSerializer().Serialize(out, Collect());
  return out.str();
}

absl::StatusOr<std::unique_ptr<MetricsEndpoint>> MetricsEndpoint::Start(
    const std::string& address,
    std::shared_ptr<prometheus::Collectable> collectable) {
  std::unique_ptr<prometheus::Exposer> exposer;
  try {
    exposer = std::make_unique<prometheus::Exposer>(address, 2);
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("cannot serve metrics on ", address, ": ", e.what()));
  }
  const std::vector<int> ports = exposer->GetListeningPorts();
  if (ports.empty() || ports.front() <= 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot serve metrics on ", address, ": no port bound"));
  }
  exposer->RegisterCollectable(collectable, "/metrics");
  return std::unique_ptr<MetricsEndpoint>(new MetricsEndpoint(
      std::move(exposer), std::move(collectable), ports.front()));
}

void MetricsEndpoint::AddCollectable(
    std::shared_ptr<prometheus::Collectable> more) {
  exposer_->RegisterCollectable(more, "/metrics");
  more_.push_back(std::move(more));
}

}  // namespace mocast::server
