// `mocast play` with several --stream: one SubscribeMany call, a line and a
// summary per stream, against an in-process server on loopback (skipped
// when the mocast binary is not built).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::Header;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::ScratchDir;
using testing::StartServer;
using testing::WaitForSubscribers;

std::string MocastBinary() {
  return std::string(MOCAST_BINARY_DIR) + "/client/mocast";
}

std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

struct CommandRun {
  int exit_code = -1;
  std::string out, err;
};

// Runs `mocast ARGS` (bounded by `timeout` 120 s: coreutils' timeout).
CommandRun RunMocast(const std::string& args, const ScratchDir& dir,
                     const std::string& name) {
  const std::string out = dir.File(name + ".out");
  const std::string err = dir.File(name + ".err");
  const std::string command = "timeout -s KILL 120 '" + MocastBinary() + "' " +
                              args + " > '" + out + "' 2> '" + err + "'";
  const int status = std::system(command.c_str());
  CommandRun run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = Slurp(out);
  run.err = Slurp(err);
  return run;
}

class PlayManyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(MocastBinary())) {
      GTEST_SKIP() << "needs " << MocastBinary() << ": build the mocast target";
    }
  }
};

TEST_F(PlayManyTest, PlaysSeveralStreamsOnOneCall) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  ScratchDir dir("play_many");
  Publisher pa(stub.get(), Header("room/a", clip, {8000}));
  Publisher pb(stub.get(), Header("room/b", clip, {8000}));
  ASSERT_TRUE(testing::WaitForStats(stub.get(), "room/b",
                                    [](const auto&) { return true; }));
  CommandRun played;
  std::thread play([&] {
    played = RunMocast("play --server " + server->address() +
                           " --stream room/a --stream room/b --rate 8000",
                       dir, "play");
  });
  const bool joined = WaitForSubscribers(stub.get(), "room/a", 1) &&
                      WaitForSubscribers(stub.get(), "room/b", 1);
  EXPECT_TRUE(joined);
  if (joined) {
    EXPECT_TRUE(pa.SendAll(clip.frames));
    EXPECT_TRUE(pb.SendAll(clip.frames));
  }
  EXPECT_TRUE(pa.Finish().ok());
  EXPECT_TRUE(pb.Finish().ok());
  play.join();
  ASSERT_EQ(played.exit_code, 0) << played.out << played.err;
  // One call: the server saw both streams' subscribers on it, and play
  // reports each stream with all its frames.
  for (const std::string name : {"room/a", "room/b"}) {
    EXPECT_THAT(played.out, HasSubstr("play: '" + name + "' at "));
    std::smatch match;
    ASSERT_TRUE(std::regex_search(
        played.out, match,
        std::regex("play: '" + name + "' done: (\\d+) frames, (\\d+) gaps")))
        << played.out;
    EXPECT_EQ(std::stoi(match[1]), clip.num_frames()) << name;
    EXPECT_EQ(std::stoi(match[2]), 0) << name;
  }
}

TEST_F(PlayManyTest, AStreamThatIsNotFoundFailsTheCommandNamingIt) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  ScratchDir dir("play_many");
  Publisher pa(stub.get(), Header("here", clip, {8000}));
  ASSERT_TRUE(testing::WaitForStats(stub.get(), "here",
                                    [](const auto&) { return true; }));
  CommandRun played;
  std::thread play([&] {
    played = RunMocast(
        "play --server " + server->address() + " --stream here --stream gone",
        dir, "play");
  });
  EXPECT_TRUE(WaitForSubscribers(stub.get(), "here", 1));
  EXPECT_TRUE(pa.SendAll(clip.frames));
  EXPECT_TRUE(pa.Finish().ok());
  play.join();
  EXPECT_EQ(played.exit_code, 1) << played.out << played.err;
  EXPECT_THAT(played.err, HasSubstr("NOT_FOUND"));
  EXPECT_THAT(played.err, HasSubstr("'gone'"));
  EXPECT_THAT(played.out, HasSubstr("play: 'here' done: 994 frames"));
}

TEST_F(PlayManyTest, OutTakesOneStream) {
  ScratchDir dir("play_many");
  const CommandRun run =
      RunMocast("play --server 127.0.0.1:1 --stream a --stream b --out x.bvh",
                dir, "play");
  EXPECT_EQ(run.exit_code, 1) << run.out << run.err;
  EXPECT_THAT(run.err, HasSubstr("--out takes a single --stream"));
}

}  // namespace
}  // namespace mocast::server
