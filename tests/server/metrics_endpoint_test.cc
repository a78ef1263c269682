// The metrics endpoint of a live server: per-tier and per-group PSNR and
// VPSNR series, counters and the latency histogram, series removed when a
// stream ends, and `promtool check metrics` on what it serves.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/joint_group.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using ::testing::Not;
using testing::Publisher;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForStats;

std::string FindPromtool() {
  for (const char* dir : {"/usr/bin", "/usr/local/bin", "/bin"}) {
    const std::string path = std::string(dir) + "/promtool";
    if (std::filesystem::exists(path)) return path;
  }
  return "";
}

// Runs `promtool check metrics` on `text`; its exit code, and its output in
// *output. The files are named by process and call: ctest runs the tests of
// this file at the same time, each in its own process.
int PromtoolCheck(const std::string& promtool, const std::string& text,
                  std::string* output) {
  static int calls = 0;
  const std::string stem = ::testing::TempDir() + "/mocast_promtool_" +
                           std::to_string(::getpid()) + "_" +
                           std::to_string(++calls);
  const std::string in = stem + ".in";
  const std::string out = stem + ".out";
  std::ofstream(in) << text;
  const std::string command =
      promtool + " check metrics < " + in + " > " + out + " 2>&1";
  const int status = std::system(command.c_str());
  std::ifstream result(out);
  std::stringstream buffer;
  buffer << result.rdbuf();
  *output = buffer.str();
  std::filesystem::remove(in);
  std::filesystem::remove(out);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(MetricsEndpointTest, ALiveStreamHasPerTierQualityAndPassesPromtool) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig(/*with_metrics=*/true));
  ASSERT_NE(server, nullptr);
  ASSERT_GT(server->metrics_port(), 0);
  EXPECT_EQ(server->metrics_url(),
            "http://127.0.0.1:" + std::to_string(server->metrics_port()) +
                "/metrics");
  auto stub = NewStub(server->address());

  Subscription sub(stub.get(), SubscribeTo("metered", 4000));
  Publisher publisher(stub.get(), testing::Header("metered", clip));
  ASSERT_TRUE(testing::WaitForSubscribers(stub.get(), "metered", 1));
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(600), 20));
  ASSERT_TRUE(WaitForStats(stub.get(), "metered", [](const v1::StreamStats& s) {
    return s.frames_ingested() == 600;
  }));
  // The subscriber's writes are counted when they start; wait for all 600.
  ASSERT_TRUE(WaitForStats(stub.get(), "metered", [&](const v1::StreamStats&) {
    return server->exporter().SerializeText().find(
               "mocast_packets_sent_total{stream=\"metered\",tier=\"4000\"} "
               "600\n") != std::string::npos;
  }));

  const std::string text = testing::HttpGet(server->metrics_port(), "/metrics");
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(text, HasSubstr("mocast_streams 1\n"));
  EXPECT_THAT(
      text,
      HasSubstr("mocast_frames_ingested_total{stream=\"metered\"} 600\n"));
  EXPECT_THAT(text, HasSubstr("# TYPE mocast_psnr_decibels gauge"));
  EXPECT_THAT(text, HasSubstr("# TYPE mocast_frames_ingested_total counter"));
  EXPECT_THAT(text, HasSubstr("# TYPE mocast_ingest_to_send_latency_seconds "
                              "histogram"));
  for (const char* tier : {"1000", "4000", "16000"}) {
    const std::string labels =
        std::string("{stream=\"metered\",tier=\"") + tier + "\"";
    EXPECT_THAT(text, HasSubstr("mocast_subscribers" + labels + "} " +
                                (std::string(tier) == "4000" ? "1" : "0")));
    EXPECT_THAT(text, HasSubstr("mocast_tier_measured_bytes_per_second" +
                                labels + "} "));
    EXPECT_THAT(text,
                HasSubstr("mocast_frames_skipped_total" + labels + "} 0\n"));
    std::vector<std::string> groups = {"all"};
    for (motion::JointGroup g : motion::kAllJointGroups) {
      if (!clip.skeleton.group_channels(g).empty()) {
        groups.emplace_back(motion::JointGroupName(g));
      }
    }
    for (const std::string& group : groups) {
      const std::string series = labels + ",group=\"" + group + "\"} ";
      EXPECT_THAT(text, HasSubstr("mocast_psnr_decibels" + series)) << series;
      EXPECT_THAT(text, HasSubstr("mocast_vpsnr_decibels" + series)) << series;
    }
  }
  EXPECT_THAT(text, HasSubstr("mocast_packets_sent_total{stream=\"metered\","
                              "tier=\"4000\"} 600\n"));
  EXPECT_THAT(text, HasSubstr("mocast_ingest_to_send_latency_seconds_count{"
                              "stream=\"metered\"} 600\n"));
  EXPECT_THAT(text, HasSubstr("mocast_ingest_to_send_latency_seconds_bucket{"
                              "stream=\"metered\",le=\"+Inf\"} 600\n"));
  EXPECT_THAT(text, HasSubstr("mocast_tier_target_bytes_per_second{stream="
                              "\"metered\",tier=\"16000\"} 2000\n"));

  const std::string promtool = FindPromtool();
  if (promtool.empty()) {
    ASSERT_TRUE(publisher.Finish().ok());
    GTEST_SKIP() << "promtool not installed (Debian package prometheus)";
  }
  std::string output;
  EXPECT_EQ(PromtoolCheck(promtool, text, &output), 0) << output << text;

  // The stream's series go when it ends.
  ASSERT_TRUE(publisher.Finish().ok());
  const std::string after =
      testing::HttpGet(server->metrics_port(), "/metrics");
  ASSERT_FALSE(after.empty());
  EXPECT_THAT(after, Not(HasSubstr("metered")));
  EXPECT_THAT(after, HasSubstr("mocast_streams 0\n"));
  EXPECT_EQ(PromtoolCheck(promtool, after, &output), 0) << output << after;
}

// A tier whose target is under what the coarsest quantizer spends says so
// while the stream is live: in its stats (what `mocast monitor` shows) and
// as a gauge a dashboard can alert on.
TEST(MetricsEndpointTest, ATierOutOfReachSaysSoWhileLive) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig(/*with_metrics=*/true);
  config.hub.stream.default_tiers_bps = {20, 4000};
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Publisher publisher(stub.get(), testing::Header("thin", clip));
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(600), 20));
  ASSERT_TRUE(WaitForStats(stub.get(), "thin", [](const v1::StreamStats& s) {
    return s.frames_ingested() == 600;
  }));
  v1::StreamStats stats;
  ASSERT_TRUE(testing::GetStats(stub.get(), "thin", &stats).ok());
  ASSERT_EQ(stats.tiers_size(), 2);
  EXPECT_THAT(stats.tiers(0).rate_warning(),
              HasSubstr("target 20 bit/s is below what this skeleton needs at "
                        "the coarsest quantizer"));
  EXPECT_EQ(stats.tiers(1).rate_warning(), "");
  const std::string text = testing::HttpGet(server->metrics_port(), "/metrics");
  EXPECT_THAT(text, HasSubstr("# TYPE mocast_tier_target_out_of_reach gauge"));
  EXPECT_THAT(text, HasSubstr("mocast_tier_target_out_of_reach{stream=\"thin\","
                              "tier=\"20\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("mocast_tier_target_out_of_reach{stream=\"thin\","
                              "tier=\"4000\"} 0\n"));
  ASSERT_TRUE(publisher.Finish().ok());
}

TEST(MetricsEndpointTest, AnUndefinedPsnrIsLeftOutAndPromtoolStillPasses) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig(/*with_metrics=*/true));
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  // A stream that never moves: every range is 0, no PSNR is defined.
  motion::FrameMatrix still(50, clip.num_channels());
  for (int i = 0; i < still.rows(); ++i) still.row(i) = clip.frames.row(0);
  Publisher publisher(stub.get(), testing::Header("still \"quoted\"", clip));
  ASSERT_TRUE(publisher.SendAll(still));
  ASSERT_TRUE(WaitForStats(
      stub.get(), "still \"quoted\"",
      [](const v1::StreamStats& s) { return s.frames_ingested() == 50; }));
  const std::string text = testing::HttpGet(server->metrics_port(), "/metrics");
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(text, HasSubstr("mocast_frames_ingested_total{stream=\"still "
                              "\\\"quoted\\\"\"} 50\n"));
  EXPECT_THAT(text, Not(HasSubstr("mocast_psnr_decibels{")));
  EXPECT_THAT(text, Not(HasSubstr("mocast_vpsnr_decibels{")));
  v1::StreamStats stats;
  ASSERT_TRUE(testing::GetStats(stub.get(), "still \"quoted\"", &stats).ok());
  EXPECT_TRUE(std::isnan(stats.tiers(0).all().psnr_db()));
  const std::string promtool = FindPromtool();
  if (!promtool.empty()) {
    std::string output;
    EXPECT_EQ(PromtoolCheck(promtool, text, &output), 0) << output << text;
  }
  ASSERT_TRUE(publisher.Finish().ok());
  if (promtool.empty()) GTEST_SKIP() << "promtool not installed";
}

}  // namespace
}  // namespace mocast::server
