// Garbage BVH files given to every tool that reads one (info, analyze,
// compare, encode, ingest): each exits 1 with a message naming the file,
// and none crashes.
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/client/run_mocast.h"

namespace mocast::client {
namespace {

using ::testing::HasSubstr;

std::string Quote(const std::filesystem::path& path) {
  return "'" + path.string() + "'";
}

TEST(GarbageBvhTest, EveryToolExitsOneWithAMessage) {
  const std::filesystem::path dir = TempDir("garbage");
  const std::string good =
      Quote(std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh");
  std::ifstream good_file(std::string(MOCAST_TEST_DATA_DIR) +
                          "/cmu-max_131_01.bvh");
  const std::string clip((std::istreambuf_iterator<char>(good_file)),
                         std::istreambuf_iterator<char>());
  ASSERT_GT(clip.size(), 1000u);
  const size_t motion = clip.find("MOTION");
  ASSERT_NE(motion, std::string::npos);

  std::vector<std::pair<std::string, std::string>> files = {
      {"empty", ""},
      {"binary", std::string("\x00\xff\x13\x37garbage\x00\x01", 13)},
      {"hierarchy only", clip.substr(0, motion)},
      {"truncated motion", clip.substr(0, motion + (clip.size() - motion) / 2)},
      {"NaN value", clip.substr(0, motion) +
                        "MOTION\nFrames: 1\nFrame Time: 0.008333\n" +
                        std::string("nan ") + std::string(95 * 2, ' ') + "\n"},
      {"unclosed brace", "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n"},
      {"100,000 nested joints",
       [] {
         std::string text =
             "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\n"
             "CHANNELS 3 Xrotation Yrotation Zrotation\n";
         for (int i = 0; i < 100000; ++i) {
           text += "JOINT j" + std::to_string(i) +
                   "\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
         }
         return text;
       }()},
  };
  for (size_t i = 0; i < files.size(); ++i) {
    const std::filesystem::path path =
        dir / ("bad" + std::to_string(i) + ".bvh");
    std::ofstream(path, std::ios::binary) << files[i].second;
    const std::string bad = Quote(path);
    const std::vector<std::string> commands = {
        "info " + bad,
        "analyze " + bad,
        "compare " + good + " " + bad,
        "compare " + bad + " " + good,
        "encode " + bad + " -o " + Quote(dir / "out.mcs"),
        // Port 1 on loopback: the file is read before any connection.
        "ingest --server 127.0.0.1:1 --stream s " + bad,
    };
    for (const std::string& command : commands) {
      const RunResult run = RunMocast(command, dir);
      EXPECT_EQ(run.exit_code, 1) << files[i].first << ": " << command << "\n"
                                  << run.err;
      EXPECT_THAT(run.err, HasSubstr("bad" + std::to_string(i) + ".bvh"))
          << files[i].first << ": " << command;
      std::printf("%s | mocast %s: exit %d: %s", files[i].first.c_str(),
                  command.substr(0, command.find(' ')).c_str(), run.exit_code,
                  run.err.substr(0, 200).c_str());
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace mocast::client
