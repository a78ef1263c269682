#include "client/codec_commands.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "codec/mcs_file.h"
#include "gtest/gtest.h"
#include "metrics/clip_quality.h"
#include "motion/bvh.h"
#include "motion/resample.h"

namespace mocast::client {
namespace {

// A file's length is known before its first frame, and `mocast encode`
// tells the encoder (codec::EncoderConfig::total_frames): the bundled clip
// cut to 4.2 s at 30 Hz, at 3000 bit/s in low-delay mode, lands its mean
// after the first S = 2 s (the rate bucket's promise) within 5 %.
TEST(EncodeClipToFileTest, TheMeanOfAShortClipLandsOnTheTarget) {
  motion::Clip clip =
      motion::Resample(motion::ReadBvhFile(std::string(MOCAST_TEST_DATA_DIR) +
                                           "/cmu-max_131_01.bvh")
                           .value(),
                       30)
          .value();
  clip.frames = clip.frames.topRows(126).eval();
  codec::EncoderConfig config;
  config.mode = codec::CodecMode::kLowDelay;
  config.target_bps = 3000;
  const std::string path =
      absl::StrCat(::testing::TempDir(), "/mocast_encode_", getpid(), ".mcs");
  absl::StatusOr<EncodeSummary> summary = EncodeClipToFile(clip, config, path);
  ASSERT_TRUE(summary.ok()) << summary.status();
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)),
                          std::istreambuf_iterator<char>());
  std::remove(path.c_str());
  absl::StatusOr<codec::McsFile> file = codec::ReadMcs(codec::AsBytes(bytes));
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_EQ(file->packets.size(), 126u);  // one packet per frame
  // A frame that sent nothing is a packet of 0 bytes, stored as 00 00.
  const std::string empty("\0\0", 2);
  double after_first = 0, after_buffer = 0;
  int64_t empties = 0;
  for (size_t f = 0; f < file->packets.size(); ++f) {
    const bool nothing = file->packets[f] == empty;
    empties += nothing;
    if (f >= 30 && !nothing) after_first += 8.0 * file->packets[f].size();
    if (f >= 60 && !nothing) after_buffer += 8.0 * file->packets[f].size();
  }
  EXPECT_NEAR(after_buffer / (66 / 30.0), 3000, 0.05 * 3000);
  // The summary `mocast encode` prints measures the same after 1 s.
  EXPECT_NEAR(summary->bps_after_1s, after_first / (96 / 30.0), 1e-9);
  EXPECT_EQ(summary->empty_packets, empties);
}

// With groups left out (decoded as 0, so the stream measures count them as
// errors), the summary also gives the quality of the coded groups alone.
TEST(EncodeClipToFileTest, ASubsetOfGroupsGetsTheQualityOfTheCodedGroups) {
  const motion::Clip clip =
      motion::ReadBvhFile(std::string(MOCAST_TEST_DATA_DIR) +
                          "/cmu-max_131_01.bvh")
          .value();
  codec::EncoderConfig config;
  config.mode = codec::CodecMode::kLowDelay;
  config.target_bps = 3000;
  config.groups = codec::GroupBit(motion::JointGroup::kLeftArm);
  const std::string path =
      absl::StrCat(::testing::TempDir(), "/mocast_subset_", getpid(), ".mcs");
  absl::StatusOr<EncodeSummary> summary = EncodeClipToFile(clip, config, path);
  ASSERT_TRUE(summary.ok()) << summary.status();
  absl::Status damage;
  absl::StatusOr<motion::Clip> decoded = DecodeFile(path, &damage);
  std::remove(path.c_str());
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  ASSERT_TRUE(damage.ok()) << damage;
  const metrics::ClipQuality q =
      metrics::MeasureClipQuality(clip, *decoded).value();
  const metrics::PooledErrors& arm =
      q.group(motion::JointGroup::kLeftArm).rotation;
  ASSERT_TRUE(arm.psnr_db.has_value() && arm.vpsnr_db.has_value());
  EXPECT_EQ(summary->coded_groups, "left_arm");
  EXPECT_DOUBLE_EQ(summary->coded_psnr_db, *arm.psnr_db);
  EXPECT_DOUBLE_EQ(summary->coded_vpsnr_db, *arm.vpsnr_db);
  EXPECT_DOUBLE_EQ(summary->vpsnr_db, *q.stream.rotation.vpsnr_db);
  EXPECT_GT(summary->coded_vpsnr_db, summary->vpsnr_db + 10);

  config.groups = codec::kAllGroups;
  summary = EncodeClipToFile(clip, config, path);
  std::remove(path.c_str());
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->coded_groups, "");
}

}  // namespace
}  // namespace mocast::client
