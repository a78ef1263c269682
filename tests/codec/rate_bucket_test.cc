// The rate promise under the leaky bucket: on every development clip, in
// both lossy modes, from 500 bit/s to 32 kbit/s, the bits of every interval
// are at most R x (its length + S), checked exactly over all intervals, and
// the mean after the first S seconds lands within 5 % of R.
#include "tests/codec/rate_bucket.h"

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "codec/stream_encoder.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/synthetic.h"

namespace mocast::codec {
namespace {

std::vector<std::string> DevelopmentClips() {
  std::vector<std::string> paths;
  std::error_code ec;
  if (!std::filesystem::is_directory(MOCAST_DEV_BVH_DIR, ec)) return paths;
  for (const auto& e :
       std::filesystem::directory_iterator(MOCAST_DEV_BVH_DIR, ec)) {
    if (e.path().extension() == ".bvh") paths.push_back(e.path());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

struct Encoded {
  std::vector<Packet> packets;
  std::string warning;
};

Encoded Encode(const motion::Clip& clip, const EncoderConfig& config) {
  auto encoder =
      StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config).value();
  Encoded e;
  std::vector<EncodedPacket> out;
  for (int f = 0; f < clip.num_frames(); ++f) {
    EXPECT_TRUE(encoder
                    ->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                      clip.num_channels()),
                             &out)
                    .ok());
  }
  encoder->Flush(&out);
  for (EncodedPacket& p : out) e.packets.push_back(std::move(p.packet));
  e.warning = encoder->rate_warning();
  return e;
}

// As `mocast encode` codes a clip: the length known, the first frame the
// reference pose, no periodic intra packets unless `intra_s`.
EncoderConfig FileConfig(const motion::Clip& clip, CodecMode mode,
                         double target, double intra_s = 0) {
  EncoderConfig config;
  config.mode = mode;
  config.target_bps = target;
  config.total_frames = clip.num_frames();
  config.reference_pose = FirstFrameReference(clip);
  config.intra_interval_s = intra_s;
  return config;
}

TEST(RateBucketTest, TheBoundHoldsOnEveryDevelopmentClip) {
  const std::vector<std::string> clips = DevelopmentClips();
  if (clips.empty()) GTEST_SKIP() << MOCAST_DEV_BVH_DIR " is absent";
  int runs = 0;
  int reported = 0;
  for (const std::string& path : clips) {
    const motion::Clip native = motion::ReadBvhFile(path).value();
    for (bool resample : {false, true}) {
      if (resample && native.sample_rate_hz == 30) continue;
      const motion::Clip clip =
          resample ? motion::Resample(native, 30).value() : native;
      const double fs = clip.sample_rate_hz;
      for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
        for (double intra_s : {0.0, 1.0}) {
          for (double target : {500.0, 1000.0, 4000.0, 16000.0, 32000.0}) {
            SCOPED_TRACE(absl::StrCat(path, " at ", fs, " Hz, ",
                                      CodecModeName(mode), ", intra ", intra_s,
                                      " s, ", target, " bit/s"));
            const EncoderConfig config =
                FileConfig(clip, mode, target, intra_s);
            const Encoded e = Encode(clip, config);
            ++runs;
            const double excess =
                BucketExcessBits(e.packets, fs, target, config.rate_buffer_s);
            const double mean = MeanAfter(e.packets, fs, clip.num_frames(),
                                          config.rate_buffer_s);
            const bool kept = excess <= kBucketSlackBits &&
                              std::abs(mean / target - 1) <= 0.05;
            if (!e.warning.empty()) {
              ++reported;
              EXPECT_FALSE(kept) << "reported, yet kept: " << e.warning;
              continue;
            }
            EXPECT_LE(excess, kBucketSlackBits);
            // The mean is judged over at least S seconds after the first S
            // (the bucket lets a shorter part spend up to R x (its length +
            // S)): not on the clips of 1.6 to 3.5 s.
            if (clip.duration_s() >= 2 * config.rate_buffer_s) {
              EXPECT_NEAR(mean, target, 0.05 * target);
            }
          }
        }
      }
    }
  }
  std::printf("%d runs, %d reported out of reach\n", runs, reported);
  EXPECT_GE(runs, 300);
  EXPECT_LE(reported, runs / 10);
}

// Every buffer the configuration allows keeps its bound; outside [0.25, 10]
// s the encoder refuses the configuration (next test).
TEST(RateBucketTest, EveryAllowedBufferKeepsItsBound) {
  const motion::Clip clip =
      motion::ReadBvhFile(std::string(MOCAST_TEST_DATA_DIR) +
                          "/cmu-max_131_01.bvh")
          .value();
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    for (double s : {0.25, 1.0, 2.0, 10.0}) {
      for (double target : {1000.0, 8000.0}) {
        SCOPED_TRACE(absl::StrCat(CodecModeName(mode), " S ", s, " ", target));
        EncoderConfig config = FileConfig(clip, mode, target);
        config.rate_buffer_s = s;
        const Encoded e = Encode(clip, config);
        EXPECT_LE(BucketExcessBits(e.packets, clip.sample_rate_hz, target, s),
                  kBucketSlackBits);
        // The mean lands, or the miss is reported (measured: low delay at
        // S = 0.25 s, 1000 and 8000 bit/s, 8 and 6.5 % under; at S = 1 s and
        // 8000 bit/s 5.1 % under).
        const double mean =
            MeanAfter(e.packets, clip.sample_rate_hz, clip.num_frames(), s);
        if (clip.duration_s() < 2 * s) continue;  // not judged (S = 10 s)
        if (e.warning.empty()) {
          EXPECT_NEAR(mean, target, 0.05 * target);
        } else {
          EXPECT_GT(std::abs(mean / target - 1), 0.05) << e.warning;
        }
      }
    }
  }
}

TEST(RateBucketTest, ABufferOutsideItsRangeIsInvalidArgument) {
  motion::SyntheticSource source(motion::MotionType::kConversational, 1);
  const motion::Clip clip = source.Generate(30);
  for (double s : {0.0, 0.2, 10.5, -1.0, std::nan("")}) {
    EncoderConfig config;
    config.rate_buffer_s = s;
    const auto encoder =
        StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config);
    ASSERT_FALSE(encoder.ok()) << s;
    EXPECT_EQ(encoder.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(encoder.status().message().find("rate buffer"), std::string::npos)
        << encoder.status();
  }
}

// A live stream (its length unknown): the mean over every 30 s after the
// first S seconds within 5 % of the target, and the bound.
TEST(RateBucketTest, ALiveStreamHoldsItsMeanOverEvery30Seconds) {
  motion::SyntheticSource source(motion::MotionType::kDance, 7);
  const motion::Clip clip = source.Generate(30 * 75);
  const double fs = clip.sample_rate_hz;
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    for (double target : {1000.0, 8000.0}) {
      SCOPED_TRACE(absl::StrCat(CodecModeName(mode), " ", target));
      EncoderConfig config;
      config.mode = mode;
      config.target_bps = target;
      config.intra_interval_s = 0;
      const Encoded e = Encode(clip, config);
      EXPECT_TRUE(e.warning.empty()) << e.warning;
      EXPECT_LE(BucketExcessBits(e.packets, fs, target, 2.0), kBucketSlackBits);
      // Windows of 30 s starting at every whole second from S on.
      for (int start = 2; start + 30 <= clip.duration_s(); ++start) {
        double bits = 0;
        for (const Packet& p : e.packets) {
          const double t = p.first_frame / fs;
          if (t >= start && t < start + 30) bits += 8.0 * p.bytes.size();
        }
        EXPECT_NEAR(bits / 30, target, 0.05 * target) << "from " << start;
      }
    }
  }
}

}  // namespace
}  // namespace mocast::codec
