// `mocast encode` and `mocast decode` as a user runs them: the built binary,
// its printed numbers checked against the files it wrote, and its answers to
// bad input (a message and exit 1, never a crash).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "metrics/clip_quality.h"
#include "motion/bvh.h"
#include "tests/client/run_mocast.h"

namespace mocast::client {
namespace {

using ::testing::HasSubstr;

// The bundled 1.6 s clip (190 frames at 120 Hz): quick to code.
std::string ClipPath() {
  return std::string(MOCAST_TEST_DATA_DIR) + "/cmu-daz_16_36.bvh";
}

std::string Quoted(const std::filesystem::path& path) {
  return "'" + path.string() + "'";
}

// The number after `label` in `text` (NaN if `label` is missing).
double NumberAfter(const std::string& text, const std::string& label) {
  const size_t at = text.find(label);
  if (at == std::string::npos) return std::nan("");
  return std::atof(text.c_str() + at + label.size());
}

size_t Count(const std::string& text, const std::string& part) {
  size_t n = 0;
  for (size_t at = text.find(part); at != std::string::npos;
       at = text.find(part, at + part.size())) {
    ++n;
  }
  return n;
}

// Encodes at 4000 bit/s in each lossy mode and decodes: the PSNR and VPSNR
// printed by encode are those of the BVH that decode writes, and the rate
// printed is the file's packet bytes over the clip's duration.
TEST(CodecCliTest, EncodePrintsTheQualityOfWhatDecodeWrites) {
  const std::filesystem::path dir = TempDir("codec_cli");
  const motion::Clip original = motion::ReadBvhFile(ClipPath()).value();
  for (const char* mode : {"low-delay", "block"}) {
    SCOPED_TRACE(mode);
    const std::filesystem::path mcs = dir / "clip.mcs";
    const std::filesystem::path bvh = dir / "clip.bvh";
    RunResult run = RunMocast("encode " + Quoted(ClipPath()) + " -o " +
                                  Quoted(mcs) + " --rate 4000 --mode " + mode,
                              dir);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_THAT(run.out, HasSubstr("190 frames, mode " + std::string(mode) +
                                   ", target 4000 bit/s"));
    const double bps = NumberAfter(run.out, "rate:");
    const double packet_bytes = NumberAfter(run.out, "bit/s (");
    const double psnr = NumberAfter(run.out, "stream PSNR:");
    const double vpsnr = NumberAfter(run.out, "dB   VPSNR:");
    EXPECT_NEAR(bps, packet_bytes * 8 / original.duration_s(), 0.1) << run.out;
    EXPECT_GT(bps, 2000) << run.out;

    run = RunMocast("decode " + Quoted(mcs) + " -o " + Quoted(bvh), dir);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_THAT(run.out, HasSubstr("190 frames at 120 Hz"));
    const motion::Clip decoded = motion::ReadBvhFile(bvh.string()).value();
    const metrics::ClipQuality q =
        metrics::MeasureClipQuality(original, decoded).value();
    ASSERT_TRUE(q.stream.rotation.psnr_db && q.stream.rotation.vpsnr_db);
    // Printed with two decimals.
    EXPECT_NEAR(psnr, *q.stream.rotation.psnr_db, 0.006) << run.out;
    EXPECT_NEAR(vpsnr, *q.stream.rotation.vpsnr_db, 0.006) << run.out;
  }
  std::filesystem::remove_all(dir);
}

TEST(CodecCliTest, LosslessGivesFloat32ValuesBack) {
  const std::filesystem::path dir = TempDir("codec_cli");
  const motion::Clip original = motion::ReadBvhFile(ClipPath()).value();
  RunResult run = RunMocast("encode " + Quoted(ClipPath()) + " -o " +
                                Quoted(dir / "l.mcs") + " --mode lossless",
                            dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("bit for bit"));
  run = RunMocast(
      "decode " + Quoted(dir / "l.mcs") + " -o " + Quoted(dir / "l.bvh"), dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const motion::Clip decoded =
      motion::ReadBvhFile((dir / "l.bvh").string()).value();
  ASSERT_EQ(decoded.frames.rows(), original.frames.rows());
  ASSERT_EQ(decoded.frames.cols(), original.frames.cols());
  int differing = 0;
  for (int f = 0; f < original.num_frames(); ++f) {
    for (int c = 0; c < original.num_channels(); ++c) {
      differing +=
          decoded.frames(f, c) !=
          static_cast<double>(static_cast<float>(original.frames(f, c)));
    }
  }
  EXPECT_EQ(differing, 0);
  std::filesystem::remove_all(dir);
}

// --groups codes only the named groups: the others decode as 0.
TEST(CodecCliTest, GroupsLeaveTheOthersOut) {
  const std::filesystem::path dir = TempDir("codec_cli");
  const motion::Clip original = motion::ReadBvhFile(ClipPath()).value();
  RunResult run = RunMocast("encode " + Quoted(ClipPath()) + " -o " +
                                Quoted(dir / "g.mcs") +
                                " --rate 2000 --groups left_arm,right_arm",
                            dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("coded groups (left_arm,right_arm)"));
  run = RunMocast(
      "decode " + Quoted(dir / "g.mcs") + " -o " + Quoted(dir / "g.bvh"), dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const motion::Clip decoded =
      motion::ReadBvhFile((dir / "g.bvh").string()).value();
  int coded_nonzero = 0;
  int others_nonzero = 0;
  for (int c = 0; c < original.num_channels(); ++c) {
    const motion::JointGroup g = original.skeleton.channel(c).group;
    const bool coded =
        g == motion::JointGroup::kLeftArm || g == motion::JointGroup::kRightArm;
    const bool nonzero = decoded.frames.col(c).cwiseAbs().maxCoeff() > 0;
    (coded ? coded_nonzero : others_nonzero) += nonzero;
  }
  EXPECT_GT(coded_nonzero, 0);
  EXPECT_EQ(others_nonzero, 0);
  std::filesystem::remove_all(dir);
}

// A target under what the coarsest quantizer spends is said once, on stderr,
// with the rate reached (which the summary prints too), and the file is
// still written.
TEST(CodecCliTest, AnUnreachableTargetIsSaidOnce) {
  const std::filesystem::path dir = TempDir("codec_cli");
  const std::string clip =
      std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh";
  RunResult run = RunMocast(
      "encode " + Quoted(clip) + " -o " + Quoted(dir / "u.mcs") + " --rate 20",
      dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(Count(run.err, "mocast encode: target 20 bit/s is below"), 1u)
      << run.err;
  EXPECT_EQ(Count(run.err, "\n"), 1u) << run.err;
  const double reached = NumberAfter(run.err, "reaching about ");
  const double after_1s = NumberAfter(run.out, "after 1 s:");
  EXPECT_NEAR(reached, after_1s, 0.6) << run.err << run.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "u.mcs"));
  // Within reach: nothing said.
  run = RunMocast("encode " + Quoted(clip) + " -o " + Quoted(dir / "r.mcs") +
                      " --rate 4000",
                  dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << run.err;
  std::filesystem::remove_all(dir);
}

TEST(CodecCliTest, BadArgumentsAreRefusedWithAMessage) {
  const std::filesystem::path dir = TempDir("codec_cli");
  const std::string out = " -o " + Quoted(dir / "x.mcs");
  const std::string in = Quoted(ClipPath());
  struct Case {
    std::string args;
    std::string message;
  };
  const Case cases[] = {
      {"encode " + Quoted(dir / "missing.bvh") + out, "missing.bvh"},
      {"encode " + in + out + " --mode fast", "unknown mode 'fast'"},
      {"encode " + in + out + " --groups left_arm,foo", "unknown group 'foo'"},
      {"encode " + in + out + " --groups ''", "names no group"},
      {"encode " + in + out + " --rate 0", "is not positive"},
      {"encode " + in + out + " --rate -5", "is not positive"},
      {"encode " + in + out + " --intra-interval -1", "0 (none) or positive"},
      {"encode " + in + out + " --group-rates left_hand=x", "--group-rates"},
      {"encode " + in + " -o " + Quoted(dir / "no" / "such" / "dir.mcs"),
       "dir.mcs"},
      {"decode " + Quoted(dir / "missing.mcs") + " -o " + Quoted(dir / "x.bvh"),
       "missing.mcs"},
      {"decode " + in + " -o " + Quoted(dir / "x.bvh"),
       "not a mocast container file"},
  };
  for (const Case& c : cases) {
    const RunResult run = RunMocast(c.args, dir);
    EXPECT_EQ(run.exit_code, 1) << c.args << "\n" << run.err;
    EXPECT_THAT(run.err, HasSubstr(c.message)) << c.args;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "x.mcs"));
  std::filesystem::remove_all(dir);
}

// A damaged file decodes up to the damage: those frames are written, the
// damage is said with where it is, and the exit code is 1.
TEST(CodecCliTest, ADamagedFileDecodesUpToTheDamage) {
  const std::filesystem::path dir = TempDir("codec_cli");
  RunResult run = RunMocast("encode " + Quoted(ClipPath()) + " -o " +
                                Quoted(dir / "d.mcs") + " --rate 8000",
                            dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::string bytes = ReadFile(dir / "d.mcs");
  ASSERT_GT(bytes.size(), 1000u);
  bytes.resize(bytes.size() * 3 / 4);
  {
    std::ofstream cut(dir / "cut.mcs", std::ios::binary);
    cut << bytes;
  }
  run = RunMocast(
      "decode " + Quoted(dir / "cut.mcs") + " -o " + Quoted(dir / "cut.bvh"),
      dir);
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("damaged after frame "));
  EXPECT_THAT(run.err, HasSubstr("at byte offset"));
  const int frames =
      static_cast<int>(NumberAfter(run.err, "damaged after frame "));
  EXPECT_GT(frames, 0);
  EXPECT_LT(frames, 190);
  const motion::Clip partial =
      motion::ReadBvhFile((dir / "cut.bvh").string()).value();
  EXPECT_EQ(partial.num_frames(), frames);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace mocast::client
