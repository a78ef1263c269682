#include "server/web/web_session.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "civetweb.h"
#include "server/web/ws_framing.h"

namespace mocast::server::web {
namespace {

// Bytes of a server frame's header for a payload of `size` bytes.
size_t FrameHeaderBytes(size_t size) {
  return size < 126 ? 2 : size <= 0xffff ? 4 : 10;
}

}  // namespace

WebSession::WebSession(mg_connection* connection, StreamHub* hub,
                       StatsTicker* ticker, const WebAuthorizer* authorize)
    : hub_(hub),
      ticker_(ticker),
      authorize_(authorize),
      connection_(connection) {}

WebSession::~WebSession() {
  if (writer_.joinable()) OnClosed();
}

void WebSession::Start() {
  writer_ = std::thread([this] { RunWriter(); });
}

bool WebSession::OnFrame(int bits, const char* data, size_t size) {
  const bool fin = (bits & 0x80) != 0;
  const int opcode = bits & 0x0f;
  {
    // After our close, any frame from the client (its close's echo is
    // due) ends the connection.
    absl::MutexLock lock(&write_mu_);
    if (close_sent_) return false;
  }
  if ((bits & 0x70) != 0) {
    return Refuse(kCloseProtocolError,
                  "a frame with reserved bits set (no extension was agreed)");
  }
  switch (opcode) {
    case MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE: {
      // Echo the client's code (RFC 6455 5.5.1), then close.
      uint16_t code = kCloseNormal;
      if (size >= 2) {
        code =
            static_cast<uint16_t>((static_cast<unsigned char>(data[0]) << 8) |
                                  static_cast<unsigned char>(data[1]));
      }
      Send(MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, ClosePayload(code, ""));
      return false;
    }
    case MG_WEBSOCKET_OPCODE_PING:
      if (!fin || size > 125) {
        return Refuse(kCloseProtocolError,
                      "a ping that is fragmented or over 125 bytes");
      }
      Send(MG_WEBSOCKET_OPCODE_PONG, std::string(data, size));
      return true;
    case MG_WEBSOCKET_OPCODE_PONG:
      return true;
    case MG_WEBSOCKET_OPCODE_TEXT:
      if (!fin) {
        return Refuse(kCloseUnsupportedData,
                      "a fragmented message: send the JSON request in one "
                      "frame");
      }
      if (size > kMaxRequestBytes) {
        return Refuse(kCloseMessageTooBig,
                      absl::StrCat("a message of ", size, " bytes, over the ",
                                   kMaxRequestBytes, " a request may have"));
      }
      return HandleRequest(data, size);
    case MG_WEBSOCKET_OPCODE_BINARY:
      return Refuse(kCloseUnsupportedData,
                    "a binary message where a JSON request was expected");
    case MG_WEBSOCKET_OPCODE_CONTINUATION:
      return Refuse(kCloseProtocolError,
                    "a continuation frame with no message to continue");
    default:
      return Refuse(kCloseProtocolError,
                    absl::StrCat("a frame with the reserved opcode ", opcode));
  }
}

bool WebSession::HandleRequest(const char* data, size_t size) {
  if (request_taken_) {
    return Refuse(kClosePolicyViolation,
                  "a session takes one request: open another WebSocket to "
                  "change it");
  }
  request_taken_ = true;
  absl::StatusOr<WebRequest> request =
      ParseWebRequest(absl::string_view(data, size));
  if (!request.ok()) {
    return Refuse(CloseCodeForStatus(request.status()),
                  std::string(request.status().message()));
  }
  // The endpoint's authorizer (WebOptions::authorize, --auth-tokens) sees
  // the request with its token.
  if (authorize_ != nullptr && *authorize_) {
    if (absl::Status status = (*authorize_)(*request); !status.ok()) {
      return Refuse(CloseCodeForStatus(status), std::string(status.message()));
    }
  }
  switch (request->op) {
    case WebOp::kSubscribe: {
      SubscribeOptions options;
      options.stream = request->stream;
      options.target_bitrate_bps = request->tier_bps;
      options.groups = request->groups;
      options.format = DeliveryFormat::kDecoded;
      options.wait_for_stream = request->wait;
      auto subscriber = std::make_shared<Subscriber>(std::move(options), this);
      {
        absl::MutexLock lock(&mu_);
        subscriber_ = subscriber;
        finished_ = false;
      }
      if (absl::Status status = hub_->Subscribe(subscriber); !status.ok()) {
        subscriber->End(status);
      }
      return true;
    }
    case WebOp::kStats: {
      std::shared_ptr<Stream> stream = hub_->Find(request->stream);
      if (stream == nullptr) {
        return Refuse(kCloseNotFound,
                      absl::StrCat("no live stream \"", request->stream, "\""));
      }
      auto watcher = std::make_shared<StatsWatcher>(
          std::move(stream), absl::Seconds(request->interval_s), this);
      {
        absl::MutexLock lock(&mu_);
        watcher_ = watcher;
        finished_ = false;
      }
      if (absl::Status status = ticker_->Add(watcher); !status.ok()) {
        watcher->End(status);
      }
      return true;
    }
    case WebOp::kList: {
      absl::MutexLock lock(&mu_);
      list_token_ = request->token;
      list_interval_ = absl::Seconds(request->interval_s);
      next_list_ = absl::Now();
      return true;
    }
  }
  return true;
}

std::vector<std::shared_ptr<Stream>> WebSession::ListedStreams() {
  std::vector<std::shared_ptr<Stream>> streams = hub_->Streams();
  if (authorize_ == nullptr || !*authorize_) return streams;
  // As ListStreams does: a token sees the streams it may subscribe to.
  WebRequest probe;
  probe.op = WebOp::kSubscribe;
  {
    absl::MutexLock lock(&mu_);
    probe.token = list_token_;
  }
  probe.listing = true;
  std::vector<std::shared_ptr<Stream>> listed;
  for (std::shared_ptr<Stream>& stream : streams) {
    probe.stream = stream->name();
    if ((*authorize_)(probe).ok()) listed.push_back(std::move(stream));
  }
  return listed;
}

bool WebSession::Refuse(uint16_t code, const std::string& reason) {
  Send(MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE, ClosePayload(code, reason));
  return false;
}

bool WebSession::Send(int opcode, const std::string& payload) {
  absl::MutexLock lock(&write_mu_);
  if (connection_ == nullptr || close_sent_) return false;
  if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) close_sent_ = true;
  return mg_websocket_write(connection_, opcode, payload.data(),
                            payload.size()) > 0;
}

void WebSession::Enqueue(Outgoing outgoing) {
  absl::MutexLock lock(&mu_);
  queue_.push_back(std::move(outgoing));
}

void WebSession::Close(uint16_t code, const std::string& reason) {
  absl::MutexLock lock(&mu_);
  if (close_queued_) return;
  close_queued_ = true;
  queue_.push_back({MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE,
                    ClosePayload(code, reason), Completion::kNone});
}

bool WebSession::Drained() const {
  absl::MutexLock lock(&mu_);
  return queue_.empty() && !in_flight_;
}

size_t WebSession::WriteMessage(const OutboundMessage& message) {
  Outgoing outgoing;
  outgoing.completion = Completion::kSubscriber;
  switch (message.kind) {
    case OutboundMessage::Kind::kStart:
      outgoing.opcode = MG_WEBSOCKET_OPCODE_TEXT;
      outgoing.payload = StartJson(*message.start);
      break;
    case OutboundMessage::Kind::kGap:
      outgoing.opcode = MG_WEBSOCKET_OPCODE_TEXT;
      outgoing.payload = GapJson(message.gap);
      break;
    case OutboundMessage::Kind::kPacket:
      outgoing.opcode = MG_WEBSOCKET_OPCODE_BINARY;
      outgoing.payload = EncodeFramesMessage(*message.packet);
      break;
    case OutboundMessage::Kind::kBatch: {
      // Sessions ask for no batching; should a batch come, its frames go
      // as one frames message.
      OutboundPacket merged;
      int rows = 0;
      for (const auto& packet : message.batch) rows += packet->num_frames();
      if (!message.batch.empty()) {
        merged.frames.resize(rows, message.batch.front()->frames.cols());
        merged.server_time_us = message.batch_time_us;
      }
      int row = 0;
      for (const auto& packet : message.batch) {
        merged.frames.middleRows(row, packet->num_frames()) = packet->frames;
        row += packet->num_frames();
        merged.sequences.insert(merged.sequences.end(),
                                packet->sequences.begin(),
                                packet->sequences.end());
        merged.capture_times_us.insert(merged.capture_times_us.end(),
                                       packet->capture_times_us.begin(),
                                       packet->capture_times_us.end());
      }
      outgoing.opcode = MG_WEBSOCKET_OPCODE_BINARY;
      outgoing.payload = EncodeFramesMessage(merged);
      break;
    }
  }
  const size_t bytes =
      outgoing.payload.size() + FrameHeaderBytes(outgoing.payload.size());
  Enqueue(std::move(outgoing));
  return bytes;
}

void WebSession::WriteStats(const StreamStats& stats) {
  Enqueue({MG_WEBSOCKET_OPCODE_TEXT, StatsJson(stats), Completion::kWatcher});
}

void WebSession::FinishCall(const absl::Status& status) {
  const std::string reason = status.ok() ? std::string("the stream ended")
                                         : std::string(status.message());
  absl::MutexLock lock(&mu_);
  finished_ = true;
  if (close_queued_) return;
  close_queued_ = true;
  queue_.push_back({MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE,
                    ClosePayload(CloseCodeForStatus(status), reason),
                    Completion::kNone});
}

bool WebSession::WriterReady() const {
  return !queue_.empty() || (closed_ && finished_) || absl::Now() >= next_list_;
}

void WebSession::RunWriter() {
  while (true) {
    Outgoing outgoing;
    bool list_due = false;
    std::shared_ptr<Subscriber> subscriber;
    std::shared_ptr<StatsWatcher> watcher;
    {
      absl::MutexLock lock(&mu_);
      mu_.AwaitWithDeadline(absl::Condition(this, &WebSession::WriterReady),
                            next_list_);
      if (!queue_.empty()) {
        outgoing = std::move(queue_.front());
        queue_.pop_front();
        in_flight_ = true;
      } else if (closed_ && finished_) {
        return;
      } else if (absl::Now() >= next_list_) {
        list_due = true;
        next_list_ = absl::Now() + list_interval_;
      } else {
        continue;
      }
      subscriber = subscriber_;
      watcher = watcher_;
    }
    if (list_due) {
      Send(MG_WEBSOCKET_OPCODE_TEXT, ListJson(ListedStreams()));
      continue;
    }
    const bool ok = Send(outgoing.opcode, outgoing.payload);
    {
      absl::MutexLock lock(&mu_);
      in_flight_ = false;
    }
    // With no lock held: the completion may queue the next message.
    if (outgoing.completion == Completion::kSubscriber && subscriber) {
      subscriber->OnWriteDone(ok);
    } else if (outgoing.completion == Completion::kWatcher && watcher) {
      watcher->OnWriteDone(ok);
    }
  }
}

void WebSession::OnClosed() {
  {
    absl::MutexLock lock(&write_mu_);
    connection_ = nullptr;
  }
  std::shared_ptr<Subscriber> subscriber;
  std::shared_ptr<StatsWatcher> watcher;
  {
    absl::MutexLock lock(&mu_);
    closed_ = true;
    subscriber = subscriber_;
    watcher = watcher_;
  }
  if (subscriber != nullptr) subscriber->OnCancel();
  if (watcher != nullptr) watcher->OnCancel();
  if (writer_.joinable()) writer_.join();
  if (subscriber != nullptr) subscriber->OnDone();
  if (watcher != nullptr) watcher->OnDone();
}

}  // namespace mocast::server::web
