#include "server/server_config.h"

#include <cmath>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "codec/rate_controller.h"
#include "motion/status_macros.h"
#include "server/metrics_exporter.h"
#include "server/web/web_endpoint.h"

namespace mocast::server {
namespace {
absl::Status ValidateLimits(const ServerConfig& config);
void AddLimitFlags(CLI::App* app, ServerConfig* config);
}  // namespace

absl::StatusOr<std::vector<double>> ParseTierList(absl::string_view text) {
  std::vector<double> tiers;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    part = absl::StripAsciiWhitespace(part);
    double bps = 0;
    if (!absl::SimpleAtod(part, &bps) || !(bps > 0) || !std::isfinite(bps)) {
      return absl::InvalidArgumentError(
          absl::StrCat("tier \"", part, "\" is not a positive rate in bit/s"));
    }
    tiers.push_back(bps);
  }
  if (tiers.empty()) return absl::InvalidArgumentError("no tier given");
  return tiers;
}

absl::Status ValidateServerConfig(const ServerConfig& config) {
  const HubOptions& hub = config.hub;
  const StreamOptions& stream = hub.stream;
  if (config.listen.empty()) {
    return absl::InvalidArgumentError("--listen is empty");
  }
  if (hub.max_streams < 1) {
    return absl::InvalidArgumentError("--max-streams must be at least 1");
  }
  if (stream.max_tiers < 1) {
    return absl::InvalidArgumentError(
        "--max-tiers-per-stream must be at least 1");
  }
  if (stream.default_tiers_bps.empty()) {
    return absl::InvalidArgumentError("--default-tiers is empty");
  }
  if (static_cast<int>(stream.default_tiers_bps.size()) > stream.max_tiers) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--default-tiers has ", stream.default_tiers_bps.size(),
        " tiers, more than --max-tiers-per-stream ", stream.max_tiers));
  }
  if (!(stream.tier.subscriber_queue_s > 0) ||
      !std::isfinite(stream.tier.subscriber_queue_s)) {
    return absl::InvalidArgumentError(
        "--subscriber-queue must be a positive number of seconds");
  }
  if (!(stream.tier.intra_interval_s >= 0) ||
      !std::isfinite(stream.tier.intra_interval_s)) {
    return absl::InvalidArgumentError(
        "--intra-interval must be 0 (none) or a positive number of seconds");
  }
  if (!(stream.tier.rate_buffer_s >= codec::kMinRateBufferS &&
        stream.tier.rate_buffer_s <= codec::kMaxRateBufferS)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--rate-buffer must be in [", codec::kMinRateBufferS, ", ",
                     codec::kMaxRateBufferS, "] seconds"));
  }
  if (!(stream.tier.min_intra_gap_s >= 0) ||
      !std::isfinite(stream.tier.min_intra_gap_s)) {
    return absl::InvalidArgumentError(
        "--min-intra-gap must be a non-negative number of seconds");
  }
  if (!(stream.tier.window_s > 0) || !std::isfinite(stream.tier.window_s)) {
    return absl::InvalidArgumentError(
        "--quality-window must be a positive number of seconds");
  }
  if (absl::Status auth = ValidateAuthConfig(config.auth, config.listen);
      !auth.ok()) {
    return auth;
  }
  RETURN_IF_ERROR(cluster::ValidateClusterOptions(config.cluster));
  return ValidateLimits(config);
}

void AddServerFlags(CLI::App* app, ServerConfig* config) {
  StreamOptions& stream = config->hub.stream;
  app->add_option("--listen", config->listen,
                  "gRPC address to listen on, host:port (port 0: any free "
                  "port; the bound one is printed)")
      ->capture_default_str();
  app->add_option("--metrics-listen", config->metrics_listen,
                  "Prometheus metrics address, host:port, served at "
                  "/metrics (port 0: any free port; empty: no endpoint)")
      ->capture_default_str();
  std::vector<std::string> defaults;
  for (double bps : stream.default_tiers_bps) {
    defaults.push_back(TierLabel(bps));
  }
  app->add_option_function<std::string>(
         "--default-tiers",
         [&stream](const std::string& text) {
           absl::StatusOr<std::vector<double>> tiers = ParseTierList(text);
           if (!tiers.ok()) {
             throw CLI::ValidationError("--default-tiers",
                                        std::string(tiers.status().message()));
           }
           stream.default_tiers_bps = *tiers;
         },
         "Rate tiers (bit/s, comma-separated) of a stream whose publisher "
         "names none")
      ->default_str(absl::StrJoin(defaults, ","));
  app->add_option("--max-tiers-per-stream", stream.max_tiers,
                  "Most rate tiers a stream may have, its ladder included; "
                  "a subscriber's target creates a tier while there are "
                  "fewer")
      ->capture_default_str();
  app->add_option("--max-streams", config->hub.max_streams,
                  "Most live streams (also bounds the metrics' series)")
      ->capture_default_str();
  app->add_option("--subscriber-queue", stream.tier.subscriber_queue_s,
                  "Seconds of frames a subscriber's queue holds; a slower "
                  "subscriber skips to the next intra frame and gets a gap")
      ->capture_default_str();
  app->add_option("--intra-interval", stream.tier.intra_interval_s,
                  "Seconds between the encoders' regular intra frames; 0: "
                  "none, an intra frame only where a subscriber needs one "
                  "(its first packet, a late join, a skip)")
      ->capture_default_str();
  app->add_option("--rate-buffer", stream.tier.rate_buffer_s,
                  "The tiers' rate buffer S in seconds (0.25 to 10): every "
                  "interval of a tier's stream spends at most its rate x (the "
                  "interval's length + S)")
      ->capture_default_str();
  app->add_option("--min-intra-gap", stream.tier.min_intra_gap_s,
                  "Least seconds of stream time between two extra intra "
                  "frames asked for by late joiners")
      ->capture_default_str();
  app->add_option("--quality-window", stream.tier.window_s,
                  "Seconds of the sliding window of the quality measures "
                  "and the measured rate")
      ->capture_default_str();
  app->add_option_function<std::string>(
      "--web-listen",
      [config](const std::string& text) {
        absl::StatusOr<std::string> address = web::NormalizeListenAddress(text);
        if (!address.ok()) {
          throw CLI::ValidationError("--web-listen",
                                     std::string(address.status().message()));
        }
        config->web_listen = *address;
      },
      "Web viewer address (live avatars and quality in the browser, "
      "WebSocket at /ws), HOST:PORT, :PORT or PORT (the last two on "
      "127.0.0.1; port 0: any free port; the URL is printed). Off unless "
      "given");

  AddAuthFlags(app, &config->auth);
  AddLimitFlags(app, config);

  cluster::ClusterOptions& cluster = config->cluster;
  app->add_option_function<std::string>(
         "--cluster",
         [&cluster](const std::string& urls) {
           cluster.urls = absl::StrSplit(urls, ',', absl::SkipEmpty());
         },
         "Join a cluster of mocastd nodes over NATS: its servers, "
         "nats://HOST:PORT[,nats://HOST:PORT...] (JetStream on). Every "
         "stream of the cluster can be subscribed to at every node. Needs "
         "--node")
      ->group("Cluster");
  app->add_option("--node", cluster.node,
                  "This node's name in the cluster, the origin its streams' "
                  "stats name")
      ->group("Cluster");
  app->add_option("--cluster-creds", cluster.creds_file,
                  "NATS credentials file (JWT and NKey seed); a user and "
                  "password go in the URLs (nats://USER:PASS@HOST:PORT)")
      ->check(CLI::ExistingFile)
      ->group("Cluster");
  app->add_option("--cluster-tls-ca", cluster.tls_ca_file,
                  "Connect to NATS over TLS, verifying its servers with this "
                  "PEM CA bundle")
      ->check(CLI::ExistingFile)
      ->group("Cluster");
  app->add_option("--cluster-replicas", cluster.replicas,
                  "NATS servers that replicate the stream directory (a "
                  "JetStream key-value bucket); 1 for a single NATS server")
      ->capture_default_str()
      ->group("Cluster");
  app->add_option("--cluster-lease", cluster.lease_ttl_s,
                  "Seconds a stream's name stays claimed after its node was "
                  "last heard (renewed every quarter of it)")
      ->capture_default_str()
      ->group("Cluster");
}

// ---- Limits (server/limits.h) and the shutdown grace ----
namespace {

// Bounds what a duration flag may be, so that its milliseconds fit an int.
constexpr double kMaxSeconds = 86400.0;

absl::Status SecondsIn(const char* flag, double value, double least,
                       bool zero_allowed) {
  if ((zero_allowed && value == 0) ||
      (value >= least && value <= kMaxSeconds)) {
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError(absl::StrCat(
      flag, " must be ", zero_allowed ? "0 or " : "",
      "a number of seconds in [", least, ", ", kMaxSeconds, "], got ", value));
}

absl::Status CountIn(const char* flag, int value, int least, int most) {
  if (value >= least && value <= most) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(flag, " must be in [", least, ", ", most, "], got ", value));
}

absl::Status ValidateLimits(const ServerConfig& config) {
  const Limits& l = config.hub.limits;
  RETURN_IF_ERROR(CountIn("--max-subscribers-per-stream",
                          l.max_subscribers_per_stream, 1, 1 << 20));
  RETURN_IF_ERROR(CountIn("--max-subscribers", l.max_subscribers, 1, 1 << 20));
  RETURN_IF_ERROR(
      CountIn("--max-channels", l.max_channels, 1, motion::kMaxChannels));
  RETURN_IF_ERROR(CountIn("--max-joints", l.max_joints, 1, motion::kMaxJoints));
  RETURN_IF_ERROR(
      CountIn("--max-frames-per-batch", l.max_frames_per_batch, 1, 1 << 20));
  RETURN_IF_ERROR(
      CountIn("--max-message-bytes", l.max_message_bytes, 1024, 64 << 20));
  RETURN_IF_ERROR(CountIn("--max-calls-per-connection",
                          l.max_calls_per_connection, 1, 1 << 16));
  if (!(l.max_rate_factor == 0 ||
        (l.max_rate_factor >= 1 && l.max_rate_factor <= 1000))) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--max-rate-factor must be 0 (no limit) or in [1, 1000], got ",
        l.max_rate_factor));
  }
  RETURN_IF_ERROR(SecondsIn("--rate-burst", l.rate_burst_s, 0.001, false));
  RETURN_IF_ERROR(SecondsIn("--publisher-idle-timeout",
                            l.publisher_idle_timeout_s, 0.1, true));
  RETURN_IF_ERROR(SecondsIn("--keepalive-time", l.keepalive_time_s, 1, false));
  RETURN_IF_ERROR(
      SecondsIn("--keepalive-timeout", l.keepalive_timeout_s, 1, false));
  RETURN_IF_ERROR(
      SecondsIn("--min-ping-interval", l.min_ping_interval_s, 0.001, false));
  RETURN_IF_ERROR(
      SecondsIn("--max-connection-idle", l.max_connection_idle_s, 0.1, false));
  return SecondsIn("--shutdown-grace", config.shutdown_grace_s, 0, false);
}

void AddLimitFlags(CLI::App* app, ServerConfig* config) {
  Limits& l = config->hub.limits;
  app->add_option("--max-subscribers-per-stream", l.max_subscribers_per_stream,
                  "Most subscribers of one stream")
      ->capture_default_str();
  app->add_option("--max-subscribers", l.max_subscribers,
                  "Most subscribers of the server, waiting ones included")
      ->capture_default_str();
  app->add_option("--max-channels", l.max_channels,
                  "Most channels (DOFs) of a stream's skeleton")
      ->capture_default_str();
  app->add_option("--max-joints", l.max_joints,
                  "Most joints of a stream's skeleton")
      ->capture_default_str();
  app->add_option("--max-frames-per-batch", l.max_frames_per_batch,
                  "Most frames of one publish batch")
      ->capture_default_str();
  app->add_option("--max-message-bytes", l.max_message_bytes,
                  "Largest message the server receives, bytes")
      ->capture_default_str();
  app->add_option("--max-rate-factor", l.max_rate_factor,
                  "A publisher sends at most this many times its declared "
                  "sample rate, after a burst (0: no limit)")
      ->capture_default_str();
  app->add_option("--rate-burst", l.rate_burst_s,
                  "Seconds of stream time a publisher may send at once "
                  "beyond --max-rate-factor")
      ->capture_default_str();
  app->add_option("--publisher-idle-timeout", l.publisher_idle_timeout_s,
                  "Seconds without a frame after which a stream ends "
                  "(0: never)")
      ->capture_default_str();
  app->add_option("--keepalive-time", l.keepalive_time_s,
                  "Seconds between the server's pings on a connection")
      ->capture_default_str();
  app->add_option("--keepalive-timeout", l.keepalive_timeout_s,
                  "Seconds a ping may go unanswered before the connection "
                  "is closed")
      ->capture_default_str();
  app->add_option("--min-ping-interval", l.min_ping_interval_s,
                  "Least seconds between a client's pings without data; "
                  "more frequent ones close its connection")
      ->capture_default_str();
  app->add_option("--max-connection-idle", l.max_connection_idle_s,
                  "Seconds a connection without calls stays open")
      ->capture_default_str();
  app->add_option("--max-calls-per-connection", l.max_calls_per_connection,
                  "Most concurrent calls of one connection")
      ->capture_default_str();
  app->add_option("--shutdown-grace", config->shutdown_grace_s,
                  "Seconds open calls get to end on SIGTERM or SIGINT before "
                  "they are cancelled")
      ->capture_default_str();
}

}  // namespace
}  // namespace mocast::server
