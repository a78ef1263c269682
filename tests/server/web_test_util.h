// A minimal WebSocket client for the web endpoint's tests (RFC 6455 client
// side: the upgrade request, masked frames, unfragmented server messages;
// pings are answered, a close is echoed), over a blocking loopback TCP socket.
// Every read is bounded by a 20 s socket timeout.
#ifndef MOCAST_TESTS_SERVER_WEB_TEST_UTIL_H_
#define MOCAST_TESTS_SERVER_WEB_TEST_UTIL_H_

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <optional>
#include <random>
#include <string>

namespace mocast::server::testing {

struct WsMessage {
  int opcode = 0;  // 1 text, 2 binary, 8 close
  std::string payload;

  // A close frame's code and reason.
  int close_code() const {
    return payload.size() >= 2 ? (static_cast<unsigned char>(payload[0]) << 8) |
                                     static_cast<unsigned char>(payload[1])
                               : 1005;
  }
  std::string close_reason() const {
    return payload.size() > 2 ? payload.substr(2) : "";
  }
};

class WsClient {
 public:
  // Connects to 127.0.0.1:port and upgrades at `path`; connected() tells.
  explicit WsClient(int port, const std::string& path = "/ws") {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    if (fd_ < 0) return;
    timeval timeout{20, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
    setsockopt(fd_, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof(timeout));
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<uint16_t>(port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) !=
        0) {
      Shut();
      return;
    }
    const std::string request =
        "GET " + path +
        " HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
        "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        "Sec-WebSocket-Version: 13\r\n\r\n";
    if (!WriteAll(request)) return;
    std::string response;
    char c;
    while (response.find("\r\n\r\n") == std::string::npos &&
           response.size() < 8192) {
      if (read(fd_, &c, 1) != 1) {
        Shut();
        return;
      }
      response.push_back(c);
    }
    // The key above is RFC 6455's example: its accept value is known.
    upgraded_ =
        response.rfind("HTTP/1.1 101", 0) == 0 &&
        response.find("s3pPLMBiTxaQ9kYGzzhZRbK+xOo=") != std::string::npos;
  }

  ~WsClient() { Shut(); }

  bool connected() const { return fd_ >= 0 && upgraded_; }

  // One masked frame: first byte `bits` (FIN, RSV, opcode) and `payload`.
  bool SendFrame(int bits, const std::string& payload) {
    if ((bits & 0x0f) == 8) close_sent_ = true;
    std::string frame;
    frame.push_back(static_cast<char>(bits));
    const size_t n = payload.size();
    if (n < 126) {
      frame.push_back(static_cast<char>(0x80 | n));
    } else if (n <= 0xffff) {
      frame.push_back(static_cast<char>(0x80 | 126));
      frame.push_back(static_cast<char>(n >> 8));
      frame.push_back(static_cast<char>(n & 0xff));
    } else {
      frame.push_back(static_cast<char>(0x80 | 127));
      for (int i = 7; i >= 0; --i) {
        frame.push_back(
            static_cast<char>((static_cast<uint64_t>(n) >> (8 * i)) & 0xff));
      }
    }
    const uint32_t key = static_cast<uint32_t>(rng_());
    char mask[4];
    std::memcpy(mask, &key, 4);
    frame.append(mask, 4);
    for (size_t i = 0; i < n; ++i) frame.push_back(payload[i] ^ mask[i & 3]);
    return WriteAll(frame);
  }
  bool SendText(const std::string& text) { return SendFrame(0x81, text); }
  bool SendRaw(const std::string& bytes) { return WriteAll(bytes); }

  // The next data or close message (pings answered on the way); nullopt on
  // EOF, error or timeout.
  std::optional<WsMessage> Read() {
    for (int i = 0; i < 1000; ++i) {
      unsigned char head[2];
      if (!ReadExact(reinterpret_cast<char*>(head), 2)) return std::nullopt;
      uint64_t n = head[1] & 0x7f;
      if (n == 126) {
        unsigned char ext[2];
        if (!ReadExact(reinterpret_cast<char*>(ext), 2)) return std::nullopt;
        n = (ext[0] << 8) | ext[1];
      } else if (n == 127) {
        unsigned char ext[8];
        if (!ReadExact(reinterpret_cast<char*>(ext), 8)) return std::nullopt;
        n = 0;
        for (unsigned char b : ext) n = (n << 8) | b;
      }
      if (n > (64u << 20)) return std::nullopt;
      WsMessage message;
      message.opcode = head[0] & 0x0f;
      message.payload.resize(n);
      if (n > 0 && !ReadExact(message.payload.data(), n)) return std::nullopt;
      if (message.opcode == 9) {
        SendFrame(0x8a, message.payload);
        continue;
      }
      if (message.opcode == 10) continue;
      if (message.opcode == 8 && !close_sent_) {
        // Echo the server's close, as RFC 6455 5.5.1 asks (browsers do).
        SendFrame(0x88, message.payload.substr(0, 2));
      }
      return message;
    }
    return std::nullopt;
  }

  // Reads until a close frame; its message, or nullopt.
  std::optional<WsMessage> ReadUntilClose(int max_messages = 100000) {
    for (int i = 0; i < max_messages; ++i) {
      std::optional<WsMessage> message = Read();
      if (!message.has_value() || message->opcode == 8) return message;
    }
    return std::nullopt;
  }

  // Sends a close (1000) and reads until the server's close or EOF.
  void Close() {
    SendFrame(0x88, std::string("\x03\xe8", 2));
    ReadUntilClose();
    Shut();
  }

 private:
  bool WriteAll(const std::string& bytes) {
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = write(fd_, bytes.data() + done, bytes.size() - done);
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }
  bool ReadExact(char* out, size_t size) {
    size_t done = 0;
    while (done < size) {
      const ssize_t n = read(fd_, out + done, size - done);
      if (n <= 0) return false;
      done += static_cast<size_t>(n);
    }
    return true;
  }
  void Shut() {
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }

  int fd_ = -1;
  bool upgraded_ = false;
  bool close_sent_ = false;
  std::mt19937 rng_{27};
};

// A frames message (server/web/ws_framing.h), decoded from its bytes.
struct WsFrames {
  uint16_t version = 0;
  uint16_t flags = 0;
  uint64_t first_sequence = 0;
  int64_t server_time_us = 0;
  std::vector<uint64_t> sequences;
  std::vector<int64_t> capture_times_us;
  std::vector<std::vector<float>> values;  // one row per frame
};

inline std::optional<WsFrames> DecodeWsFrames(const std::string& bytes) {
  auto u = [&bytes](size_t offset, int size) {
    uint64_t v = 0;
    for (int i = size - 1; i >= 0; --i) {
      v = (v << 8) | static_cast<unsigned char>(bytes[offset + i]);
    }
    return v;
  };
  if (bytes.size() < 32 || bytes.compare(0, 4, "MCWF") != 0)
    return std::nullopt;
  WsFrames out;
  out.version = static_cast<uint16_t>(u(4, 2));
  out.flags = static_cast<uint16_t>(u(6, 2));
  const uint64_t frames = u(8, 4);
  const uint64_t channels = u(12, 4);
  out.first_sequence = u(16, 8);
  out.server_time_us = static_cast<int64_t>(u(24, 8));
  if (bytes.size() != 32 + 16 * frames + 4 * frames * channels)
    return std::nullopt;
  for (uint64_t f = 0; f < frames; ++f) {
    out.sequences.push_back(u(32 + 8 * f, 8));
    out.capture_times_us.push_back(
        static_cast<int64_t>(u(32 + 8 * frames + 8 * f, 8)));
  }
  const size_t values = 32 + 16 * frames;
  for (uint64_t f = 0; f < frames; ++f) {
    std::vector<float> row(channels);
    for (uint64_t c = 0; c < channels; ++c) {
      const uint32_t bits =
          static_cast<uint32_t>(u(values + 4 * (f * channels + c), 4));
      std::memcpy(&row[c], &bits, 4);
    }
    out.values.push_back(std::move(row));
  }
  return out;
}

}  // namespace mocast::server::testing

#endif  // MOCAST_TESTS_SERVER_WEB_TEST_UTIL_H_
