// The mocastd executable: --help, the printed ports (port 0 for both),
// grpc.health.v1 health checking, server reflection, the metrics endpoint,
// and a clean stop on SIGTERM and SIGINT (subscribers get UNAVAILABLE).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <future>
#include <regex>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

extern char** environ;

namespace mocast::server {
namespace {

using testing::Deadline;
using ::testing::HasSubstr;
using testing::LoadTestClip;
using testing::NewStub;
using testing::Publisher;
using testing::SubscribeTo;
using testing::Subscription;

const std::string kMocastd = std::string(MOCAST_BINARY_DIR) + "/server/mocastd";

// A mocastd child process with its stdout on a pipe.
class Daemon {
 public:
  explicit Daemon(std::vector<std::string> args) {
    int fds[2];
    if (pipe(fds) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    args.insert(args.begin(), kMocastd);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, kMocastd.c_str(), &actions, nullptr, argv.data(),
                    environ) != 0) {
      pid_ = -1;
    }
    posix_spawn_file_actions_destroy(&actions);
    close(fds[1]);
    out_ = fds[0];
  }

  ~Daemon() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }

  bool running() const { return pid_ > 0; }

  // Reads stdout until `pattern` matches a line (at most 30 s); the match.
  std::smatch WaitForLine(const std::regex& pattern) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      size_t newline;
      while ((newline = buffer_.find('\n')) != std::string::npos) {
        const std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        lines_.push_back(line);
        std::smatch match;
        if (std::regex_search(lines_.back(), match, pattern)) return match;
      }
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      char chunk[512];
      const ssize_t n = read(out_, chunk, sizeof(chunk));
      if (n <= 0) break;
      buffer_.append(chunk, static_cast<size_t>(n));
    }
    return std::smatch();
  }

  // Sends `signal` and waits (at most 20 s) for the exit; the exit code, or
  // -1 if it did not exit normally in time.
  int Stop(int signal) {
    kill(pid_, signal);
    return Wait();
  }

  int Wait() {
    for (int i = 0; i < 2000; ++i) {
      int status = 0;
      const pid_t done = waitpid(pid_, &status, WNOHANG);
      if (done == pid_) {
        exited_ = true;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool exited_ = false;
  std::string buffer_;
  std::vector<std::string> lines_;
};

std::string Flatten(const grpc::ByteBuffer& buffer) {
  std::vector<grpc::Slice> slices;
  std::string out;
  if (!buffer.Dump(&slices).ok()) return out;
  for (const grpc::Slice& s : slices) {
    out.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  return out;
}

grpc::ByteBuffer Buffer(const std::string& bytes) {
  grpc::Slice slice(bytes);
  return grpc::ByteBuffer(&slice, 1);
}

// grpc.health.v1.Health/Check for the whole server; the serialized
// HealthCheckResponse.
std::string HealthCheck(grpc::GenericStub* stub, grpc::Status* status) {
  grpc::ClientContext context;
  context.set_deadline(Deadline(10));
  const grpc::ByteBuffer request = Buffer("");  // HealthCheckRequest{}
  grpc::ByteBuffer response;
  std::promise<grpc::Status> done;
  stub->UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(),
                  &request, &response,
                  [&done](grpc::Status s) { done.set_value(s); });
  *status = done.get_future().get();
  return Flatten(response);
}

// ServerReflectionInfo with one list_services request; the serialized
// responses, concatenated.
class ReflectionCall
    : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  explicit ReflectionCall(grpc::GenericStub* stub) {
    context_.set_deadline(Deadline(10));
    stub->PrepareBidiStreamingCall(
        &context_,
        "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
        grpc::StubOptions(), this);
    request_ = Buffer(std::string("\x3a\x00", 2));  // list_services = ""
    StartWrite(&request_);
    StartRead(&response_);
    StartCall();
  }
  void OnWriteDone(bool ok) override {
    if (ok) StartWritesDone();
  }
  void OnReadDone(bool ok) override {
    if (!ok) return;
    received_ += Flatten(response_);
    StartRead(&response_);
  }
  void OnDone(const grpc::Status& status) override { done_.set_value(status); }

  grpc::Status Wait() { return done_.get_future().get(); }
  const std::string& received() const { return received_; }

 private:
  grpc::ClientContext context_;
  grpc::ByteBuffer request_;
  grpc::ByteBuffer response_;
  std::string received_;
  std::promise<grpc::Status> done_;
};

class MocastdTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kMocastd)) {
      GTEST_SKIP() << kMocastd << " is not built";
    }
  }
};

TEST_F(MocastdTest, HelpExplainsEveryFlag) {
  Daemon daemon({"--help"});
  ASSERT_TRUE(daemon.running());
  daemon.WaitForLine(std::regex("--quality-window"));
  EXPECT_EQ(daemon.Wait(), 0);
  // Read again, this time all of it.
  Daemon again({"--help"});
  std::string all;
  for (const char* flag :
       {"--listen", "--metrics-listen", "--default-tiers",
        "--max-tiers-per-stream", "--max-streams", "--subscriber-queue",
        "--intra-interval", "--min-intra-gap", "--quality-window"}) {
    EXPECT_FALSE(again.WaitForLine(std::regex(flag)).empty()) << flag;
  }
  EXPECT_EQ(again.Wait(), 0);
}

TEST_F(MocastdTest, BadFlagsAreRefused) {
  Daemon tiers({"--default-tiers", "1000,abc"});
  EXPECT_NE(tiers.Wait(), 0);
  Daemon limit({"--max-tiers-per-stream", "0", "--listen", "127.0.0.1:0",
                "--metrics-listen", ""});
  EXPECT_EQ(limit.Wait(), 1);
}

TEST_F(MocastdTest, ServesOnPortsItPicksAndStopsCleanlyOnSigterm) {
  Daemon daemon({"--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0"});
  ASSERT_TRUE(daemon.running());
  const std::smatch grpc_line = daemon.WaitForLine(
      std::regex(R"(mocastd listening on 127\.0\.0\.1:(\d+))"));
  ASSERT_FALSE(grpc_line.empty());
  const std::string address = "127.0.0.1:" + grpc_line[1].str();
  const std::smatch metrics_line = daemon.WaitForLine(
      std::regex(R"(metrics on http://127\.0\.0\.1:(\d+)/metrics)"));
  ASSERT_FALSE(metrics_line.empty());
  const int metrics_port = std::stoi(metrics_line[1].str());
  EXPECT_NE(std::stoi(grpc_line[1].str()), 0);
  EXPECT_NE(metrics_port, 0);

  auto channel =
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub generic(channel);
  grpc::Status health_status;
  EXPECT_EQ(HealthCheck(&generic, &health_status), "\x08\x01");  // SERVING
  EXPECT_TRUE(health_status.ok()) << health_status.error_message();
  ReflectionCall reflection(&generic);
  const grpc::Status reflection_status = reflection.Wait();
  EXPECT_TRUE(reflection_status.ok()) << reflection_status.error_message();
  EXPECT_THAT(reflection.received(), HasSubstr("mocast.v1.MotionService"));
  EXPECT_THAT(reflection.received(), HasSubstr("grpc.health.v1.Health"));
  EXPECT_THAT(testing::HttpGet(metrics_port, "/metrics"),
              HasSubstr("mocast_streams 0\n"));

  // A live stream with a subscriber, and one waiting for a stream.
  const motion::Clip clip = LoadTestClip();
  auto stub = NewStub(address);
  Subscription live(stub.get(), SubscribeTo("live", 0));
  Subscription waiting(stub.get(), SubscribeTo("absent", 0));
  Publisher publisher(stub.get(), testing::Header("live", clip));
  ASSERT_TRUE(testing::WaitForSubscribers(stub.get(), "live", 1));
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(100)));
  ASSERT_TRUE(testing::WaitForStats(
      stub.get(), "live",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 100; }));

  EXPECT_EQ(daemon.Stop(SIGTERM), 0);
  const testing::Received& r = live.Wait();
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::UNAVAILABLE)
      << r.status.error_message();
  EXPECT_EQ(r.packets().size(), 100u);
  EXPECT_EQ(waiting.Wait().status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_FALSE(publisher.Finish().ok());
}

TEST_F(MocastdTest, StopsOnSigint) {
  Daemon daemon({"--listen", "127.0.0.1:0", "--metrics-listen", ""});
  ASSERT_TRUE(daemon.running());
  const std::smatch line = daemon.WaitForLine(
      std::regex(R"(mocastd listening on 127\.0\.0\.1:(\d+))"));
  ASSERT_FALSE(line.empty());
  EXPECT_EQ(daemon.Stop(SIGINT), 0);
}

}  // namespace
}  // namespace mocast::server
