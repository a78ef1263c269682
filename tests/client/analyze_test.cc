#include "client/analyze.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "client/plot.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/synthetic.h"
#include "motion/thesis_skeleton.h"

namespace mocast::client {
namespace {

using motion::ChannelType;
using motion::JointGroup;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using C = ChannelType;

motion::Joint MakeJoint(std::string name, int parent,
                        std::vector<ChannelType> channels,
                        std::optional<JointGroup> group = std::nullopt) {
  motion::Joint j;
  j.name = std::move(name);
  j.parent = parent;
  j.channels = std::move(channels);
  j.group = group;
  return j;
}

// Channels: 0 Hips.Xposition, 1 Hips.Yposition, 2 Hips.Zrotation (root_torso),
// 3 LeftArm.Zrotation, 4 LeftArm.Xrotation (left_arm), 5 Finger.Zrotation
// (left_hand).
motion::Skeleton SmallSkeleton() {
  auto s = motion::Skeleton::Create(
      {MakeJoint("Hips", -1, {C::kXPosition, C::kYPosition, C::kZRotation},
                 JointGroup::kRootTorso),
       MakeJoint("LeftArm", 0, {C::kZRotation, C::kXRotation},
                 JointGroup::kLeftArm),
       MakeJoint("Finger", 1, {C::kZRotation}, JointGroup::kLeftHand)});
  EXPECT_TRUE(s.ok()) << s.status();
  return *s;
}

// 400 frames: X = n (range 399), Y = 5, Hips Z alternates 179 / -179, the
// arm angles are smooth sinusoids, the finger ramps 0..70.
motion::Clip SmallClip(int frames = 400) {
  motion::Clip clip;
  clip.skeleton = SmallSkeleton();
  clip.sample_rate_hz = 30;
  clip.frames.resize(frames, 6);
  for (int n = 0; n < frames; ++n) {
    clip.frames(n, 0) = n;
    clip.frames(n, 1) = 5;
    clip.frames(n, 2) = n % 2 == 0 ? 179 : -179;
    clip.frames(n, 3) = 30 * std::sin(2 * M_PI * 0.5 * n / 30);
    clip.frames(n, 4) = 10 * std::cos(2 * M_PI * 0.25 * n / 30);
    clip.frames(n, 5) = frames > 1 ? 70.0 * n / (frames - 1) : 0;
  }
  return clip;
}

// Every number in the JSON is finite (NaN would have become null, but check
// nothing slipped through as a number).
void ExpectFinite(const nlohmann::json& j, const std::string& path = "") {
  if (j.is_number_float()) {
    EXPECT_TRUE(std::isfinite(j.get<double>())) << path;
  } else if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      ExpectFinite(it.value(), path + "." + it.key());
    }
  } else if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) {
      ExpectFinite(j[i], path + "[" + std::to_string(i) + "]");
    }
  }
}

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/mocast_analyze_" +
                          std::to_string(::getpid()) + "_" + name;
  std::filesystem::remove_all(dir);
  return dir;
}

bool HaveGnuplot() {
  return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

TEST(UnwrapAnglesTest, HandSized) {
  const std::vector<double> v = {170, -170, -150, 170, 10};
  EXPECT_THAT(UnwrapAngles(v), ElementsAre(170, 190, 210, 170, 10));
  EXPECT_TRUE(UnwrapAngles({}).empty());
}

TEST(TemporalSignalTest, UnwrapsRotationsOnly) {
  const motion::Clip clip = SmallClip();
  const std::vector<double> z = TemporalSignal(clip, 2);
  EXPECT_EQ(z[0], 179);
  EXPECT_EQ(z[1], 181);
  EXPECT_EQ(z[2], 179);
  EXPECT_EQ(TemporalSignal(clip, 0), ChannelValues(clip, 0));
  EXPECT_EQ(ChannelValues(clip, 0)[39], 39);
  EXPECT_EQ(ChannelValues(clip, 1)[39], 5);
}

TEST(AnalyzeClipTest, PerDofSummaryAndBits) {
  auto a = AnalyzeClip(SmallClip());
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(a->dofs.size(), 6u);
  EXPECT_EQ(a->frames, 400);
  const DofAnalysis& x = a->dofs[0];
  EXPECT_EQ(x.summary.range, 399);
  EXPECT_DOUBLE_EQ(x.summary.mean, 199.5);
  // log2(399 / 0.0005) = 19.6, capped at 16.
  EXPECT_EQ(x.bits, 16);
  EXPECT_EQ(x.noise_sigma, 0.0005);
  const DofAnalysis& y = a->dofs[1];
  EXPECT_EQ(y.summary.range, 0);
  EXPECT_EQ(y.bits, 0);
  EXPECT_FALSE(y.fit.defined);
  EXPECT_FALSE(y.stationarity.defined);
  // Stored values: the table range of the alternating angle is 358 degrees;
  // floor(log2(358 / 0.03)) = 13.
  const DofAnalysis& z = a->dofs[2];
  EXPECT_EQ(z.summary.range, 358);
  EXPECT_EQ(z.whole_bits(), 13);
  // The finger: 70 degrees on the 8-bit glove.
  const DofAnalysis& f = a->dofs[5];
  EXPECT_EQ(f.hardware_bits, 8);
  EXPECT_EQ(f.bits, 8);
  EXPECT_EQ(a->bits_per_frame, 16 + 0 + 13 + a->dofs[3].whole_bits() +
                                   a->dofs[4].whole_bits() + 8);
}

TEST(AnalyzeClipTest, GroupPooling) {
  auto a = AnalyzeClip(SmallClip());
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_EQ(a->groups.size(), 8u);
  const GroupAnalysis& root = a->groups[0];
  EXPECT_EQ(root.group, JointGroup::kRootTorso);
  EXPECT_EQ(root.dofs, 3);
  EXPECT_THAT(root.moving, ElementsAre(0, 2));
  // Only the rotation is pooled for the measures with units.
  EXPECT_THAT(root.pooled, ElementsAre(2));
  EXPECT_TRUE(root.pooled_rotations);
  // Wrapped differences of 179, -179, 179, ...: 200 of +2 and 199 of -2;
  // median 2, b = 199 * 4 / 399.
  ASSERT_TRUE(root.laplace.defined);
  EXPECT_EQ(root.laplace.location, 2);
  EXPECT_DOUBLE_EQ(root.laplace.scale, 199.0 * 4 / 399);
  ASSERT_TRUE(root.psd.has_value());
  EXPECT_EQ(root.psd->bins(), a->fft_size / 2 + 1);
  // The +-2 degree alternation is at fs/2: the PSD peaks at Nyquist, so
  // there is no cut-off.
  EXPECT_FALSE(root.cutoff_40db_hz.has_value());

  const GroupAnalysis& arm = a->groups[2];
  EXPECT_THAT(arm.pooled, ElementsAre(3, 4));
  ASSERT_TRUE(arm.fit.defined);
  EXPECT_GT(arm.fit.alpha, 0);
  ASSERT_TRUE(arm.cutoff_40db_hz.has_value());
  EXPECT_LT(*arm.cutoff_40db_hz, 15);
  ASSERT_TRUE(arm.mean_deviation.has_value());

  const GroupAnalysis& neck = a->groups[1];
  EXPECT_EQ(neck.dofs, 0);
  EXPECT_TRUE(neck.pooled.empty());
  EXPECT_FALSE(neck.fit.defined);
  EXPECT_FALSE(neck.psd.has_value());
  EXPECT_FALSE(neck.mean_deviation.has_value());
  EXPECT_EQ(a->max_lag, 100);  // 8 s at 30 Hz is 240 frames, capped at N/4
  AnalyzeOptions options;
  options.max_lag_s = 1;
  auto b = AnalyzeClip(SmallClip(), options);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->max_lag, 30);
  EXPECT_EQ(b->fft_size, 512);
}

TEST(AnalyzeClipTest, PositionsPoolWhenAGroupHasNoMovingRotation) {
  motion::Clip clip = SmallClip();
  for (int n = 0; n < clip.num_frames(); ++n) clip.frames(n, 2) = 3;
  auto a = AnalyzeClip(clip);
  ASSERT_TRUE(a.ok());
  EXPECT_THAT(a->groups[0].pooled, ElementsAre(0));
  EXPECT_FALSE(a->groups[0].pooled_rotations);
  EXPECT_DOUBLE_EQ(a->groups[0].laplace.scale, 0);  // all steps are 1
  EXPECT_FALSE(a->groups[0].laplace.defined);
  const nlohmann::json j = AnalysisJson(*a, clip.skeleton, "x");
  EXPECT_EQ(j["groups"][0]["pooled_kind"], "position");
}

TEST(AnalyzeClipTest, ConstantClipHasNoNan) {
  motion::Clip clip = SmallClip();
  clip.frames.setConstant(0.1);
  auto a = AnalyzeClip(clip);
  ASSERT_TRUE(a.ok()) << a.status();
  for (const DofAnalysis& d : a->dofs) {
    EXPECT_EQ(d.summary.range, 0);
    EXPECT_EQ(d.summary.stddev, 0);
    EXPECT_EQ(d.bits, 0);
    EXPECT_FALSE(d.fit.defined);
  }
  EXPECT_EQ(a->bits_per_frame, 0);
  for (const GroupAnalysis& g : a->groups) {
    EXPECT_TRUE(g.moving.empty());
    EXPECT_FALSE(g.fit.defined);
    EXPECT_FALSE(g.cutoff_40db_hz.has_value());
  }
  const nlohmann::json j = AnalysisJson(*a, clip.skeleton, "constant");
  ExpectFinite(j);
  EXPECT_TRUE(j["groups"][0]["fit"].is_null());
  EXPECT_TRUE(j["groups"][0]["cutoff_40db_hz"].is_null());
  EXPECT_TRUE(j["dofs"][0]["stationarity"].is_null());
  EXPECT_EQ(j["groups"][0]["pooled_kind"], "none");
  const std::string text = FormatAnalysisTables(*a, clip.skeleton, "constant");
  EXPECT_THAT(text, HasSubstr("6 still DOFs omitted"));
  EXPECT_THAT(text, Not(HasSubstr("nan")));
}

TEST(AnalyzeClipTest, SingleFrame) {
  auto a = AnalyzeClip(SmallClip(1));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->max_lag, 0);
  EXPECT_EQ(a->dofs[0].summary.count, 1);
  const nlohmann::json j = AnalysisJson(*a, SmallSkeleton(), "one");
  ExpectFinite(j);
  EXPECT_EQ(j["frames"], 1);
}

TEST(AnalyzeClipTest, BadInput) {
  motion::Clip empty = SmallClip();
  empty.frames.resize(0, 6);
  EXPECT_THAT(AnalyzeClip(empty).status().message(), HasSubstr("no frames"));
  motion::Clip nan = SmallClip();
  nan.frames(3, 2) = std::nan("");
  EXPECT_EQ(AnalyzeClip(nan).status().code(),
            absl::StatusCode::kInvalidArgument);
  AnalyzeOptions options;
  options.max_lag_s = 0;
  EXPECT_THAT(AnalyzeClip(SmallClip(), options).status().message(),
              HasSubstr("max lag"));
  options = {};
  options.resolution.angle_sigma_deg = -1;
  EXPECT_FALSE(AnalyzeClip(SmallClip(), options).ok());
  options = {};
  options.stationarity_segments = 1;
  EXPECT_FALSE(ValidateAnalyzeOptions(options).ok());
  options = {};
  options.fit_lags = 1;
  EXPECT_FALSE(ValidateAnalyzeOptions(options).ok());
  options = {};
  options.histogram_bins = 0;
  EXPECT_FALSE(ValidateAnalyzeOptions(options).ok());
  EXPECT_TRUE(ValidateAnalyzeOptions({}).ok());
}

TEST(AnalyzeClipTest, ProgressReachesOne) {
  std::vector<double> seen;
  auto a = AnalyzeClip(SmallClip(), {}, [&](double f) { seen.push_back(f); });
  ASSERT_TRUE(a.ok());
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
}

TEST(AnalyzeClipTest, TablesAndJson) {
  const motion::Clip clip = SmallClip();
  auto a = AnalyzeClip(clip);
  ASSERT_TRUE(a.ok());
  const std::string text = FormatAnalysisTables(*a, clip.skeleton, "small.bvh");
  EXPECT_THAT(text, HasSubstr("source: small.bvh"));
  EXPECT_THAT(text, HasSubstr("Table 5-2"));
  EXPECT_THAT(text, HasSubstr("Table 5-4"));
  EXPECT_THAT(text,
              HasSubstr("Hips                     Xposition  root_torso"));
  EXPECT_THAT(text, HasSubstr("1 still DOFs omitted"));
  EXPECT_THAT(text, HasSubstr("neck_head"));
  const nlohmann::json j = AnalysisJson(*a, clip.skeleton, "small.bvh");
  ExpectFinite(j);
  EXPECT_EQ(j["source"], "small.bvh");
  EXPECT_EQ(j["channels"], 6);
  EXPECT_EQ(j["dofs"][0]["joint"], "Hips");
  EXPECT_EQ(j["dofs"][0]["channel"], "Xposition");
  EXPECT_EQ(j["dofs"][0]["range"], 399.0);
  EXPECT_EQ(j["dofs"][5]["group"], "left_hand");
  EXPECT_EQ(j["dofs"][5]["hardware_bits"], 8);
  EXPECT_EQ(j["groups"].size(), 8u);
  EXPECT_EQ(j["groups"][2]["group"], "left_arm");
  EXPECT_TRUE(j["groups"][2]["fit"]["alpha"].is_number());
  EXPECT_TRUE(j["groups"][0]["cutoff_40db_hz"].is_null());
  EXPECT_EQ(j["settings"]["psd_window"], "parzen");
  EXPECT_EQ(j["bits_per_frame"], a->bits_per_frame);
}

TEST(AnalyzeClipTest, JointPdfChannels) {
  auto a = AnalyzeClip(SmallClip());
  ASSERT_TRUE(a.ok());
  // The left arm pools two rotations; the sine (30 deg) moves more.
  EXPECT_EQ(JointPdfChannels(*a), (std::pair<int, int>(3, 4)));
  motion::Clip still = SmallClip();
  for (int n = 0; n < still.num_frames(); ++n) still.frames(n, 4) = 0;
  auto b = AnalyzeClip(still);
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(JointPdfChannels(*b), std::nullopt);
}

TEST(AnalyzeClipTest, SyntheticDanceRecoversAlpha) {
  motion::SyntheticSource source(motion::MotionType::kDance, 99);
  const motion::Clip clip = source.Generate(3000);
  auto a = AnalyzeClip(clip);
  ASSERT_TRUE(a.ok()) << a.status();
  const double alpha = motion::ThesisAlpha(motion::MotionType::kDance);
  for (const GroupAnalysis& g : a->groups) {
    if (g.moving.empty()) continue;
    const std::string name(motion::JointGroupName(g.group));
    ASSERT_TRUE(g.fit.defined) << name;
    EXPECT_NEAR(g.fit.alpha, alpha, 0.25 * alpha) << name;
    // A Gaussian autocorrelation has a Gaussian spectrum: the -40 dB point
    // of exp(-alpha m^2) is at sqrt(4 ln(10^4) alpha) / (2 pi) fs = 3.55 Hz.
    // The source clips each DOF to the table's min and max (some at 1.5
    // standard deviations), which adds broadband content: the measured
    // cut-off is higher, but it exists.
    ASSERT_TRUE(g.cutoff_40db_hz.has_value()) << name;
    EXPECT_GT(*g.cutoff_40db_hz, 3.3) << name;
    EXPECT_LT(*g.cutoff_40db_hz, 10) << name;
  }
}

std::vector<std::string> BundledClips() {
  return {std::string(MOCAST_TEST_DATA_DIR) + "/cmu-daz_16_36.bvh",
          std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh"};
}

// Invariants that hold for any real clip.
void CheckRealClip(const motion::Clip& clip, const std::string& name) {
  auto a = AnalyzeClip(clip);
  ASSERT_TRUE(a.ok()) << name << ": " << a.status();
  int bits = 0;
  for (int c = 0; c < clip.num_channels(); ++c) {
    const DofAnalysis& d = a->dofs[c];
    EXPECT_GE(d.bits, 0) << name;
    EXPECT_LE(d.bits, d.hardware_bits) << name;
    EXPECT_NEAR(d.summary.range, d.summary.max - d.summary.min, 0) << name;
    EXPECT_GE(d.summary.mean, d.summary.min) << name;
    EXPECT_LE(d.summary.mean, d.summary.max) << name;
    EXPECT_LE(d.summary.stddev, d.summary.range) << name;
    bits += d.whole_bits();
  }
  EXPECT_EQ(bits, a->bits_per_frame);
  int with_psd = 0;
  for (const GroupAnalysis& g : a->groups) {
    const std::string group = name + " " + std::string(JointGroupName(g.group));
    if (g.pooled.empty()) continue;
    ++with_psd;
    ASSERT_TRUE(g.psd.has_value()) << group;
    for (double p : g.psd->power)
      EXPECT_GE(p, -1e-9 * g.psd->power[0]) << group;
    if (g.cutoff_40db_hz && g.cutoff_50db_hz) {
      EXPECT_LE(*g.cutoff_40db_hz, *g.cutoff_50db_hz) << group;
    }
    if (g.fit.defined) {
      EXPECT_GT(g.fit.alpha, 0) << group;
    }
  }
  EXPECT_GT(with_psd, 0) << name;
  ExpectFinite(AnalysisJson(*a, clip.skeleton, name));
}

TEST(AnalyzeRealClipsTest, BundledClips) {
  for (const std::string& path : BundledClips()) {
    auto clip = motion::ReadBvhFile(path);
    ASSERT_TRUE(clip.ok()) << clip.status();
    CheckRealClip(*clip, path);
    auto at30 = motion::Resample(*clip, 30);
    ASSERT_TRUE(at30.ok());
    CheckRealClip(*at30, path + " @30Hz");
  }
}

TEST(AnalyzeRealClipsTest, BundledArmsAreBandLimitedAt120Hz) {
  // cmu-max_131_01: the arms' long-term PSD falls 40 dB below its peak well
  // before the 60 Hz Nyquist frequency.
  auto clip = motion::ReadBvhFile(BundledClips()[1]);
  ASSERT_TRUE(clip.ok());
  auto a = AnalyzeClip(*clip);
  ASSERT_TRUE(a.ok());
  const GroupAnalysis& arm = a->groups[static_cast<int>(JointGroup::kLeftArm)];
  ASSERT_TRUE(arm.cutoff_40db_hz.has_value());
  EXPECT_LT(*arm.cutoff_40db_hz, 30);
  ASSERT_TRUE(arm.fit.defined);
  EXPECT_LT(arm.fit.alpha, 0.05);
}

TEST(AnalyzeRealClipsTest, DevelopmentClips) {
  std::error_code ec;
  if (!std::filesystem::is_directory(MOCAST_DEV_BVH_DIR, ec)) {
    GTEST_SKIP() << "development set " << MOCAST_DEV_BVH_DIR << " is absent";
  }
  int count = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(MOCAST_DEV_BVH_DIR, ec)) {
    if (entry.path().extension() != ".bvh") continue;
    auto clip = motion::ReadBvhFile(entry.path());
    ASSERT_TRUE(clip.ok()) << clip.status();
    CheckRealClip(*clip, entry.path());
    ++count;
  }
  EXPECT_GT(count, 0);
}

TEST(PlotTest, Quoting) {
  EXPECT_EQ(ShellQuote("a b"), "'a b'");
  EXPECT_EQ(ShellQuote("it's"), "'it'\\''s'");
  EXPECT_EQ(GnuplotQuote("it's"), "'it''s'");
}

TEST(PlotTest, MissingGnuplotIsReported) {
  const std::string dir = TempDir("missing");
  auto a = AnalyzeClip(SmallClip());
  ASSERT_TRUE(a.ok());
  auto written =
      WriteAnalysisPlots(*a, SmallClip(), dir, "/nonexistent/gnuplot");
  EXPECT_EQ(written.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(written.status().message(), HasSubstr("not found"));
}

TEST(PlotTest, FailingScriptIsReported) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  const std::string dir = TempDir("failing");
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(
      WriteTextFile(dir + "/bad.gp", "plot sin(x) with nonsense\n").ok());
  const absl::Status s = RunGnuplot(dir + "/bad.gp", dir + "/bad.log");
  EXPECT_EQ(s.code(), absl::StatusCode::kInternal);
  EXPECT_THAT(s.message(), HasSubstr("exited with status"));
}

TEST(PlotTest, WritesPngFiles) {
  if (!HaveGnuplot()) GTEST_SKIP() << "gnuplot is not installed";
  auto clip = motion::ReadBvhFile(BundledClips()[1]);
  ASSERT_TRUE(clip.ok());
  auto a = AnalyzeClip(*clip);
  ASSERT_TRUE(a.ok());
  const std::string dir = TempDir("plots");
  auto written = WriteAnalysisPlots(*a, *clip, dir + "/nested/");
  ASSERT_TRUE(written.ok()) << written.status();
  std::vector<std::string> names;
  for (const std::string& path : *written) {
    names.push_back(std::filesystem::path(path).filename());
    std::ifstream png(path, std::ios::binary);
    char magic[8] = {};
    png.read(magic, 8);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << path;
  }
  EXPECT_THAT(names, ::testing::IsSupersetOf(
                         {"psd_left_arm.png", "value_pdf_left_arm.png",
                          "diff_pdf_left_arm.png", "acf_left_arm.png",
                          "joint_pdf.png", "short_term_psd.png"}));
}

// Runs the real binary; returns its exit code and fills stdout/stderr.
int RunMocast(const std::string& args, std::string* out, std::string* err) {
  const std::string err_path = TempDir("stderr.txt");
  const std::string command = std::string(MOCAST_BINARY_DIR) +
                              "/client/mocast " + args + " 2>" +
                              ShellQuote(err_path);
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1;
  out->clear();
  char buffer[4096];
  size_t n;
  while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0)
    out->append(buffer, n);
  const int status = pclose(pipe);
  std::ifstream e(err_path);
  err->assign(std::istreambuf_iterator<char>(e), {});
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(AnalyzeBinaryTest, JsonOutputParses) {
  std::string out, err;
  const std::string clip = BundledClips()[1];
  ASSERT_EQ(
      RunMocast("analyze --json --resample 30 " + ShellQuote(clip), &out, &err),
      0)
      << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_EQ(j["source"], clip);
  EXPECT_DOUBLE_EQ(j["sample_rate_hz"].get<double>(), 30);
  EXPECT_EQ(j["channels"], 96);
  EXPECT_EQ(j["groups"].size(), 8u);
  EXPECT_EQ(j["dofs"].size(), 96u);
  ExpectFinite(j);
  EXPECT_TRUE(j["groups"][2]["fit"]["alpha"].is_number());
}

TEST(AnalyzeBinaryTest, TextOutput) {
  std::string out, err;
  ASSERT_EQ(RunMocast("analyze " + ShellQuote(BundledClips()[0]), &out, &err),
            0)
      << err;
  EXPECT_THAT(out, HasSubstr("Table 5-2"));
  EXPECT_THAT(out, HasSubstr("-40dB Hz"));
}

TEST(AnalyzeBinaryTest, BadInputExitsWithOne) {
  std::string out, err;
  EXPECT_EQ(RunMocast("analyze /nonexistent/clip.bvh", &out, &err), 1);
  EXPECT_THAT(err, HasSubstr("/nonexistent/clip.bvh"));
  const std::string clip = ShellQuote(BundledClips()[0]);
  EXPECT_EQ(RunMocast("analyze --resample 0 " + clip, &out, &err), 1);
  EXPECT_THAT(err, HasSubstr("--resample must be a positive rate"));
  EXPECT_EQ(RunMocast("analyze --resample -5 " + clip, &out, &err), 1);
  EXPECT_THAT(err, HasSubstr("--resample"));
  const std::string bad = TempDir("bad.bvh");
  ASSERT_TRUE(WriteTextFile(bad, "HIERARCHY\nROOT Hips\n{\n").ok());
  EXPECT_EQ(RunMocast("analyze " + ShellQuote(bad), &out, &err), 1);
  EXPECT_THAT(err, HasSubstr("bad.bvh"));
  EXPECT_EQ(RunMocast("analyze --skip 100000 " + clip, &out, &err), 1);
  EXPECT_THAT(err, HasSubstr("leaves no frames"));
}

}  // namespace
}  // namespace mocast::client
