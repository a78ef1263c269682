// ClusterOptions: how a mocastd joins a cluster of nodes over NATS
// (mocastd --cluster ... --node ...). Plain values.
#ifndef MOCAST_SERVER_CLUSTER_CLUSTER_OPTIONS_H_
#define MOCAST_SERVER_CLUSTER_CLUSTER_OPTIONS_H_

#include <string>
#include <vector>

#include "absl/status/status.h"

namespace mocast::server::cluster {

struct ClusterOptions {
  // NATS servers, "nats://HOST:PORT" (user:password@ allowed); empty: no
  // cluster, and nothing changes.
  std::vector<std::string> urls;
  // This node's name, the origin named in the stats of its streams.
  std::string node;
  // A NATS credentials file (JWT and NKey seed), or empty.
  std::string creds_file;
  // A PEM CA bundle: connect to NATS over TLS, verifying the servers by it.
  std::string tls_ca_file;
  // The stream directory's JetStream key-value bucket, and how many NATS
  // servers replicate it (1 for a single server).
  std::string bucket = "mocast_streams";
  int replicas = 3;
  // A publisher's lease: renewed every lease_ttl_s / 4 while it lives;
  // another node may take the name once it expires.
  double lease_ttl_s = 8.0;
  // The origin's heartbeat of each stream, and how long a node waits
  // without one before it ends the stream's remote subscribers with
  // UNAVAILABLE.
  double beat_interval_s = 0.5;
  double origin_timeout_s = 2.0;
  // Bound of every NATS request (directory, intra, stats), seconds.
  double request_timeout_s = 1.0;

  bool enabled() const { return !urls.empty(); }
};

// InvalidArgument naming the flag: a URL that is not nats:// or tls://, a
// node name that is empty or not 1 to 64 printable characters, times that
// are not positive, an origin timeout not above the beat interval.
absl::Status ValidateClusterOptions(const ClusterOptions& options);

}  // namespace mocast::server::cluster

#endif  // MOCAST_SERVER_CLUSTER_CLUSTER_OPTIONS_H_
