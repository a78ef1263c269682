// Tests of `mocast compare` (client/compare.h) and `mocast experiment
// vmse-vs-psnr` (client/experiment.h): the JSON shape and values, the text
// table, the real binary on a bundled clip, and a sweep of the development
// clips.
#include "client/compare.h"

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "client/experiment.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "tests/client/run_mocast.h"

namespace mocast::client {
namespace {

using motion::ChannelType;
using motion::Clip;
using motion::JointGroup;
using ::testing::HasSubstr;
using ::testing::UnorderedElementsAreArray;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string DataPath(const std::string& name) {
  return std::string(MOCAST_TEST_DATA_DIR) + "/" + name;
}

// Root (X, Z position, Z rotation) and Arm (Z rotation, left_arm).
Clip SmallClip(const std::vector<std::vector<double>>& rows) {
  std::vector<motion::Joint> joints(2);
  joints[0].name = "Root";
  joints[0].channels = {ChannelType::kXPosition, ChannelType::kZPosition,
                        ChannelType::kZRotation};
  joints[0].group = JointGroup::kRootTorso;
  joints[1].name = "Arm";
  joints[1].parent = 0;
  joints[1].offset = Eigen::Vector3d(0, 1, 0);
  joints[1].channels = {ChannelType::kZRotation};
  joints[1].group = JointGroup::kLeftArm;
  Clip clip;
  auto skeleton = motion::Skeleton::Create(std::move(joints));
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  clip.skeleton = *skeleton;
  clip.sample_rate_hz = 30;
  clip.frames.resize(static_cast<Eigen::Index>(rows.size()), 4);
  for (size_t n = 0; n < rows.size(); ++n) {
    for (int c = 0; c < 4; ++c) clip.frames(n, c) = rows[n][c];
  }
  return clip;
}

// Original: X {0, 1, 2, 3} (R 3), Z constant (R 0), Root.Z constant 0
// (R 0), Arm.Z {0, 10, 20, 30} (R 30).
Clip SmallOriginal() {
  return SmallClip({{0, 7, 0, 0}, {1, 7, 0, 10}, {2, 7, 0, 20}, {3, 7, 0, 30}});
}
// Approximation: X identical, Arm.Z off by 1 in every frame.
Clip SmallApprox() {
  return SmallClip({{0, 7, 0, 1}, {1, 7, 0, 11}, {2, 7, 0, 21}, {3, 7, 0, 31}});
}

std::vector<std::string> Keys(const nlohmann::json& object) {
  std::vector<std::string> keys;
  for (const auto& item : object.items()) keys.push_back(item.key());
  return keys;
}

const std::vector<std::string> kStreamKeys = {"dofs",
                                              "still",
                                              "mse",
                                              "vmse",
                                              "pmse",
                                              "psnr_db",
                                              "vpmse",
                                              "vpsnr_db",
                                              "translation_psnr_db",
                                              "translation_vpsnr_db",
                                              "w",
                                              "max_m",
                                              "mean_position_error",
                                              "unnatural_frames"};
const std::vector<std::string> kDofKeys = {
    "joint",   "channel", "group", "range",    "still",
    "mse",     "rmse",    "nmse",  "nsnr_db",  "pmse",
    "psnr_db", "vmse",    "vpmse", "vpsnr_db", "max_abs_error"};

TEST(MeasureJsonTest, NullInfAndNumbers) {
  EXPECT_TRUE(MeasureJson(std::nullopt).is_null());
  EXPECT_TRUE(MeasureJson(std::numeric_limits<double>::quiet_NaN()).is_null());
  EXPECT_EQ(MeasureJson(kInf), "inf");
  EXPECT_EQ(MeasureJson(-kInf), "-inf");
  EXPECT_EQ(MeasureJson(1.5), 1.5);
  EXPECT_EQ(MeasureJson(0.0), 0.0);
}

TEST(FormatMeasureTest, TableCells) {
  EXPECT_EQ(FormatMeasure(std::nullopt), "n/a");
  EXPECT_EQ(FormatMeasure(kInf), "inf");
  EXPECT_EQ(FormatMeasure(0.000123456), "0.0001235");
  EXPECT_EQ(FormatDb(43.2109), "43.21");
  EXPECT_EQ(FormatDb(kInf), "inf");
  EXPECT_EQ(FormatDb(std::nullopt), "n/a");
}

TEST(CompareClipsTest, JsonShape) {
  auto json = CompareClips(SmallOriginal(), SmallApprox());
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_THAT(Keys(*json),
              UnorderedElementsAreArray(std::vector<std::string>{
                  "frames", "sample_rate_hz", "stream", "groups", "dofs"}));
  EXPECT_EQ((*json)["frames"], 4);
  EXPECT_EQ((*json)["sample_rate_hz"], 30.0);
  EXPECT_THAT(Keys((*json)["stream"]), UnorderedElementsAreArray(kStreamKeys));
  std::vector<std::string> group_names;
  for (JointGroup g : motion::kAllJointGroups) {
    group_names.emplace_back(motion::JointGroupName(g));
  }
  ASSERT_THAT(Keys((*json)["groups"]), UnorderedElementsAreArray(group_names));
  for (const std::string& name : group_names) {
    EXPECT_THAT(Keys((*json)["groups"][name]),
                UnorderedElementsAreArray(kStreamKeys))
        << name;
  }
  ASSERT_TRUE((*json)["dofs"].is_array());
  ASSERT_EQ((*json)["dofs"].size(), 4u);
  for (const nlohmann::json& d : (*json)["dofs"]) {
    EXPECT_THAT(Keys(d), UnorderedElementsAreArray(kDofKeys));
  }
}

TEST(CompareClipsTest, JsonValues) {
  auto json = CompareClips(SmallOriginal(), SmallApprox());
  ASSERT_TRUE(json.ok()) << json.status();
  const nlohmann::json& dofs = (*json)["dofs"];
  EXPECT_EQ(dofs[0]["joint"], "Root");
  EXPECT_EQ(dofs[0]["channel"], "Xposition");
  EXPECT_EQ(dofs[0]["group"], "root_torso");
  EXPECT_EQ(dofs[3]["joint"], "Arm");
  EXPECT_EQ(dofs[3]["channel"], "Zrotation");
  EXPECT_EQ(dofs[3]["group"], "left_arm");
  // X identical: zero error, infinite PSNR, written "inf".
  EXPECT_EQ(dofs[0]["mse"], 0.0);
  EXPECT_EQ(dofs[0]["psnr_db"], "inf");
  EXPECT_EQ(dofs[0]["vpsnr_db"], "inf");
  EXPECT_EQ(dofs[0]["nsnr_db"], "inf");
  // Z constant: R = 0, PSNR not defined -> null.
  EXPECT_EQ(dofs[1]["range"], 0.0);
  EXPECT_TRUE(dofs[1]["psnr_db"].is_null());
  EXPECT_TRUE(dofs[1]["pmse"].is_null());
  EXPECT_TRUE(dofs[1]["vpsnr_db"].is_null());
  // Root.Z all zero: NMSE not defined either.
  EXPECT_TRUE(dofs[2]["nmse"].is_null());
  // Arm.Z: error -1 throughout; R = 30; sum theta^2 = 1400; VMSE = 0.0625.
  EXPECT_DOUBLE_EQ(dofs[3]["mse"].get<double>(), 1);
  EXPECT_DOUBLE_EQ(dofs[3]["rmse"].get<double>(), 1);
  EXPECT_DOUBLE_EQ(dofs[3]["range"].get<double>(), 30);
  EXPECT_DOUBLE_EQ(dofs[3]["nmse"].get<double>(), 4.0 / 1400);
  EXPECT_NEAR(dofs[3]["psnr_db"].get<double>(), 10 * std::log10(900.0), 1e-12);
  EXPECT_NEAR(dofs[3]["vmse"].get<double>(), 0.0625, 1e-14);
  EXPECT_NEAR(dofs[3]["vpsnr_db"].get<double>(), 10 * std::log10(900 / 0.0625),
              1e-10);
  EXPECT_DOUBLE_EQ(dofs[3]["max_abs_error"].get<double>(), 1);

  const nlohmann::json& stream = (*json)["stream"];
  EXPECT_EQ(stream["dofs"], 1);  // only Arm.Z is a rotation with R > 0
  EXPECT_NEAR(stream["psnr_db"].get<double>(), 10 * std::log10(900.0), 1e-12);
  EXPECT_EQ(stream["translation_psnr_db"], "inf");
  EXPECT_EQ(stream["translation_vpsnr_db"], "inf");
  // w over X (no error) and Arm.Z (e / R = 1/30): (1/900) / 2.
  EXPECT_NEAR(stream["w"].get<double>(), 1.0 / 1800, 1e-15);
  EXPECT_NEAR(stream["max_m"].get<double>(), 1.0 / 30, 1e-15);
  EXPECT_EQ(stream["unnatural_frames"], 0);

  const nlohmann::json& torso = (*json)["groups"]["root_torso"];
  EXPECT_EQ(torso["dofs"], 0);  // Root.Z has no range
  EXPECT_TRUE(torso["psnr_db"].is_null());
  EXPECT_EQ(torso["mse"], 0.0);
  EXPECT_EQ(torso["translation_psnr_db"], "inf");
  EXPECT_EQ(torso["mean_position_error"], 0.0);
  const nlohmann::json& hand = (*json)["groups"]["left_hand"];
  EXPECT_EQ(hand["dofs"], 0);
  EXPECT_TRUE(hand["psnr_db"].is_null());
  EXPECT_TRUE(hand["translation_psnr_db"].is_null());
  EXPECT_TRUE(hand["w"].is_null());
  EXPECT_TRUE(hand["max_m"].is_null());
  EXPECT_TRUE(hand["mean_position_error"].is_null());
  // Arm.Z rotates nothing below it: the arm joint itself does not move.
  EXPECT_NEAR(
      (*json)["groups"]["left_arm"]["mean_position_error"].get<double>(), 0,
      1e-12);
}

TEST(CompareClipsTest, IdenticalClipsAreInfEverywhere) {
  auto json = CompareClips(SmallOriginal(), SmallOriginal());
  ASSERT_TRUE(json.ok()) << json.status();
  EXPECT_EQ((*json)["stream"]["psnr_db"], "inf");
  EXPECT_EQ((*json)["stream"]["vpsnr_db"], "inf");
  EXPECT_EQ((*json)["stream"]["pmse"], 0.0);
  // The dump is valid JSON (no NaN or Infinity tokens).
  EXPECT_NO_THROW(nlohmann::json::parse(json->dump()));
}

TEST(CompareClipsTest, RejectsDifferentFrameCountsAndSkeletons) {
  Clip shorter = SmallApprox();
  shorter.frames.conservativeResize(3, 4);
  auto json = CompareClips(SmallOriginal(), shorter);
  EXPECT_EQ(json.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(json.status().message(), HasSubstr("frames"));

  auto other = motion::ReadBvhFile(DataPath("cmu-daz_16_36.bvh"));
  ASSERT_TRUE(other.ok()) << other.status();
  json = CompareClips(SmallOriginal(), *other);
  EXPECT_EQ(json.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(json.status().message(), HasSubstr("skeletons differ"));
}

TEST(FormatClipQualityTableTest, HasStreamGroupsAndDofs) {
  auto quality = metrics::MeasureClipQuality(SmallOriginal(), SmallApprox());
  ASSERT_TRUE(quality.ok()) << quality.status();
  const std::string table =
      FormatClipQualityTable(*quality, SmallOriginal().skeleton);
  EXPECT_THAT(table, HasSubstr("4 frames at 30 Hz, 4 DOFs"));
  EXPECT_THAT(table, HasSubstr("\nstream "));
  for (JointGroup g : motion::kAllJointGroups) {
    EXPECT_THAT(table,
                HasSubstr("\n" + std::string(motion::JointGroupName(g))));
  }
  EXPECT_THAT(table, HasSubstr("Root.Xposition"));
  EXPECT_THAT(table, HasSubstr("Arm.Zrotation"));
  EXPECT_THAT(table, HasSubstr("inf"));
  EXPECT_THAT(table, HasSubstr("n/a"));
  EXPECT_THAT(table, HasSubstr("29.54"));  // 10 log10(900), the stream PSNR
  // The stream line comes before the groups, the groups before the DOFs.
  EXPECT_LT(table.find("\nstream"), table.find("\nroot_torso"));
  EXPECT_LT(table.find("\nright_leg"), table.find("Root.Xposition"));
}

// --- experiment vmse-vs-psnr ---

TEST(ExperimentTest, QuantizeClip) {
  // Rotations to multiples of the step; translations to step / 360 of their
  // range (X: range 3, step 36 deg -> 0.3); a channel of range 0 unchanged.
  Clip clip = SmallClip({{0, 7.2, 3.1, 17.9},
                         {1.1, 7.2, -3.1, 18.1},
                         {2.9, 7.2, 0, -17.9},
                         {3, 7.2, 54.1, 0}});
  Clip q = QuantizeClip(clip, 36);
  EXPECT_DOUBLE_EQ(q.frames(0, 3), 0);      // 17.9 / 36 = 0.497 -> 0
  EXPECT_DOUBLE_EQ(q.frames(1, 3), 36);     // 18.1 / 36 = 0.503 -> 1
  EXPECT_DOUBLE_EQ(q.frames(2, 3), 0);      // -17.9 -> -0
  EXPECT_DOUBLE_EQ(q.frames(3, 2), 72);     // 54.1 / 36 = 1.503 -> 2
  EXPECT_DOUBLE_EQ(q.frames(1, 2), 0);      // -3.1 -> -0
  EXPECT_NEAR(q.frames(1, 0), 1.2, 1e-12);  // 1.1 / 0.3 = 3.67 -> 4
  EXPECT_NEAR(q.frames(2, 0), 3.0, 1e-12);  // 2.9 / 0.3 = 9.67 -> 10
  EXPECT_EQ(q.frames(0, 1), 7.2);           // range 0: left as is
}

TEST(ExperimentTest, DelayClipHoldsTheFirstFrame) {
  Clip clip = SmallOriginal();
  Clip d = DelayClip(clip, 2);
  EXPECT_EQ(d.frames(0, 3), 0);
  EXPECT_EQ(d.frames(1, 3), 0);
  EXPECT_EQ(d.frames(2, 3), 0);
  EXPECT_EQ(d.frames(3, 3), 10);
  Clip none = DelayClip(clip, 0);
  EXPECT_EQ(none.frames, clip.frames);
  Clip all = DelayClip(clip, 10);
  EXPECT_EQ(all.frames(3, 3), 0);
}

TEST(ExperimentTest, RunVmseVsPsnrOnTheBundledClip) {
  auto clip = motion::ReadBvhFile(DataPath("cmu-max_131_01.bvh"));
  ASSERT_TRUE(clip.ok()) << clip.status();
  auto points = RunVmseVsPsnr(*clip);
  ASSERT_TRUE(points.ok()) << points.status();
  ASSERT_EQ(points->size(), 13u);
  for (const VmseVsPsnrPoint& p : *points) {
    ASSERT_TRUE(p.psnr_db.has_value());
    ASSERT_TRUE(p.vpsnr_db.has_value());
    ASSERT_TRUE(p.body_psnr_db.has_value());
    ASSERT_TRUE(p.body_vpsnr_db.has_value());
    ASSERT_TRUE(std::isfinite(*p.psnr_db));
    if (p.kind == SimulatedError::kQuantization) {
      // Quantization noise is broadband: the VMSE emphasises it.
      EXPECT_LT(*p.vpsnr_db, *p.psnr_db) << p.parameter << " deg";
    } else {
      // The root path is smooth, so a delay's error in it is slow and the
      // VMSE subdues it.
      EXPECT_GT(*p.translation_vpsnr_db, *p.translation_psnr_db)
          << p.parameter << " frames";
    }
  }
  const VmseVsPsnrPoint& finest = (*points)[0];
  const VmseVsPsnrPoint& coarsest = (*points)[7];
  EXPECT_EQ(finest.kind, SimulatedError::kQuantization);
  EXPECT_EQ(finest.parameter, 0.1);
  EXPECT_EQ(coarsest.parameter, 20);
  // Fine quantization error is close to white: at 120 Hz its VMSE / MSE is
  // the mean of alpha^2 over 0..60 Hz, (1 * 0.25^2 + 2 * 0.5^2 + 4 * 1^2 +
  // 53 * 2.25^2) / 60 = 4.552, so VPSNR - PSNR is about -6.58 dB.
  EXPECT_NEAR(*finest.vpsnr_db - *finest.psnr_db, -10 * std::log10(4.552), 0.3);
  // Severe quantization leaves long constant runs (slow error): the two
  // measures draw together.
  EXPECT_GT(*coarsest.vpsnr_db - *coarsest.psnr_db,
            *finest.vpsnr_db - *finest.psnr_db + 2);
  EXPECT_GT(*finest.psnr_db, *coarsest.psnr_db);
  // Delays: the longer the delay, the more the VMSE favours it (body).
  const VmseVsPsnrPoint& shortest = (*points)[8];
  const VmseVsPsnrPoint& longest = (*points)[12];
  EXPECT_EQ(shortest.parameter, 1);
  EXPECT_EQ(longest.parameter, 16);
  EXPECT_GT(*shortest.psnr_db, *longest.psnr_db);
  EXPECT_GT(*longest.body_vpsnr_db, *longest.body_psnr_db);
  EXPECT_GT(*longest.body_vpsnr_db - *longest.body_psnr_db,
            *shortest.body_vpsnr_db - *shortest.body_psnr_db + 2);

  const std::string table = FormatVmseVsPsnrTable(*points);
  EXPECT_THAT(table, HasSubstr("quantize"));
  EXPECT_THAT(table, HasSubstr("0.1 deg"));
  EXPECT_THAT(table, HasSubstr("16 fr"));
}

TEST(ExperimentTest, RejectsBadParameters) {
  VmseVsPsnrOptions options;
  options.quantizer_steps_deg = {1, 0};
  EXPECT_EQ(RunVmseVsPsnr(SmallOriginal(), options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = {};
  options.delays_frames = {-1};
  EXPECT_EQ(RunVmseVsPsnr(SmallOriginal(), options).status().code(),
            absl::StatusCode::kInvalidArgument);
  Clip bad = SmallOriginal();
  bad.sample_rate_hz = 0;
  EXPECT_EQ(RunVmseVsPsnr(bad).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ExperimentTest, DataAndScript) {
  std::vector<VmseVsPsnrPoint> points(3);
  points[0] = {
      SimulatedError::kQuantization, 0.5, 40.0, 35.5, 50.0, 45.0, 41.0, 36.0};
  points[1] = {SimulatedError::kQuantization,
               2,
               kInf,
               std::nullopt,
               std::nullopt,
               std::nullopt,
               std::nullopt,
               std::nullopt};
  points[2] = {SimulatedError::kDelay, 4, 20.0, 30.25, 0.0, 0.0, 21.0, 31.0};
  const std::string data = VmseVsPsnrData(points);
  EXPECT_THAT(data, HasSubstr("0.5 40.000000 35.500000 41.000000 36.000000\n"));
  EXPECT_THAT(data, HasSubstr("2 NaN NaN NaN NaN\n"));
  EXPECT_THAT(data, HasSubstr("\n\n\n# delay"));
  EXPECT_THAT(data, HasSubstr("4 20.000000 30.250000 21.000000 31.000000\n"));
  const std::string script =
      VmseVsPsnrGnuplotScript("/tmp/a b/d.dat", "/tmp/it's.png", "t");
  EXPECT_THAT(script, HasSubstr("set output '/tmp/it''s.png'"));
  EXPECT_THAT(script, HasSubstr("'/tmp/a b/d.dat' index 0"));
  EXPECT_THAT(script, HasSubstr("index 1 using 1:3"));
}

TEST(ExperimentTest, PlotWritesAPngWhenGnuplotIsInstalled) {
  const std::filesystem::path dir = TempDir("plot");
  std::vector<VmseVsPsnrPoint> points = {
      {SimulatedError::kQuantization, 0.5, 40.0, 35.5, 50.0, 45.0, 41.0, 36.0},
      {SimulatedError::kQuantization, 2, 30.0, 28.0, 40.0, 38.0, 31.0, 29.0},
      {SimulatedError::kDelay, 1, 25.0, 31.0, 30.0, 36.0, 26.0, 32.0},
      {SimulatedError::kDelay, 2, 20.0, 27.0, 25.0, 32.0, 21.0, 28.0}};
  auto png = PlotVmseVsPsnr(points, (dir / "out").string(), "test");
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "vmse_vs_psnr.dat"));
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "vmse_vs_psnr.gp"));
  if (std::system("command -v gnuplot > /dev/null 2>&1") != 0) {
    EXPECT_EQ(png.status().code(), absl::StatusCode::kFailedPrecondition);
  } else {
    ASSERT_TRUE(png.ok()) << png.status();
    std::ifstream file(*png, std::ios::binary);
    char magic[4] = {};
    file.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG");
  }
  std::filesystem::remove_all(dir);
}

// --- The real binary ---

TEST(CompareBinaryTest, JsonMatchesTheLibraryOnAPerturbedCopy) {
  const std::filesystem::path dir = TempDir("compare");
  const std::string original_path = DataPath("cmu-daz_16_36.bvh");
  auto original = motion::ReadBvhFile(original_path);
  ASSERT_TRUE(original.ok()) << original.status();
  const Clip approx = QuantizeClip(*original, 1.0);
  const std::string approx_path = (dir / "approx.bvh").string();
  ASSERT_TRUE(motion::WriteBvhFile(approx, approx_path).ok());

  RunResult run = RunMocast(
      "compare '" + original_path + "' '" + approx_path + "' --json", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  nlohmann::json printed = nlohmann::json::parse(run.out);
  // BVH writing is exact, so the binary sees the same clips.
  auto expected = CompareClips(*original, approx);
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_EQ(printed, *expected);
  EXPECT_EQ(printed["frames"], 190);
  EXPECT_TRUE(printed["stream"]["psnr_db"].is_number());

  run = RunMocast("compare '" + original_path + "' '" + approx_path + "'", dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("190 frames at 120 Hz"));
  EXPECT_THAT(run.out, HasSubstr("\nstream "));
  EXPECT_THAT(run.out, HasSubstr("lShldr.Zrotation"));
  std::filesystem::remove_all(dir);
}

TEST(CompareBinaryTest, DifferentFrameCountsFail) {
  const std::filesystem::path dir = TempDir("compare_error");
  const std::string original_path = DataPath("cmu-daz_16_36.bvh");
  auto original = motion::ReadBvhFile(original_path);
  ASSERT_TRUE(original.ok()) << original.status();
  Clip shorter = *original;
  shorter.frames.conservativeResize(150, shorter.frames.cols());
  const std::string shorter_path = (dir / "shorter.bvh").string();
  ASSERT_TRUE(motion::WriteBvhFile(shorter, shorter_path).ok());

  RunResult run =
      RunMocast("compare '" + original_path + "' '" + shorter_path + "'", dir);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("190 frames"));
  EXPECT_THAT(run.err, HasSubstr("150"));
  EXPECT_TRUE(run.out.empty()) << run.out;

  run = RunMocast("compare '" + original_path + "' '" +
                      (dir / "missing.bvh").string() + "' --json",
                  dir);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("missing.bvh"));
  std::filesystem::remove_all(dir);
}

TEST(ExperimentBinaryTest, PrintsTheTable) {
  const std::filesystem::path dir = TempDir("experiment");
  RunResult run =
      RunMocast("experiment vmse-vs-psnr '" + DataPath("cmu-daz_16_36.bvh") +
                    "' --out-dir '" + (dir / "plots").string() + "' --rate 30",
                dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // 190 frames at 120 Hz span 1.575 s: 48 frames at 30 Hz.
  EXPECT_THAT(run.out, HasSubstr("48 frames at 30 Hz"));
  EXPECT_THAT(run.out, HasSubstr("quantize"));
  EXPECT_THAT(run.out, HasSubstr("delay"));
  EXPECT_TRUE(std::filesystem::exists(dir / "plots" / "vmse_vs_psnr.dat"));
  std::filesystem::remove_all(dir);
}

// --- The development set ---

TEST(CompareDevelopmentClipsTest, EveryClipAgainstAQuantizedCopy) {
  std::error_code ec;
  if (!std::filesystem::is_directory(MOCAST_DEV_BVH_DIR, ec)) {
    GTEST_SKIP() << "no development clips at " << MOCAST_DEV_BVH_DIR;
  }
  std::vector<std::string> paths;
  for (const auto& entry :
       std::filesystem::directory_iterator(MOCAST_DEV_BVH_DIR, ec)) {
    if (entry.path().extension() == ".bvh") paths.push_back(entry.path());
  }
  std::sort(paths.begin(), paths.end());
  ASSERT_FALSE(paths.empty());
  for (const std::string& path : paths) {
    SCOPED_TRACE(path);
    auto clip = motion::ReadBvhFile(path);
    ASSERT_TRUE(clip.ok()) << clip.status();
    auto json = CompareClips(*clip, QuantizeClip(*clip, 1.0));
    ASSERT_TRUE(json.ok()) << json.status();
    const nlohmann::json& stream = (*json)["stream"];
    EXPECT_EQ((*json)["frames"], clip->num_frames());
    EXPECT_GT(stream["dofs"].get<int>(), 0);
    ASSERT_TRUE(stream["psnr_db"].is_number());
    ASSERT_TRUE(stream["vpsnr_db"].is_number());
    // A 1 degree step: the error is at most 0.5 degree per DOF, so the PSNR
    // is well above 0 dB.
    EXPECT_GT(stream["psnr_db"].get<double>(), 20);
    EXPECT_EQ((*json)["groups"].size(), 8u);
    double mse = 0;
    for (const nlohmann::json& d : (*json)["dofs"]) {
      EXPECT_LE(
          d["max_abs_error"].get<double>(),
          d["channel"].get<std::string>().find("rotation") != std::string::npos
              ? 0.5 + 1e-9
              : 0.5 / 360 * d["range"].get<double>() + 1e-9);
      if (d["channel"].get<std::string>().find("rotation") !=
              std::string::npos &&
          !d["still"].get<bool>()) {
        mse += d["mse"].get<double>();
      }
    }
    EXPECT_NEAR(stream["mse"].get<double>(), mse, 1e-9 * mse);
    EXPECT_NO_THROW(nlohmann::json::parse(json->dump()));
  }
}

}  // namespace
}  // namespace mocast::client
