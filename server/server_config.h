// ServerConfig: everything mocastd is configured with, its command-line
// flags (CLI11) and their validation. Plain values.
#ifndef MOCAST_SERVER_SERVER_CONFIG_H_
#define MOCAST_SERVER_SERVER_CONFIG_H_

#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/auth_config.h"
#include "server/cluster/cluster_options.h"
#include "server/stream_hub.h"

namespace mocast::server {

struct ServerConfig {
  // gRPC address; port 0 picks a free port.
  std::string listen = "127.0.0.1:50051";
  // Prometheus endpoint address (path /metrics); empty: none.
  std::string metrics_listen = "127.0.0.1:9464";
  HubOptions hub;
  // Web viewer address (server/web/web_endpoint.h), "HOST:PORT" as
  // web::NormalizeListenAddress gives it; empty: none.
  std::string web_listen;

  // Tokens, TLS (server/auth_config.h).
  AuthConfig auth;
  // --shutdown-grace: on SIGTERM, how long open calls may take to end before
  // they are cancelled.
  double shutdown_grace_s = 10.0;

  // --cluster, --node, ...: a node of a cluster over NATS
  // (server/cluster/cluster_relay.h); off without --cluster.
  cluster::ClusterOptions cluster;
};

// Parses "1000,4000,16000" (bit/s). InvalidArgument for an empty list or an
// entry that is not a finite positive number.
absl::StatusOr<std::vector<double>> ParseTierList(absl::string_view text);

// InvalidArgument naming the setting that is out of range.
absl::Status ValidateServerConfig(const ServerConfig& config);

// Adds mocastd's flags to `app`, writing into *config (which must outlive
// the parse).
void AddServerFlags(CLI::App* app, ServerConfig* config);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_SERVER_CONFIG_H_
