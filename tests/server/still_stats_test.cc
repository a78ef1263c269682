// Still channels (motion/still.h) in a live server: a stream whose left
// hand, and one arm channel, hold rounding noise of range 1e-9
// (tests/metrics/still_clips.h) has a still left_hand in GetStreamStats
// (GroupQuality.still, PSNR and VPSNR NaN), no left_hand sample on /metrics
// and "still" in `mocast monitor`, and the stream's figures of the same
// clip with those channels exactly constant.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/metrics/still_clips.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using ::testing::HasSubstr;
using testing::LoopbackConfig;
using testing::NewStub;
using ::testing::Not;
using testing::Publisher;
using testing::StartServer;
using testing::WaitForStats;

const v1::GroupQuality* FindGroup(const v1::TierStats& tier,
                                  const std::string& name) {
  for (const v1::GroupQuality& g : tier.groups()) {
    if (g.group() == name) return &g;
  }
  return nullptr;
}

// Publishes `clip` as `name` (one tier at 8 kbit/s) and returns its stats
// once every frame is in.
v1::StreamStats PublishAndWait(v1::MotionService::Stub* stub,
                               const std::string& name,
                               const motion::Clip& clip,
                               std::unique_ptr<Publisher>* publisher) {
  *publisher =
      std::make_unique<Publisher>(stub, testing::Header(name, clip, {8000}));
  EXPECT_TRUE((*publisher)->SendAll(clip.frames));
  const uint64_t frames = static_cast<uint64_t>(clip.num_frames());
  EXPECT_TRUE(WaitForStats(stub, name, [frames](const v1::StreamStats& s) {
    return s.frames_ingested() == frames;
  }));
  v1::StreamStats stats;
  EXPECT_TRUE(testing::GetStats(stub, name, &stats).ok());
  return stats;
}

// Runs the built `mocast` with `args`; its stdout, or nullopt if the binary
// is not built.
std::optional<std::string> RunMocast(const std::string& args) {
  const std::string binary = std::string(MOCAST_BINARY_DIR) + "/client/mocast";
  if (!std::filesystem::exists(binary)) return std::nullopt;
  FILE* pipe = popen((binary + " " + args + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return std::nullopt;
  std::string out;
  char buffer[4096];
  while (size_t n = fread(buffer, 1, sizeof(buffer), pipe))
    out.append(buffer, n);
  pclose(pipe);
  return out;
}

TEST(StillStatsTest, StillGroupEverywhereAndStreamAsIfConstant) {
  auto server = StartServer(LoopbackConfig(/*with_metrics=*/true));
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  std::unique_ptr<Publisher> noisy_publisher, flat_publisher;
  const motion::Clip noisy =
      mocast::testing::StillClip(mocast::testing::Hold::kNoise);
  const v1::StreamStats noisy_stats =
      PublishAndWait(stub.get(), "noisy", noisy, &noisy_publisher);
  const v1::StreamStats flat_stats = PublishAndWait(
      stub.get(), "flat",
      mocast::testing::StillClip(mocast::testing::Hold::kConstant),
      &flat_publisher);
  // The noise survives float32 on the wire (it sits at 0).
  ASSERT_GT(testing::FloatRounded(noisy.frames)
                .col(mocast::testing::HeldChannels(noisy.skeleton)[0])
                .maxCoeff(),
            0.0);

  for (const v1::StreamStats* stats : {&noisy_stats, &flat_stats}) {
    SCOPED_TRACE(stats->stream());
    ASSERT_EQ(stats->tiers_size(), 1);
    const v1::TierStats& tier = stats->tiers(0);
    const v1::GroupQuality* hand = FindGroup(tier, "left_hand");
    ASSERT_NE(hand, nullptr);
    EXPECT_TRUE(hand->still());
    EXPECT_TRUE(std::isnan(hand->psnr_db()));
    EXPECT_TRUE(std::isnan(hand->vpsnr_db()));
    EXPECT_TRUE(std::isnan(hand->total_psnr_db()));
    EXPECT_TRUE(std::isnan(hand->total_vpsnr_db()));
    EXPECT_GE(hand->total_mse(), 0.0);
    const v1::GroupQuality* arm = FindGroup(tier, "left_arm");
    ASSERT_NE(arm, nullptr);
    EXPECT_FALSE(arm->still());
    EXPECT_TRUE(std::isfinite(arm->total_psnr_db()));
    EXPECT_FALSE(tier.all().still());
    EXPECT_TRUE(std::isfinite(tier.all().psnr_db()));
  }
  // The stream's figures equal those of the constant clip.
  const v1::TierStats& n = noisy_stats.tiers(0);
  const v1::TierStats& f = flat_stats.tiers(0);
  EXPECT_EQ(n.all().psnr_db(), f.all().psnr_db());
  EXPECT_EQ(n.all().vpsnr_db(), f.all().vpsnr_db());
  EXPECT_EQ(n.all().total_psnr_db(), f.all().total_psnr_db());
  EXPECT_EQ(n.all().total_vpsnr_db(), f.all().total_vpsnr_db());
  EXPECT_EQ(n.all().total_mse(), f.all().total_mse());
  EXPECT_EQ(n.all().total_vmse(), f.all().total_vmse());
  EXPECT_EQ(FindGroup(n, "left_arm")->total_psnr_db(),
            FindGroup(f, "left_arm")->total_psnr_db());

  // /metrics: no left_hand sample (rather than a number), the others there.
  const std::string text = testing::HttpGet(server->metrics_port(), "/metrics");
  ASSERT_FALSE(text.empty());
  EXPECT_THAT(text, HasSubstr("mocast_psnr_decibels{stream=\"noisy\","));
  EXPECT_THAT(text, HasSubstr("group=\"left_arm\""));
  EXPECT_THAT(text, HasSubstr("group=\"all\""));
  EXPECT_THAT(text, Not(HasSubstr("group=\"left_hand\"")));

  // `mocast monitor`: "still" on the left_hand row.
  const std::optional<std::string> monitor =
      RunMocast("monitor --server " + server->address() +
                " --once --stream noisy "
                "--groups");
  if (monitor.has_value()) {
    const size_t at = monitor->find("left_hand");
    ASSERT_NE(at, std::string::npos) << *monitor;
    const std::string row = monitor->substr(at, monitor->find('\n', at) - at);
    EXPECT_THAT(
        row, ::testing::MatchesRegex("left_hand +still +still +still +still *"))
        << row;
    const size_t arm = monitor->find("left_arm");
    ASSERT_NE(arm, std::string::npos);
    EXPECT_THAT(monitor->substr(arm, monitor->find('\n', arm) - arm),
                Not(HasSubstr("still")));
  }
  ASSERT_TRUE(noisy_publisher->Finish().ok());
  ASSERT_TRUE(flat_publisher->Finish().ok());
  if (!monitor.has_value()) GTEST_SKIP() << "mocast is not built";
}

// A hand channel of range 2e-4 moves: the hand is pooled and has a PSNR.
TEST(StillStatsTest, RangeOfTwoTenThousandthsIsNotStill) {
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  motion::Clip clip = mocast::testing::StillClip(mocast::testing::Hold::kNoise);
  mocast::testing::SetRange(
      &clip, mocast::testing::HeldChannels(clip.skeleton)[1], 2e-4);
  std::unique_ptr<Publisher> publisher;
  const v1::StreamStats stats =
      PublishAndWait(stub.get(), "moving", clip, &publisher);
  ASSERT_EQ(stats.tiers_size(), 1);
  const v1::GroupQuality* hand = FindGroup(stats.tiers(0), "left_hand");
  ASSERT_NE(hand, nullptr);
  EXPECT_FALSE(hand->still());
  EXPECT_FALSE(std::isnan(hand->total_psnr_db()));
  EXPECT_FALSE(std::isnan(hand->total_vpsnr_db()));
  ASSERT_TRUE(publisher->Finish().ok());
}

}  // namespace
}  // namespace mocast::server
