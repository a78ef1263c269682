// Tests of still channels (motion/still.h) in the `mocast` tool: compare's
// JSON and table, info's "never move", analyze's omitted DOFs and the
// monitor table, on the bundled clip with the left hand and one arm channel
// held at rounding noise of range 1e-9 (tests/metrics/still_clips.h), against
// the same clip with them exactly constant.
#include <filesystem>
#include <string>

#include "client/analyze.h"
#include "client/monitor.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "nlohmann/json.hpp"
#include "tests/client/run_mocast.h"
#include "tests/metrics/still_clips.h"

namespace mocast::client {
namespace {

using testing::Approximation;
using ::testing::HasSubstr;
using testing::HeldChannels;
using testing::Hold;
using ::testing::Not;
using testing::StillClip;

std::string Quoted(const std::filesystem::path& p) {
  return "'" + p.string() + "'";
}

// Writes `clip` and its approximation; returns their paths.
std::pair<std::filesystem::path, std::filesystem::path> WritePair(
    const motion::Clip& clip, const std::filesystem::path& dir,
    const std::string& name) {
  const std::filesystem::path original = dir / (name + ".bvh");
  const std::filesystem::path approx = dir / (name + "_approx.bvh");
  EXPECT_TRUE(motion::WriteBvhFile(clip, original.string()).ok());
  EXPECT_TRUE(motion::WriteBvhFile(Approximation(clip), approx.string()).ok());
  return {original, approx};
}

nlohmann::json CompareJson(const motion::Clip& clip,
                           const std::filesystem::path& dir,
                           const std::string& name) {
  const auto [original, approx] = WritePair(clip, dir, name);
  const RunResult run = RunMocast(
      "compare --json " + Quoted(original) + " " + Quoted(approx), dir);
  EXPECT_EQ(run.exit_code, 0) << run.err;
  return nlohmann::json::parse(run.out, nullptr, /*allow_exceptions=*/false);
}

TEST(StillCliTest, CompareJsonSaysStillAndMatchesTheConstantClip) {
  const std::filesystem::path dir = TempDir("still_cli");
  const motion::Clip noisy = StillClip(Hold::kNoise);
  const nlohmann::json n = CompareJson(noisy, dir, "noisy");
  const nlohmann::json c = CompareJson(StillClip(Hold::kConstant), dir, "flat");
  ASSERT_TRUE(n.is_object()) << n;
  ASSERT_TRUE(c.is_object()) << c;
  for (const nlohmann::json* j : {&n, &c}) {
    const nlohmann::json& hand = (*j)["groups"]["left_hand"];
    EXPECT_EQ(hand["still"], true) << hand;
    EXPECT_TRUE(hand["psnr_db"].is_null()) << hand;
    EXPECT_TRUE(hand["vpsnr_db"].is_null()) << hand;
    EXPECT_EQ(hand["dofs"], 0);
    // The still channel the approximation moved (by 0.01) is reported.
    EXPECT_NEAR(hand["mse"].get<double>(), 1e-4, 1e-9) << hand;
    EXPECT_EQ((*j)["groups"]["left_arm"]["still"], false);
    EXPECT_TRUE((*j)["groups"]["left_arm"]["psnr_db"].is_number());
    EXPECT_EQ((*j)["groups"]["right_hand"]["still"], false);
    EXPECT_EQ((*j)["stream"]["still"], false);
  }
  const std::vector<int> held = HeldChannels(noisy.skeleton);
  for (int ch : held) {
    const nlohmann::json& d = n["dofs"][ch];
    EXPECT_EQ(d["still"], true) << d;
    EXPECT_GT(d["range"].get<double>(), 0.0) << d;  // as measured: 1e-9
    EXPECT_TRUE(d["psnr_db"].is_null()) << d;
    EXPECT_TRUE(d["vpsnr_db"].is_null()) << d;
  }
  EXPECT_NEAR(n["dofs"][held.front()]["mse"].get<double>(), 1e-4, 1e-9);
  EXPECT_NEAR(n["dofs"][held.front()]["max_abs_error"].get<double>(), 0.01,
              1e-8);
  // The stream's figures are those of the constant clip.
  for (const char* key : {"dofs", "mse", "vmse", "psnr_db", "vpsnr_db",
                          "translation_psnr_db", "w", "max_m"}) {
    EXPECT_EQ(n["stream"][key], c["stream"][key]) << key;
  }
  for (const char* key :
       {"dofs", "still", "mse", "vmse", "psnr_db", "vpsnr_db", "w", "max_m"}) {
    EXPECT_EQ(n["groups"]["left_arm"][key], c["groups"]["left_arm"][key])
        << key;
  }
  // Positions move with the hand's 1e-9 degrees by about 1e-12.
  EXPECT_NEAR(n["stream"]["mean_position_error"].get<double>(),
              c["stream"]["mean_position_error"].get<double>(), 1e-9);
}

TEST(StillCliTest, CompareTableSaysStill) {
  const std::filesystem::path dir = TempDir("still_cli");
  const auto [original, approx] =
      WritePair(StillClip(Hold::kNoise), dir, "noisy");
  const RunResult run =
      RunMocast("compare " + Quoted(original) + " " + Quoted(approx), dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("still: range < 0.0001"));
  // The left_hand line: no DOF pooled, "still" for PSNR and VPSNR, the MSE.
  const size_t at = run.out.find("\nleft_hand ");
  ASSERT_NE(at, std::string::npos) << run.out;
  const std::string line =
      run.out.substr(at + 1, run.out.find('\n', at + 1) - at - 1);
  EXPECT_THAT(
      line, ::testing::MatchesRegex("left_hand +0 +still +still +0\\.0001 .*"))
      << line;
  const size_t arm = run.out.find("\nleft_arm ");
  ASSERT_NE(arm, std::string::npos);
  EXPECT_THAT(run.out.substr(arm + 1, run.out.find('\n', arm + 1) - arm - 1),
              Not(HasSubstr("still")));
  // A held DOF's line: "still" in its PSNR columns.
  EXPECT_THAT(run.out, ::testing::ContainsRegex(
                           "lhand\\.Xrotation[^\n]* still [^\n]* still "));
}

TEST(StillCliTest, InfoAndAnalyzeCountNoiseAsNeverMoving) {
  const std::filesystem::path dir = TempDir("still_cli");
  const motion::Clip noisy = StillClip(Hold::kNoise);
  const motion::Clip flat = StillClip(Hold::kConstant);
  ASSERT_TRUE(motion::WriteBvhFile(noisy, (dir / "noisy.bvh").string()).ok());
  ASSERT_TRUE(motion::WriteBvhFile(flat, (dir / "flat.bvh").string()).ok());
  const RunResult n = RunMocast("info " + Quoted(dir / "noisy.bvh"), dir);
  const RunResult c = RunMocast("info " + Quoted(dir / "flat.bvh"), dir);
  ASSERT_EQ(n.exit_code, 0) << n.err;
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const auto static_line = [](const std::string& out) {
    const size_t at = out.find("static:");
    return out.substr(at, out.find('\n', at) - at);
  };
  EXPECT_THAT(static_line(n.out), HasSubstr("(range < 0.0001)"));
  EXPECT_EQ(static_line(n.out), static_line(c.out));

  absl::StatusOr<ClipAnalysis> an = AnalyzeClip(noisy);
  absl::StatusOr<ClipAnalysis> ac = AnalyzeClip(flat);
  ASSERT_TRUE(an.ok()) << an.status();
  ASSERT_TRUE(ac.ok()) << ac.status();
  EXPECT_EQ(an->bits_per_frame, ac->bits_per_frame);
  for (size_t g = 0; g < an->groups.size(); ++g) {
    EXPECT_EQ(an->groups[g].moving, ac->groups[g].moving) << g;
  }
  const GroupAnalysis& hand =
      an->groups[static_cast<int>(motion::JointGroup::kLeftHand)];
  EXPECT_TRUE(hand.moving.empty());
  for (int ch : HeldChannels(noisy.skeleton)) {
    EXPECT_EQ(an->dofs[ch].whole_bits(), 0) << ch;
    EXPECT_FALSE(an->dofs[ch].stationarity.defined) << ch;
  }
}

TEST(StillCliTest, EncodeSaysACodedStillGroupIsStill) {
  const std::filesystem::path dir = TempDir("still_cli");
  ASSERT_TRUE(motion::WriteBvhFile(StillClip(Hold::kNoise),
                                   (dir / "noisy.bvh").string())
                  .ok());
  RunResult run = RunMocast("encode " + Quoted(dir / "noisy.bvh") + " -o " +
                                Quoted(dir / "hand.mcs") +
                                " --groups left_hand --rate 2000",
                            dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("coded groups (left_hand): still"));
  run =
      RunMocast("encode " + Quoted(dir / "noisy.bvh") + " -o " +
                    Quoted(dir / "arm.mcs") + " --groups left_arm --rate 2000",
                dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("coded groups (left_arm): PSNR "));
}

TEST(StillCliTest, MonitorSaysStill) {
  v1::StreamStats stats;
  stats.set_stream("noisy");
  v1::TierStats* tier = stats.add_tiers();
  tier->set_bitrate_bps(4000);
  tier->mutable_all()->set_psnr_db(31.5);
  tier->mutable_all()->set_vpsnr_db(30.25);
  v1::GroupQuality* hand = tier->add_groups();
  hand->set_group("left_hand");
  hand->set_psnr_db(std::nan(""));
  hand->set_vpsnr_db(std::nan(""));
  hand->set_total_psnr_db(std::nan(""));
  hand->set_total_vpsnr_db(std::nan(""));
  hand->set_mse(1e-4);
  hand->set_still(true);
  v1::GroupQuality* arm = tier->add_groups();
  arm->set_group("left_arm");
  arm->set_psnr_db(std::nan(""));  // not defined yet, not still
  const std::string table = FormatStatsTable({stats}, /*per_group=*/true);
  const size_t at = table.find("left_hand");
  ASSERT_NE(at, std::string::npos) << table;
  const std::string line = table.substr(at, table.find('\n', at) - at);
  EXPECT_THAT(
      line, ::testing::MatchesRegex("left_hand +still +still +still +still *"))
      << line;
  const size_t a = table.find("left_arm");
  EXPECT_THAT(table.substr(a, table.find('\n', a) - a),
              Not(HasSubstr("still")));
  EXPECT_THAT(table, HasSubstr("31.5"));
}

}  // namespace
}  // namespace mocast::client
