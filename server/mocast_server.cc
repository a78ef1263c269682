#include "server/mocast_server.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/health_check_service_interface.h"
#include "motion/status_macros.h"
#include "server/auth_tls.h"
#include "server/message_size.h"

namespace mocast::server {

namespace {

// The transport's share of the limits (server/limits.h).
void AddLimitArgs(const Limits& limits, grpc::ServerBuilder* builder) {
  auto ms = [](double s) { return static_cast<int>(s * 1000); };
  // Above --max-message-bytes: the service refuses what lies between
  // (server/message_size.h), naming the flag and counting it.
  builder->SetMaxReceiveMessageSize(TransportReceiveLimit(limits));
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_TIME_MS,
                              ms(limits.keepalive_time_s));
  builder->AddChannelArgument(GRPC_ARG_KEEPALIVE_TIMEOUT_MS,
                              ms(limits.keepalive_timeout_s));
  builder->AddChannelArgument(
      GRPC_ARG_HTTP2_MIN_RECV_PING_INTERVAL_WITHOUT_DATA_MS,
      ms(limits.min_ping_interval_s));
  builder->AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS,
                              ms(limits.max_connection_idle_s));
  builder->AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS,
                              limits.max_calls_per_connection);
}

}  // namespace

std::string ListenHost(const std::string& address) {
  const size_t colon = address.rfind(':');
  return colon == std::string::npos ? address : address.substr(0, colon);
}

absl::StatusOr<std::unique_ptr<MocastServer>> MocastServer::Start(
    const ServerConfig& config) {
  RETURN_IF_ERROR(ValidateServerConfig(config));
  std::unique_ptr<MocastServer> server(new MocastServer());
  HubOptions hub_options = config.hub;
  // Local streams name this node as their origin.
  if (config.cluster.enabled()) hub_options.stream.node = config.cluster.node;
  server->hub_ = std::make_unique<StreamHub>(std::move(hub_options));
  server->ticker_ = std::make_unique<StatsTicker>(
      absl::Milliseconds(100), [hub = server->hub_.get()] {
        for (const auto& stream : hub->Streams()) stream->RefreshStats();
      });
  if (config.cluster.enabled()) {
    ASSIGN_OR_RETURN(server->relay_, cluster::ClusterRelay::Start(
                                         config.cluster, server->hub_.get()));
    server->hub_->SetDirectory(server->relay_.get());
  }
  if (!config.auth.tokens_file.empty()) {
    ASSIGN_OR_RETURN(server->authorizer_,
                     Authorizer::FromFile(config.auth.tokens_file));
    // Refusals by token count in mocast_rejected_total, by reason only.
    server->authorizer_->set_on_reject(
        [hub = server->hub_.get()](absl::string_view reason) {
          hub->rejections().Count(reason);
        });
  }
  ASSIGN_OR_RETURN(std::shared_ptr<grpc::ServerCredentials> credentials,
                   MakeServerCredentials(config.auth));
  server->service_ = std::make_unique<MotionService>(
      server->hub_.get(), server->ticker_.get(), server->authorizer_.get());
  server->exporter_ = std::make_shared<MetricsExporter>(server->hub_.get());

  if (!config.metrics_listen.empty()) {
    ASSIGN_OR_RETURN(
        server->metrics_,
        MetricsEndpoint::Start(config.metrics_listen, server->exporter_));
    if (server->relay_ != nullptr) {
      server->metrics_->AddCollectable(server->relay_);
    }
    server->metrics_url_ =
        absl::StrCat("http://", ListenHost(config.metrics_listen), ":",
                     server->metrics_->port(), "/metrics");
  }

  if (!config.web_listen.empty()) {
    web::WebOptions web_options;
    web_options.listen = config.web_listen;
    if (Authorizer* authorizer = server->authorizer_.get()) {
      // The viewer obeys the same tokens: a request's "token" field needs
      // subscribe on its stream; a list shows the streams it may subscribe
      // to (probes of those are not counted as refusals).
      web_options.authorize =
          [authorizer](const web::WebRequest& request) -> absl::Status {
        const std::string bearer = absl::StrCat("Bearer ", request.token);
        ASSIGN_OR_RETURN(Identity identity, authorizer->Authenticate({bearer}));
        if (request.listing) {
          return identity.May(Role::kSubscribe, request.stream)
                     ? absl::OkStatus()
                     : absl::PermissionDeniedError("not listed");
        }
        if (request.op == web::WebOp::kList) return absl::OkStatus();
        return authorizer->Permit(identity, Role::kSubscribe, request.stream);
      };
    }
    ASSIGN_OR_RETURN(
        server->web_,
        web::WebEndpoint::Start(std::move(web_options), server->hub_.get(),
                                server->ticker_.get()));
    server->web_url_ = server->web_->url();
  }

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  AddLimitArgs(config.hub.limits, &builder);
  builder.AddListeningPort(config.listen, credentials, &server->port_);
  builder.RegisterService(server->service_.get());
  server->server_ = builder.BuildAndStart();
  if (server->server_ == nullptr || server->port_ == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", config.listen));
  }
  server->address_ =
      absl::StrCat(ListenHost(config.listen), ":", server->port_);
  if (grpc::HealthCheckServiceInterface* health =
          server->server_->GetHealthCheckService()) {
    health->SetServingStatus(true);
    if (server->relay_ != nullptr) {
      server->relay_->SetConnectionListener([health](bool connected) {
        health->SetServingStatus(kClusterHealthService, connected);
      });
    }
  }
  server->ticker_->Start();
  const double idle_s = config.hub.limits.publisher_idle_timeout_s;
  if (idle_s > 0) {
    server->idle_reaper_ = std::make_unique<IdleReaper>(
        server->hub_.get(),
        std::min(absl::Seconds(1), absl::Seconds(idle_s) / 4));
  }
  return server;
}

MocastServer::~MocastServer() { Shutdown(); }

absl::StatusOr<Authorizer::ReloadSummary> MocastServer::ReloadAuthTokens() {
  if (authorizer_ == nullptr) {
    return absl::FailedPreconditionError("no --auth-tokens file to reload");
  }
  return authorizer_->Reload();
}

int MocastServer::metrics_port() const {
  return metrics_ == nullptr ? 0 : metrics_->port();
}

void MocastServer::Shutdown(absl::Duration grace) {
  {
    absl::MutexLock lock(&mu_);
    if (shut_down_) return;
    shut_down_ = true;
  }
  if (server_ != nullptr) {
    if (grpc::HealthCheckServiceInterface* health =
            server_->GetHealthCheckService()) {
      health->SetServingStatus(false);
    }
  }
  // Subscribers and watchers get UNAVAILABLE first; the publishers' next
  // batch is refused.
  if (hub_ != nullptr) hub_->Shutdown();
  // After the hub: the streams' ends are published to the cluster.
  if (relay_ != nullptr) relay_->Stop();
  if (ticker_ != nullptr) ticker_->Stop();
  if (idle_reaper_ != nullptr) idle_reaper_->Stop();
  web_.reset();  // its sessions got 1001 from the hub and the ticker
  if (server_ != nullptr) {
    server_->Shutdown(absl::ToChronoTime(absl::Now() + grace));
    server_->Wait();
  }
  metrics_.reset();
}

}  // namespace mocast::server
