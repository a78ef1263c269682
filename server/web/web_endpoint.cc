#include "server/web/web_endpoint.h"

#include <filesystem>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "civetweb.h"
#include "server/web/ws_framing.h"

namespace mocast::server::web {
namespace {

constexpr char kWebSocketPath[] = "/ws";

// civetweb logs to stderr unless told otherwise; its errors reach the
// client as HTTP statuses or close codes already.
int QuietLog(const mg_connection*, const char*) { return 1; }

std::string HostOf(const std::string& address) {
  return address.substr(0, address.rfind(':'));
}

}  // namespace

std::string WebOptions::DefaultStaticDir() { return MOCAST_WEB_STATIC_DIR; }

absl::StatusOr<std::string> NormalizeListenAddress(absl::string_view text) {
  std::string host = "127.0.0.1";
  absl::string_view port_text = text;
  const size_t colon = text.rfind(':');
  if (colon != absl::string_view::npos) {
    if (colon > 0) host = std::string(text.substr(0, colon));
    port_text = text.substr(colon + 1);
  }
  int port = -1;
  if (!absl::SimpleAtoi(port_text, &port) || port < 0 || port > 65535) {
    return absl::InvalidArgumentError(absl::StrCat(
        "web address \"", text, "\": the port is not a number in [0, 65535]"));
  }
  if (host == "[]") {
    return absl::InvalidArgumentError(
        absl::StrCat("web address \"", text, "\" has an empty host"));
  }
  return absl::StrCat(host, ":", port);
}

WebEndpoint::WebEndpoint(WebOptions options, StreamHub* hub,
                         StatsTicker* ticker)
    : options_(std::move(options)), hub_(hub), ticker_(ticker) {}

absl::StatusOr<std::unique_ptr<WebEndpoint>> WebEndpoint::Start(
    WebOptions options, StreamHub* hub, StatsTicker* ticker) {
  absl::StatusOr<std::string> listen = NormalizeListenAddress(options.listen);
  if (!listen.ok()) return listen.status();
  options.listen = *listen;
  std::error_code error;
  if (!std::filesystem::is_regular_file(
          std::filesystem::path(options.static_dir) / "index.html", error)) {
    return absl::FailedPreconditionError(
        absl::StrCat("the web viewer's files are not in ", options.static_dir,
                     " (build the mocast_web_static target)"));
  }
  mg_init_library(0);
  if (mg_check_feature(MG_FEATURES_WEBSOCKET) == 0) {
    mg_exit_library();
    return absl::FailedPreconditionError(
        "this civetweb is built without WebSocket support");
  }
  std::unique_ptr<WebEndpoint> endpoint(
      new WebEndpoint(std::move(options), hub, ticker));
  const WebOptions& o = endpoint->options_;
  // One worker per WebSocket session, and a few for the files.
  const std::string threads = absl::StrCat(o.max_sessions + 8);
  // Name and value pairs. An idle session is pinged every 5 s
  // (websocket_timeout_ms); one that stops answering is dropped.
  // clang-format off
  const char* config[] = {
      "listening_ports", o.listen.c_str(),
      "document_root", o.static_dir.c_str(),
      "num_threads", threads.c_str(),
      "enable_directory_listing", "no",
      "request_timeout_ms", "10000",
      "websocket_timeout_ms", "5000",
      "enable_websocket_ping_pong", "yes",
      "static_file_max_age", "0",
      "additional_header", "X-Content-Type-Options: nosniff",
      nullptr};
  // clang-format on
  mg_callbacks callbacks{};
  callbacks.log_message = QuietLog;
  endpoint->context_ = mg_start(&callbacks, nullptr, config);
  if (endpoint->context_ == nullptr) {
    mg_exit_library();
    return absl::UnavailableError(
        absl::StrCat("cannot serve the web viewer on ", o.listen));
  }
  mg_set_websocket_handler(endpoint->context_, kWebSocketPath, nullptr,
                           &WebEndpoint::OnReady, &WebEndpoint::OnData,
                           &WebEndpoint::OnClose, endpoint.get());
  mg_server_port ports[4] = {};
  const int count = mg_get_server_ports(endpoint->context_, 4, ports);
  if (count < 1 || ports[0].port <= 0) {
    endpoint->Stop();
    return absl::UnavailableError(absl::StrCat(
        "cannot serve the web viewer on ", o.listen, ": no port bound"));
  }
  endpoint->port_ = ports[0].port;
  endpoint->url_ =
      absl::StrCat("http://", HostOf(o.listen), ":", endpoint->port_, "/");
  return endpoint;
}

WebEndpoint::~WebEndpoint() { Stop(); }

void WebEndpoint::Stop() {
  std::vector<std::shared_ptr<WebSession>> sessions;
  {
    absl::MutexLock lock(&mu_);
    if (stopping_) return;
    stopping_ = true;
    for (const auto& [connection, session] : sessions_) {
      sessions.push_back(session);
    }
  }
  if (context_ == nullptr) return;
  for (const auto& session : sessions) {
    session->Close(kCloseGoingAway, "the server is shutting down");
  }
  // Lets the writers send what is queued (the close frames) before
  // civetweb drops the connections; bounded, so that a stalled browser
  // cannot hold the shutdown.
  const absl::Time deadline = absl::Now() + absl::Seconds(1);
  for (const auto& session : sessions) {
    while (!session->Drained() && absl::Now() < deadline) {
      absl::SleepFor(absl::Milliseconds(5));
    }
  }
  sessions.clear();
  mg_stop(context_);  // joins the workers; each open session's OnClose runs
  context_ = nullptr;
  mg_exit_library();
}

void WebEndpoint::OnReady(mg_connection* connection, void* data) {
  auto* endpoint = static_cast<WebEndpoint*>(data);
  auto session = std::make_shared<WebSession>(connection, endpoint->hub_,
                                              endpoint->ticker_,
                                              &endpoint->options_.authorize);
  bool full = false;
  bool stopping = false;
  {
    absl::MutexLock lock(&endpoint->mu_);
    full = static_cast<int>(endpoint->sessions_.size()) >=
           endpoint->options_.max_sessions;
    stopping = endpoint->stopping_;
    endpoint->sessions_[connection] = session;
  }
  session->Start();
  if (stopping) {
    session->Close(kCloseGoingAway, "the server is shutting down");
  } else if (full) {
    session->Close(
        kCloseResourceExhausted,
        absl::StrCat("the server already has ", endpoint->options_.max_sessions,
                     " web sessions, its limit"));
  }
}

int WebEndpoint::OnData(mg_connection* connection, int bits, char* data,
                        size_t size, void* endpoint_data) {
  auto* endpoint = static_cast<WebEndpoint*>(endpoint_data);
  std::shared_ptr<WebSession> session;
  {
    absl::MutexLock lock(&endpoint->mu_);
    auto it = endpoint->sessions_.find(connection);
    if (it != endpoint->sessions_.end()) session = it->second;
  }
  if (session == nullptr) return 0;
  return session->OnFrame(bits, data, size) ? 1 : 0;
}

void WebEndpoint::OnClose(const mg_connection* connection, void* data) {
  auto* endpoint = static_cast<WebEndpoint*>(data);
  std::shared_ptr<WebSession> session;
  {
    absl::MutexLock lock(&endpoint->mu_);
    auto it = endpoint->sessions_.find(connection);
    if (it == endpoint->sessions_.end()) return;
    session = std::move(it->second);
    endpoint->sessions_.erase(it);
  }
  session->OnClosed();
}

}  // namespace mocast::server::web
