// WebSession: one WebSocket connection of the web endpoint. Its first (and
// only) message is a JSON request (server/web/ws_messages.h): a decoded
// subscription (the session is the sink of a hub Subscriber, format
// kDecoded), a stats watch (the sink of a StatsWatcher on the server's
// StatsTicker) or a stream list sent every interval. Bad input is answered
// with a close code and a reason (server/web/ws_framing.h) and touches
// nothing else.
//
// Threads: civetweb's worker for the connection reads (OnFrame, OnClosed);
// the session's own writer thread does every write of messages, so that a
// slow browser blocks only that thread, never the publisher's fan-out or
// the stats ticker, which only queue (the Subscriber's bounded queue keeps
// at most one message in the session's queue at a time).
//
// Thread-safe. The hub, the ticker and the options must outlive the
// session; the connection is used until OnClosed() returns.
#ifndef MOCAST_SERVER_WEB_WEB_SESSION_H_
#define MOCAST_SERVER_WEB_WEB_SESSION_H_

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "server/stats_ticker.h"
#include "server/stats_watcher.h"
#include "server/stream_hub.h"
#include "server/subscriber.h"
#include "server/web/ws_messages.h"

struct mg_connection;

namespace mocast::server::web {

// Decides whether a request may proceed (its token, its stream); OK or the
// status the client is closed with (UNAUTHENTICATED: 4401,
// PERMISSION_DENIED: 4403).
using WebAuthorizer = std::function<absl::Status(const WebRequest& request)>;

class WebSession final : public SubscriberSink, public StatsSink {
 public:
  // `authorize` may be empty (everything allowed).
  WebSession(mg_connection* connection, StreamHub* hub, StatsTicker* ticker,
             const WebAuthorizer* authorize);
  // The writer must be stopped: OnClosed().
  ~WebSession() override;

  WebSession(const WebSession&) = delete;
  WebSession& operator=(const WebSession&) = delete;

  // Starts the writer thread.
  void Start();

  // civetweb's worker: one frame from the client (`bits`: its first byte,
  // FIN, RSV and opcode). False closes the connection.
  bool OnFrame(int bits, const char* data, size_t size);
  // civetweb's worker: the connection is closing. Stops every write, ends
  // the subscription or watch, joins the writer; blocks until then.
  void OnClosed();

  // Queues a close frame after what is queued, unless one was queued or
  // sent already.
  void Close(uint16_t code, const std::string& reason);
  // True while nothing waits in the session's queue.
  bool Drained() const;

  // SubscriberSink and StatsSink (a session has one of the two).
  size_t WriteMessage(const OutboundMessage& message) override;
  void WriteStats(const StreamStats& stats) override;
  void FinishCall(const absl::Status& status) override;

 private:
  enum class Completion { kNone, kSubscriber, kWatcher };
  struct Outgoing {
    int opcode = 0;
    std::string payload;
    Completion completion = Completion::kNone;
  };

  bool HandleRequest(const char* data, size_t size);
  // Answers from the reader: a close frame at once; later writes are
  // dropped. Returns false (for OnFrame).
  bool Refuse(uint16_t code, const std::string& reason);
  // The hub's streams that the list request's token may subscribe to (all
  // without an authorize hook).
  std::vector<std::shared_ptr<Stream>> ListedStreams();
  // Writes one message; false when it is not written (the connection is
  // gone or closed, or the write failed).
  bool Send(int opcode, const std::string& payload);
  void Enqueue(Outgoing outgoing);
  bool WriterReady() const ABSL_SHARED_LOCKS_REQUIRED(mu_);
  void RunWriter();

  StreamHub* const hub_;
  StatsTicker* const ticker_;
  const WebAuthorizer* const authorize_;

  // The reader's.
  bool request_taken_ = false;

  absl::Mutex write_mu_;
  mg_connection* connection_ ABSL_GUARDED_BY(write_mu_);  // null once closed
  bool close_sent_ ABSL_GUARDED_BY(write_mu_) = false;

  mutable absl::Mutex mu_;
  std::shared_ptr<Subscriber> subscriber_ ABSL_GUARDED_BY(mu_);
  std::shared_ptr<StatsWatcher> watcher_ ABSL_GUARDED_BY(mu_);
  std::deque<Outgoing> queue_ ABSL_GUARDED_BY(mu_);
  bool close_queued_ ABSL_GUARDED_BY(mu_) = false;
  // True while no subscriber or watcher may still call the sink.
  bool finished_ ABSL_GUARDED_BY(mu_) = true;
  bool closed_ ABSL_GUARDED_BY(mu_) = false;     // OnClosed() has begun
  bool in_flight_ ABSL_GUARDED_BY(mu_) = false;  // the writer is sending
  absl::Duration list_interval_ ABSL_GUARDED_BY(mu_) = absl::ZeroDuration();
  std::string list_token_ ABSL_GUARDED_BY(mu_);  // the list request's
  absl::Time next_list_ ABSL_GUARDED_BY(mu_) = absl::InfiniteFuture();
  std::thread writer_;
};

}  // namespace mocast::server::web

#endif  // MOCAST_SERVER_WEB_WEB_SESSION_H_
