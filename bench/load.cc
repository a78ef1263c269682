// load: the fan-out benchmark. Starts mocastd (and nats-server for the
// baselines) on loopback, then P publishers and S subscribers per stream in
// this one process, all on callbacks (gRPC's callback client API, the NATS
// C client's shared delivery pool): no thread per subscriber. Publishers
// send the bundled clip resampled to 30 Hz at its real rate, one frame per
// tick, each stamped with its capture time; subscribers read the same clock
// when a message arrives.
//
// Systems, each measured in the same run and the same layout:
//   mocast        Subscribe, ENCODED delivery at one tier
//   mocast-b50    the same with max_delay_ms 50 (batched delivery)
//   nats-raw      each publisher on its own subject, the raw float32 frame
//   nats-packet   the same, carrying mocast's low-delay packet of the tier
//                 (codec::StreamEncoder in the publisher)
// and in the viewer layout (PxV: V viewers, each watching all P streams on
// one call or subscription; P x V subscriber streams):
//   mocast-v      one SubscribeMany call per viewer, max_delay_ms 0
//   mocast-v-b50  the same with max_delay_ms 50
//   nats-raw-v    one subscription per viewer on every publisher's subject
//                 (a wildcard), the raw float32 frame, one message a frame
//   nats-packet-v the same carrying mocast's packets
// NATS messages and mocast packets carry the same 16 bytes of metadata
// (sequence, capture time) beside their payload.
//
// Per shape (publishers x subscribers per stream): frames delivered per
// second, capture-to-delivery latency p50/p99/max, frames skipped, server
// CPU seconds per second and RSS (/proc/PID/stat, /proc/PID/status), message
// bytes per subscriber per second (serialized SubscribeResponse, or NATS
// payload) and TCP payload bytes per subscriber per second (tcp_info's
// bytes_received summed over this process's sockets: what the server sent,
// HTTP/2, gRPC or NATS framing included; /proc/PID/io would miss gRPC's
// sendmsg, which it does not count). Then a
// bounded capacity search: the most subscribers over 100 streams held with
// p99 < 100 ms, no frame skipped and at least 99 % of the frames delivered.
//
// Flags: load --help. Progress on stderr; the table on stdout and in
// bench/results/load.md (or --output).
#include <dirent.h>
#include <fcntl.h>
#include <linux/tcp.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "codec/stream_encoder.h"
#include "grpcpp/grpcpp.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "nats/nats.h"
#include "proto/convert.h"

namespace mocast::bench {
namespace {

using Clock = std::chrono::steady_clock;

int64_t NowUs() { return absl::ToUnixMicros(absl::Now()); }

// ---- What the subscribers measure ----

// Latency histogram: 0.1 ms buckets up to 10 s, the last one open.
class LatencyHistogram {
 public:
  static constexpr int kBuckets = 100001;
  LatencyHistogram() : buckets_(kBuckets) {}
  void Record(int64_t us) {
    if (us < 0) us = 0;
    const int64_t b = std::min<int64_t>(us / 100, kBuckets - 1);
    buckets_[b].fetch_add(1, std::memory_order_relaxed);
    int64_t max = max_us_.load(std::memory_order_relaxed);
    while (us > max && !max_us_.compare_exchange_weak(max, us)) {
    }
  }
  void Reset() {
    for (auto& b : buckets_) b.store(0, std::memory_order_relaxed);
    max_us_.store(0);
  }
  // Milliseconds; NaN without samples.
  double PercentileMs(double percent) const {
    uint64_t total = 0;
    for (const auto& b : buckets_) total += b.load(std::memory_order_relaxed);
    if (total == 0) return NAN;
    const uint64_t rank = std::max<uint64_t>(
        1, static_cast<uint64_t>(std::ceil(percent / 100.0 * total)));
    uint64_t seen = 0;
    for (int i = 0; i < kBuckets; ++i) {
      seen += buckets_[i].load(std::memory_order_relaxed);
      if (seen >= rank) return (i + 1) * 0.1;  // the bucket's upper edge
    }
    return max_ms();
  }
  double max_ms() const { return max_us_.load() / 1000.0; }

 private:
  std::vector<std::atomic<uint64_t>> buckets_;
  std::atomic<int64_t> max_us_{0};
};

struct Counters {
  std::atomic<bool> measuring{false};
  std::atomic<uint64_t> frames{0};
  std::atomic<uint64_t> messages{0};
  std::atomic<uint64_t> message_bytes{0};
  std::atomic<uint64_t> skipped{0};
  std::atomic<uint64_t> errors{0};
  LatencyHistogram latency;

  void Add(uint64_t frames_n, uint64_t bytes, int64_t latency_us) {
    if (!measuring.load(std::memory_order_relaxed)) return;
    frames.fetch_add(frames_n, std::memory_order_relaxed);
    messages.fetch_add(1, std::memory_order_relaxed);
    message_bytes.fetch_add(bytes, std::memory_order_relaxed);
    latency.Record(latency_us);
  }
  void Skip(uint64_t n) {
    if (measuring.load(std::memory_order_relaxed)) {
      skipped.fetch_add(n, std::memory_order_relaxed);
    }
  }
  void StartMeasuring() {
    frames = 0;
    messages = 0;
    message_bytes = 0;
    skipped = 0;
    latency.Reset();
    measuring = true;
  }
};

// ---- A server process ----

struct ProcSample {
  double cpu_s = 0;
  uint64_t rss_bytes = 0;
};

ProcSample SampleProc(pid_t pid) {
  ProcSample s;
  {
    std::ifstream in(absl::StrCat("/proc/", pid, "/stat"));
    std::string text((std::istreambuf_iterator<char>(in)),
                     std::istreambuf_iterator<char>());
    const size_t close = text.rfind(')');
    if (close != std::string::npos) {
      std::vector<std::string> fields =
          absl::StrSplit(text.substr(close + 2), ' ');
      // Fields 14 and 15 of stat(5) (utime, stime) are 12 and 13 here.
      if (fields.size() > 13) {
        s.cpu_s = (std::stod(fields[11]) + std::stod(fields[12])) /
                  sysconf(_SC_CLK_TCK);
      }
    }
  }
  {
    std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("VmRSS:", 0) == 0) {
        s.rss_bytes = std::stoull(line.substr(6)) * 1024;
      }
    }
  }
  return s;
}

// A child process with its stdout on a pipe.
class ServerProcess {
 public:
  // Starts argv; returns null on failure (said on stderr). quiet: its
  // stderr goes to /dev/null.
  static std::unique_ptr<ServerProcess> Start(std::vector<std::string> argv,
                                              bool quiet) {
    int out[2];
    if (pipe(out) != 0) return nullptr;
    const pid_t pid = fork();
    if (pid < 0) return nullptr;
    if (pid == 0) {
      dup2(out[1], 1);
      if (quiet) {
        const int null = open("/dev/null", O_WRONLY);
        dup2(null, 2);
      }
      close(out[0]);
      close(out[1]);
      std::vector<char*> args;
      for (std::string& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      execvp(args[0], args.data());
      std::fprintf(stderr, "load: cannot run %s: %s\n", args[0],
                   std::strerror(errno));
      _exit(127);
    }
    close(out[1]);
    return std::unique_ptr<ServerProcess>(new ServerProcess(pid, out[0]));
  }

  ~ServerProcess() { Stop(); }

  pid_t pid() const { return pid_; }

  // The rest of the first stdout line that starts with `prefix`, waiting up
  // to `timeout`; empty if none came.
  std::string WaitForLine(const std::string& prefix, absl::Duration timeout) {
    const absl::Time deadline = absl::Now() + timeout;
    std::string buffer;
    while (absl::Now() < deadline) {
      pollfd p{fd_, POLLIN, 0};
      const int ms = static_cast<int>(std::max<int64_t>(
          1, absl::ToInt64Milliseconds(deadline - absl::Now())));
      if (poll(&p, 1, ms) <= 0) continue;
      char c[512];
      const ssize_t n = read(fd_, c, sizeof(c));
      if (n <= 0) return "";
      buffer.append(c, n);
      size_t start = 0;
      for (size_t nl; (nl = buffer.find('\n', start)) != std::string::npos;
           start = nl + 1) {
        const std::string line = buffer.substr(start, nl - start);
        if (line.rfind(prefix, 0) == 0) return line.substr(prefix.size());
      }
      buffer.erase(0, start);
    }
    return "";
  }

  // SIGTERM, then SIGKILL after 10 s.
  void Stop() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    for (int i = 0; i < 1000; ++i) {
      int status;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = 0;
        break;
      }
      // Drain stdout so that the server never blocks on a full pipe.
      char c[512];
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 10) > 0 && read(fd_, c, sizeof(c)) <= 0) {
        // Closed: keep waiting for the exit.
      }
    }
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = 0;
    }
    close(fd_);
  }

 private:
  ServerProcess(pid_t pid, int fd) : pid_(pid), fd_(fd) {}
  pid_t pid_;
  int fd_;
};

// TCP payload bytes received by every TCP socket of this process
// (tcp_info.tcpi_bytes_received): what the servers sent to this process's
// connections, framing included, retransmissions and headers not.
uint64_t TcpBytesReceived() {
  uint64_t total = 0;
  DIR* dir = opendir("/proc/self/fd");
  if (dir == nullptr) return 0;
  while (dirent* entry = readdir(dir)) {
    int fd = 0;
    if (!absl::SimpleAtoi(entry->d_name, &fd) || fd == dirfd(dir)) continue;
    tcp_info info{};
    socklen_t len = sizeof(info);
    if (getsockopt(fd, IPPROTO_TCP, TCP_INFO, &info, &len) == 0 &&
        len >= offsetof(tcp_info, tcpi_bytes_received) + 8) {
      total += info.tcpi_bytes_received;
    }
  }
  closedir(dir);
  return total;
}

int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  socklen_t len = sizeof(addr);
  getsockname(s, reinterpret_cast<sockaddr*>(&addr), &len);
  close(s);
  return ntohs(addr.sin_port);
}

// ---- Options and results ----

enum class System {
  kMocast,
  kMocastBatched,
  kNatsRaw,
  kNatsPacket,
  kMocastViewer,
  kMocastViewerBatched,
  kNatsRawViewer,
  kNatsPacketViewer,
};

constexpr System kAllSystems[] = {
    System::kMocast,        System::kMocastBatched,
    System::kNatsRaw,       System::kNatsPacket,
    System::kMocastViewer,  System::kMocastViewerBatched,
    System::kNatsRawViewer, System::kNatsPacketViewer};

bool IsMocast(System s) {
  return s == System::kMocast || s == System::kMocastBatched ||
         s == System::kMocastViewer || s == System::kMocastViewerBatched;
}
// The viewer layout: one call (subscription) per viewer for all streams.
bool IsViewer(System s) {
  return s == System::kMocastViewer || s == System::kMocastViewerBatched ||
         s == System::kNatsRawViewer || s == System::kNatsPacketViewer;
}
bool IsBatched(System s) {
  return s == System::kMocastBatched || s == System::kMocastViewerBatched;
}
bool IsRaw(System s) {
  return s == System::kNatsRaw || s == System::kNatsRawViewer;
}

const char* SystemName(System s) {
  switch (s) {
    case System::kMocast:
      return "mocast";
    case System::kMocastBatched:
      return "mocast-b50";
    case System::kNatsRaw:
      return "nats-raw";
    case System::kNatsPacket:
      return "nats-packet";
    case System::kMocastViewer:
      return "mocast-v";
    case System::kMocastViewerBatched:
      return "mocast-v-b50";
    case System::kNatsRawViewer:
      return "nats-raw-v";
    case System::kNatsPacketViewer:
      return "nats-packet-v";
  }
  return "?";
}

struct Options {
  double seconds = 20;
  double warmup = 5;
  std::string shapes = "1x1000,10x100,100x10,100x100";
  std::string systems = "mocast,mocast-b50,nats-raw,nats-packet";
  bool capacity = true;
  int capacity_streams = 100;
  int capacity_max_per_stream = 160;
  double capacity_seconds = 10;
  double tier_bps = 16000;
  int max_delay_ms = 50;
  int connections = 8;
  std::string clip;
  std::string mocastd;
  std::string nats_server = "nats-server";
  std::string server_prefix;  // e.g. "valgrind --tool=callgrind"
  bool callgrind_window = false;
  std::string output;
};

struct Shape {
  int publishers = 0;
  int per_stream = 0;
  int subscribers() const { return publishers * per_stream; }
  std::string label() const {
    return absl::StrCat(publishers, "x", per_stream);
  }
};

struct Result {
  System system;
  Shape shape;
  bool ok = false;  // the run happened (servers started, publishers ran)
  double seconds = 0;
  double frames_per_s = 0;
  double expected_per_s = 0;
  double p50_ms = NAN, p99_ms = NAN, max_ms = NAN;
  uint64_t skipped = 0;
  uint64_t errors = 0;
  double cpu_s_per_s = 0;
  double client_cpu_s_per_s = 0;  // this process: publishers, subscribers
  double rss_mib = 0;
  double message_bytes_per_sub_s = 0;
  double tcp_bytes_per_sub_s = 0;

  bool Holds() const {
    return ok && skipped == 0 && errors == 0 && p99_ms < 100 &&
           frames_per_s >= 0.99 * expected_per_s;
  }
};

// ---- The source ----

struct Source {
  motion::Clip clip;
  std::vector<double> reference;
  // nats-packet's payloads: the low-delay packet of each frame of the clip
  // at the tier, from the second of two passes of one encoder (its rate
  // control settled), so that publishing costs no encoding.
  std::vector<std::string> packets;
  v1::StreamHeader header;  // without the stream name
};

// ---- mocast ----

class MocastPublisher final
    : public grpc::ClientWriteReactor<v1::PublishRequest> {
 public:
  MocastPublisher(v1::MotionService::Stub* stub, v1::StreamHeader header) {
    *in_flight_.mutable_header() = std::move(header);
    writing_ = true;
    stub->async()->Publish(&context_, &response_, this);
    StartWrite(&in_flight_);
    StartCall();
  }

  void Push(const double* values, int channels, uint64_t sequence,
            int64_t capture_us) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closing_ || failed_) return;
      proto::FrameToProto(absl::MakeConstSpan(values, channels), sequence,
                          capture_us, pending_.mutable_frames()->add_frames());
    }
    MaybeWrite();
  }

  void OnWriteDone(bool ok) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      writing_ = false;
      if (!ok) failed_ = true;
    }
    if (ok) MaybeWrite();
  }

  void Close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closing_ = true;
    }
    MaybeWrite();
  }

  void OnDone(const grpc::Status& status) override {
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    status_ = status;
    cv_.notify_all();
  }

  bool WaitDone(absl::Duration timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, absl::ToChronoMilliseconds(timeout),
                        [this] { return done_; });
  }
  void Cancel() { context_.TryCancel(); }

 private:
  void MaybeWrite() {
    bool write = false, writes_done = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (writing_ || failed_ || writes_done_sent_) return;
      if (pending_.frames().frames_size() > 0) {
        in_flight_.Clear();
        in_flight_.Swap(&pending_);
        writing_ = true;
        write = true;
      } else if (closing_) {
        writes_done_sent_ = true;
        writes_done = true;
      }
    }
    if (write) StartWrite(&in_flight_);
    if (writes_done) StartWritesDone();
  }

  grpc::ClientContext context_;
  v1::PublishResponse response_;
  v1::PublishRequest in_flight_;  // untouched while writing_
  std::mutex mu_;
  std::condition_variable cv_;
  v1::PublishRequest pending_;
  bool writing_ = false;
  bool closing_ = false;
  bool failed_ = false;
  bool writes_done_sent_ = false;
  bool done_ = false;
  grpc::Status status_;
};

class MocastSubscriber final
    : public grpc::ClientReadReactor<v1::SubscribeResponse> {
 public:
  MocastSubscriber(v1::MotionService::Stub* stub, v1::SubscribeRequest request,
                   Counters* counters)
      : request_(std::move(request)), counters_(counters) {
    stub->async()->Subscribe(&context_, &request_, this);
    StartRead(&response_);
    StartCall();
  }

  void OnReadDone(bool ok) override {
    if (!ok) return;
    const int64_t now = NowUs();
    switch (response_.kind_case()) {
      case v1::SubscribeResponse::kStart:
        next_sequence_ = response_.start().first_sequence();
        break;
      case v1::SubscribeResponse::kPacket:
        OnPacket(response_.packet(), now, response_.ByteSizeLong());
        break;
      case v1::SubscribeResponse::kBatch:
        OnBatch(response_.batch(), now, response_.ByteSizeLong());
        break;
      case v1::SubscribeResponse::kGap:
        counters_->Skip(response_.gap().frames_skipped());
        next_sequence_ = response_.gap().resume_sequence();
        break;
      default:
        break;
    }
    StartRead(&response_);
  }

  void OnDone(const grpc::Status& status) override {
    if (!status.ok() && status.error_code() != grpc::StatusCode::CANCELLED) {
      counters_->errors.fetch_add(1);
      std::lock_guard<std::mutex> lock(mu_);
      error_ = status.error_message();
    }
    std::lock_guard<std::mutex> lock(mu_);
    done_ = true;
    cv_.notify_all();
  }

  void Cancel() { context_.TryCancel(); }
  bool WaitDone(absl::Duration timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, absl::ToChronoMilliseconds(timeout),
                        [this] { return done_; });
  }
  std::string error() {
    std::lock_guard<std::mutex> lock(mu_);
    return error_;
  }

 private:
  void OnPacket(const v1::Packet& packet, int64_t now, size_t bytes) {
    if (packet.first_sequence() > next_sequence_) {
      counters_->Skip(packet.first_sequence() - next_sequence_);
    }
    next_sequence_ = packet.last_sequence() + 1;
    counters_->Add(packet.last_sequence() - packet.first_sequence() + 1, bytes,
                   now - packet.capture_time_us());
  }

  // A batch: one latency sample per frame, the capture times between its
  // first and last frame's taken as evenly spaced.
  void OnBatch(const v1::PacketBatch& batch, int64_t now, size_t bytes) {
    if (batch.first_sequence() > next_sequence_) {
      counters_->Skip(batch.first_sequence() - next_sequence_);
    }
    next_sequence_ = batch.last_sequence() + 1;
    const uint64_t frames = batch.last_sequence() - batch.first_sequence() + 1;
    const int64_t first = batch.first_capture_time_us();
    const int64_t span = batch.capture_time_us() - first;
    for (uint64_t i = 0; i < frames; ++i) {
      const int64_t capture = frames > 1
                                  ? first + span * static_cast<int64_t>(i) /
                                                static_cast<int64_t>(frames - 1)
                                  : batch.capture_time_us();
      counters_->Add(1, i == 0 ? bytes : 0, now - capture);
    }
  }

  v1::SubscribeRequest request_;
  Counters* counters_;
  grpc::ClientContext context_;
  v1::SubscribeResponse response_;
  uint64_t next_sequence_ = 0;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::string error_;
};

// A viewer: one SubscribeMany call for every stream.
class MocastViewer final
    : public grpc::ClientReadReactor<v1::SubscribeManyResponse> {
 public:
  MocastViewer(v1::MotionService::Stub* stub, v1::SubscribeManyRequest request,
               Counters* counters)
      : request_(std::move(request)),
        counters_(counters),
        next_sequence_(request_.streams_size(), 0) {
    stub->async()->SubscribeMany(&context_, &request_, this);
    StartRead(&response_);
    StartCall();
  }

  void OnReadDone(bool ok) override {
    if (!ok) return;
    const int64_t now = NowUs();
    // The response's bytes count with its first frame.
    size_t bytes = response_.ByteSizeLong();
    for (const v1::StreamMessage& m : response_.messages()) {
      if (m.index() >= next_sequence_.size()) continue;
      uint64_t& next = next_sequence_[m.index()];
      if (m.has_end()) {
        if (m.end().code() != 0) counters_->errors.fetch_add(1);
        continue;
      }
      const v1::SubscribeResponse& r = m.response();
      switch (r.kind_case()) {
        case v1::SubscribeResponse::kStart:
          next = r.start().first_sequence();
          break;
        case v1::SubscribeResponse::kPacket: {
          const v1::Packet& packet = r.packet();
          if (packet.first_sequence() > next) {
            counters_->Skip(packet.first_sequence() - next);
          }
          next = packet.last_sequence() + 1;
          counters_->Add(packet.last_sequence() - packet.first_sequence() + 1,
                         bytes, now - packet.capture_time_us());
          bytes = 0;
          break;
        }
        case v1::SubscribeResponse::kGap:
          counters_->Skip(r.gap().frames_skipped());
          next = r.gap().resume_sequence();
          break;
        default:
          break;
      }
    }
    StartRead(&response_);
  }

  void OnDone(const grpc::Status& status) override {
    std::lock_guard<std::mutex> lock(mu_);
    if (!status.ok() && status.error_code() != grpc::StatusCode::CANCELLED) {
      counters_->errors.fetch_add(1);
      error_ = status.error_message();
    }
    done_ = true;
    cv_.notify_all();
  }

  void Cancel() { context_.TryCancel(); }
  bool WaitDone(absl::Duration timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, absl::ToChronoMilliseconds(timeout),
                        [this] { return done_; });
  }
  std::string error() {
    std::lock_guard<std::mutex> lock(mu_);
    return error_;
  }

 private:
  v1::SubscribeManyRequest request_;
  Counters* counters_;
  grpc::ClientContext context_;
  v1::SubscribeManyResponse response_;
  std::vector<uint64_t> next_sequence_;  // per stream
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::string error_;
};

// ---- NATS ----

struct NatsSubscriber {
  Counters* counters = nullptr;
  uint64_t next_sequence = 0;
  bool started = false;
  natsSubscription* sub = nullptr;
};

// Message layout: sequence (8 bytes), capture time (8 bytes), payload.
constexpr int kMetaBytes = 16;

void OnNatsMessage(natsConnection*, natsSubscription*, natsMsg* msg,
                   void* closure) {
  auto* s = static_cast<NatsSubscriber*>(closure);
  const int64_t now = NowUs();
  const int length = natsMsg_GetDataLength(msg);
  if (length >= kMetaBytes) {
    uint64_t sequence;
    int64_t capture;
    std::memcpy(&sequence, natsMsg_GetData(msg), 8);
    std::memcpy(&capture, natsMsg_GetData(msg) + 8, 8);
    if (s->started && sequence > s->next_sequence) {
      s->counters->Skip(sequence - s->next_sequence);
    }
    s->started = true;
    s->next_sequence = sequence + 1;
    s->counters->Add(1, static_cast<uint64_t>(length), now - capture);
  }
  natsMsg_Destroy(msg);
}

// A viewer: one subscription on every publisher's subject ("load.*"); the
// sequence is followed per subject.
struct NatsViewer {
  Counters* counters = nullptr;
  std::vector<uint64_t> next_sequence;  // per publisher
  std::vector<bool> started;
  natsSubscription* sub = nullptr;
};

void OnNatsViewerMessage(natsConnection*, natsSubscription*, natsMsg* msg,
                         void* closure) {
  auto* v = static_cast<NatsViewer*>(closure);
  const int64_t now = NowUs();
  const int length = natsMsg_GetDataLength(msg);
  const char* subject = natsMsg_GetSubject(msg);
  int p = -1;
  if (length >= kMetaBytes && subject != nullptr &&
      std::strncmp(subject, "load.", 5) == 0 &&
      absl::SimpleAtoi(subject + 5, &p) && p >= 0 &&
      p < static_cast<int>(v->next_sequence.size())) {
    uint64_t sequence;
    int64_t capture;
    std::memcpy(&sequence, natsMsg_GetData(msg), 8);
    std::memcpy(&capture, natsMsg_GetData(msg) + 8, 8);
    if (v->started[p] && sequence > v->next_sequence[p]) {
      v->counters->Skip(sequence - v->next_sequence[p]);
    }
    v->started[p] = true;
    v->next_sequence[p] = sequence + 1;
    v->counters->Add(1, static_cast<uint64_t>(length), now - capture);
  }
  natsMsg_Destroy(msg);
}

natsConnection* NatsConnect(const std::string& url) {
  natsOptions* opts = nullptr;
  natsOptions_Create(&opts);
  natsOptions_SetURL(opts, url.c_str());
  natsOptions_UseGlobalMessageDelivery(opts, true);
  natsOptions_SetMaxPendingMsgs(opts, 1 << 20);
  natsConnection* nc = nullptr;
  for (int i = 0; i < 100; ++i) {
    if (natsConnection_Connect(&nc, opts) == NATS_OK) break;
    nc = nullptr;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  natsOptions_Destroy(opts);
  return nc;
}

// ---- One run ----

class Runner {
 public:
  Runner(const Options& options, const Source& source)
      : options_(options), source_(source) {}

  Result Run(System system, Shape shape, double seconds) {
    Result r;
    r.system = system;
    r.shape = shape;
    r.expected_per_s = shape.subscribers() * source_.clip.sample_rate_hz;
    std::fprintf(stderr, "load: %s %s (%d subscribers): starting\n",
                 SystemName(system), shape.label().c_str(),
                 shape.subscribers());
    if (IsMocast(system)) {
      RunMocast(system, shape, seconds, &r);
    } else {
      RunNats(system, shape, seconds, &r);
    }
    std::fprintf(
        stderr,
        "load: %s %s: %.0f frames/s of %.0f, p99 %.1f ms, skipped "
        "%llu, errors %llu, cpu %.2f s/s, rss %.1f MiB\n",
        SystemName(system), shape.label().c_str(), r.frames_per_s,
        r.expected_per_s, r.p99_ms, static_cast<unsigned long long>(r.skipped),
        static_cast<unsigned long long>(r.errors), r.cpu_s_per_s, r.rss_mib);
    return r;
  }

 private:
  // Drives `publish(p, row, sequence, capture_us)` for every publisher at the
  // clip's rate for warmup + seconds, measuring from the end of the warm-up.
  template <typename Publish>
  void Pace(int publishers, double seconds, pid_t server, Counters* counters,
            Result* r, Publish publish) {
    const double rate = source_.clip.sample_rate_hz;
    const int rows = source_.clip.num_frames();
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / rate));
    const int64_t warmup_ticks = std::llround(options_.warmup * rate);
    const int64_t ticks = warmup_ticks + std::llround(seconds * rate);
    const Clock::time_point start = Clock::now();
    ProcSample before;
    uint64_t tcp_before = 0;
    ProcSample client_before;
    Clock::time_point measure_start;
    for (int64_t t = 0; t < ticks; ++t) {
      std::this_thread::sleep_until(start + t * period);
      if (t == warmup_ticks) {
        counters->StartMeasuring();
        if (options_.callgrind_window) {
          // Only the measured window in the profile: zero it now, dump it
          // at the end.
          std::system(
              absl::StrCat("callgrind_control -z ", server, " > /dev/null")
                  .c_str());
        }
        before = SampleProc(server);
        client_before = SampleProc(getpid());
        tcp_before = TcpBytesReceived();
        measure_start = Clock::now();
      }
      const int64_t capture = NowUs();
      for (int p = 0; p < publishers; ++p) {
        // Publishers start at different places in the clip.
        const int row = static_cast<int>((t + p * 37) % rows);
        publish(p, row, static_cast<uint64_t>(t), capture);
      }
      if (t % static_cast<int64_t>(rate) == 0 && t > 0) {
        std::fprintf(stderr, "  %5.1f s: %llu frames, %llu skipped\n", t / rate,
                     static_cast<unsigned long long>(counters->frames.load()),
                     static_cast<unsigned long long>(counters->skipped.load()));
      }
    }
    // Frames of the last tick get their flight time before the count stops.
    std::this_thread::sleep_until(start + ticks * period);
    counters->measuring = false;
    const double elapsed =
        std::chrono::duration<double>(Clock::now() - measure_start).count();
    const ProcSample after = SampleProc(server);
    if (options_.callgrind_window) {
      std::system(absl::StrCat("callgrind_control -d ", server, " > /dev/null")
                      .c_str());
    }
    const uint64_t tcp_after = TcpBytesReceived();
    const ProcSample client_after = SampleProc(getpid());
    const int subs = std::max(1, r->shape.subscribers());
    r->ok = true;
    r->seconds = elapsed;
    r->frames_per_s = counters->frames.load() / elapsed;
    r->p50_ms = counters->latency.PercentileMs(50);
    r->p99_ms = counters->latency.PercentileMs(99);
    r->max_ms = counters->latency.max_ms();
    r->skipped = counters->skipped.load();
    r->errors = counters->errors.load();
    r->cpu_s_per_s = (after.cpu_s - before.cpu_s) / elapsed;
    r->client_cpu_s_per_s =
        (client_after.cpu_s - client_before.cpu_s) / elapsed;
    r->rss_mib = after.rss_bytes / 1048576.0;
    r->message_bytes_per_sub_s =
        counters->message_bytes.load() / elapsed / subs;
    r->tcp_bytes_per_sub_s =
        static_cast<double>(tcp_after - tcp_before) / elapsed / subs;
  }

  void RunMocast(System system, Shape shape, double seconds, Result* r) {
    std::vector<std::string> argv;
    for (absl::string_view part :
         absl::StrSplit(options_.server_prefix, ' ', absl::SkipEmpty())) {
      argv.emplace_back(part);
    }
    argv.insert(
        argv.end(),
        {options_.mocastd, "--listen", "127.0.0.1:0", "--metrics-listen", "",
         "--max-streams", std::to_string(std::max(64, shape.publishers * 2)),
         // The subscriber limits sized to the shape: a benchmark measures
         // capacity, not the defaults that guard a public server.
         "--max-subscribers-per-stream",
         std::to_string(std::max(256, shape.per_stream * 2)),
         // The load generator multiplexes many calls on few connections.
         "--max-calls-per-connection", "65536", "--max-subscribers",
         std::to_string(std::max(4096, shape.subscribers() * 2))});
    std::unique_ptr<ServerProcess> server = ServerProcess::Start(argv, false);
    if (server == nullptr) return;
    const std::string address =
        server->WaitForLine("mocastd listening on ", absl::Seconds(60));
    if (address.empty()) {
      std::fprintf(stderr, "load: mocastd did not start\n");
      return;
    }
    Counters counters;
    const int channels = source_.clip.num_channels();
    std::vector<std::unique_ptr<v1::MotionService::Stub>> stubs;
    for (int i = 0; i <= options_.connections; ++i) {
      grpc::ChannelArguments args;
      args.SetInt("mocast.load.connection", i);  // one connection each
      args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
      stubs.push_back(v1::MotionService::NewStub(grpc::CreateCustomChannel(
          address, grpc::InsecureChannelCredentials(), args)));
    }
    // Publishers on connection 0, subscribers spread over the others.
    std::vector<std::unique_ptr<MocastPublisher>> publishers;
    for (int p = 0; p < shape.publishers; ++p) {
      v1::StreamHeader header = source_.header;
      header.set_stream(absl::StrCat("load-", p));
      header.add_tier_bitrates_bps(options_.tier_bps);
      publishers.push_back(
          std::make_unique<MocastPublisher>(stubs[0].get(), header));
    }
    // Subscribers join live streams: waiting ones are bounded by the
    // server (1024), which the viewer layout passes at once. At most 20 s.
    for (int i = 0; i < 200; ++i) {
      grpc::ClientContext context;
      context.set_deadline(std::chrono::system_clock::now() +
                           std::chrono::seconds(5));
      v1::ListStreamsResponse list;
      if (stubs[0]
              ->ListStreams(&context, v1::ListStreamsRequest(), &list)
              .ok() &&
          list.streams_size() >= shape.publishers) {
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    std::vector<std::unique_ptr<MocastSubscriber>> subscribers;
    std::vector<std::unique_ptr<MocastViewer>> viewers;
    auto Request = [&](int p) {
      v1::SubscribeRequest request;
      request.set_stream(absl::StrCat("load-", p));
      request.set_target_bitrate_bps(options_.tier_bps);
      request.set_delivery(v1::ENCODED);
      request.set_wait_for_stream(true);
      return request;
    };
    for (int s = 0; s < shape.per_stream; ++s) {
      if (IsViewer(system)) {
        v1::SubscribeManyRequest request;
        for (int p = 0; p < shape.publishers; ++p) {
          *request.add_streams() = Request(p);
        }
        if (IsBatched(system)) {
          request.set_max_delay_ms(
              static_cast<uint32_t>(options_.max_delay_ms));
        }
        const size_t c = 1 + viewers.size() % options_.connections;
        viewers.push_back(std::make_unique<MocastViewer>(
            stubs[c].get(), std::move(request), &counters));
        continue;
      }
      for (int p = 0; p < shape.publishers; ++p) {
        v1::SubscribeRequest request = Request(p);
        if (IsBatched(system)) {
          request.set_max_delay_ms(
              static_cast<uint32_t>(options_.max_delay_ms));
        }
        const size_t c = 1 + subscribers.size() % options_.connections;
        subscribers.push_back(std::make_unique<MocastSubscriber>(
            stubs[c].get(), std::move(request), &counters));
      }
    }
    Pace(shape.publishers, seconds, server->pid(), &counters, r,
         [&](int p, int row, uint64_t sequence, int64_t capture) {
           publishers[p]->Push(source_.clip.frames.row(row).data(), channels,
                               sequence, capture);
         });
    // Teardown, bounded as a whole: the publishers half-close and get 20 s
    // to finish, then are cancelled; the subscribers are cancelled at once.
    for (auto& s : subscribers) s->Cancel();
    for (auto& v : viewers) v->Cancel();
    for (auto& p : publishers) p->Close();
    const absl::Time deadline = absl::Now() + absl::Seconds(20);
    bool clean = true;
    for (auto& p : publishers) {
      if (!p->WaitDone(
              std::max(absl::ZeroDuration(), deadline - absl::Now()))) {
        p->Cancel();
      }
    }
    const absl::Time last = absl::Now() + absl::Seconds(20);
    for (auto& p : publishers) {
      clean = p->WaitDone(std::max(absl::ZeroDuration(), last - absl::Now())) &&
              clean;
    }
    for (auto& s : subscribers) {
      clean = s->WaitDone(std::max(absl::ZeroDuration(), last - absl::Now())) &&
              clean;
    }
    for (auto& v : viewers) {
      clean = v->WaitDone(std::max(absl::ZeroDuration(), last - absl::Now())) &&
              clean;
    }
    for (auto& s : subscribers) {
      if (const std::string e = s->error(); !e.empty()) {
        std::fprintf(stderr, "load: a subscriber ended with: %s\n", e.c_str());
        break;
      }
    }
    for (auto& v : viewers) {
      if (const std::string e = v->error(); !e.empty()) {
        std::fprintf(stderr, "load: a viewer ended with: %s\n", e.c_str());
        break;
      }
    }
    if (!clean) {
      // A call still running would outlive its reactor: leave them.
      std::fprintf(stderr, "load: some calls did not end; leaking them\n");
      for (auto& s : subscribers) s.release();
      for (auto& v : viewers) v.release();
      for (auto& p : publishers) p.release();
    }
    server->Stop();
  }

  void RunNats(System system, Shape shape, double seconds, Result* r) {
    const int port = FreePort();
    std::vector<std::string> argv;
    for (absl::string_view part :
         absl::StrSplit(options_.server_prefix, ' ', absl::SkipEmpty())) {
      argv.emplace_back(part);
    }
    argv.insert(argv.end(), {options_.nats_server, "-a", "127.0.0.1", "-p",
                             std::to_string(port)});
    std::unique_ptr<ServerProcess> server = ServerProcess::Start(argv, true);
    if (server == nullptr) return;
    const std::string url = absl::StrCat("nats://127.0.0.1:", port);
    natsConnection* pub_conn = NatsConnect(url);
    if (pub_conn == nullptr) {
      std::fprintf(stderr, "load: cannot connect to nats-server at %s\n",
                   url.c_str());
      return;
    }
    std::vector<natsConnection*> conns;
    for (int i = 0; i < options_.connections; ++i) {
      natsConnection* nc = NatsConnect(url);
      if (nc != nullptr) conns.push_back(nc);
    }
    Counters counters;
    std::vector<std::unique_ptr<NatsSubscriber>> subscribers;
    std::vector<std::unique_ptr<NatsViewer>> viewers;
    for (int s = 0; s < shape.per_stream && !conns.empty(); ++s) {
      if (IsViewer(system)) {
        auto viewer = std::make_unique<NatsViewer>();
        viewer->counters = &counters;
        viewer->next_sequence.assign(shape.publishers, 0);
        viewer->started.assign(shape.publishers, false);
        natsConnection* nc = conns[viewers.size() % conns.size()];
        if (natsConnection_Subscribe(&viewer->sub, nc, "load.*",
                                     OnNatsViewerMessage,
                                     viewer.get()) != NATS_OK) {
          counters.errors.fetch_add(1);
        } else {
          natsSubscription_SetPendingLimits(viewer->sub, 1 << 24, 1 << 30);
        }
        viewers.push_back(std::move(viewer));
        continue;
      }
      for (int p = 0; p < shape.publishers; ++p) {
        auto sub = std::make_unique<NatsSubscriber>();
        sub->counters = &counters;
        natsConnection* nc = conns[subscribers.size() % conns.size()];
        if (natsConnection_Subscribe(&sub->sub, nc,
                                     absl::StrCat("load.", p).c_str(),
                                     OnNatsMessage, sub.get()) != NATS_OK) {
          counters.errors.fetch_add(1);
        } else {
          natsSubscription_SetPendingLimits(sub->sub, 1 << 20, 1 << 30);
        }
        subscribers.push_back(std::move(sub));
      }
    }
    for (natsConnection* nc : conns) natsConnection_FlushTimeout(nc, 10000);

    const int channels = source_.clip.num_channels();
    std::string message;
    Pace(shape.publishers, seconds, server->pid(), &counters, r,
         [&](int p, int row, uint64_t sequence, int64_t capture) {
           message.resize(kMetaBytes);
           std::memcpy(message.data(), &sequence, 8);
           std::memcpy(message.data() + 8, &capture, 8);
           if (IsRaw(system)) {
             const double* values = source_.clip.frames.row(row).data();
             for (int c = 0; c < channels; ++c) {
               const float v = static_cast<float>(values[c]);
               message.append(reinterpret_cast<const char*>(&v), 4);
             }
           } else {
             message.append(source_.packets[row]);
           }
           natsConnection_Publish(pub_conn, absl::StrCat("load.", p).c_str(),
                                  message.data(),
                                  static_cast<int>(message.size()));
         });
    for (auto& sub : subscribers) {
      if (sub->sub == nullptr) continue;
      int64_t dropped = 0;
      natsSubscription_GetDropped(sub->sub, &dropped);
      if (dropped > 0) counters.skipped.fetch_add(dropped);
      natsSubscription_Unsubscribe(sub->sub);
    }
    for (auto& v : viewers) {
      if (v->sub == nullptr) continue;
      int64_t dropped = 0;
      natsSubscription_GetDropped(v->sub, &dropped);
      if (dropped > 0) counters.skipped.fetch_add(dropped);
      natsSubscription_Unsubscribe(v->sub);
    }
    r->skipped = counters.skipped.load();
    natsConnection_Destroy(pub_conn);
    for (natsConnection* nc : conns) natsConnection_Close(nc);
    for (auto& sub : subscribers) natsSubscription_Destroy(sub->sub);
    for (auto& v : viewers) natsSubscription_Destroy(v->sub);
    for (natsConnection* nc : conns) natsConnection_Destroy(nc);
    server->Stop();
  }

  const Options& options_;
  const Source& source_;
};

// ---- Output ----

std::string Ms(double ms) {
  return std::isnan(ms) ? "-" : absl::StrFormat("%.1f", ms);
}

std::string Table(const std::vector<Result>& results) {
  std::string out = absl::StrFormat(
      "| %-11s | %-7s | %6s | %10s | %7s | %7s | %8s | %7s | %6s | %7s | %8s "
      "| %8s | %9s | %9s |\n",
      "system", "shape", "subs", "frames/s", "of %", "p50 ms", "p99 ms",
      "max ms", "skip", "cpu s/s", "load cpu", "rss MiB", "msg B/s/sub",
      "tcp B/s/sub");
  out += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Result& r : results) {
    out += absl::StrFormat(
        "| %-11s | %-7s | %6d | %10.0f | %7.1f | %7s | %8s | %7s | %6d | "
        "%7.2f | %8.2f | %8.1f | %11.1f | %11.1f |\n",
        SystemName(r.system), r.shape.label(), r.shape.subscribers(),
        r.frames_per_s,
        r.expected_per_s > 0 ? 100.0 * r.frames_per_s / r.expected_per_s : 0,
        Ms(r.p50_ms), Ms(r.p99_ms), Ms(r.max_ms),
        static_cast<int>(r.skipped + r.errors), r.cpu_s_per_s,
        r.client_cpu_s_per_s, r.rss_mib, r.message_bytes_per_sub_s,
        r.tcp_bytes_per_sub_s);
  }
  return out;
}

const Result* Find(const std::vector<Result>& results, System s,
                   const std::string& shape) {
  for (const Result& r : results) {
    if (r.system == s && r.shape.label() == shape) return &r;
  }
  return nullptr;
}

std::string Ratios(const std::vector<Result>& results,
                   const std::vector<Shape>& shapes) {
  std::string out =
      "Ratios against NATS carrying raw frames in the same layout (mocast / "
      "nats-raw, mocast-v / nats-raw-v): frames/s, p99, server CPU per "
      "delivered frame, TCP bytes per subscriber stream\n\n"
      "| system | shape | frames/s | p99 | cpu/frame | tcp B/sub |\n"
      "|---|---|---|---|---|---|\n";
  for (System s : {System::kMocast, System::kMocastBatched, System::kNatsPacket,
                   System::kMocastViewer, System::kMocastViewerBatched,
                   System::kNatsPacketViewer}) {
    const System base = IsViewer(s) ? System::kNatsRawViewer : System::kNatsRaw;
    for (const Shape& shape : shapes) {
      const Result* a = Find(results, s, shape.label());
      const Result* b = Find(results, base, shape.label());
      if (a == nullptr || b == nullptr || !a->ok || !b->ok) continue;
      const double cpu_a = a->cpu_s_per_s / std::max(1.0, a->frames_per_s);
      const double cpu_b = b->cpu_s_per_s / std::max(1.0, b->frames_per_s);
      out += absl::StrFormat(
          "| %s | %s | %.2f | %.2f | %.2f | %.3f |\n", SystemName(s),
          shape.label(), a->frames_per_s / std::max(1.0, b->frames_per_s),
          a->p99_ms / b->p99_ms, cpu_a / cpu_b,
          a->tcp_bytes_per_sub_s / std::max(1.0, b->tcp_bytes_per_sub_s));
    }
  }
  return out;
}

std::string Machine() {
  std::string model;
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  std::ifstream load("/proc/loadavg");
  std::string loadavg;
  std::getline(load, loadavg);
  return absl::StrFormat("nproc %ld, %s; load average at the end %s",
                         sysconf(_SC_NPROCESSORS_ONLN), model, loadavg);
}

}  // namespace

int Main(int argc, char** argv) {
  Options o;
  o.clip = MOCAST_LOAD_DEFAULT_CLIP;
  o.mocastd = MOCAST_LOAD_DEFAULT_MOCASTD;
  o.output = MOCAST_LOAD_DEFAULT_OUTPUT;
  CLI::App app{"load: mocast's fan-out against NATS on loopback"};
  app.add_option("--seconds", o.seconds, "Measured seconds per shape")
      ->capture_default_str();
  app.add_option("--warmup", o.warmup, "Seconds before measuring")
      ->capture_default_str();
  app.add_option("--shapes", o.shapes,
                 "Comma-separated PUBLISHERSxSUBSCRIBERS_PER_STREAM")
      ->capture_default_str();
  app.add_option("--systems", o.systems,
                 "Comma-separated of mocast, mocast-b50, nats-raw, "
                 "nats-packet, and in the viewer layout mocast-v, "
                 "mocast-v-b50, nats-raw-v, nats-packet-v")
      ->capture_default_str();
  app.add_option("--capacity", o.capacity,
                 "Run the capacity search (true/false)")
      ->capture_default_str();
  app.add_option("--capacity-streams", o.capacity_streams)
      ->capture_default_str();
  app.add_option("--capacity-max-per-stream", o.capacity_max_per_stream,
                 "Largest subscribers per stream the search tries")
      ->capture_default_str();
  app.add_option("--capacity-seconds", o.capacity_seconds,
                 "Measured seconds of each capacity step")
      ->capture_default_str();
  app.add_option("--tier-bps", o.tier_bps,
                 "The tier subscribers take (and nats-packet encodes)")
      ->capture_default_str();
  app.add_option("--max-delay-ms", o.max_delay_ms, "mocast-b50's max_delay_ms")
      ->capture_default_str();
  app.add_option("--connections", o.connections,
                 "Subscriber connections (publishers have their own)")
      ->capture_default_str();
  app.add_option("--clip", o.clip, "BVH clip, resampled to 30 Hz")
      ->capture_default_str();
  app.add_option("--mocastd", o.mocastd)->capture_default_str();
  app.add_option("--nats-server", o.nats_server)->capture_default_str();
  app.add_option("--server-prefix", o.server_prefix,
                 "Command put before the servers' (e.g. valgrind "
                 "--tool=callgrind)");
  app.add_flag("--callgrind-window", o.callgrind_window,
               "With a callgrind --server-prefix: zero the server's counts "
               "when measuring starts and dump them when it ends");
  app.add_option("--output", o.output,
                 "Markdown file of the results (empty: "
                 "none)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  signal(SIGPIPE, SIG_IGN);

  Source source;
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(o.clip);
  if (clip.ok()) clip = motion::Resample(*clip, 30.0);
  if (!clip.ok()) {
    std::fprintf(stderr, "load: %s\n", clip.status().ToString().c_str());
    return 1;
  }
  source.clip = *std::move(clip);
  source.reference = codec::FirstFrameReference(source.clip);
  proto::StreamDescription description;
  description.skeleton = source.clip.skeleton;
  description.sample_rate_hz = source.clip.sample_rate_hz;
  description.reference_pose = source.reference;
  source.header = proto::StreamHeaderToProto(description);
  {
    codec::EncoderConfig config;
    config.mode = codec::CodecMode::kLowDelay;
    config.target_bps = o.tier_bps;
    config.reference_pose = source.reference;
    absl::StatusOr<std::unique_ptr<codec::StreamEncoder>> encoder =
        codec::StreamEncoder::Create(source.clip.skeleton,
                                     source.clip.sample_rate_hz, config);
    if (!encoder.ok()) {
      std::fprintf(stderr, "load: %s\n", encoder.status().ToString().c_str());
      return 1;
    }
    std::vector<codec::EncodedPacket> packets;
    const int rows = source.clip.num_frames();
    const int channels = source.clip.num_channels();
    source.packets.resize(rows);
    for (int pass = 0; pass < 2; ++pass) {
      for (int row = 0; row < rows; ++row) {
        packets.clear();
        if (!(*encoder)
                 ->Encode(absl::MakeConstSpan(
                              source.clip.frames.row(row).data(), channels),
                          &packets)
                 .ok() ||
            packets.size() != 1) {
          std::fprintf(stderr, "load: encoding the clip failed\n");
          return 1;
        }
        source.packets[row] = packets[0].packet.bytes;
      }
    }
  }

  std::vector<System> systems;
  for (absl::string_view name : absl::StrSplit(o.systems, ',')) {
    bool found = false;
    for (System s : kAllSystems) {
      if (name == SystemName(s)) {
        systems.push_back(s);
        found = true;
      }
    }
    if (!found) {
      std::fprintf(stderr, "load: unknown system %s\n",
                   std::string(name).c_str());
      return 1;
    }
  }
  std::vector<Shape> shapes;
  for (absl::string_view text :
       absl::StrSplit(o.shapes, ',', absl::SkipEmpty())) {
    std::vector<std::string> parts = absl::StrSplit(text, 'x');
    Shape shape;
    if (parts.size() != 2 || !absl::SimpleAtoi(parts[0], &shape.publishers) ||
        !absl::SimpleAtoi(parts[1], &shape.per_stream) ||
        shape.publishers < 1 || shape.per_stream < 1) {
      std::fprintf(stderr, "load: bad shape %s (want PxS)\n",
                   std::string(text).c_str());
      return 1;
    }
    shapes.push_back(shape);
  }
  nats_Open(-1);
  nats_SetMessageDeliveryPoolSize(2);

  Runner runner(o, source);
  std::vector<Result> results;
  for (const Shape& shape : shapes) {
    for (System s : systems) results.push_back(runner.Run(s, shape, o.seconds));
  }

  // Capacity: double the subscribers per stream while the run holds, then
  // bisect twice between the last that held and the first that did not.
  std::string capacity;
  if (o.capacity) {
    capacity = "Capacity: most subscribers over " +
               std::to_string(o.capacity_streams) +
               " streams at 30 Hz with p99 < 100 ms, no frame skipped, >= 99 % "
               "delivered (" +
               absl::StrFormat("%.0f", o.capacity_seconds) +
               " s per step)\n\n| system | capacity (subscribers) | steps "
               "|\n|---|---|---|\n";
    for (System s : systems) {
      int good = 0, bad = 0;
      std::vector<std::string> steps;
      auto Try = [&](int per_stream) {
        Result r =
            runner.Run(s, {o.capacity_streams, per_stream}, o.capacity_seconds);
        steps.push_back(absl::StrFormat("%d:%s(p99 %s)", r.shape.subscribers(),
                                        r.Holds() ? "ok" : "no", Ms(r.p99_ms)));
        results.push_back(r);
        return r.Holds();
      };
      for (int per = 10; per <= o.capacity_max_per_stream; per *= 2) {
        if (Try(per)) {
          good = per;
        } else {
          bad = per;
          break;
        }
      }
      for (int i = 0; i < 2 && bad > 0 && bad - good > 1; ++i) {
        const int mid = (good + bad) / 2;
        if (Try(mid)) {
          good = mid;
        } else {
          bad = mid;
        }
      }
      capacity += absl::StrFormat(
          "| %s | %s%d | %s |\n", SystemName(s), bad == 0 ? ">= " : "",
          good * o.capacity_streams, absl::StrJoin(steps, ", "));
    }
  }

  std::string command = "bench/load";
  for (int i = 1; i < argc; ++i) absl::StrAppend(&command, " ", argv[i]);
  const std::string report = absl::StrCat(
      "# load\n\n",
      absl::FormatTime("%Y-%m-%d %H:%M UTC", absl::Now(), absl::UTCTimeZone()),
      "; ", Machine(), "\n\nCommand: `", command, "`\n\nTier ", o.tier_bps,
      " bit/s, ", o.connections,
      " subscriber connections, publishers on their own. Latency: capture to "
      "delivery at the subscriber. skip: frames skipped plus failed calls. "
      "tcp: TCP payload bytes received by this process's sockets (tcp_info) "
      "per subscriber.\n\n",
      Table(results), "\n", Ratios(results, shapes), "\n", capacity);
  std::printf("%s", report.c_str());
  if (!o.output.empty()) {
    std::ofstream out(o.output);
    out << report;
    if (!out) {
      std::fprintf(stderr, "load: cannot write %s\n", o.output.c_str());
      return 1;
    }
  }
  nats_Close();
  return 0;
}

}  // namespace mocast::bench

int main(int argc, char** argv) { return mocast::bench::Main(argc, argv); }
