// Snapshots of a stream's statistics, as the stream hub reports them to
// GetStreamStats, WatchStats and the metrics endpoint. Plain values.
#ifndef MOCAST_SERVER_STREAM_STATS_H_
#define MOCAST_SERVER_STREAM_STATS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "metrics/quality_meter.h"
#include "motion/joint_group.h"
#include "server/latency_histogram.h"

namespace mocast::server {

// How current the quality in a Stats() snapshot must be. kCached: as of
// the stats ticker's last refresh (at most half a second old), for readers
// that must stay cheap (a metrics scrape on civetweb's small thread stack,
// the web endpoint); kCurrent: computed now if frames came since.
enum class StatsFreshness { kCached, kCurrent };

struct GroupStats {
  motion::JointGroup group = motion::JointGroup::kRootTorso;
  // quality.still: every channel of the group is still (motion/still.h),
  // so its PSNR and VPSNR are nullopt by the rule; GroupQuality.still.
  metrics::WindowedQuality quality;
};

struct TierStats {
  double bitrate_bps = 0;           // the tier's target
  double measured_bitrate_bps = 0;  // its packets over the last window
  int subscribers = 0;
  uint64_t frames_skipped = 0;  // by slow subscribers, since the start
  uint64_t packets_sent = 0;    // to subscribers, since the start
  uint64_t bytes_sent = 0;      // serialized messages, since the start
  int64_t frames_measured = 0;  // frames the quality meter has seen
  // The encoder's report of a target out of reach (codec::StreamEncoder::
  // rate_warning); empty while it is within reach.
  std::string rate_warning;
  // The groups the stream has (with channels), in JointGroup order.
  std::vector<GroupStats> groups;
  // Rotation DOFs of the whole skeleton; all.still: every channel is still.
  metrics::WindowedQuality all;
};

struct StreamStats {
  std::string stream;
  // The cluster node of its publisher (server/cluster/); empty outside a
  // cluster.
  std::string origin_node;
  int subscribers = 0;
  uint64_t frames_ingested = 0;
  std::vector<TierStats> tiers;  // ascending target rate
  LatencyHistogram::Snapshot send_latency;
};

}  // namespace mocast::server

#endif  // MOCAST_SERVER_STREAM_STATS_H_
