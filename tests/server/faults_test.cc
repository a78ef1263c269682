// Faults the server survives, each against a real server: malformed bytes on
// every method, bad values (NaN, infinity, channel counts, sequences, a
// skeleton with a cycle or 10,000 joints), while a second stream keeps
// flowing; and, on a mocastd child process, subscribers killed with SIGKILL,
// publishers that vanish without half-closing and 1,000 connect / subscribe /
// disconnect cycles on a live stream (its file descriptors, threads and RSS
// return to their base), a client that stops answering (closed by the
// keepalive), a subscriber that never reads for 60 s (RSS stays bounded) and
// SIGTERM under load (every call ends within --shutdown-grace, exit 0, the
// readers get every frame accepted before the signal).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "gmock/gmock.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

extern char** environ;

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForStats;
using testing::WaitForSubscribers;

const std::string kMocastd = std::string(MOCAST_BINARY_DIR) + "/server/mocastd";
const std::string kMocast = std::string(MOCAST_BINARY_DIR) + "/client/mocast";

pid_t Spawn(std::vector<std::string> args, int stdout_fd = -1) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  const int null_fd = open("/dev/null", O_WRONLY);
  posix_spawn_file_actions_adddup2(
      &actions, stdout_fd >= 0 ? stdout_fd : null_fd, STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, null_fd, STDERR_FILENO);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, args[0].c_str(), &actions, nullptr, argv.data(),
                  environ) != 0) {
    pid = -1;
  }
  posix_spawn_file_actions_destroy(&actions);
  close(null_fd);
  return pid;
}

// The exit code after at most `seconds`; -1 if not exited normally by then.
int WaitExit(pid_t pid, int seconds) {
  for (int i = 0; i < seconds * 100; ++i) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1;
}

// A mocastd child on 127.0.0.1, port 0, no metrics endpoint.
class Daemon {
 public:
  explicit Daemon(std::vector<std::string> extra) {
    int fds[2];
    if (pipe(fds) != 0) return;
    std::vector<std::string> args = {kMocastd, "--listen", "127.0.0.1:0",
                                     "--metrics-listen", ""};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = Spawn(args, fds[1]);
    close(fds[1]);
    const std::regex listening(R"(mocastd listening on (\S+))");
    std::string out;
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (pid_ > 0 && std::chrono::steady_clock::now() < deadline) {
      std::smatch match;
      if (std::regex_search(out, match, listening)) {
        address_ = match[1];
        break;
      }
      pollfd p{fds[0], POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      char chunk[256];
      const ssize_t n = read(fds[0], chunk, sizeof(chunk));
      if (n <= 0) break;
      out.append(chunk, static_cast<size_t>(n));
    }
    out_ = fds[0];
  }
  ~Daemon() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (out_ >= 0) close(out_);
  }
  const std::string& address() const { return address_; }
  pid_t pid() const { return pid_; }
  int Stop(int signal, int seconds) {
    kill(pid_, signal);
    const int code = WaitExit(pid_, seconds);
    exited_ = code >= 0;
    return code;
  }

 private:
  pid_t pid_ = -1;
  int out_ = -1;
  bool exited_ = false;
  std::string address_;
};

// What /proc says of a process.
struct Usage {
  int fds = 0;
  int threads = 0;
  int64_t rss_kb = 0;
};

Usage ReadUsage(pid_t pid) {
  Usage usage;
  const std::string proc = "/proc/" + std::to_string(pid);
  std::error_code error;
  for (auto it = std::filesystem::directory_iterator(proc + "/fd", error);
       !error && it != std::filesystem::directory_iterator(); ++it) {
    ++usage.fds;
  }
  std::ifstream status(proc + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("Threads:", 0) == 0)
      usage.threads = std::stoi(line.substr(8));
    if (line.rfind("VmRSS:", 0) == 0) usage.rss_kb = std::stoll(line.substr(6));
  }
  return usage;
}

// Tolerances of "back to base": a few descriptors and threads that gRPC
// keeps or starts on demand (its executor, a pending accept), and RSS that
// the allocator keeps.
constexpr int kFdSlack = 4;
constexpr int kThreadSlack = 4;
constexpr int64_t kRssSlackKb = 32 * 1024;

// Polls (at most 30 s) until the process is back within the slack of
// `base`; the last reading.
Usage WaitForBase(pid_t pid, const Usage& base) {
  Usage now;
  for (int i = 0; i < 300; ++i) {
    now = ReadUsage(pid);
    if (now.fds <= base.fds + kFdSlack &&
        now.threads <= base.threads + kThreadSlack &&
        now.rss_kb <= base.rss_kb + kRssSlackKb) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return now;
}

// A stream that keeps flowing during a fault: a paced publisher thread and
// a reading subscriber. Check() stops it and checks that every frame sent
// arrived, in order, without a gap.
class Bystander {
 public:
  Bystander(const std::string& address, const motion::Clip& clip,
            const std::string& name)
      : stub_(NewStub(address)),
        clip_(clip),
        name_(name),
        subscription_(stub_.get(), SubscribeTo(name, 4000)),
        publisher_(stub_.get(), testing::Header(name, clip, {4000})) {
    EXPECT_TRUE(WaitForSubscribers(stub_.get(), name_, 1)) << name_;
    thread_ = std::thread([this] {
      uint64_t sequence = 0;
      for (int i = 0; i < 100000 && !stop_.load(); ++i) {
        const int first = static_cast<int>(sequence % 980);
        if (!publisher_.Send(clip_.frames, first, 10, sequence - first)) break;
        sequence += 10;
        sent_.store(sequence);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }

  void Check() {
    stop_.store(true);
    thread_.join();
    const grpc::Status status = publisher_.Finish();
    EXPECT_TRUE(status.ok()) << name_ << ": " << status.error_message();
    const testing::Received& received = subscription_.Wait();
    EXPECT_TRUE(received.status.ok()) << received.status.error_message();
    EXPECT_TRUE(received.gaps().empty());
    uint64_t next = 0;
    for (const v1::Packet* p : received.packets()) {
      EXPECT_EQ(p->first_sequence(), next);
      next = p->last_sequence() + 1;
    }
    EXPECT_EQ(next, sent_.load()) << name_;
    EXPECT_GT(sent_.load(), 0u);
  }

 private:
  std::unique_ptr<v1::MotionService::Stub> stub_;
  const motion::Clip& clip_;
  std::string name_;
  Subscription subscription_;
  Publisher publisher_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> sent_{0};
  std::thread thread_;
};

// One call of any method with raw bytes as its only request message.
class RawCall
    : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  RawCall(grpc::GenericStub* stub, const std::string& method,
          const std::string& bytes) {
    context_.set_deadline(testing::Deadline(20));
    stub->PrepareBidiStreamingCall(&context_, method, grpc::StubOptions(),
                                   this);
    grpc::Slice slice(bytes);
    request_ = grpc::ByteBuffer(&slice, 1);
    StartWrite(&request_);
    StartRead(&response_);
    StartCall();
  }
  void OnWriteDone(bool ok) override {
    if (ok) StartWritesDone();
  }
  void OnReadDone(bool ok) override {
    if (ok) StartRead(&response_);
  }
  void OnDone(const grpc::Status& status) override { done_.set_value(status); }
  grpc::Status Wait() { return done_.get_future().get(); }

 private:
  grpc::ClientContext context_;
  grpc::ByteBuffer request_;
  grpc::ByteBuffer response_;
  std::promise<grpc::Status> done_;
};

TEST(FaultsTest, MalformedBytesOnEveryMethod) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  Bystander bystander(server->address(), clip, "bystander");
  grpc::GenericStub generic(grpc::CreateChannel(
      server->address(), grpc::InsecureChannelCredentials()));
  // A truncated varint, a field of wire type 7 (none), a length past the end.
  const std::vector<std::string> garbage = {std::string("\x08\xff\xff\xff", 4),
                                            std::string("\x0f\x01", 2),
                                            std::string("\x0a\x7f\x41", 3)};
  for (const char* method : {"Publish", "Subscribe", "ListStreams",
                             "GetStreamStats", "WatchStats"}) {
    for (const std::string& bytes : garbage) {
      RawCall call(&generic, std::string("/mocast.v1.MotionService/") + method,
                   bytes);
      const grpc::Status status = call.Wait();
      EXPECT_FALSE(status.ok()) << method;
      EXPECT_NE(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED)
          << method;
      std::printf("%s, malformed bytes: %d %s\n", method,
                  static_cast<int>(status.error_code()),
                  status.error_message().c_str());
    }
  }
  bystander.Check();
}

grpc::Status PublishHeaderOnly(v1::MotionService::Stub* stub,
                               const v1::StreamHeader& header) {
  Publisher publisher(stub, header);
  return publisher.Finish();
}

TEST(FaultsTest, BadValuesFailAloneWhileAnotherStreamFlows) {
  const motion::Clip clip = LoadTestClip();  // 31 joints, 96 channels
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Bystander bystander(server->address(), clip, "bystander");

  struct BadHeader {
    const char* what;
    v1::StreamHeader header;
    grpc::StatusCode code;
    const char* message;
  };
  std::vector<BadHeader> headers;
  {
    v1::StreamHeader h = testing::Header("cycle", clip);
    h.mutable_skeleton()->mutable_joints(1)->set_parent(2);
    h.mutable_skeleton()->mutable_joints(2)->set_parent(1);
    headers.push_back(
        {"a cycle", h, grpc::StatusCode::INVALID_ARGUMENT, "joint 1"});
  }
  {
    v1::StreamHeader h = testing::Header("self", clip);
    h.mutable_skeleton()->mutable_joints(3)->set_parent(3);
    headers.push_back(
        {"its own parent", h, grpc::StatusCode::INVALID_ARGUMENT, "joint 3"});
  }
  {
    v1::StreamHeader h = testing::Header("huge", clip);
    for (int i = 0; i < 10000 - 31; ++i) {
      v1::Joint* j = h.mutable_skeleton()->add_joints();
      j->set_name("j" + std::to_string(i));
      j->set_parent(0);
    }
    headers.push_back({"10,000 joints", h, grpc::StatusCode::RESOURCE_EXHAUSTED,
                       "--max-joints"});
  }
  {
    v1::StreamHeader h = testing::Header("nanoffset", clip);
    h.mutable_skeleton()->mutable_joints(2)->set_offset(0, std::nan(""));
    headers.push_back(
        {"a NaN offset", h, grpc::StatusCode::INVALID_ARGUMENT, "joint 2"});
  }
  {
    v1::StreamHeader h = testing::Header("infrate", clip);
    h.set_sample_rate_hz(INFINITY);
    headers.push_back(
        {"an infinite rate", h, grpc::StatusCode::INVALID_ARGUMENT, "rate"});
  }
  for (const BadHeader& bad : headers) {
    const grpc::Status status = PublishHeaderOnly(stub.get(), bad.header);
    EXPECT_EQ(status.error_code(), bad.code) << bad.what;
    EXPECT_THAT(status.error_message(), HasSubstr(bad.message)) << bad.what;
    std::printf("header with %s: %d %s\n", bad.what,
                static_cast<int>(status.error_code()),
                status.error_message().c_str());
  }

  struct BadFrame {
    const char* what;
    std::function<void(v1::FrameBatch*)> spoil;
    const char* message;
  };
  const std::vector<BadFrame> frames = {
      {"NaN",
       [](v1::FrameBatch* b) { b->mutable_frames(2)->set_values(5, NAN); },
       "frame 2, channel 5"},
      {"-infinity",
       [](v1::FrameBatch* b) {
         b->mutable_frames(2)->set_values(5, -INFINITY);
       },
       "frame 2, channel 5"},
      {"95 channels",
       [](v1::FrameBatch* b) {
         b->mutable_frames(1)->mutable_values()->RemoveLast();
       },
       "95 values, the skeleton has 96 channels"},
      {"no channels",
       [](v1::FrameBatch* b) { b->mutable_frames(1)->clear_values(); },
       "0 values"},
      {"a repeated sequence",
       [](v1::FrameBatch* b) { b->mutable_frames(3)->set_sequence(2); },
       "not greater than the previous frame's 2"},
      {"a decreasing sequence",
       [](v1::FrameBatch* b) { b->mutable_frames(3)->set_sequence(0); },
       "not greater than the previous frame's 2"},
  };
  int n = 0;
  for (const BadFrame& bad : frames) {
    const std::string name = "bad" + std::to_string(n++);
    Publisher publisher(stub.get(), testing::Header(name, clip));
    v1::PublishRequest request;
    for (int i = 0; i < 5; ++i) {
      proto::FrameToProto(
          absl::MakeConstSpan(clip.frames.row(i).data(), clip.num_channels()),
          i, 0, request.mutable_frames()->add_frames());
    }
    bad.spoil(request.mutable_frames());
    publisher.SendRaw(request);
    const grpc::Status status = publisher.Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << bad.what;
    EXPECT_THAT(status.error_message(), HasSubstr(bad.message)) << bad.what;
    std::printf("frames with %s: %d %s\n", bad.what,
                static_cast<int>(status.error_code()),
                status.error_message().c_str());
  }
  {  // a batch over the default 1 MiB message limit: about 2.4 MB
    Publisher publisher(stub.get(), testing::Header("oversized", clip));
    v1::PublishRequest request;
    for (int i = 0; i < 6000; ++i) {
      proto::FrameToProto(absl::MakeConstSpan(clip.frames.row(i % 990).data(),
                                              clip.num_channels()),
                          i, 0, request.mutable_frames()->add_frames());
    }
    publisher.SendRaw(request);
    const grpc::Status status = publisher.Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    std::printf("an oversized message (%zu bytes): %d %s\n",
                request.ByteSizeLong(), static_cast<int>(status.error_code()),
                status.error_message().c_str());
  }
  bystander.Check();
}

class MocastdFaultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kMocastd) ||
        !std::filesystem::exists(kMocast)) {
      GTEST_SKIP() << "needs " << kMocastd << " and " << kMocast;
    }
  }
};

// One subscribe on a fresh connection to the live `stream`: reads until its
// first packet, then cancels; the connection goes with the stub. False if no
// packet came.
bool ConnectSubscribeDisconnect(const std::string& address,
                                const std::string& stream, int index) {
  grpc::ChannelArguments args;
  args.SetInt("mocast.test.connection", index);  // a connection of its own
  auto stub = NewStub(address, args);
  grpc::ClientContext context;
  context.set_deadline(testing::Deadline(20));
  auto reader = stub->Subscribe(&context, SubscribeTo(stream, 4000));
  v1::SubscribeResponse response;
  bool packet = false;
  for (int i = 0; i < 1000 && !packet && reader->Read(&response); ++i) {
    packet = response.has_packet();
  }
  context.TryCancel();
  while (reader->Read(&response)) {
  }
  reader->Finish();
  return packet;
}

TEST_F(MocastdFaultsTest, KilledClientsAndCyclesLeaveNothingBehind) {
  const motion::Clip clip = LoadTestClip();
  // Every joiner gets its intra frame at the next batch.
  Daemon daemon({"--subscriber-queue", "10", "--min-intra-gap", "0"});
  ASSERT_FALSE(daemon.address().empty());
  // Warm up (gRPC starts some threads on first use), then the base.
  {
    Bystander warm(daemon.address(), clip, "warm");
    for (int i = 0; i < 5; ++i) {
      EXPECT_TRUE(
          ConnectSubscribeDisconnect(daemon.address(), "warm", 100000 + i));
    }
    warm.Check();
  }
  const Usage base = WaitForBase(daemon.pid(), ReadUsage(daemon.pid()));
  std::printf("base: %d fds, %d threads, %lld kB RSS\n", base.fds, base.threads,
              static_cast<long long>(base.rss_kb));

  Bystander bystander(daemon.address(), clip, "bystander");
  const std::string bundled = testing::TestDataPath("cmu-max_131_01.bvh");
  // Subscribers (mocast play) killed with SIGKILL mid-stream.
  std::vector<pid_t> players;
  for (int i = 0; i < 3; ++i) {
    players.push_back(Spawn({kMocast, "play", "--server", daemon.address(),
                             "--stream", "bystander"}));
  }
  auto stub = NewStub(daemon.address());
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "bystander", 4));
  for (pid_t p : players) kill(p, SIGKILL);
  for (pid_t p : players) waitpid(p, nullptr, 0);
  EXPECT_TRUE(WaitForSubscribers(stub.get(), "bystander", 1));

  // Publishers (mocast ingest) killed with SIGKILL: no half-close. Their
  // subscribers hear that the publisher went away.
  for (int i = 0; i < 3; ++i) {
    const std::string name = "vanishing" + std::to_string(i);
    Subscription watcher(stub.get(), SubscribeTo(name, 0));
    const pid_t ingest =
        Spawn({kMocast, "ingest", "--server", daemon.address(), "--stream",
               name, "--loop", "--speed", "1", bundled});
    ASSERT_TRUE(WaitForStats(stub.get(), name, [](const v1::StreamStats& s) {
      return s.frames_ingested() > 0;
    }));
    kill(ingest, SIGKILL);
    waitpid(ingest, nullptr, 0);
    const grpc::Status status = watcher.Wait().status;
    EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED)
        << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr("went away"));
    std::printf("subscriber of a publisher killed with SIGKILL: %d %s\n",
                static_cast<int>(status.error_code()),
                status.error_message().c_str());
  }

  // 1,000 connect / subscribe / disconnect cycles on the live stream, eight
  // at a time; each gets a packet.
  constexpr int kCyclers = 8;
  constexpr int kCycles = 1000 / kCyclers;
  std::atomic<int> served{0};
  std::vector<std::thread> cyclers;
  for (int t = 0; t < kCyclers; ++t) {
    cyclers.emplace_back([&daemon, &served, t] {
      for (int i = 0; i < kCycles; ++i) {
        if (ConnectSubscribeDisconnect(daemon.address(), "bystander",
                                       t * kCycles + i)) {
          served.fetch_add(1);
        }
      }
    });
  }
  for (std::thread& t : cyclers) t.join();
  EXPECT_EQ(served.load(), kCyclers * kCycles);
  EXPECT_TRUE(WaitForSubscribers(stub.get(), "bystander", 1));
  bystander.Check();

  const Usage after = WaitForBase(daemon.pid(), base);
  std::printf("after: %d fds, %d threads, %lld kB RSS\n", after.fds,
              after.threads, static_cast<long long>(after.rss_kb));
  EXPECT_LE(after.fds, base.fds + kFdSlack);
  EXPECT_LE(after.threads, base.threads + kThreadSlack);
  EXPECT_LE(after.rss_kb, base.rss_kb + kRssSlackKb);
  EXPECT_EQ(daemon.Stop(SIGTERM, 30), 0);
}

// A client that stops answering (SIGSTOP: its pings go unanswered, its
// window stays shut) loses its connection after --keepalive-time +
// --keepalive-timeout; the other subscriber of the stream keeps reading.
TEST_F(MocastdFaultsTest, KeepaliveClosesASilentClient) {
  const motion::Clip clip = LoadTestClip();
  Daemon daemon({"--keepalive-time", "1", "--keepalive-timeout", "1"});
  ASSERT_FALSE(daemon.address().empty());
  Bystander bystander(daemon.address(), clip, "bystander");
  auto stub = NewStub(daemon.address());
  const pid_t player = Spawn(
      {kMocast, "play", "--server", daemon.address(), "--stream", "bystander"});
  ASSERT_GT(player, 0);
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "bystander", 2));
  kill(player, SIGSTOP);
  const auto stopped = std::chrono::steady_clock::now();
  // WaitForSubscribers polls for at most 20 s: ten times 1 s + 1 s.
  EXPECT_TRUE(WaitForSubscribers(stub.get(), "bystander", 1));
  std::printf(
      "a stopped subscriber's call ended %.1f s after SIGSTOP "
      "(keepalive 1 s + 1 s)\n",
      std::chrono::duration<double>(std::chrono::steady_clock::now() - stopped)
          .count());
  kill(player, SIGKILL);
  waitpid(player, nullptr, 0);
  bystander.Check();
  EXPECT_EQ(daemon.Stop(SIGTERM, 30), 0);
}

TEST_F(MocastdFaultsTest, SubscriberThatNeverReadsForAMinute) {
  const motion::Clip clip = LoadTestClip();
  Daemon daemon({"--subscriber-queue", "2", "--max-rate-factor", "0"});
  ASSERT_FALSE(daemon.address().empty());
  auto stub = NewStub(daemon.address());
  // Opened, never read.
  grpc::ClientContext context;
  auto reader = stub->Subscribe(&context, SubscribeTo("fast", 0));
  // A publisher of its own: the helper's 60 s deadline is too short here.
  grpc::ClientContext publish_context;
  publish_context.set_deadline(testing::Deadline(300));
  v1::PublishResponse response;
  auto writer = stub->Publish(&publish_context, &response);
  {
    v1::PublishRequest request;
    *request.mutable_header() = testing::Header("fast", clip);
    ASSERT_TRUE(writer->Write(request));
  }
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "fast", 1));
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> sent{0};
  std::thread fast([&] {
    uint64_t sequence = 0;
    for (int i = 0; i < 10000000 && !stop.load(); ++i) {
      v1::PublishRequest request;
      for (int f = 0; f < 90; ++f) {
        const int row = static_cast<int>((sequence + f) % 900);
        proto::FrameToProto(absl::MakeConstSpan(clip.frames.row(row).data(),
                                                clip.num_channels()),
                            sequence + f, 0,
                            request.mutable_frames()->add_frames());
      }
      if (!writer->Write(request)) break;
      sequence += 90;
      sent.store(sequence);
    }
  });
  std::vector<int64_t> rss;
  for (int s = 0; s < 60; ++s) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    rss.push_back(ReadUsage(daemon.pid()).rss_kb);
  }
  stop.store(true);
  fast.join();
  // From 10 s on (the queues, gRPC's buffers and the allocator warm), RSS
  // grows by less than 32 MB; the frames sent in the last 50 s were far
  // more (printed).
  int64_t most = 0;
  for (size_t i = 10; i < rss.size(); ++i) most = std::max(most, rss[i]);
  std::printf(
      "frames sent: %llu; RSS at 10 s %lld kB, at 60 s %lld kB, "
      "most %lld kB\n",
      static_cast<unsigned long long>(sent.load()),
      static_cast<long long>(rss[9]), static_cast<long long>(rss[59]),
      static_cast<long long>(most));
  EXPECT_LE(most, rss[9] + 32 * 1024);
  EXPECT_GT(sent.load(), 120u * 60);  // faster than real time
  // Every frame sent was taken (the publisher was not slowed down).
  const uint64_t total = sent.load();
  EXPECT_TRUE(WaitForStats(stub.get(), "fast", [total](const auto& stats) {
    return stats.frames_ingested() == total;
  }));
  writer->WritesDone();
  const grpc::Status status = writer->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.frames_accepted(), total);
  context.TryCancel();
  EXPECT_EQ(daemon.Stop(SIGTERM, 30), 0);
}

TEST_F(MocastdFaultsTest, SigtermUnderLoad) {
  const motion::Clip clip = LoadTestClip();
  constexpr int kGraceS = 5;
  // A deep queue: the reading subscribers never skip on a loaded machine.
  Daemon daemon({"--shutdown-grace", std::to_string(kGraceS),
                 "--max-rate-factor", "0", "--subscriber-queue", "60"});
  ASSERT_FALSE(daemon.address().empty());
  auto stub = NewStub(daemon.address());
  constexpr int kStreams = 2;
  std::vector<std::unique_ptr<Subscription>> readers;
  std::vector<std::unique_ptr<Publisher>> publishers;
  grpc::ClientContext idle_context;  // a subscriber that never reads
  auto idle_reader = stub->Subscribe(&idle_context, SubscribeTo("load0", 0));
  for (int s = 0; s < kStreams; ++s) {
    const std::string name = "load" + std::to_string(s);
    readers.push_back(
        std::make_unique<Subscription>(stub.get(), SubscribeTo(name, 0)));
    readers.push_back(
        std::make_unique<Subscription>(stub.get(), SubscribeTo(name, 4000)));
    publishers.push_back(
        std::make_unique<Publisher>(stub.get(), testing::Header(name, clip)));
  }
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "load0", 3));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "load1", 2));
  std::vector<std::thread> threads;
  std::atomic<bool> stop{false};
  for (int s = 0; s < kStreams; ++s) {
    threads.emplace_back([&, s] {
      uint64_t sequence = 0;
      for (int i = 0; i < 100000 && !stop.load(); ++i) {
        const int first = static_cast<int>(sequence % 980);
        if (!publishers[s]->Send(clip.frames, first, 10, sequence - first)) {
          break;
        }
        sequence += 10;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    });
  }
  // Under load for a while; what the server has taken before the signal.
  std::vector<uint64_t> ingested(kStreams, 0);
  for (int s = 0; s < kStreams; ++s) {
    const std::string name = "load" + std::to_string(s);
    ASSERT_TRUE(WaitForStats(stub.get(), name, [](const v1::StreamStats& st) {
      return st.frames_ingested() >= 200;
    }));
  }
  for (int s = 0; s < kStreams; ++s) {
    v1::StreamStats stats;
    ASSERT_TRUE(
        testing::GetStats(stub.get(), "load" + std::to_string(s), &stats).ok());
    ingested[s] = stats.frames_ingested();
  }
  const auto signalled = std::chrono::steady_clock::now();
  const int code = daemon.Stop(SIGTERM, kGraceS + 30);
  const double took_s = std::chrono::duration<double>(
                            std::chrono::steady_clock::now() - signalled)
                            .count();
  stop.store(true);
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(code, 0);
  std::printf("SIGTERM to exit: %.2f s (grace %d s)\n", took_s, kGraceS);
  for (int s = 0; s < kStreams; ++s) {
    const grpc::Status status = publishers[s]->Finish();
    std::printf("publisher %d: %d %s\n", s,
                static_cast<int>(status.error_code()),
                status.error_message().c_str());
    EXPECT_EQ(status.error_code(), grpc::StatusCode::UNAVAILABLE);
  }
  for (size_t r = 0; r < readers.size(); ++r) {
    const testing::Received& received = readers[r]->Wait();
    EXPECT_EQ(received.status.error_code(), grpc::StatusCode::UNAVAILABLE)
        << received.status.error_message();
    EXPECT_TRUE(received.gaps().empty());
    uint64_t next = 0;
    for (const v1::Packet* p : received.packets()) {
      EXPECT_EQ(p->first_sequence(), next) << "reader " << r;
      next = p->last_sequence() + 1;
    }
    // Every frame accepted before the signal, and on to the last one.
    EXPECT_GE(next, ingested[r / 2]) << "reader " << r;
    std::printf(
        "reader %zu: %llu frames, %llu ingested before the signal, "
        "%d %s\n",
        r, static_cast<unsigned long long>(next),
        static_cast<unsigned long long>(ingested[r / 2]),
        static_cast<int>(received.status.error_code()),
        received.status.error_message().c_str());
  }
  v1::SubscribeResponse ignored;
  while (idle_reader->Read(&ignored)) {
  }
  const grpc::Status idle = idle_reader->Finish();
  EXPECT_FALSE(idle.ok());
  std::printf("never-reading subscriber: %d %s\n",
              static_cast<int>(idle.error_code()),
              idle.error_message().c_str());
}

}  // namespace
}  // namespace mocast::server
