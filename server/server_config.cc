#include "server/server_config.h"

#include <cmath>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "server/metrics_exporter.h"
#include "server/web/web_endpoint.h"

namespace mocast::server {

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
  if (!(stream.tier.intra_interval_s > 0) ||
      !std::isfinite(stream.tier.intra_interval_s)) {
    return absl::InvalidArgumentError(
        "--intra-interval must be a positive number of seconds");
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
  return absl::OkStatus();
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
                  "Seconds between the encoders' regular intra frames")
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
}

}  // namespace mocast::server
