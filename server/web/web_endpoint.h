// WebEndpoint: mocastd's web viewer. civetweb serves the static files of
// the viewer (server/web/static, with three.js, copied into the build
// output) over HTTP and WebSocket sessions at /ws (server/web/web_session.h:
// decoded frames, stats, the stream list) on their own port. A session is
// one more subscriber or stats watcher of the hub, in this process.
//
// civetweb holds one worker thread per open WebSocket (its read loop); the
// endpoint bounds them at WebOptions::max_sessions, and a session past the
// bound is closed with 4429.
//
// Thread-safe. The hub and the ticker must outlive the endpoint. Stop()
// closes every session with 1001 after what is queued for it (bounded by
// a second) and stops the server.
#ifndef MOCAST_SERVER_WEB_WEB_ENDPOINT_H_
#define MOCAST_SERVER_WEB_WEB_ENDPOINT_H_

#include <map>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/synchronization/mutex.h"
#include "server/stats_ticker.h"
#include "server/stream_hub.h"
#include "server/web/web_session.h"

struct mg_connection;
struct mg_context;

namespace mocast::server::web {

struct WebOptions {
  // "HOST:PORT" as NormalizeListenAddress gives it; port 0 picks a free one.
  std::string listen = "127.0.0.1:0";
  // The viewer's files (index.html, viewer.js, vendor/three/...).
  std::string static_dir = DefaultStaticDir();
  // Most open WebSocket sessions.
  int max_sessions = 32;
  // Called with each session's request (its "token" field included) before
  // it is served, and for each stream a list would show (request.listing);
  // empty: every request is served. MocastServer sets it from
  // --auth-tokens.
  WebAuthorizer authorize;

  // The build output's copy of server/web/static.
  static std::string DefaultStaticDir();
};

// "HOST:PORT" from what --web-listen takes: "HOST:PORT", ":PORT" or "PORT"
// (the last two on loopback, 127.0.0.1). InvalidArgument for an empty
// host with brackets, or a port that is not a number in [0, 65535].
absl::StatusOr<std::string> NormalizeListenAddress(absl::string_view text);

class WebEndpoint {
 public:
  // Listens on options.listen. InvalidArgument for a bad address;
  // FailedPrecondition when civetweb lacks WebSocket support or the static
  // files are missing; Unavailable if it cannot listen there.
  static absl::StatusOr<std::unique_ptr<WebEndpoint>> Start(
      WebOptions options, StreamHub* hub, StatsTicker* ticker);

  // Stop()s.
  ~WebEndpoint();

  WebEndpoint(const WebEndpoint&) = delete;
  WebEndpoint& operator=(const WebEndpoint&) = delete;

  int port() const { return port_; }
  // "http://127.0.0.1:8080/".
  const std::string& url() const { return url_; }

  // Idempotent.
  void Stop();

 private:
  WebEndpoint(WebOptions options, StreamHub* hub, StatsTicker* ticker);

  static void OnReady(mg_connection* connection, void* endpoint);
  static int OnData(mg_connection* connection, int bits, char* data,
                    size_t size, void* endpoint);
  static void OnClose(const mg_connection* connection, void* endpoint);

  const WebOptions options_;
  StreamHub* const hub_;
  StatsTicker* const ticker_;
  mg_context* context_ = nullptr;
  int port_ = 0;
  std::string url_;

  absl::Mutex mu_;
  std::map<const mg_connection*, std::shared_ptr<WebSession>> sessions_
      ABSL_GUARDED_BY(mu_);
  bool stopping_ ABSL_GUARDED_BY(mu_) = false;
};

}  // namespace mocast::server::web

#endif  // MOCAST_SERVER_WEB_WEB_ENDPOINT_H_
