#include "server/cluster/cluster_options.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"

namespace mocast::server::cluster {

absl::Status ValidateClusterOptions(const ClusterOptions& options) {
  if (!options.enabled()) {
    if (!options.node.empty()) {
      return absl::InvalidArgumentError("--node needs --cluster");
    }
    return absl::OkStatus();
  }
  for (const std::string& url : options.urls) {
    if (!absl::StartsWith(url, "nats://") && !absl::StartsWith(url, "tls://")) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--cluster: \"", url, "\" is not a nats:// or tls:// URL"));
    }
  }
  if (options.node.empty() || options.node.size() > 64) {
    return absl::InvalidArgumentError(
        "--node: a cluster node needs a name of 1 to 64 characters");
  }
  for (char c : options.node) {
    if (c < 0x21 || c > 0x7e) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--node: \"", options.node,
          "\" has a character that is not printable ASCII or is a space"));
    }
  }
  if (!(options.lease_ttl_s > 0) || !(options.beat_interval_s > 0) ||
      !(options.request_timeout_s > 0)) {
    return absl::InvalidArgumentError(
        "cluster: the lease TTL, beat interval and request timeout must be "
        "positive");
  }
  if (!(options.origin_timeout_s > options.beat_interval_s)) {
    return absl::InvalidArgumentError(
        "cluster: the origin timeout must exceed the beat interval");
  }
  if (options.replicas < 1 || options.replicas > 5) {
    return absl::InvalidArgumentError(
        "--cluster-replicas: 1 to 5 NATS servers replicate the directory");
  }
  return absl::OkStatus();
}

}  // namespace mocast::server::cluster
