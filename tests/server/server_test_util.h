// Helpers of the server tests: a MocastServer on loopback with ports the OS
// picks, a blocking publisher and a subscriber that reads on its own thread,
// the test clip, and a minimal HTTP GET for the metrics endpoint. Every wait
// is bounded in count and time.
#ifndef MOCAST_TESTS_SERVER_SERVER_TEST_UTIL_H_
#define MOCAST_TESTS_SERVER_SERVER_TEST_UTIL_H_

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/synchronization/mutex.h"
#include "grpcpp/grpcpp.h"
#include "grpcpp/support/client_interceptor.h"
#include "gtest/gtest.h"
#include "mocast/v1/mocast.grpc.pb.h"
#include "motion/bvh.h"
#include "motion/clip.h"
#include "proto/convert.h"
#include "server/mocast_server.h"
#include "server/server_config.h"

namespace mocast::server::testing {

inline std::string TestDataPath(const std::string& name) {
  return std::string(MOCAST_TEST_DATA_DIR) + "/" + name;
}

// cmu-max_131_01.bvh: 31 joints, 120 Hz, 994 frames.
inline motion::Clip LoadTestClip() {
  absl::StatusOr<motion::Clip> clip =
      motion::ReadBvhFile(TestDataPath("cmu-max_131_01.bvh"));
  EXPECT_TRUE(clip.ok()) << clip.status();
  return clip.ok() ? *std::move(clip) : motion::Clip();
}

// The clip's values as the wire carries them (float32).
inline motion::FrameMatrix FloatRounded(const motion::FrameMatrix& frames) {
  return frames.cast<float>().cast<double>();
}

// Ports the OS picks; no metrics endpoint (with_metrics: one on a port the
// OS picks; stopping it takes civetweb up to 2 s). Tests publish far faster
// than real time, so a subscriber's queue holds a minute of frames unless a
// test is about slow subscribers, and the frame rate is not limited unless
// a test is about that limit.
inline ServerConfig LoopbackConfig(bool with_metrics = false) {
  ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.metrics_listen = with_metrics ? "127.0.0.1:0" : "";
  config.hub.stream.tier.subscriber_queue_s = 60;
  config.hub.limits.max_rate_factor = 0;
  return config;
}

inline std::unique_ptr<MocastServer> StartServer(const ServerConfig& config) {
  absl::StatusOr<std::unique_ptr<MocastServer>> server =
      MocastServer::Start(config);
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? *std::move(server) : nullptr;
}

inline std::unique_ptr<v1::MotionService::Stub> NewStub(
    const std::string& address,
    const grpc::ChannelArguments& args = grpc::ChannelArguments()) {
  return v1::MotionService::NewStub(grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args));
}

inline std::chrono::system_clock::time_point Deadline(int seconds) {
  return std::chrono::system_clock::now() + std::chrono::seconds(seconds);
}

inline v1::StreamHeader Header(const std::string& name,
                               const motion::Clip& clip,
                               std::vector<double> tiers = {}) {
  proto::StreamDescription description;
  description.name = name;
  description.skeleton = clip.skeleton;
  description.sample_rate_hz = clip.sample_rate_hz;
  description.tier_bitrates_bps = std::move(tiers);
  return proto::StreamHeaderToProto(description);
}

// A Publish call driven synchronously.
class Publisher {
 public:
  Publisher(v1::MotionService::Stub* stub, const v1::StreamHeader& header) {
    context_.set_deadline(Deadline(60));
    writer_ = stub->Publish(&context_, &response_);
    v1::PublishRequest request;
    *request.mutable_header() = header;
    writer_->Write(request);
  }

  // Sends frames [first, first + count) of `frames` as one batch, with
  // sequence numbers sequence_base + index. False once the call is over.
  bool Send(const motion::FrameMatrix& frames, int first, int count,
            uint64_t sequence_base = 0) {
    v1::PublishRequest request;
    v1::FrameBatch* batch = request.mutable_frames();
    for (int i = first; i < first + count; ++i) {
      proto::FrameToProto(
          absl::MakeConstSpan(frames.row(i).data(), frames.cols()),
          sequence_base + static_cast<uint64_t>(i), 1000 * i,
          batch->add_frames());
    }
    return writer_->Write(request);
  }

  bool SendRaw(const v1::PublishRequest& request) {
    return writer_->Write(request);
  }

  // Sends every frame in batches of `batch` frames.
  bool SendAll(const motion::FrameMatrix& frames, int batch = 10,
               uint64_t sequence_base = 0) {
    for (int first = 0; first < frames.rows(); first += batch) {
      const int count =
          std::min<int>(batch, static_cast<int>(frames.rows()) - first);
      if (!Send(frames, first, count, sequence_base)) return false;
    }
    return true;
  }

  grpc::Status Finish() {
    writer_->WritesDone();
    return writer_->Finish();
  }

  const v1::PublishResponse& response() const { return response_; }

 private:
  grpc::ClientContext context_;
  v1::PublishResponse response_;
  std::unique_ptr<grpc::ClientWriter<v1::PublishRequest>> writer_;
};

// Everything a subscription received, in order.
struct Received {
  std::vector<v1::SubscribeResponse> messages;
  grpc::Status status;

  const v1::SubscriptionStart* start() const {
    for (const auto& m : messages) {
      if (m.has_start()) return &m.start();
    }
    return nullptr;
  }
  std::vector<const v1::Packet*> packets() const {
    std::vector<const v1::Packet*> out;
    for (const auto& m : messages) {
      if (m.has_packet()) out.push_back(&m.packet());
    }
    return out;
  }
  std::vector<const v1::Frame*> frames() const {
    std::vector<const v1::Frame*> out;
    for (const auto& m : messages) {
      if (m.has_frames()) {
        for (const auto& f : m.frames().frames()) out.push_back(&f);
      }
    }
    return out;
  }
  std::vector<const v1::Gap*> gaps() const {
    std::vector<const v1::Gap*> out;
    for (const auto& m : messages) {
      if (m.has_gap()) out.push_back(&m.gap());
    }
    return out;
  }
};

// A Subscribe call. Start() opens it; with `read_now` a thread reads every
// message until the call ends, otherwise ReadAll() does so later.
class Subscription {
 public:
  Subscription(v1::MotionService::Stub* stub, v1::SubscribeRequest request,
               bool read_now = true) {
    context_.set_deadline(Deadline(90));
    reader_ = stub->Subscribe(&context_, request);
    if (read_now) thread_ = std::thread([this] { ReadAll(); });
  }

  ~Subscription() {
    context_.TryCancel();
    Join();
  }

  // Reads until the call ends (on the caller's thread unless read_now).
  void ReadAll() {
    v1::SubscribeResponse message;
    while (reader_->Read(&message)) {
      absl::MutexLock lock(&mu_);
      received_.messages.push_back(message);
    }
    grpc::Status status = reader_->Finish();
    absl::MutexLock lock(&mu_);
    received_.status = status;
    done_ = true;
  }

  // Waits for the call to end (bounded by its deadline) and returns what it
  // received.
  const Received& Wait() {
    Join();
    return received_;
  }

  grpc::ClientContext& context() { return context_; }

 private:
  void Join() {
    if (thread_.joinable()) thread_.join();
  }

  grpc::ClientContext context_;
  std::unique_ptr<grpc::ClientReader<v1::SubscribeResponse>> reader_;
  std::thread thread_;
  absl::Mutex mu_;
  Received received_;
  bool done_ = false;
};

inline v1::SubscribeRequest SubscribeTo(const std::string& stream,
                                        double target_bps,
                                        v1::Delivery delivery = v1::ENCODED,
                                        std::vector<std::string> groups = {},
                                        bool wait = true) {
  v1::SubscribeRequest request;
  request.set_stream(stream);
  request.set_target_bitrate_bps(target_bps);
  request.set_delivery(delivery);
  for (const std::string& g : groups) request.add_groups(g);
  request.set_wait_for_stream(wait);
  return request;
}

inline grpc::Status GetStats(v1::MotionService::Stub* stub,
                             const std::string& stream, v1::StreamStats* out) {
  grpc::ClientContext context;
  context.set_deadline(Deadline(10));
  v1::GetStreamStatsRequest request;
  request.set_stream(stream);
  return stub->GetStreamStats(&context, request, out);
}

// Polls (every 10 ms, at most 20 s) until `done` holds for the stream's
// statistics; false if it never does.
inline bool WaitForStats(
    v1::MotionService::Stub* stub, const std::string& stream,
    const std::function<bool(const v1::StreamStats&)>& done) {
  for (int i = 0; i < 2000; ++i) {
    v1::StreamStats stats;
    if (GetStats(stub, stream, &stats).ok() && done(stats)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

inline bool WaitForSubscribers(v1::MotionService::Stub* stub,
                               const std::string& stream, int count) {
  return WaitForStats(stub, stream, [count](const v1::StreamStats& s) {
    return static_cast<int>(s.subscribers()) == count;
  });
}

// GET http://127.0.0.1:port/path; the body, or empty on any failure. Bounded
// by a 10 s socket timeout.
inline std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return "";
  timeval timeout{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof(timeout));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) !=
      0) {
    close(fd);
    return "";
  }
  const std::string request = "GET " + path +
                              " HTTP/1.0\r\nHost: 127.0.0.1\r\n"
                              "Connection: close\r\n\r\n";
  if (write(fd, request.data(), request.size()) !=
      static_cast<ssize_t>(request.size())) {
    close(fd);
    return "";
  }
  std::string response;
  char buffer[4096];
  for (int i = 0; i < 100000; ++i) {
    const ssize_t n = read(fd, buffer, sizeof(buffer));
    if (n <= 0) break;
    response.append(buffer, static_cast<size_t>(n));
  }
  close(fd);
  const size_t body = response.find("\r\n\r\n");
  if (response.rfind("HTTP/1.", 0) != 0 || body == std::string::npos ||
      response.find(" 200 ") == std::string::npos) {
    return "";
  }
  return response.substr(body + 4);
}

// ------------------------------------------------ authentication and TLS

// Adds `authorization: <value>` to every call of a channel.
class AuthorizationInterceptor final : public grpc::experimental::Interceptor {
 public:
  explicit AuthorizationInterceptor(std::string value)
      : value_(std::move(value)) {}
  void Intercept(
      grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(
            grpc::experimental::InterceptionHookPoints::
                PRE_SEND_INITIAL_METADATA)) {
      methods->GetSendInitialMetadata()->emplace("authorization", value_);
    }
    methods->Proceed();
  }

 private:
  const std::string value_;
};

class AuthorizationInterceptorFactory final
    : public grpc::experimental::ClientInterceptorFactoryInterface {
 public:
  explicit AuthorizationInterceptorFactory(std::string value)
      : value_(std::move(value)) {}
  grpc::experimental::Interceptor* CreateClientInterceptor(
      grpc::experimental::ClientRpcInfo* /*info*/) override {
    return new AuthorizationInterceptor(value_);
  }

 private:
  const std::string value_;
};

// A channel whose calls carry `authorization: Bearer TOKEN` (none for an
// empty token).
inline std::shared_ptr<grpc::Channel> TokenChannel(
    const std::string& address, const std::string& token,
    std::shared_ptr<grpc::ChannelCredentials> credentials =
        grpc::InsecureChannelCredentials()) {
  std::vector<
      std::unique_ptr<grpc::experimental::ClientInterceptorFactoryInterface>>
      interceptors;
  if (!token.empty()) {
    interceptors.push_back(
        std::make_unique<AuthorizationInterceptorFactory>("Bearer " + token));
  }
  return grpc::experimental::CreateCustomChannelWithInterceptors(
      address, std::move(credentials), grpc::ChannelArguments(),
      std::move(interceptors));
}

inline std::unique_ptr<v1::MotionService::Stub> NewTokenStub(
    const std::string& address, const std::string& token) {
  return v1::MotionService::NewStub(TokenChannel(address, token));
}

// An empty directory under the system's temporary directory, named after
// `name`, the running test and the process; removed by the destructor.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("mocast_" + name + "_" + info->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  std::string File(const std::string& name) const {
    return (path_ / name).string();
  }
  // Writes `text` to File(name) and returns its path.
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(File(name), std::ios::binary | std::ios::trunc) << text;
    return File(name);
  }

 private:
  std::filesystem::path path_;
};

inline std::string ReadWholeFile(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// The built mocastd as a child process, its stdout and stderr in files of
// `dir`; killed by the destructor if still running.
class MocastdProcess {
 public:
  static std::string Binary() {
    return std::string(MOCAST_BINARY_DIR) + "/server/mocastd";
  }

  MocastdProcess(const ScratchDir& dir, std::vector<std::string> args)
      : out_(dir.File("mocastd.out")), err_(dir.File("mocastd.err")) {
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const std::string binary = Binary();
    args.insert(args.begin(), binary);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, binary.c_str(), &actions, nullptr, argv.data(),
                    ::environ) != 0) {
      pid_ = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
  }

  ~MocastdProcess() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }

  MocastdProcess(const MocastdProcess&) = delete;
  MocastdProcess& operator=(const MocastdProcess&) = delete;

  // Waits (at most 30 s) for "mocastd listening on ADDRESS"; the address,
  // or empty if it exits or does not print it.
  std::string WaitForAddress() {
    const std::regex listening("mocastd listening on (\\S+)");
    for (int i = 0; i < 1500; ++i) {
      std::smatch match;
      const std::string out = stdout_text();
      if (std::regex_search(out, match, listening)) return match[1];
      if (exited_ || waitpid(pid_, &status_, WNOHANG) == pid_) {
        exited_ = true;
        return "";
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return "";
  }

  // Waits (at most 30 s) until the text of `stream` (stdout or stderr)
  // contains `text` `count` times; false if it does not.
  bool WaitForText(bool on_stderr, const std::string& text, int count = 1) {
    for (int i = 0; i < 1500; ++i) {
      const std::string all = on_stderr ? stderr_text() : stdout_text();
      int found = 0;
      for (size_t at = all.find(text); at != std::string::npos;
           at = all.find(text, at + 1)) {
        ++found;
      }
      if (found >= count) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  void Signal(int signal_number) { kill(pid_, signal_number); }

  // Waits (at most 30 s) for the exit; its code, or -1 if it did not exit
  // normally in time.
  int Wait() {
    for (int i = 0; i < 3000 && !exited_; ++i) {
      if (waitpid(pid_, &status_, WNOHANG) == pid_) {
        exited_ = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return exited_ && WIFEXITED(status_) ? WEXITSTATUS(status_) : -1;
  }

  std::string stdout_text() const { return ReadWholeFile(out_); }
  std::string stderr_text() const { return ReadWholeFile(err_); }

 private:
  const std::string out_;
  const std::string err_;
  pid_t pid_ = -1;
  int status_ = 0;
  bool exited_ = false;
};

}  // namespace mocast::server::testing

#endif  // MOCAST_TESTS_SERVER_SERVER_TEST_UTIL_H_
