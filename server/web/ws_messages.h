// The JSON messages of mocastd's WebSocket endpoint, protocol version 1
// (README, "Web viewer"): the client's one request, and the server's text
// messages (start, gap, stats, list). Values that are not defined (a PSNR
// while nothing has moved) are null; an exact reconstruction is "inf".
//
// Plain functions, no state: safe from any thread.
#ifndef MOCAST_SERVER_WEB_WS_MESSAGES_H_
#define MOCAST_SERVER_WEB_WS_MESSAGES_H_

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "codec/codec_config.h"
#include "motion/skeleton.h"
#include "server/delivery.h"
#include "server/stream.h"
#include "server/stream_stats.h"

namespace mocast::server::web {

// Longest request a client may send.
inline constexpr size_t kMaxRequestBytes = 4096;

enum class WebOp {
  kSubscribe,  // decoded frames of one tier and group set
  kStats,      // the stream's statistics every interval (as WatchStats)
  kList,       // every live stream every interval
};

// A client's request, validated.
struct WebRequest {
  WebOp op = WebOp::kList;
  std::string stream;   // kSubscribe, kStats
  double tier_bps = 0;  // kSubscribe; 0: the highest tier
  codec::GroupMask groups = codec::kAllGroups;  // kSubscribe
  bool wait = false;      // kSubscribe: wait for the stream to appear
  double interval_s = 1;  // kStats, kList
  // The client's credential, for the endpoint's authorize hook; never
  // logged or echoed.
  std::string token;
  // Set by the session, never parsed: a probe of whether a listed stream is
  // shown, which the authorize hook answers without counting a refusal.
  bool listing = false;
};

// Parses {"v":1,"op":"subscribe","stream":..,"tier_bps":..,"groups":[..],
// "wait":..,"token":..}, {"op":"stats","stream":..,"interval_s":..} or
// {"op":"list","interval_s":..} ("v" may be left out; unknown fields are
// ignored). InvalidArgument naming what is wrong: not JSON, not an object,
// a version other than 1, an unknown op, a field of the wrong type, an
// empty stream name, a rate that is not finite and non-negative, an
// unknown group, an interval outside [0.1, 60] s.
absl::StatusOr<WebRequest> ParseWebRequest(absl::string_view text);

// {"type":"start","v":1,"stream":..,"sample_rate_hz":..,"tier_bps":..,
//  "groups":[..],"first_sequence":..,"num_channels":..,"skeleton":{..}}.
std::string StartJson(const SubscriptionStartInfo& start);

// {"type":"gap","frames_skipped":..,"resume_sequence":..}.
std::string GapJson(const GapInfo& gap);

// {"type":"stats","server_time_us":..,...}: the fields of GetStreamStats,
// and when they were written (wall clock, microseconds since 1970).
std::string StatsJson(const StreamStats& stats);

// {"type":"list","streams":[{"name","sample_rate_hz","num_joints",
//  "num_channels","groups","subscribers","frames_ingested","tiers":[..]}]}.
std::string ListJson(const std::vector<std::shared_ptr<Stream>>& streams);

}  // namespace mocast::server::web

#endif  // MOCAST_SERVER_WEB_WS_MESSAGES_H_
