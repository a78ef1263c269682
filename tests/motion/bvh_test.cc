#include "motion/bvh.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "absl/strings/str_replace.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/motion/test_util.h"

namespace mocast::motion {
namespace {

using ::testing::HasSubstr;

constexpr char kSmall[] =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "\tOFFSET 0 0 0\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Chest\n"
    "\t{\n"
    "\t\tOFFSET 0 10 0\n"
    "\t\tCHANNELS 3 Yrotation Xrotation Zrotation\n"
    "\t\tEnd Site\n"
    "\t\t{\n"
    "\t\t\tOFFSET 0 5 0\n"
    "\t\t}\n"
    "\t}\n"
    "}\n"
    "MOTION\n"
    "Frames: 2\n"
    "Frame Time: 0.0333333\n"
    "1 2 3 0 0 0 0 0 0\n"
    "-1.5 +2e1 .25 10 20 30 40 50 60\n";

TEST(BvhTest, ParsesSmallFile) {
  absl::StatusOr<Clip> clip = ParseBvh(kSmall, "small.bvh");
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(clip->skeleton.num_joints(), 2);
  EXPECT_EQ(clip->num_channels(), 9);
  EXPECT_EQ(clip->num_frames(), 2);
  EXPECT_NEAR(clip->sample_rate_hz, 30.0, 1e-4);
  EXPECT_EQ(clip->skeleton.joint(1).channels[0], ChannelType::kYRotation);
  ASSERT_TRUE(clip->skeleton.joint(1).end_site.has_value());
  EXPECT_EQ(clip->skeleton.joint(1).end_site->y(), 5);
  EXPECT_EQ(clip->frames(1, 0), -1.5);
  EXPECT_EQ(clip->frames(1, 1), 20);
  EXPECT_EQ(clip->frames(1, 2), 0.25);
  EXPECT_EQ(clip->frames(1, 8), 60);
}

TEST(BvhTest, AcceptsCrlfMixedEndingsAndTabs) {
  std::string crlf = absl::StrReplaceAll(kSmall, {{"\n", "\r\n"}});
  absl::StatusOr<Clip> a = ParseBvh(crlf, "crlf.bvh");
  ASSERT_TRUE(a.ok()) << a.status();
  // Mixed: every other line CRLF, one lone CR.
  std::string mixed;
  int i = 0;
  for (char c : std::string(kSmall)) {
    if (c == '\n') {
      mixed += (i++ % 3 == 0) ? "\r\n" : (i % 3 == 1 ? "\n" : "\r");
    } else {
      mixed += c;
    }
  }
  absl::StatusOr<Clip> b = ParseBvh(mixed, "mixed.bvh");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(a->frames, b->frames);
}

void ExpectError(const std::string& text, absl::string_view what,
                 absl::string_view where) {
  absl::StatusOr<Clip> clip = ParseBvh(text, "bad.bvh");
  ASSERT_FALSE(clip.ok()) << "accepted: " << what;
  EXPECT_EQ(clip.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(clip.status().message(), HasSubstr(std::string(what)));
  EXPECT_THAT(clip.status().message(), HasSubstr(std::string(where)));
}

std::string Replace(absl::string_view from, absl::string_view to) {
  return absl::StrReplaceAll(kSmall, {{from, to}});
}

TEST(BvhTest, RejectsMissingHierarchy) {
  ExpectError(Replace("HIERARCHY\n", ""), "missing HIERARCHY", "bad.bvh:1:");
  ExpectError("", "missing HIERARCHY", "bad.bvh:1:");
}

TEST(BvhTest, RejectsMissingMotion) {
  ExpectError(Replace("MOTION\n", ""), "missing MOTION", "bad.bvh:16:");
  std::string cut(kSmall);
  ExpectError(cut.substr(0, cut.find("MOTION")), "missing MOTION", "bad.bvh:");
}

TEST(BvhTest, RejectsFrameCountMismatch) {
  ExpectError(Replace("Frames: 2", "Frames: 3"),
              "'Frames: 3' but the file has 2 motion lines", "bad.bvh:");
  ExpectError(Replace("Frames: 2", "Frames: 1"),
              "'Frames: 1' but the file has 2 motion lines", "bad.bvh:20:");
}

TEST(BvhTest, RejectsWrongValueCount) {
  ExpectError(Replace("1 2 3 0 0 0 0 0 0\n", "1 2 3 0 0 0 0 0\n"),
              "frame 0 has 8 values; the hierarchy has 9 channels",
              "bad.bvh:19:");
  ExpectError(Replace("1 2 3 0 0 0 0 0 0\n", "1 2 3 0 0 0 0 0 0 7\n"),
              "frame 0 has 10 values", "bad.bvh:19:");
}

TEST(BvhTest, RejectsNonFiniteValues) {
  for (const char* bad : {"nan", "inf", "-inf", "1e400", "abc", "1.2.3"}) {
    ExpectError(Replace("-1.5 +2e1", std::string(bad) + " +2e1"),
                "is not a finite number", "bad.bvh:20:");
  }
}

TEST(BvhTest, RejectsNonPositiveFrameTime) {
  for (const char* bad : {"0", "-0.03", "nan", "x"}) {
    ExpectError(Replace("0.0333333", bad), "is not a positive number",
                "bad.bvh:18:");
  }
}

TEST(BvhTest, RejectsMalformedHierarchy) {
  ExpectError(Replace("CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation"),
              "unknown channel 'Wrotation'", "bad.bvh:9:");
  ExpectError(Replace("CHANNELS 3 Yrotation", "CHANNELS 4 Yrotation"),
              "CHANNELS count", "bad.bvh:9:");
  ExpectError(Replace("OFFSET 0 10 0", "OFFSET 0 10"), "OFFSET needs 3",
              "bad.bvh:8:");
  ExpectError(Replace("JOINT Chest", "JOINT Hips"), "duplicate joint name",
              "bad.bvh:");
  ExpectError(Replace("\t}\n}\nMOTION", "\t}\nMOTION"), "unexpected 'MOTION'",
              "bad.bvh:");
}

TEST(BvhTest, WriteReadIsExactOnSmallFile) {
  absl::StatusOr<Clip> a = ParseBvh(kSmall, "small.bvh");
  ASSERT_TRUE(a.ok());
  absl::StatusOr<Clip> b = ParseBvh(FormatBvh(*a), "written.bvh");
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_TRUE(a->skeleton.SameLayout(b->skeleton));
  EXPECT_EQ(a->frames, b->frames);
  EXPECT_NEAR(a->sample_rate_hz, b->sample_rate_hz, 1e-9);
}

TEST(BvhTest, ReadWriteReadOnBundledAndDevelopmentClips) {
  std::vector<std::string> paths = testing::DevelopmentClips();
  paths.push_back(testing::TestDataPath("cmu-daz_16_36.bvh"));
  paths.push_back(testing::TestDataPath("cmu-max_131_01.bvh"));
  const std::string tmp =
      (std::filesystem::temp_directory_path() /
       ("mocast_bvh_test_" + std::to_string(::getpid()) + ".bvh"))
          .string();
  for (const std::string& path : paths) {
    absl::StatusOr<Clip> a = ReadBvhFile(path);
    ASSERT_TRUE(a.ok()) << a.status();
    EXPECT_GT(a->num_frames(), 0) << path;
    ASSERT_TRUE(WriteBvhFile(*a, tmp).ok());
    absl::StatusOr<Clip> b = ReadBvhFile(tmp);
    ASSERT_TRUE(b.ok()) << b.status();
    ASSERT_TRUE(a->skeleton.SameLayout(b->skeleton)) << path;
    ASSERT_EQ(a->frames.rows(), b->frames.rows());
    EXPECT_LE((a->frames - b->frames).cwiseAbs().maxCoeff(), 1e-6) << path;
    EXPECT_NEAR(a->sample_rate_hz, b->sample_rate_hz, 1e-6) << path;
  }
  std::filesystem::remove(tmp);
}

TEST(BvhTest, MissingFileIsNotFound) {
  EXPECT_EQ(ReadBvhFile("/nonexistent/x.bvh").status().code(),
            absl::StatusCode::kNotFound);
}

// A frame time printed with a few decimals stands for an integer rate when
// that rate prints back to it; 1 / t is a little off (120.0005 Hz), which
// moves frame 120 into second 0 for a per-second count.
TEST(BvhTest, FrameTimeOfAnIntegerRateReadsAsThatRate) {
  auto rate = [](const std::string& frame_time) {
    std::string text(kSmall);
    const std::string old = "Frame Time: 0.0333333";
    text.replace(text.find(old), old.size(), "Frame Time: " + frame_time);
    absl::StatusOr<Clip> clip = ParseBvh(text, "rate.bvh");
    EXPECT_TRUE(clip.ok()) << clip.status();
    return clip.ok() ? clip->sample_rate_hz : -1.0;
  };
  EXPECT_EQ(rate("0.0333333"), 30.0);
  EXPECT_EQ(rate("0.0083333"), 120.0);
  EXPECT_EQ(rate(".0083333"), 120.0);
  EXPECT_EQ(rate("0.00833333"), 120.0);
  EXPECT_EQ(rate("0.016667"), 60.0);
  EXPECT_EQ(rate("0.01"), 100.0);
  EXPECT_EQ(rate("0.008333333333333333"), 120.0);
  // Not an integer rate: 29.97 Hz, 1 / 0.0300 = 33.3 Hz.
  EXPECT_DOUBLE_EQ(rate("0.0333667"), 1 / 0.0333667);
  EXPECT_NE(rate("0.0333667"), 30.0);
  EXPECT_DOUBLE_EQ(rate("0.0300"), 1 / 0.03);
  // Too few decimals to tell 33 Hz from 34 Hz: as written.
  EXPECT_DOUBLE_EQ(rate("0.03"), 1 / 0.03);
  // Exponent notation: as written.
  EXPECT_DOUBLE_EQ(rate("8.3333e-3"), 1 / 8.3333e-3);
}

TEST(BvhTest, DevelopmentClipCounts) {
  if (testing::DevelopmentClips().empty()) {
    GTEST_SKIP() << "development set " MOCAST_DEV_BVH_DIR " is absent";
  }
  // Counts from ../shared/data/bvh/SOURCES.md.
  absl::StatusOr<Clip> c =
      ReadBvhFile(std::string(MOCAST_DEV_BVH_DIR) + "/iclone-cmu_005_02.bvh");
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->skeleton.num_joints(), 100);
  EXPECT_EQ(c->num_channels(), 303);
  EXPECT_NEAR(c->sample_rate_hz, 60, 0.01);
}

}  // namespace
}  // namespace mocast::motion
