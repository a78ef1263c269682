// MocastServer: a running mocastd: the stream hub, the stats ticker, the
// gRPC server (MotionService, grpc.health.v1 health checking and server
// reflection) and the Prometheus endpoint. Used by main.cc and by the
// integration tests, which start it on ports the OS picks.
//
// Thread-safe. Shutdown() ends every subscription with UNAVAILABLE, then
// stops the gRPC server (calls still open after a short grace period are
// cancelled) and the metrics endpoint.
//
// With --auth-tokens an Authorizer gates MotionService (health and
// reflection stay open); with --tls-cert the port serves TLS
// (server/auth_tls.h).
//
// With --cluster the node joins the others over NATS (server/cluster/): the
// health service "mocast.cluster" is SERVING while it is connected, and
// the metrics endpoint adds the relay's families.
#ifndef MOCAST_SERVER_MOCAST_SERVER_H_
#define MOCAST_SERVER_MOCAST_SERVER_H_

#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "server/authorizer.h"
#include "server/cluster/cluster_relay.h"
#include "server/idle_reaper.h"
#include "server/metrics_exporter.h"
#include "server/motion_service.h"
#include "server/server_config.h"
#include "server/stats_ticker.h"
#include "server/stream_hub.h"
#include "server/web/web_endpoint.h"

namespace mocast::server {

// The health service name that says whether the node reaches its cluster.
inline constexpr char kClusterHealthService[] = "mocast.cluster";

class MocastServer {
 public:
  // InvalidArgument for a bad config; Unavailable if an address cannot be
  // bound.
  static absl::StatusOr<std::unique_ptr<MocastServer>> Start(
      const ServerConfig& config);

  // Shutdown()s.
  ~MocastServer();

  MocastServer(const MocastServer&) = delete;
  MocastServer& operator=(const MocastServer&) = delete;

  // "127.0.0.1:50051": the listen host with the bound port.
  const std::string& address() const { return address_; }
  int port() const { return port_; }
  // 0 without a metrics endpoint.
  int metrics_port() const;
  // "http://127.0.0.1:9464/metrics", or empty.
  const std::string& metrics_url() const { return metrics_url_; }

  // "http://127.0.0.1:8080/" (the web viewer), or empty.
  const std::string& web_url() const { return web_url_; }
  int web_port() const { return web_ == nullptr ? 0 : web_->port(); }

  StreamHub& hub() { return *hub_; }
  const MetricsExporter& exporter() const { return *exporter_; }
  // Null without --auth-tokens.
  Authorizer* authorizer() { return authorizer_.get(); }
  // Null without --cluster.
  cluster::ClusterRelay* cluster() { return relay_.get(); }

  // Re-reads the token file (Authorizer::Reload); FailedPrecondition
  // without --auth-tokens.
  absl::StatusOr<Authorizer::ReloadSummary> ReloadAuthTokens();

  // Idempotent; `grace` bounds the wait for open calls.
  void Shutdown(absl::Duration grace = absl::Seconds(2));

 private:
  MocastServer() = default;

  // First, so that it outlives the calls that hold its CallAuths.
  std::unique_ptr<Authorizer> authorizer_;
  std::unique_ptr<StreamHub> hub_;
  std::unique_ptr<StatsTicker> ticker_;
  std::unique_ptr<IdleReaper> idle_reaper_;
  std::unique_ptr<MotionService> service_;
  std::shared_ptr<MetricsExporter> exporter_;
  std::unique_ptr<MetricsEndpoint> metrics_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<web::WebEndpoint> web_;
  // With --cluster: the hub's directory, so it outlives the hub's calls
  // into it until Shutdown() stops it.
  std::shared_ptr<cluster::ClusterRelay> relay_;
  std::string web_url_;
  std::string address_;
  std::string metrics_url_;
  int port_ = 0;
  absl::Mutex mu_;
  bool shut_down_ ABSL_GUARDED_BY(mu_) = false;
};

// The host part of "host:port" ("[::1]:0" gives "[::1]").
std::string ListenHost(const std::string& address);

}  // namespace mocast::server

#endif  // MOCAST_SERVER_MOCAST_SERVER_H_
