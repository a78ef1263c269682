// Helpers of the cluster tests: a 3-server nats-server cluster (JetStream,
// routes on loopback, ports found free) and mocastd nodes joined to it, each
// a child process; a publisher that feeds the bundled clip at its real rate
// on its own thread; a subscription that timestamps what it receives. Every
// wait is bounded in count and time.
#ifndef MOCAST_TESTS_CLUSTER_CLUSTER_UTIL_H_
#define MOCAST_TESTS_CLUSTER_CLUSTER_UTIL_H_

#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/synchronization/mutex.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

namespace mocast::server::testing {

// A loopback port nothing listens on (bound, then closed: a later bind by
// the server may race another process, which the tests tolerate).
inline int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t length = sizeof(address);
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) == 0) {
    port = ntohs(address.sin_port);
  }
  close(fd);
  return port;
}

inline bool PortAccepts(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok =
      connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) == 0;
  close(fd);
  return ok;
}

// One nats-server of the cluster, a child process; killed by the
// destructor.
class NatsServer {
 public:
  NatsServer(const ScratchDir& dir, int index, int client_port,
             const std::vector<int>& route_ports)
      : client_port_(client_port) {
    std::vector<std::string> routes;
    for (int port : route_ports) {
      routes.push_back(absl::StrCat("nats-route://127.0.0.1:", port));
    }
    const std::string name = absl::StrCat("n", index);
    const std::string conf = dir.Write(
        name + ".conf",
        absl::StrCat("server_name: ", name, "\nlisten: 127.0.0.1:", client_port,
                     "\njetstream {\n  store_dir: \"", dir.File(name + "_js"),
                     "\"\n  max_memory_store: 64MB\n  max_file_store: 64MB\n}\n"
                     "cluster {\n  name: mocast_test\n  listen: 127.0.0.1:",
                     route_ports[index - 1], "\n  routes: [",
                     absl::StrJoin(routes, ", "), "]\n}\n"));
    const std::string log = dir.File(name + ".log");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    std::vector<std::string> args = {Binary(), "-c", conf};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, args[0].c_str(), &actions, nullptr, argv.data(),
                    ::environ) != 0) {
      pid_ = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
  }

  ~NatsServer() { Kill(); }

  NatsServer(const NatsServer&) = delete;
  NatsServer& operator=(const NatsServer&) = delete;

  static std::string Binary() { return "/usr/sbin/nats-server"; }

  // Waits (at most 30 s) until it accepts connections.
  bool WaitReady() {
    for (int i = 0; i < 300 && pid_ > 0; ++i) {
      if (PortAccepts(client_port_)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

  void Kill() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }

  std::string url() const {
    return absl::StrCat("nats://127.0.0.1:", client_port_);
  }

 private:
  const int client_port_;
  pid_t pid_ = -1;
};

// A node: mocastd with --cluster, its own scratch directory.
struct Node {
  std::unique_ptr<ScratchDir> dir;
  std::unique_ptr<MocastdProcess> process;
  std::string address;
  int metrics_port = 0;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::MotionService::Stub> stub;
};

// Three nats-servers with routes to each other, and mocastd nodes
// "node1".."nodeN", node i connected to server i first.
class Cluster {
 public:
  explicit Cluster(int nodes = 3, std::vector<std::string> extra_args = {})
      : dir_("cluster") {
    std::vector<int> client_ports, route_ports;
    for (int i = 0; i < 3; ++i) {
      client_ports.push_back(FreePort());
      route_ports.push_back(FreePort());
    }
    for (int i = 0; i < 3; ++i) {
      nats_.push_back(std::make_unique<NatsServer>(dir_, i + 1, client_ports[i],
                                                   route_ports));
    }
    for (auto& server : nats_) ready_ &= server->WaitReady();
    for (int i = 0; i < nodes && ready_; ++i) {
      std::vector<std::string> urls;
      for (int k = 0; k < 3; ++k) urls.push_back(nats_[(i + k) % 3]->url());
      Node node;
      node.dir =
          std::make_unique<ScratchDir>(absl::StrCat("cluster_node", i + 1));
      std::vector<std::string> args = {"--listen",
                                       "127.0.0.1:0",
                                       "--metrics-listen",
                                       "127.0.0.1:0",
                                       "--cluster",
                                       absl::StrJoin(urls, ","),
                                       "--node",
                                       absl::StrCat("node", i + 1),
                                       "--subscriber-queue",
                                       "30"};
      args.insert(args.end(), extra_args.begin(), extra_args.end());
      node.process = std::make_unique<MocastdProcess>(*node.dir, args);
      node.address = node.process->WaitForAddress();
      if (node.address.empty()) {
        ready_ = false;
        ADD_FAILURE() << "node " << i + 1
                      << " did not start: " << node.process->stderr_text();
        break;
      }
      std::smatch match;
      const std::string out = node.process->stdout_text();
      static const std::regex metrics("metrics on http://[^:]+:(\\d+)/");
      if (std::regex_search(out, match, metrics)) {
        node.metrics_port = std::stoi(match[1]);
      }
      node.channel =
          grpc::CreateChannel(node.address, grpc::InsecureChannelCredentials());
      node.stub = v1::MotionService::NewStub(node.channel);
      nodes_.push_back(std::move(node));
    }
  }

  bool ready() const { return ready_; }
  Node& node(int i) { return nodes_[i - 1]; }
  v1::MotionService::Stub* stub(int i) { return nodes_[i - 1].stub.get(); }
  NatsServer& nats(int i) { return *nats_[i - 1]; }
  const ScratchDir& dir() const { return dir_; }

 private:
  ScratchDir dir_;
  std::vector<std::unique_ptr<NatsServer>> nats_;
  std::vector<Node> nodes_;
  bool ready_ = true;
};

// ListStreams at a node: the stream's stats, if it lists it.
inline std::optional<v1::StreamStats> Listed(v1::MotionService::Stub* stub,
                                             const std::string& stream) {
  grpc::ClientContext context;
  context.set_deadline(Deadline(5));
  v1::ListStreamsResponse response;
  if (!stub->ListStreams(&context, v1::ListStreamsRequest(), &response).ok()) {
    return std::nullopt;
  }
  for (const v1::StreamStats& stats : response.streams()) {
    if (stats.stream() == stream) return stats;
  }
  return std::nullopt;
}

// Polls (every 50 ms, at most `seconds`) until the node lists the stream
// with that origin.
inline bool WaitForListed(v1::MotionService::Stub* stub,
                          const std::string& stream, const std::string& origin,
                          int seconds = 30) {
  for (int i = 0; i < seconds * 20; ++i) {
    std::optional<v1::StreamStats> stats = Listed(stub, stream);
    if (stats.has_value() && stats->origin_node() == origin) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Publishes the clip at its real rate (batches of 12 frames every 100 ms at
// 120 Hz), looping with increasing sequence numbers, on its own thread,
// until Stop() or `max_frames`. The stream exists once Started() is true.
class LiveFeed {
 public:
  LiveFeed(v1::MotionService::Stub* stub, const v1::StreamHeader& header,
           motion::FrameMatrix frames, int max_frames = 1 << 30)
      : frames_(std::move(frames)) {
    publisher_ = std::make_unique<Publisher>(stub, header);
    thread_ = std::thread([this, max_frames] { Run(max_frames); });
  }
  ~LiveFeed() { Stop(); }

  // Ends the publish call (OK unless the server refused it) and returns
  // its status.
  grpc::Status Stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    if (!finished_) {
      finished_ = true;
      status_ = publisher_->Finish();
    }
    return status_;
  }
  // Frames sent so far.
  int64_t sent() const { return sent_.load(); }
  uint64_t next_sequence() const { return static_cast<uint64_t>(sent_.load()); }

 private:
  void Run(int max_frames) {
    const int rows = static_cast<int>(frames_.rows());
    const int batch = 12;
    auto next = std::chrono::steady_clock::now();
    for (int64_t sent = 0; sent < max_frames && !stop_.load();) {
      const int first = static_cast<int>(sent % rows);
      const int count = std::min(batch, rows - first);
      const uint64_t base = static_cast<uint64_t>(sent - first);
      if (!publisher_->Send(frames_, first, count, base)) break;
      sent += count;
      sent_.store(sent);
      next += std::chrono::microseconds(1000000 * count / 120);
      std::this_thread::sleep_until(next);
    }
  }

  const motion::FrameMatrix frames_;
  std::unique_ptr<Publisher> publisher_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<int64_t> sent_{0};
  bool finished_ = false;
  grpc::Status status_;
};

// A subscription that notes when each message arrived.
class TimedSubscription {
 public:
  TimedSubscription(v1::MotionService::Stub* stub,
                    const v1::SubscribeRequest& request) {
    context_.set_deadline(Deadline(120));
    reader_ = stub->Subscribe(&context_, request);
    thread_ = std::thread([this] {
      v1::SubscribeResponse message;
      while (reader_->Read(&message)) {
        absl::MutexLock lock(&mu_);
        messages_.push_back(message);
        times_.push_back(std::chrono::steady_clock::now());
      }
      grpc::Status status = reader_->Finish();
      absl::MutexLock lock(&mu_);
      status_ = status;
      end_time_ = std::chrono::steady_clock::now();
      done_ = true;
    });
  }
  ~TimedSubscription() {
    context_.TryCancel();
    if (thread_.joinable()) thread_.join();
  }

  void Cancel() { context_.TryCancel(); }
  // Waits (bounded by the call's deadline) for the end.
  grpc::Status Wait() {
    if (thread_.joinable()) thread_.join();
    return status_;
  }
  bool done() {
    absl::MutexLock lock(&mu_);
    return done_;
  }
  std::chrono::steady_clock::time_point end_time() {
    absl::MutexLock lock(&mu_);
    return end_time_;
  }

  // Packets (encoded delivery) by first sequence: their data.
  std::map<uint64_t, std::string> Packets() {
    absl::MutexLock lock(&mu_);
    std::map<uint64_t, std::string> out;
    for (const auto& m : messages_) {
      if (m.has_packet()) out[m.packet().first_sequence()] = m.packet().data();
    }
    return out;
  }
  // Decoded frames by sequence: their values.
  std::map<uint64_t, std::vector<float>> Frames() {
    absl::MutexLock lock(&mu_);
    std::map<uint64_t, std::vector<float>> out;
    for (const auto& m : messages_) {
      if (!m.has_frames()) continue;
      for (const v1::Frame& f : m.frames().frames()) {
        out[f.sequence()] = {f.values().begin(), f.values().end()};
      }
    }
    return out;
  }
  // The first packet, if any.
  std::optional<v1::Packet> FirstPacket() {
    absl::MutexLock lock(&mu_);
    for (const auto& m : messages_) {
      if (m.has_packet()) return m.packet();
    }
    return std::nullopt;
  }
  // Frames received so far (packets or decoded).
  int64_t frames() {
    absl::MutexLock lock(&mu_);
    int64_t count = 0;
    for (const auto& m : messages_) {
      if (m.has_packet()) {
        count += static_cast<int64_t>(m.packet().last_sequence() -
                                      m.packet().first_sequence() + 1);
      }
      if (m.has_frames()) count += m.frames().frames_size();
    }
    return count;
  }
  // The longest time between two packets that arrived after `from`.
  std::chrono::duration<double> LongestSilenceAfter(
      std::chrono::steady_clock::time_point from) {
    absl::MutexLock lock(&mu_);
    std::chrono::duration<double> longest{0};
    for (size_t i = 1; i < times_.size(); ++i) {
      if (times_[i] < from) continue;
      longest = std::max<std::chrono::duration<double>>(
          longest, times_[i] - std::max(times_[i - 1], from));
    }
    return longest;
  }
  // Runs of missing sequence numbers between packets (encoded delivery):
  // each run's length in frames.
  std::vector<uint64_t> MissingRuns() {
    absl::MutexLock lock(&mu_);
    std::vector<uint64_t> runs;
    std::optional<uint64_t> last;
    for (const auto& m : messages_) {
      if (!m.has_packet()) continue;
      if (last.has_value() && m.packet().first_sequence() > *last + 1) {
        runs.push_back(m.packet().first_sequence() - *last - 1);
      }
      last = m.packet().last_sequence();
    }
    return runs;
  }

 private:
  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReader<v1::SubscribeResponse>> reader_;
  std::thread thread_;
  absl::Mutex mu_;
  std::vector<v1::SubscribeResponse> messages_ ABSL_GUARDED_BY(mu_);
  std::vector<std::chrono::steady_clock::time_point> times_
      ABSL_GUARDED_BY(mu_);
  grpc::Status status_;
  std::chrono::steady_clock::time_point end_time_ ABSL_GUARDED_BY(mu_);
  bool done_ ABSL_GUARDED_BY(mu_) = false;
};

// Polls (every 50 ms, at most `seconds`) until `done`.
inline bool Eventually(const std::function<bool()>& done, int seconds = 30) {
  for (int i = 0; i < seconds * 20; ++i) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done();
}

// A sample of the node's metrics endpoint, or -1 when it is missing.
inline double MetricValue(int port, const std::string& name) {
  const std::string body = HttpGet(port, "/metrics");
  const std::regex line("\n" + name + " ([-+0-9.eE]+)");
  std::smatch match;
  if (!std::regex_search(body, match, line)) return -1;
  return std::stod(match[1]);
}

}  // namespace mocast::server::testing

#endif  // MOCAST_TESTS_CLUSTER_CLUSTER_UTIL_H_
