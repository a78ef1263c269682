// Round trip, determinism, group subsets, intra start, rate accuracy, angle
// wrapping and bad input for the stream encoder and decoder.
#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "codec/byte_io.h"
#include "codec/group_coder_shared.h"
#include "codec/group_decoder.h"
#include "codec/group_encoder.h"
#include "codec/mcs_file.h"
#include "codec/packet.h"
#include "codec/stream_decoder.h"
#include "codec/stream_encoder.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/angle.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/resample.h"
#include "motion/synthetic.h"
#include "tests/codec/rate_bucket.h"

namespace mocast::codec {
namespace {

using ::testing::HasSubstr;

motion::Clip BundledClip(const char* name = "cmu-max_131_01.bvh") {
  return motion::ReadBvhFile(std::string(MOCAST_TEST_DATA_DIR) + "/" + name)
      .value();
}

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
  StreamHeader header;
  std::vector<Packet> packets;
  motion::FrameMatrix reconstruction;  // frames x channels
  std::string warning;
  double bps = 0;
};

Encoded Encode(const motion::Clip& clip, const EncoderConfig& config) {
  auto encoder =
      StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config).value();
  Encoded e;
  e.header = encoder->header();
  e.reconstruction.setZero(clip.num_frames(), clip.num_channels());
  std::vector<EncodedPacket> out;
  auto take = [&] {
    for (EncodedPacket& p : out) {
      e.reconstruction.middleRows(p.packet.first_frame, p.packet.num_frames) =
          p.reconstruction;
      e.packets.push_back(std::move(p.packet));
    }
    out.clear();
  };
  for (int f = 0; f < clip.num_frames(); ++f) {
    EXPECT_TRUE(encoder
                    ->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                      clip.num_channels()),
                             &out)
                    .ok());
    take();
  }
  encoder->Flush(&out);
  take();
  e.warning = encoder->rate_warning();
  e.bps = encoder->measured_bps();
  return e;
}

// Decodes packets [first, end) with a fresh decoder; rows of frames before
// the first packet's frame stay zero.
motion::FrameMatrix Decode(const Encoded& e, GroupMask groups = kAllGroups,
                           size_t first = 0) {
  auto decoder = StreamDecoder::Create(e.header, groups).value();
  motion::FrameMatrix all = motion::FrameMatrix::Zero(e.reconstruction.rows(),
                                                      e.reconstruction.cols());
  motion::FrameMatrix frames;
  for (size_t i = first; i < e.packets.size(); ++i) {
    std::string bytes = e.packets[i].bytes;
    if (groups != kAllGroups)
      bytes = SelectGroups(AsBytes(bytes), groups).value();
    absl::Status s = decoder->Decode(AsBytes(bytes), &frames);
    EXPECT_TRUE(s.ok()) << s << " packet " << i;
    if (!s.ok()) break;
    all.middleRows(e.packets[i].first_frame, frames.rows()) = frames;
  }
  return all;
}

bool BitEqual(const motion::FrameMatrix& a, const motion::FrameMatrix& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

EncoderConfig Config(CodecMode mode, double bps) {
  EncoderConfig c;
  c.mode = mode;
  c.target_bps = bps;
  return c;
}

TEST(StreamCodecTest, DecoderEqualsEncoderReconstructionInEveryMode) {
  const motion::Clip clip = BundledClip();
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    for (double bps : {1000.0, 16000.0}) {
      const Encoded e = Encode(clip, Config(mode, bps));
      EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction))
          << CodecModeName(mode) << " " << bps;
    }
  }
}

TEST(StreamCodecTest, DeterministicOnEveryDevelopmentClip) {
  const std::vector<std::string> clips = DevelopmentClips();
  if (clips.empty()) GTEST_SKIP() << MOCAST_DEV_BVH_DIR " is absent";
  for (const std::string& path : clips) {
    const motion::Clip clip = motion::ReadBvhFile(path).value();
    for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
      // With the reference pose `mocast encode` gives (the rest pose is the
      // bundled clips' tests').
      EncoderConfig config = Config(mode, 8000);
      config.reference_pose = FirstFrameReference(clip);
      const Encoded e = Encode(clip, config);
      EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction))
          << path << " " << CodecModeName(mode);
      // Encoding twice gives the same bytes.
      const Encoded again = Encode(clip, config);
      ASSERT_EQ(again.packets.size(), e.packets.size());
      for (size_t i = 0; i < e.packets.size(); ++i) {
        ASSERT_EQ(again.packets[i].bytes, e.packets[i].bytes) << path;
      }
    }
  }
}

void ExpectFloat32BitForBit(const motion::Clip& clip,
                            const motion::FrameMatrix& decoded) {
  ASSERT_EQ(decoded.rows(), clip.num_frames());
  for (int f = 0; f < clip.num_frames(); ++f) {
    for (int c = 0; c < clip.num_channels(); ++c) {
      const float want = static_cast<float>(clip.frames(f, c));
      const float got = static_cast<float>(decoded(f, c));
      ASSERT_EQ(std::memcmp(&want, &got, sizeof(float)), 0)
          << "frame " << f << " channel " << c;
    }
  }
}

// Every development clip back bit for bit (cmu_01_01 failed to decode
// before lossless intra payloads kept at least a byte: see
// AnIntraPayloadOfZerosIsSent).
TEST(StreamCodecTest, LosslessOnEveryDevelopmentClip) {
  const std::vector<std::string> clips = DevelopmentClips();
  if (clips.empty()) GTEST_SKIP() << MOCAST_DEV_BVH_DIR " is absent";
  for (const std::string& path : clips) {
    SCOPED_TRACE(path);
    const motion::Clip clip = motion::ReadBvhFile(path).value();
    ExpectFloat32BitForBit(
        clip, Decode(Encode(clip, Config(CodecMode::kLossless, 0))));
  }
}

TEST(StreamCodecTest, LosslessReturnsFloat32BitForBit) {
  const motion::Clip clip = BundledClip("cmu-daz_16_36.bvh");
  const Encoded e = Encode(clip, Config(CodecMode::kLossless, 0));
  ExpectFloat32BitForBit(clip, Decode(e));
  // Rate targets of a group's, and the stream's length, are no business of
  // the lossless mode: nothing is dropped to meet them.
  EncoderConfig targets = Config(CodecMode::kLossless, 0);
  for (double& t : targets.group_target_bps) t = 100;
  targets.total_frames = clip.num_frames();
  ExpectFloat32BitForBit(clip, Decode(Encode(clip, targets)));
  // Special values survive too: -0, denormals, huge values.
  motion::Clip odd = clip;
  odd.frames.row(3).setConstant(-0.0);
  odd.frames(4, 0) = 1e-40;
  odd.frames(5, 1) = -3e38;
  const Encoded o = Encode(odd, Config(CodecMode::kLossless, 0));
  const motion::FrameMatrix d = Decode(o);
  EXPECT_TRUE(std::signbit(d(3, 0)));
  EXPECT_EQ(static_cast<float>(d(4, 0)), static_cast<float>(1e-40));
  EXPECT_EQ(static_cast<float>(d(5, 1)), -3e38f);
}

TEST(StreamCodecTest, SubsetOfGroupsDecodesThoseGroupsExactly) {
  const motion::Clip clip = BundledClip();
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    SCOPED_TRACE(CodecModeName(mode));
    const Encoded e = Encode(clip, Config(mode, 8000));
    const GroupMask mask = GroupBit(motion::JointGroup::kLeftArm) |
                           GroupBit(motion::JointGroup::kRightLeg);
    const motion::FrameMatrix part = Decode(e, mask);
    const motion::FrameMatrix full = Decode(e);
    for (int c = 0; c < clip.num_channels(); ++c) {
      const motion::JointGroup g = clip.skeleton.channel(c).group;
      if (HasGroup(mask, g)) {
        ASSERT_TRUE((part.col(c).array() == full.col(c).array()).all()) << c;
      } else {
        ASSERT_TRUE((part.col(c).array() == 0).all()) << c;
      }
    }
    // The subset packets are smaller.
    int64_t full_bytes = 0, part_bytes = 0;
    for (const Packet& p : e.packets) {
      full_bytes += p.bytes.size();
      part_bytes += SelectGroups(AsBytes(p.bytes), mask).value().size();
    }
    EXPECT_LT(part_bytes, full_bytes / 2);
  }
}

TEST(StreamCodecTest, DecoderCanStartAtAnyIntraPacket) {
  const motion::Clip clip = BundledClip();
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    const Encoded e = Encode(clip, Config(mode, 8000));
    int intras = 0;
    for (size_t i = 0; i < e.packets.size(); ++i) {
      if (!e.packets[i].intra) continue;
      ++intras;
      const motion::FrameMatrix late = Decode(e, kAllGroups, i);
      const int64_t from = e.packets[i].first_frame;
      ASSERT_TRUE((late.bottomRows(late.rows() - from).array() ==
                   e.reconstruction.bottomRows(late.rows() - from).array())
                      .all())
          << CodecModeName(mode) << " from packet " << i;
    }
    // 8.3 s at one intra frame per second.
    EXPECT_GE(intras, 8) << CodecModeName(mode);
  }
}

TEST(StreamCodecTest, InterPacketBeforeIntraIsFailedPrecondition) {
  const motion::Clip clip = BundledClip();
  const Encoded e = Encode(clip, Config(CodecMode::kLowDelay, 8000));
  auto decoder = StreamDecoder::Create(e.header).value();
  motion::FrameMatrix frames;
  ASSERT_FALSE(e.packets[5].intra);
  EXPECT_EQ(decoder->Decode(AsBytes(e.packets[5].bytes), &frames).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(decoder->Decode(AsBytes(e.packets[0].bytes), &frames).ok());
}

TEST(StreamCodecTest, IntraOnRequest) {
  const motion::Clip clip = BundledClip();
  auto encoder = StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz,
                                       Config(CodecMode::kLowDelay, 8000))
                     .value();
  std::vector<EncodedPacket> out;
  for (int f = 0; f < 40; ++f) {
    if (f == 17) encoder->RequestIntra();
    ASSERT_TRUE(encoder
                    ->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                      clip.num_channels()),
                             &out)
                    .ok());
  }
  for (int f = 0; f < 40; ++f) {
    EXPECT_EQ(out[f].packet.intra, f == 0 || f == 17) << f;
  }
}

// Intra packets at a configured interval, in every mode, re-phased by a
// request: the bundled clip at 120 Hz with intra frames every 0.5 s (low
// delay, lossless: one packet per frame) or 1 s (block mode, 0.5 s blocks
// of 60 frames), an intra frame requested before frame 200. The next intra
// packet after a request comes one interval after it.
TEST(StreamCodecTest, IntraPacketsComeAtTheIntervalAndOnRequest) {
  const motion::Clip clip = BundledClip();
  ASSERT_EQ(clip.sample_rate_hz, 120);
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    SCOPED_TRACE(CodecModeName(mode));
    EncoderConfig config = Config(mode, 8000);
    const bool block = mode == CodecMode::kBlock;
    config.intra_interval_s = block ? 1.0 : 0.5;
    auto encoder =
        StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config)
            .value();
    std::vector<EncodedPacket> out;
    for (int f = 0; f < clip.num_frames(); ++f) {
      if (f == 200) encoder->RequestIntra();
      ASSERT_TRUE(
          encoder
              ->Encode(absl::Span<const double>(clip.frames.row(f).data(),
                                                clip.num_channels()),
                       &out)
              .ok());
    }
    encoder->Flush(&out);
    std::vector<int64_t> intra;
    for (const EncodedPacket& p : out) {
      if (p.packet.intra) intra.push_back(p.packet.first_frame);
    }
    // Low delay and lossless: every 60 frames, then frame 200 and every
    // 60 after it. Block mode: every 120 frames, then the block the
    // request fell in (frames 180 to 239) and every 120 after it.
    std::vector<int64_t> expected =
        block ? std::vector<int64_t>{0, 120, 180}
              : std::vector<int64_t>{0, 60, 120, 180, 200};
    const int64_t interval = block ? 120 : 60;
    for (int64_t f = expected.back() + interval; f < clip.num_frames();
         f += interval) {
      expected.push_back(f);
    }
    EXPECT_EQ(intra, expected);
  }
}

// The rate promise (rate_bucket.h): the bucket's bound over every interval,
// and the mean after the first S seconds within 5 % of the target (a live
// stream, its length unknown: within 5 % over 30 s, so a shorter one only
// within 5 % plus the bucket's aim, S / 2 over its length after S).
void ExpectRateAccuracy(const motion::Clip& clip, const EncoderConfig& config,
                        bool mean = true) {
  const CodecMode mode = config.mode;
  const double target = config.target_bps;
  const Encoded e = Encode(clip, config);
  ASSERT_TRUE(e.warning.empty()) << e.warning;
  const double fs = clip.sample_rate_hz;
  const double s = config.rate_buffer_s;
  EXPECT_LE(BucketExcessBits(e.packets, fs, target, s), kBucketSlackBits)
      << CodecModeName(mode) << " target " << target;
  const double rest_s = clip.duration_s() - s;
  const double band =
      config.total_frames > 0 || rest_s >= 30 ? 0.05 : 0.05 + 0.5 * s / rest_s;
  if (mean) {
    EXPECT_NEAR(MeanAfter(e.packets, fs, clip.num_frames(), s), target,
                band * target)
        << CodecModeName(mode) << " target " << target;
  }
}

void ExpectRateAccuracy(const motion::Clip& clip, CodecMode mode, double target,
                        bool mean = true) {
  ExpectRateAccuracy(clip, Config(mode, target), mean);
}

TEST(StreamCodecTest, RateLandsOnTargetLowDelay) {
  motion::SyntheticSource source(motion::MotionType::kDance, 3);
  const motion::Clip synthetic = source.Generate(30 * 40);
  const motion::Clip real = BundledClip();
  for (double target : {500.0, 2000.0, 8000.0, 32000.0}) {
    ExpectRateAccuracy(synthetic, CodecMode::kLowDelay, target);
  }
  for (double target : {2000.0, 8000.0, 32000.0, 64000.0}) {
    ExpectRateAccuracy(real, CodecMode::kLowDelay, target);
  }
}

// A file's length is known before its first frame (EncoderConfig::
// total_frames, as mocast encode sets it): low-delay mode then lands the mean
// after the first S seconds of a clip of a few seconds (the loop pays its
// debt back over what is left).
TEST(StreamCodecTest, AKnownLengthLandsTheMeanOfAShortClip) {
  const motion::Clip bundled = BundledClip();
  for (double rate : {30.0, 120.0}) {
    motion::Clip clip = motion::Resample(bundled, rate).value();
    const int frames =
        static_cast<int>(std::lround((rate == 30 ? 4.1 : 4.4) * rate));
    clip.frames = clip.frames.topRows(frames).eval();
    for (double target : {1500.0, 3000.0, 12000.0}) {
      SCOPED_TRACE(absl::StrCat(rate, " Hz, ", frames, " frames"));
      EncoderConfig config = Config(CodecMode::kLowDelay, target);
      config.total_frames = clip.num_frames();
      config.intra_interval_s = 0;  // as mocast encode codes a file
      ExpectRateAccuracy(clip, config);
    }
  }
}

// At 24 Hz a second has fewer packets to turn around in, and at a few
// hundred bit/s an intra packet is half a second's bits. Without the speed
// limit of the index giving way, the bundled clip at 24 Hz had a second 26 %
// over at 500 bit/s and one 30 % under at 750; without the cap on predicted
// packets (coded coarser, or not sent), at 30 Hz one 31 % over at 500 and
// one 26 % over at 750.
TEST(StreamCodecTest, RateLandsOnTargetLowDelayAtLowRates) {
  for (double rate : {24.0, 30.0}) {
    const motion::Clip clip = motion::Resample(BundledClip(), rate).value();
    for (double target : {500.0, 750.0}) {
      SCOPED_TRACE(absl::StrCat(rate, " Hz"));
      ExpectRateAccuracy(clip, CodecMode::kLowDelay, target);
      const Encoded e = Encode(clip, Config(CodecMode::kLowDelay, target));
      EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction)) << target;
    }
  }
}

// Block mode too: the mean and every second. The bundled clip ends in a
// second of almost no motion, which needs a quantizer 20 to 40 index units
// finer than the rest to spend its bits (the block search used to reach 15).
TEST(StreamCodecTest, RateLandsOnTargetBlock) {
  motion::SyntheticSource source(motion::MotionType::kDance, 3);
  const motion::Clip synthetic = source.Generate(30 * 40);
  for (double target : {500.0, 2000.0, 8000.0, 32000.0}) {
    ExpectRateAccuracy(synthetic, CodecMode::kBlock, target);
  }
  const motion::Clip real = motion::Resample(BundledClip(), 30).value();
  for (double target : {2000.0, 3000.0, 8000.0, 32000.0}) {
    ExpectRateAccuracy(real, CodecMode::kBlock, target);
  }
}

// Block mode cuts every calendar second into the fewest blocks of at most
// 0.5 s, of lengths that differ by at most one, so that no block straddles
// two seconds. With fixed 12-frame blocks at 25 Hz one second in twelve held
// three block starts and spent 40 to 50 % over the target.
TEST(StreamCodecTest, BlocksNeverStraddleASecond) {
  const motion::Clip bundled = BundledClip();
  struct Case {
    double rate;
    int longest;     // header().block_frames
    int per_second;  // blocks in a whole second
  };
  for (const Case c : {Case{25, 9, 3}, Case{29.97, 10, 3}, Case{30, 15, 2},
                       Case{24, 12, 2}, Case{120, 60, 2}, Case{7, 4, 2}}) {
    SCOPED_TRACE(c.rate);
    const motion::Clip clip = motion::Resample(bundled, c.rate).value();
    const Encoded e = Encode(clip, Config(CodecMode::kBlock, 4000));
    EXPECT_EQ(e.header.block_frames, c.longest);
    ASSERT_FALSE(e.packets.empty());
    std::map<int64_t, std::vector<int>> seconds;  // block lengths
    int64_t next = 0;
    for (const Packet& p : e.packets) {
      EXPECT_EQ(p.first_frame, next);
      next = p.first_frame + p.num_frames;
      EXPECT_LE(p.num_frames, c.longest);
      const auto second = [&](int64_t frame) {
        return static_cast<int64_t>(std::floor(frame / c.rate + 1e-9));
      };
      EXPECT_EQ(second(p.first_frame), second(next - 1))
          << "frames " << p.first_frame << ".." << next - 1;
      seconds[second(p.first_frame)].push_back(p.num_frames);
    }
    EXPECT_EQ(next, clip.num_frames());
    // Whole seconds (the last may be cut by the end of the clip).
    for (auto it = seconds.begin(); std::next(it) != seconds.end(); ++it) {
      const std::vector<int>& lengths = it->second;
      EXPECT_EQ(static_cast<int>(lengths.size()), c.per_second)
          << "second " << it->first;
      EXPECT_LE(*std::max_element(lengths.begin(), lengths.end()) -
                    *std::min_element(lengths.begin(), lengths.end()),
                1)
          << "second " << it->first;
    }
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
  }
  // Blocks over a second are not cut.
  EncoderConfig two_seconds = Config(CodecMode::kBlock, 4000);
  two_seconds.block_duration_s = 2;
  const Encoded e = Encode(bundled, two_seconds);
  EXPECT_EQ(e.header.block_frames, 240);
  EXPECT_EQ(e.packets[0].num_frames, 240);
}

TEST(StreamCodecTest, RateLandsOnTargetBlockAtAnOddRate) {
  const motion::Clip clip = motion::Resample(BundledClip(), 25).value();
  for (double target : {2000.0, 8000.0}) {
    ExpectRateAccuracy(clip, CodecMode::kBlock, target);
  }
}

// A jump in the input (here the clip played twice: its last frame followed
// by its first) costs one frame many bits; the rate control pays for it
// without wrecking the rest of that second, so the clip played twice is
// coded about as well as once.
TEST(StreamCodecTest, AJumpInTheMotionDoesNotWreckItsSecond) {
  const motion::Clip once = BundledClip();
  motion::Clip twice = once;
  twice.frames.resize(2 * once.num_frames(), once.num_channels());
  twice.frames << once.frames, once.frames;
  auto mse = [](const motion::Clip& clip) {
    const Encoded e = Encode(clip, Config(CodecMode::kLowDelay, 16000));
    return (clip.frames - e.reconstruction).array().square().mean();
  };
  const double single = mse(once);
  const double looped = mse(twice);
  // Measured: 0.94x; with the quantizer slammed to the coarsest for the rest
  // of the jump's second, 2.5x.
  EXPECT_LT(looped, 1.5 * single) << looped << " vs " << single;
}

// The mean after the first second from a stream's packets, in bit/s.
double MeanAfterFirstSecond(const Encoded& e, double sample_rate_hz,
                            int64_t frames) {
  const int64_t first = static_cast<int64_t>(std::ceil(sample_rate_hz));
  double bits = 0;
  for (const Packet& p : e.packets) {
    if (p.first_frame >= first) bits += 8.0 * p.bytes.size();
  }
  return bits * sample_rate_hz / static_cast<double>(frames - first);
}

// The numbers of a report of the rate's reach: the seconds and rate of the
// window at the edge, and the rate reached.
struct ReachNumbers {
  double window_s = -1;
  double window_bps = -1;
  double reached_bps = -1;
};
ReachNumbers ParseReach(const std::string& warning) {
  ReachNumbers n;
  const size_t open = warning.find(" quantizer (");
  const size_t reach = warning.find("reaching about ");
  if (open == std::string::npos || reach == std::string::npos) return n;
  const size_t spent = warning.find(" s at it spent ", open);
  if (spent == std::string::npos) return n;
  n.window_s = std::atof(warning.c_str() + open + 12);
  n.window_bps = std::atof(warning.c_str() + spent + 15);
  n.reached_bps = std::atof(warning.c_str() + reach + 15);
  return n;
}

TEST(StreamCodecTest, UnreachableTargetIsReportedOnce) {
  const motion::Clip clip = BundledClip();
  const Encoded e = Encode(clip, Config(CodecMode::kLowDelay, 20));
  EXPECT_THAT(e.warning, HasSubstr("target 20 bit/s is below"));
  EXPECT_THAT(e.warning, HasSubstr("reaching about"));
  EXPECT_EQ(e.warning.find("target", 1), std::string::npos) << e.warning;
  EXPECT_GT(e.bps, 20);
  // The numbers said are the stream's: the rate reached is the mean after
  // the first second, and the window at the coarsest quantizer spent over
  // the target.
  const ReachNumbers n = ParseReach(e.warning);
  const double mean =
      MeanAfterFirstSecond(e, clip.sample_rate_hz, clip.num_frames());
  EXPECT_NEAR(n.reached_bps, mean, 1.0) << e.warning;
  EXPECT_GT(n.window_bps, 1.05 * 20) << e.warning;
  EXPECT_GE(n.window_s, 0.5) << e.warning;
  EXPECT_LE(n.window_s, 2.0) << e.warning;
  const Encoded ok = Encode(clip, Config(CodecMode::kLowDelay, 16000));
  EXPECT_TRUE(ok.warning.empty());
}

// The bundled cmu-daz_16_36 at 30 Hz looped `times` times (1.6 s each):
// its hands barely move.
motion::Clip StillHandClip(int times = 8) {
  const motion::Clip once =
      motion::Resample(BundledClip("cmu-daz_16_36.bvh"), 30).value();
  motion::Clip clip = once;
  clip.frames.resize(times * once.num_frames(), once.num_channels());
  for (int k = 0; k < times; ++k) {
    clip.frames.middleRows(k * once.num_frames(), once.num_frames()) =
        once.frames;
  }
  return clip;
}

// The bundled clip resampled to `rate` and cut to `seconds`.
motion::Clip BundledClipCut(double rate, double seconds) {
  motion::Clip clip = motion::Resample(BundledClip(), rate).value();
  clip.frames.conservativeResize(static_cast<int>(rate * seconds),
                                 clip.num_channels());
  return clip;
}

// The mean rate of the packets that start after the first second, in bit/s
// (what the rate promise is about).
double MeanAfterFirstSecond(const Encoded& e, const motion::Clip& clip) {
  double bits = 0;
  for (const Packet& p : e.packets) {
    if (p.first_frame >= clip.sample_rate_hz) bits += p.bytes.size() * 8.0;
  }
  return bits / (clip.duration_s() - 1);
}

// The mean after the first S = 2 s (the default buffer), in bit/s: what the
// rate promise is about.
double MeanAfterBuffer(const Encoded& e, const motion::Clip& clip) {
  return MeanAfter(e.packets, clip.sample_rate_hz, clip.num_frames(), 2.0);
}

// What a group's target counts: its payload and a length byte (the
// packets' masks and flags, 2 to 3 bytes an intra packet, are the
// stream's). Expects the group's bucket bound over every interval, and its
// mean after the first S seconds within 5 % of `target`.
void ExpectGroupOnTarget(const Encoded& e, const motion::Clip& clip,
                         motion::JointGroup group, double target,
                         double buffer_s = 2.0) {
  const PacketBits bits = [group](const Packet& p) {
    const PacketView view = ParsePacket(AsBytes(p.bytes)).value();
    const size_t n = view.payloads[static_cast<int>(group)].size();
    return n > 0 ? 8.0 * (n + 1) : 0.0;
  };
  const double fs = clip.sample_rate_hz;
  EXPECT_LE(BucketExcessBits(e.packets, fs, target, buffer_s, bits),
            kBucketSlackBits);
  if (clip.duration_s() >= 2 * buffer_s) {
    EXPECT_NEAR(MeanAfter(e.packets, fs, clip.num_frames(), buffer_s, bits),
                target, 0.05 * target);
  }
}

// `group` alone, in low-delay mode at its own target, the length known.
EncoderConfig GroupAloneConfig(const motion::Clip& clip,
                               motion::JointGroup group, double target) {
  EncoderConfig c;
  c.mode = CodecMode::kLowDelay;
  c.group_target_bps[static_cast<int>(group)] = target;
  c.groups = GroupBit(group);
  c.total_frames = clip.num_frames();
  return c;
}

// A hand that barely moves spends next to nothing on predicted frames at
// any quantizer: its intra packets are most of its bits, so a target above
// what they take at the finest quantizer is reported. The low-delay bit
// model counted every channel of the group in its bits per channel-sample,
// so it assumed the bits double every 6 index units finer, inflated itself
// whenever the index moved finer and held the hand at a coarse quantizer:
// the bundled cmu-daz_16_36 looped 8 times at 30 Hz, left hand at 1000
// bit/s, spent 324 bit/s without a report (now 505, reported; the finest
// quantizer spends about 496).
TEST(StreamCodecTest, AStillGroupAtItsOwnTargetReachesTheFinestQuantizer) {
  const motion::Clip clip = StillHandClip();
  const motion::JointGroup hand = motion::JointGroup::kLeftHand;
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    SCOPED_TRACE(CodecModeName(mode));
    EncoderConfig c;
    c.mode = mode;
    c.group_target_bps[static_cast<int>(hand)] = 1000;
    c.groups = GroupBit(hand);
    const Encoded e = Encode(clip, c);
    EXPECT_THAT(e.warning, HasSubstr("is above what group left_hand needs at "
                                     "the finest quantizer"));
    EXPECT_GT(e.bps, 450);
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
  }
}

// The same hand at a target it can reach: held there, not left coarse. Its
// predicted packets send nothing at any quantizer; the low-delay model of
// them grew with every index unit finer all the same, so the hand was held
// far under its target (RateController::SetSparseRescale: here 150 and 200
// bit/s ended 12 and 30 % under). Still left: nearer the hand's reach
// (about 496 bit/s) it ends under by more than 5 % (bench/codec_probe on
// the clip looped 8 times, then resampled: 300 bit/s -5.6 %, 400 -8.8 %;
// -30 % and -33 % before).
TEST(StreamCodecTest, AStillGroupLandsOnATargetWithinItsReach) {
  const motion::Clip clip = StillHandClip();
  const motion::JointGroup hand = motion::JointGroup::kLeftHand;
  for (double target : {150.0, 200.0}) {
    SCOPED_TRACE(target);
    const Encoded e = Encode(clip, GroupAloneConfig(clip, hand, target));
    EXPECT_TRUE(e.warning.empty()) << e.warning;
    ExpectGroupOnTarget(e, clip, hand, target);
  }
}

// At the finest quantizer float32 input has only so many bits to send: a
// target above that is reported like one below the coarsest.
TEST(StreamCodecTest, TargetAboveTheFinestQuantizerIsReported) {
  const motion::Clip clip = motion::Resample(BundledClip(), 30).value();
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    const Encoded e = Encode(clip, Config(mode, 200000));
    EXPECT_THAT(e.warning, HasSubstr("target 200000 bit/s is above"))
        << CodecModeName(mode);
    EXPECT_THAT(e.warning, HasSubstr("finest quantizer ("));
    const ReachNumbers n = ParseReach(e.warning);
    EXPECT_GT(n.window_bps, 0) << e.warning;
    EXPECT_LT(n.window_bps, 0.95 * 200000) << e.warning;
    EXPECT_NEAR(n.reached_bps,
                MeanAfterFirstSecond(e, clip.sample_rate_hz, clip.num_frames()),
                1.0)
        << e.warning;
    EXPECT_LT(e.bps, 0.95 * 200000);
  }
}

// A clip under 2 s: its only window of the rate's reach, from 1 s to its
// end, is shorter than the 1 s that windows are otherwise judged from, so
// the end of the stream judges it (before, cmu-daz_16_36 at 30 Hz and 64
// kbit/s spent 45.6 kbit/s after its first second without a report).
TEST(StreamCodecTest, TargetOutOfReachIsReportedForAClipUnderTwoSeconds) {
  const motion::Clip clip =
      motion::Resample(BundledClip("cmu-daz_16_36.bvh"), 30).value();
  ASSERT_LT(clip.num_frames(), 60);
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    SCOPED_TRACE(CodecModeName(mode));
    EncoderConfig config = Config(mode, 64000);
    config.total_frames = clip.num_frames();
    const Encoded e = Encode(clip, config);
    EXPECT_THAT(e.warning, HasSubstr("target 64000 bit/s is above"));
    EXPECT_LT(e.bps, 0.95 * 64000);
    // Within reach, no report.
    EXPECT_TRUE(Encode(clip, Config(mode, 8000)).warning.empty());
  }
}

// A hand that barely moves, at a target four times what it needs at the
// finest quantizer (about 500 bit/s), on a clip of 3.2 s: the index walks
// to the finest within its first 2 s window but not soon enough for the
// window's mean index to be 4 units or less, and the clip ends 0.2 s into
// the next window, too short to judge; so a window now also opens at every
// odd second (before, 774.5 bit/s after the first second, the packets'
// bytes, and nothing said).
TEST(StreamCodecTest, TargetAboveAGroupsReachIsReportedOnAShortClip) {
  const motion::Clip clip = StillHandClip(2);
  const motion::JointGroup hand = motion::JointGroup::kLeftHand;
  const Encoded e = Encode(clip, GroupAloneConfig(clip, hand, 2000));
  EXPECT_THAT(e.warning,
              HasSubstr("target 2000 bit/s is above what group left_hand "
                        "needs at the finest quantizer"));
  EXPECT_LT(MeanAfterFirstSecond(e, clip), 0.95 * 2000);
}

// Near the coarsest quantizer's reach (the bundled clip cut to 2.8 to 7.6 s
// at 24 to 30 Hz and 175 to 275 bit/s), a report is given exactly when the
// promise failed (the bucket, or a mean after the first S seconds off by
// over 5 %, on clips under 2 S after the first second); far below the reach
// (100 bit/s) the coarsest quantizer's.
TEST(StreamCodecTest, AReportOfReachStandsOnlyIfTheMeanMissed) {
  struct Case {
    double rate, seconds, target;
    bool reported;
  };
  for (const Case c : {Case{24, 2.8, 175, false}, Case{30, 5.8, 175, false},
                       Case{30, 6.7, 200, false}, Case{24, 4.0, 175, false},
                       Case{24, 7.6, 250, false}, Case{24, 7.6, 275, false},
                       Case{25, 7.6, 250, false}, Case{25, 7.6, 275, false},
                       Case{30, 7.6, 250, false}, Case{30, 7.6, 275, false},
                       Case{25, 3.7, 275, false}, Case{30, 3.7, 250, false},
                       Case{24, 4.0, 100, true}, Case{30, 5.8, 100, true}}) {
    SCOPED_TRACE(absl::StrCat(c.rate, " Hz, ", c.seconds, " s, ", c.target));
    const motion::Clip clip = BundledClipCut(c.rate, c.seconds);
    EncoderConfig config = Config(CodecMode::kLowDelay, c.target);
    config.total_frames = clip.num_frames();
    const Encoded e = Encode(clip, config);
    const double mean = MeanAfterBuffer(e, clip);
    // The promise: the bucket, and the mean after S = 2 s where it is judged
    // (over at least 2 s).
    const bool kept =
        BucketExcessBits(e.packets, c.rate, c.target, 2.0) <=
            kBucketSlackBits &&
        std::abs((c.seconds < 4 ? MeanAfterFirstSecond(e, clip) : mean) /
                     c.target -
                 1) <= 0.05;
    EXPECT_EQ(e.warning.empty(), kept) << e.warning << " mean " << mean;
    if (c.reported) {
      EXPECT_THAT(e.warning, HasSubstr("is below what this skeleton needs"));
    }
  }
}

// `clip` with frame `at` held for `seconds` more (a held pose, a paused
// source): its copies follow it.
motion::Clip HoldFrame(const motion::Clip& clip, int at, double seconds) {
  const int held = static_cast<int>(std::lround(seconds * clip.sample_rate_hz));
  motion::Clip out = clip;
  out.frames.resize(clip.num_frames() + held, clip.num_channels());
  out.frames.topRows(at + 1) = clip.frames.topRows(at + 1);
  out.frames.middleRows(at + 1, held) = clip.frames.row(at).replicate(held, 1);
  out.frames.bottomRows(clip.num_frames() - at - 1) =
      clip.frames.bottomRows(clip.num_frames() - at - 1);
  return out;
}

// A held pose, before the motion or in a pause: its predicted packets
// spend nothing at the index they are coded at, and the rate loop took
// that for a rate curve that spends nothing. cmu_01_01 with its first frame
// held 3 s at 1500 bit/s spent 1722 bit/s after the first second in low
// delay, 11 of 23 seconds over 25 %, with a false report of the coarsest
// quantizer's reach; the bundled clip so held, 2075 bit/s and 9 of 9 (its
// first frame the reference pose, as mocast encode and ingest give it; with
// no reference pose, a second of 3200 bits where the motion starts); block
// mode landed the mean but reported the finest quantizer's reach. Now the
// motion after the held pose spends the target, the bucket holds, and only
// the held pose's report may be given.
TEST(StreamCodecTest, AHeldPoseLeavesTheRateOfTheMotionAlone) {
  const motion::Clip bundled = BundledClip();
  for (double rate : {30.0, 120.0}) {
    const motion::Clip clip = motion::Resample(bundled, rate).value();
    for (const int at : {0, static_cast<int>(4 * rate)}) {
      const motion::Clip held = HoldFrame(clip, at, 3.0);
      const int last_still = at + static_cast<int>(std::lround(3 * rate));
      for (const auto& [mode, reference] :
           {std::pair{CodecMode::kLowDelay, false},
            std::pair{CodecMode::kLowDelay, true},
            std::pair{CodecMode::kBlock, false},
            std::pair{CodecMode::kBlock, true}}) {
        SCOPED_TRACE(absl::StrCat(rate, " Hz, held at frame ", at, ", ",
                                  CodecModeName(mode),
                                  reference ? ", first frame reference" : ""));
        EncoderConfig config = Config(mode, 1500);
        config.total_frames = held.num_frames();
        if (reference) config.reference_pose = FirstFrameReference(held);
        const Encoded e = Encode(held, config);
        // The held frames cannot spend the target, and their underspend is
        // not paid back: the motion after them spends the target (within
        // 15 %: its own part of the clip, 4.3 to 8.3 s; measured 10.9 %
        // under at worst, 38 % over before the held pose's rules), and a
        // mean that misses is reported as the held pose's.
        if (!e.warning.empty()) {
          EXPECT_THAT(e.warning, HasSubstr("its input held still for"));
        }
        double motion_bits = 0;
        for (const Packet& p : e.packets) {
          if (p.first_frame > last_still) motion_bits += 8.0 * p.bytes.size();
        }
        const double motion_s =
            (held.num_frames() - last_still - 1) / held.sample_rate_hz;
        EXPECT_NEAR(motion_bits / motion_s, 1500, 0.15 * 1500);
        EXPECT_LE(BucketExcessBits(e.packets, rate, 1500, 2.0),
                  kBucketSlackBits);
        EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
      }
    }
  }
}

// At 24 Hz and 500 / 750 bit/s, the bundled clip with its first frame held
// 3 s: the bucket holds, and the mean after the first S seconds lands or is
// reported as the held pose's.
TEST(StreamCodecTest, AHeldPoseLandsTheMeanAtLowRates) {
  const motion::Clip clip =
      HoldFrame(motion::Resample(BundledClip(), 24).value(), 0, 3.0);
  for (double target : {500.0, 750.0}) {
    SCOPED_TRACE(target);
    EncoderConfig config = Config(CodecMode::kLowDelay, target);
    config.total_frames = clip.num_frames();
    config.reference_pose = FirstFrameReference(clip);
    const Encoded e = Encode(clip, config);
    const double mean = MeanAfterBuffer(e, clip);
    if (e.warning.empty()) {
      EXPECT_NEAR(mean, target, 0.05 * target);
    } else {
      EXPECT_THAT(e.warning, HasSubstr("its input held still for"));
      EXPECT_LT(mean, 0.95 * target);
    }
    EXPECT_LE(BucketExcessBits(e.packets, 24, target, 2.0), kBucketSlackBits);
  }
}

// Under a stream target a low-delay payload keeps its group's last step
// while the controller's index stays within kStepHold (2) units of it: its
// step change
// costs bits in every payload (at 1500 bit/s 9 to 14 % of them before).
// Without the hold, changes of 1 or 2 units were the most common
// (cmu_01_01 at 30 Hz and 1500 bit/s: 417 of 980 payloads). Here, without
// it: at 30 Hz 131 of 358 payloads kept their group's step and 146 changed
// by 1 or 2 units, at 120 Hz 1326 of 2066 and 639; with it 202 of 364 and
// 70, 1712 of 2101 and 217. The decoder follows.
TEST(StreamCodecTest, APayloadHoldsItsStepWhileTheIndexStaysNear) {
  for (const auto& [rate, bps] :
       {std::pair{30.0, 1500.0}, std::pair{120.0, 6000.0}}) {
    SCOPED_TRACE(absl::StrCat(rate, " Hz, ", bps, " bit/s"));
    const motion::Clip clip = motion::Resample(BundledClip(), rate).value();
    EncoderConfig config = Config(CodecMode::kLowDelay, bps);
    config.total_frames = clip.num_frames();
    config.reference_pose = FirstFrameReference(clip);
    const Encoded e = Encode(clip, config);
    std::map<int, int> changes;  // |change| -> payloads
    int payloads = 0;
    std::vector<double> recon(clip.num_channels());
    for (motion::JointGroup g : motion::kAllJointGroups) {
      GroupDecoder decoder(e.header, g);
      int last = -1;
      for (const Packet& p : e.packets) {
        const PacketView view = ParsePacket(AsBytes(p.bytes)).value();
        const auto payload = view.payloads[static_cast<int>(g)];
        ASSERT_TRUE(decoder.DecodeFrame(payload, p.intra, recon.data()).ok());
        if (payload.empty()) continue;  // the prediction, at no step
        if (!p.intra) {
          ++payloads;
          ++changes[std::abs(decoder.coded_step() - last)];
        }
        last = decoder.coded_step();
      }
    }
    std::printf(
        "  %d predicted payloads, %d at their group's last step, %d changed "
        "by 1 or 2 units\n",
        payloads, changes[0], changes[1] + changes[2]);
    EXPECT_GT(payloads, 300);
    EXPECT_GT(changes[0], 0.45 * payloads);
    EXPECT_LT(changes[1] + changes[2], 0.25 * payloads);
    EXPECT_TRUE(e.warning.empty()) << e.warning;
    EXPECT_NEAR(MeanAfterBuffer(e, clip), bps, 0.05 * bps);
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
  }
}

// A pose held for most of a clip: its seconds spend only intra packets at
// any quantizer, the mean after the first second cannot land, and the
// encoder says why.
TEST(StreamCodecTest, ATargetAHeldPoseCannotSpendIsReported) {
  const motion::Clip clip =
      HoldFrame(BundledClipCut(30, 3.0), 60, 5.0);  // 8 s, 5 of them held
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    SCOPED_TRACE(CodecModeName(mode));
    EncoderConfig config = Config(mode, 6000);
    config.total_frames = clip.num_frames();
    const Encoded e = Encode(clip, config);
    EXPECT_LT(MeanAfterFirstSecond(e, clip), 0.95 * 6000);
    EXPECT_THAT(e.warning, HasSubstr("its input held still for"));
  }
}

// A target just above what the finest quantizer spends (6 % over its mean
// after the first second), on clips of 2.6 to 2.9 s at 10 and 15 Hz: every
// 2 s window opens with an intra packet that lifts its bits over 95 % of the
// target, so no window says so, yet the mean after the first second ends 11
// to 13 % under (the bundled clip at 10 Hz cut to 2.9 s: 21288 bit/s for
// 24262, before the end of the stream judged the mean). Now reported.
TEST(StreamCodecTest, AMeanUnderTheTargetAtTheFinestQuantizerIsReported) {
  for (const auto& [rate, seconds] :
       {std::pair{10.0, 2.6}, std::pair{10.0, 2.9}, std::pair{15.0, 2.6}}) {
    SCOPED_TRACE(absl::StrCat(rate, " Hz, ", seconds, " s"));
    const motion::Clip clip = BundledClipCut(rate, seconds);
    EncoderConfig finest = Config(CodecMode::kLowDelay, 0);
    finest.fixed_step_index = 0;
    finest.total_frames = clip.num_frames();
    const double target =
        1.06 * MeanAfterFirstSecond(Encode(clip, finest), clip);
    EncoderConfig config = Config(CodecMode::kLowDelay, target);
    config.total_frames = clip.num_frames();
    const Encoded e = Encode(clip, config);
    EXPECT_LT(MeanAfterFirstSecond(e, clip), 0.95 * target);
    EXPECT_THAT(e.warning,
                HasSubstr("is above what this skeleton needs at the finest "
                          "quantizer"));
  }
}

// A group's packets obey a bucket of their own, as the stream's do
// (RateController::CapBits): the bundled cmu-daz_16_36 (1.6 s at 120 Hz)
// with its right leg alone at 500 bit/s.
TEST(StreamCodecTest, AGroupTargetIsCappedLikeTheStreams) {
  const motion::Clip clip = BundledClip("cmu-daz_16_36.bvh");
  const motion::JointGroup leg = motion::JointGroup::kRightLeg;
  const Encoded e = Encode(clip, GroupAloneConfig(clip, leg, 500));
  EXPECT_TRUE(e.warning.empty()) << e.warning;
  ExpectGroupOnTarget(e, clip, leg, 500);
  EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
}

// Block mode told the stream's length aims its blocks in the last S seconds
// at the bits that land the mean after the first S seconds (95 to 105 % of
// them): a short clip's mean lands.
TEST(StreamCodecTest, BlockModeToldTheLengthLandsAShortClipsMean) {
  const motion::Clip clip = BundledClipCut(30, 4.4);
  for (double target : {3000.0, 6000.0, 12000.0}) {
    SCOPED_TRACE(target);
    EncoderConfig config = Config(CodecMode::kBlock, target);
    config.total_frames = clip.num_frames();
    const Encoded e = Encode(clip, config);
    EXPECT_TRUE(e.warning.empty()) << e.warning;
    EXPECT_NEAR(MeanAfterBuffer(e, clip), target, 0.05 * target);
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
  }
}

// The low-delay predictor after levels of 0 (no news of the channel): the
// velocity term shrinks by kZeroLevelVelocityDamping each frame, so a run of
// them (a coarse step, a skipped packet) settles instead of extrapolating the
// last velocity without end (bitstream 5 drifted 10 units a frame here:
// 410 after 40 frames).
// The encoder's forward DST-I (folded by the basis's symmetry) against the
// orthonormal definition and against DstI, the reconstruction's: equal to
// rounding, at every block length up to 130 (a 0.5 s block at 240 Hz is
// 119), odd and even; DstI twice is the identity (DST-I is its own
// inverse).
TEST(DstTest, ForwardDstIEqualsTheDefinitionAndDstI) {
  DstBasis basis;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> value(-100, 100);
  for (int m = 1; m <= 130; ++m) {
    std::vector<double> x(m), fast(m), slow(m), back(m);
    for (double& v : x) v = value(rng);
    ForwardDstI(x.data(), fast.data(), m, &basis);
    DstI(x.data(), slow.data(), m, &basis);
    DstI(slow.data(), back.data(), m, &basis);
    double worst = 0, worst_definition = 0, worst_back = 0;
    for (int k = 0; k < m; ++k) {
      double definition = 0;
      for (int n = 0; n < m; ++n) {
        definition += std::sqrt(2.0 / (m + 1)) *
                      std::sin(std::numbers::pi * (k + 1) * (n + 1) / (m + 1)) *
                      x[n];
      }
      worst = std::max(worst, std::abs(fast[k] - slow[k]));
      worst_definition =
          std::max(worst_definition, std::abs(fast[k] - definition));
      worst_back = std::max(worst_back, std::abs(back[k] - x[k]));
    }
    EXPECT_LT(worst, 1e-10) << m;
    EXPECT_LT(worst_definition, 1e-10) << m;
    EXPECT_LT(worst_back, 1e-10) << m;
  }
}

TEST(PredictorTest, ARunOfZeroLevelsSettles) {
  ChannelHistory h;
  h.Commit(0, /*rotation=*/false);
  h.Commit(10, false);
  h.quiet = false;  // a residual came with the last frame: full velocity
  EXPECT_DOUBLE_EQ(h.Predict(false), 20);
  h.quiet = true;
  EXPECT_DOUBLE_EQ(h.Predict(false), 10 + 10 * kZeroLevelVelocityDamping);
  double r = 10;
  for (int f = 0; f < 40; ++f) {
    r = h.Predict(false);  // reconstruction = prediction + 0 steps
    h.Commit(r, false);
    h.quiet = true;
  }
  // 10 + 10 (d + d^2 + ...) = 40 at most for d = 0.75.
  EXPECT_LT(r, 40.0 + 1e-9);
  EXPECT_NEAR(h.Predict(false), r, 1e-3);
  // Rotations the same, across the wrap: from 170 at 10 degrees a frame.
  ChannelHistory a;
  a.Commit(160, true);
  a.Commit(170, true);
  a.quiet = true;
  EXPECT_DOUBLE_EQ(a.Predict(true), motion::WrapAngle(177.5));
  a.Commit(177.5, true);
  EXPECT_DOUBLE_EQ(a.Predict(true), motion::WrapAngle(177.5 + 5.625));
}

// JointBasis tracks the eigenvectors of the decayed covariance of the
// residuals: the identity without history; orthonormal; V^T C V is A,
// whose diagonal orders the columns (largest first) and whose off-diagonal
// the rotations keep small.
TEST(JointBasisTest, TracksTheEigenvectorsOfTheResidualCovariance) {
  JointBasis b;
  std::array<double, 9> v = b.Basis();
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(v[3 * r + k], r == k ? 1.0 : 0.0);
  }
  // Residuals mostly along (1, 1, 1): the first column turns to that axis.
  for (int f = 0; f < 20; ++f) {
    const double s = f % 2 ? 3.0 : -2.0, t = f % 3 ? 0.01 : -0.02;
    const double r[3] = {s, s + t, s - t};
    b.Add(r);
  }
  v = b.Basis();
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(std::abs(v[3 * r]), 1 / std::sqrt(3.0), 0.01) << r;
  }
  // Random correlated residuals (C accumulated here as JointBasis does).
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  JointBasis random;
  double c[3][3] = {};
  for (int f = 0; f < 50; ++f) {
    const double x = normal(rng), y = normal(rng), z = normal(rng);
    const double r[3] = {2 * x + y, x - 0.5 * z, 0.3 * y + z};
    random.Add(r);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        c[i][j] = kJointCovarianceDecay * c[i][j] + r[i] * r[j];
      }
    }
  }
  v = random.Basis();
  double q[3][3] = {}, dot[3][3] = {};
  for (int k = 0; k < 3; ++k) {
    for (int l = 0; l < 3; ++l) {
      for (int i = 0; i < 3; ++i) {
        dot[k][l] += v[3 * i + k] * v[3 * i + l];
        for (int j = 0; j < 3; ++j) {
          q[k][l] += v[3 * i + k] * c[i][j] * v[3 * j + l];
        }
      }
      EXPECT_NEAR(dot[k][l], k == l ? 1.0 : 0.0, 1e-12) << k << " " << l;
    }
  }
  EXPECT_GE(q[0][0], q[1][1]);
  EXPECT_GE(q[1][1], q[2][2]);
  for (int k = 0; k < 3; ++k) {
    for (int l = k + 1; l < 3; ++l) {
      // Channel correlations here: up to 0.9.
      EXPECT_LT(std::abs(q[k][l]), 0.2 * std::sqrt(q[k][k] * q[l][l]))
          << k << " " << l;
    }
  }
  // Components and back: the identity.
  const double u[3] = {0.3, -2.0, 5.5};
  double z[3], w[3];
  ToComponents(v, u, z);
  FromComponents(v, z, w);
  for (int r = 0; r < 3; ++r) EXPECT_NEAR(w[r], u[r], 1e-12);
}

// The stream header of `clip` coded in `mode` at the fixed quantizer
// `index`, for tests of the group coders alone.
StreamHeader FixedStepHeader(const motion::Clip& clip, CodecMode mode,
                             int index) {
  EncoderConfig config = Config(mode, 0);
  config.fixed_step_index = index;
  return StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config)
      .value()
      ->header();
}

// A joint's three rotation channels are coded along axes of their motion:
// low delay along the principal axes of their past residuals, block mode
// along the axis of the block's net turn. A joint turning about the axis
// (1, 1, 1), its three angles moving as one, costs its group far less than
// three angles moving alike but independently: low delay 0.60x (0.89x
// channel by channel, where the three levels' magnitudes only share
// contexts), block 0.47x (0.87x channel by channel).
// Byte trimming (group_encoder.cc): a low-delay payload is paid in whole
// bytes; a level that just missed the dead zone is stepped towards zero
// when that ends its payload a byte shorter for little error, and one the
// dead zone rounded down is stepped back up when the bits fit the bytes. Every
// group of the bundled clip at 30 Hz, a fixed step of 1 degree, an intra frame
// every second, coded with the trim and without it: the decoder follows either
// bit for bit, and the trim saves bytes for an error the bytes pay for.
TEST(GroupEncoderTest, AByteTrimEndsPayloadsShorterForLittleError) {
  const motion::Clip clip = motion::Resample(BundledClip(), 30).value();
  const int index = IndexForStep(1.0);
  const StreamHeader header =
      FixedStepHeader(clip, CodecMode::kLowDelay, index);
  struct Cost {
    double bytes = 0;
    double payloads = 0;
    double squared_steps = 0;  // squared error, in squared steps
  };
  auto code = [&](bool trim) {
    Cost cost;
    std::vector<double> recon(clip.num_channels()),
        decoded(clip.num_channels());
    std::string payload;
    for (motion::JointGroup g : motion::kAllJointGroups) {
      GroupEncoder encoder(header, g);
      GroupDecoder decoder(header, g);
      encoder.set_byte_trim(trim);
      const GroupLayout& layout = encoder.layout();
      for (int f = 0; f < clip.num_frames(); ++f) {
        const bool intra = f % 30 == 0;
        encoder.EncodeFrame(clip.frames.row(f).data(), intra, index,
                            recon.data(), &payload);
        EXPECT_TRUE(
            decoder.DecodeFrame(AsBytes(payload), intra, decoded.data()).ok());
        cost.bytes += static_cast<double>(payload.size());
        cost.payloads += !payload.empty();
        for (int i = 0; i < layout.size(); ++i) {
          const int c = layout.channels[i];
          EXPECT_EQ(decoded[c], recon[c]) << f << " " << c;
          const double d =
              (layout.rotation[i]
                   ? motion::WrappedDifference(clip.frames(f, c), recon[c])
                   : clip.frames(f, c) - recon[c]) /
              layout.Step(i, index);
          cost.squared_steps += d * d;
        }
      }
    }
    return cost;
  };
  const Cost on = code(true), off = code(false);
  std::printf(
      "  trim on %.0f bytes, %.0f payloads, %.1f squared steps; off "
      "%.0f, %.0f, %.1f\n",
      on.bytes, on.payloads, on.squared_steps, off.bytes, off.payloads,
      off.squared_steps);
  EXPECT_LT(on.bytes, 0.96 * off.bytes);
  // The error bought (plain squared error, unweighted; the trim's error,
  // carried on by the noise feedback, lies at the low frequencies VMSE
  // weighs least): 5434 against 5761 bytes for 1.08x the squared error.
  // Trimming towards zero alone took 5380 bytes for 1.28x, and at lambda
  // 0.4 instead of 0.1, 5146 bytes for 1.69x.
  EXPECT_GT(on.squared_steps, off.squared_steps);
  EXPECT_LT(on.squared_steps, 1.2 * off.squared_steps);
}

// The stream encoder tries a packet near its second's cap on the group
// encoders themselves (EncodeTrialFrame) and takes it back when it does not
// fit. Every group of the bundled clip at 30 Hz, at a step around 0.1
// degree (levels that get byte-trimmed and skip-tried): an encoder that
// codes each predicted frame first as a trial at another index (or the
// same) and takes it back codes every frame as one that never tried, byte
// for byte, and a trial kept codes as the frame coded plainly.
TEST(GroupEncoderTest, ATrialTakenBackLeavesNoTrace) {
  const motion::Clip clip = motion::Resample(BundledClip(), 30).value();
  const int index = IndexForStep(0.1);
  const StreamHeader header =
      FixedStepHeader(clip, CodecMode::kLowDelay, index);
  std::vector<double> recon(clip.num_channels()), plain(clip.num_channels()),
      scratch(clip.num_channels());
  std::string payload, expected;
  int trials = 0, nonempty = 0;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    GroupEncoder tried(header, g), untried(header, g);
    GroupDecoder decoder(header, g);
    for (int f = 0; f < clip.num_frames(); ++f) {
      const double* frame = clip.frames.row(f).data();
      const bool intra = f % 30 == 0;
      if (!intra) {
        const int other = f % 3 == 0   ? index
                          : f % 3 == 1 ? index + 8
                                       : kMaxStepIndex;
        if (f % 6 != 0) {  // more than one trial taken back in a row
          tried.EncodeTrialFrame(frame, index + 16, scratch.data(), &payload);
          tried.TakeBack();
        }
        tried.EncodeTrialFrame(frame, other, scratch.data(), &payload);
        ++trials;
        // Every third frame keeps its trial at the index itself.
        if (f % 6 != 0) {
          tried.TakeBack();
          tried.TakeBack();  // a second one does nothing
        }
      }
      untried.EncodeFrame(frame, intra, index, plain.data(), &expected);
      if (intra || f % 6 != 0) {
        tried.EncodeFrame(frame, intra, index, recon.data(), &payload);
      } else {
        recon = scratch;
      }
      ASSERT_EQ(payload, expected) << motion::JointGroupName(g) << " " << f;
      nonempty += !payload.empty();
      ASSERT_TRUE(
          decoder.DecodeFrame(AsBytes(payload), intra, scratch.data()).ok());
      for (int c : tried.layout().channels) {
        ASSERT_EQ(recon[c], plain[c]) << f << " " << c;
        ASSERT_EQ(scratch[c], plain[c]) << f << " " << c;
      }
    }
  }
  EXPECT_GT(trials, 1000);
  EXPECT_GT(nonempty, 1000);
}

// Block mode keeps the winning size-only trial (EncodeBlock without a
// reconstruction, on a copy) and finishes it (FinishBlock) instead of
// coding the block again. Every group of the bundled clip at 30 Hz, blocks
// of 15 frames, an intra block every second, at indices that change from
// block to block: finishing a trial codes every block as EncodeBlock with
// the reconstruction does, byte for byte, with the same reconstruction, and
// the decoder follows; FinishBlock without a trial pending does nothing.
TEST(GroupEncoderTest, AFinishedBlockTrialCodesAsTheBlock) {
  const motion::Clip clip = motion::Resample(BundledClip(), 30).value();
  const int base_index = IndexForStep(0.5);
  const StreamHeader header =
      FixedStepHeader(clip, CodecMode::kBlock, base_index);
  constexpr int kFrames = 15;
  int blocks = 0, nonempty = 0;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    auto kept = std::make_unique<GroupEncoder>(header, g);
    GroupEncoder plain(header, g);
    GroupDecoder decoder(header, g);
    for (int first = 0; first + kFrames <= clip.num_frames();
         first += kFrames) {
      const motion::FrameMatrix input = clip.frames.middleRows(first, kFrames);
      const bool intra = first % 30 == 0;
      const int index = base_index + (first / kFrames) % 5 * 8;
      kept->PrepareBlock(input, intra);
      auto trial = std::make_unique<GroupEncoder>(*kept);
      std::string trial_payload, payload, other;
      trial->EncodeBlock(input, intra, index, nullptr, &trial_payload);
      // A losing trial at another index changes nothing.
      GroupEncoder(*kept).EncodeBlock(input, intra, index + 16, nullptr,
                                      &other);
      motion::FrameMatrix recon =
          motion::FrameMatrix::Zero(kFrames, clip.num_channels());
      motion::FrameMatrix expected = recon, decoded = recon;
      kept = std::move(trial);
      kept->FinishBlock(&recon);
      const motion::FrameMatrix finished = recon;
      kept->FinishBlock(&recon);  // nothing pending: no change
      plain.EncodeBlock(input, intra, index, &expected, &payload);
      ASSERT_EQ(trial_payload, payload) << first;
      ASSERT_TRUE(
          decoder.DecodeBlock(AsBytes(payload), intra, kFrames, &decoded).ok());
      for (int c : plain.layout().channels) {
        for (int f = 0; f < kFrames; ++f) {
          ASSERT_EQ(finished(f, c), expected(f, c)) << first << " " << c;
          ASSERT_EQ(recon(f, c), expected(f, c)) << first << " " << c;
          ASSERT_EQ(decoded(f, c), expected(f, c)) << first << " " << c;
        }
      }
      ++blocks;
      nonempty += !payload.empty();
    }
  }
  EXPECT_GT(blocks, 100);
  EXPECT_GT(nonempty, 100);
}

TEST(StreamCodecTest, AJointsCorrelatedAnglesCostLessThanIndependentOnes) {
  motion::Clip still = BundledClip();
  for (int f = 1; f < still.num_frames(); ++f) {
    still.frames.row(f) = still.frames.row(0);
  }
  const motion::Skeleton& s = still.skeleton;
  const int joint = s.FindJoint("LeftShoulder").value();
  const int first = s.first_channel(joint);
  const GroupMask arm = GroupBit(s.joint_group(joint));
  // An angle whose acceleration is random: residuals of a few steps.
  auto walk = [&](uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal(0.0, 2.0);
    std::vector<double> x(still.num_frames());
    double angle = 0, velocity = 0;
    for (double& a : x) {
      velocity = 0.9 * velocity + normal(rng);
      angle = 0.98 * angle + velocity;
      a = angle;
    }
    return x;
  };
  auto cost = [&](CodecMode mode, const std::array<uint32_t, 3>& seeds,
                  double* rmse) {
    motion::Clip clip = still;
    for (int i = 0; i < 3; ++i) {
      const std::vector<double> x = walk(seeds[i]);
      for (int f = 0; f < clip.num_frames(); ++f) {
        clip.frames(f, first + i) = motion::WrapAngle(x[f]);
      }
    }
    EncoderConfig c = Config(mode, 0);
    c.fixed_step_index = IndexForStep(0.5);
    const Encoded e = Encode(clip, c);
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
    int64_t bytes = 0;
    for (const Packet& p : e.packets) {
      bytes += SelectGroups(AsBytes(p.bytes), arm).value().size();
    }
    double sum = 0;
    for (int f = 0; f < clip.num_frames(); ++f) {
      for (int i = 0; i < 3; ++i) {
        const double d = motion::WrappedDifference(
            clip.frames(f, first + i), e.reconstruction(f, first + i));
        sum += d * d;
      }
    }
    *rmse = std::sqrt(sum / (3.0 * clip.num_frames()));
    return static_cast<double>(bytes);
  };
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    SCOPED_TRACE(CodecModeName(mode));
    double rmse_together, rmse_apart;
    const double bytes_together = cost(mode, {5, 5, 5}, &rmse_together);
    const double bytes_apart = cost(mode, {5, 6, 7}, &rmse_apart);
    EXPECT_LT(bytes_together, 0.75 * bytes_apart);
    // Not bought with much error (low delay: 0.36 against 0.29 degrees,
    // more of the frames with a lone level or two are dropped; block 0.063
    // against 0.105).
    EXPECT_LT(rmse_together, 1.3 * rmse_apart);
  }
}

// A joint whose Euler angles flip to the equivalent triple
// (x + 180, 180 - y, z + 180) halfway, and a yaw that spins through +-180:
// every decoded frame still puts every joint where the original does.
TEST(StreamCodecTest, EulerFlipAndWrapNeverGiveAWrongFrame) {
  motion::Clip clip = BundledClip();
  const motion::Skeleton& s = clip.skeleton;
  const int joint = s.FindJoint("LeftShoulder").value();
  const int first = s.first_channel(joint);
  ASSERT_EQ(s.joint(joint).channels.size(), 3u);
  for (int f = clip.num_frames() / 2; f < clip.num_frames(); ++f) {
    // For ZXY order the equivalent triple is (z + 180, 180 - x, y + 180).
    clip.frames(f, first) += 180;
    clip.frames(f, first + 1) = 180 - clip.frames(f, first + 1);
    clip.frames(f, first + 2) += 180;
    for (int i = 0; i < 3; ++i) {
      clip.frames(f, first + i) = motion::WrapAngle(clip.frames(f, first + i));
    }
  }
  const int yaw = s.first_channel(0) + 3;
  for (int f = 0; f < clip.num_frames(); ++f) {
    clip.frames(f, yaw) = motion::WrapAngle(f * 2.0);  // wraps every 180 frames
  }
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    const Encoded e = Encode(clip, Config(mode, 32000));
    const motion::FrameMatrix d = Decode(e);
    double worst = 0;
    for (int f = 0; f < clip.num_frames(); ++f) {
      const auto a = motion::JointPositions(s, clip.frames.row(f).data());
      const auto b = motion::JointPositions(s, d.row(f).data());
      for (size_t j = 0; j < a.size(); ++j) {
        worst = std::max(worst, (a[j] - b[j]).norm());
      }
    }
    // The figure is about 60 units tall; a wrong frame would be off by tens.
    EXPECT_LT(worst, 2.0) << CodecModeName(mode);
  }
}

TEST(StreamCodecTest, BadFramesAreInvalidArgument) {
  const motion::Clip clip = BundledClip();
  auto encoder = StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz,
                                       Config(CodecMode::kLowDelay, 8000))
                     .value();
  std::vector<EncodedPacket> out;
  std::vector<double> frame(clip.num_channels() - 1, 0.0);
  absl::Status s = encoder->Encode(frame, &out);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("95 values"));
  frame.assign(clip.num_channels(), 0.0);
  frame[7] = std::nan("");
  s = encoder->Encode(frame, &out);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("not finite"));
  EXPECT_TRUE(out.empty());
}

TEST(StreamCodecTest, BadConfigsAreInvalidArgument) {
  const motion::Clip clip = BundledClip();
  EXPECT_FALSE(StreamEncoder::Create(clip.skeleton, 0, EncoderConfig()).ok());
  EXPECT_FALSE(
      StreamEncoder::Create(clip.skeleton, 2001, EncoderConfig()).ok());
  EncoderConfig c;
  c.target_bps = -1;
  EXPECT_FALSE(StreamEncoder::Create(clip.skeleton, 30, c).ok());
  c = EncoderConfig();
  c.groups = 0;
  EXPECT_FALSE(StreamEncoder::Create(clip.skeleton, 30, c).ok());
  c = EncoderConfig();
  c.intra_interval_s = -1;
  EXPECT_FALSE(StreamEncoder::Create(clip.skeleton, 30, c).ok());
  c.intra_interval_s = 0;  // no periodic intra packets
  EXPECT_TRUE(StreamEncoder::Create(clip.skeleton, 30, c).ok());
  for (int index : {-2, kMaxStepIndex + 1}) {
    c = EncoderConfig();
    c.fixed_step_index = index;
    const auto e = StreamEncoder::Create(clip.skeleton, 30, c);
    EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument) << index;
    EXPECT_THAT(e.status().message(), HasSubstr("quantizer index")) << index;
  }
  // A reference pose of the wrong size, or not finite as float32.
  for (int bad = 0; bad < 3; ++bad) {
    c = EncoderConfig();
    c.reference_pose = FirstFrameReference(clip);
    if (bad == 0) c.reference_pose.pop_back();
    if (bad == 1) c.reference_pose[5] = std::nan("");
    if (bad == 2) c.reference_pose[7] = 1e39;  // beyond float32
    const auto e = StreamEncoder::Create(clip.skeleton, 30, c);
    EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument) << bad;
    EXPECT_THAT(e.status().message(), HasSubstr("reference pose")) << bad;
  }
}

// A pose held far from the rest pose (here every rotation 170 degrees off,
// so that most of them wrap through +-180) costs every intra frame its
// distance from 0, unless the header gives a reference pose to code intra
// values from (their wrapped difference from it). Both decode to the
// encoder's reconstruction, also from a later intra frame, and reconstruct
// intra frames within half a step.
TEST(StreamCodecTest, AReferencePoseCostsIntraFramesLess) {
  motion::Clip clip = BundledClip();
  for (int c = 0; c < clip.num_channels(); ++c) {
    if (!motion::IsRotation(clip.skeleton.channel(c).type)) continue;
    for (int f = 0; f < clip.num_frames(); ++f) {
      clip.frames(f, c) = motion::WrapAngle(clip.frames(f, c) + 170);
    }
  }
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    size_t intra_bytes[2] = {0, 0};
    size_t intra_packets[2] = {0, 0};
    for (int with = 0; with < 2; ++with) {
      EncoderConfig config = Config(mode, 0);
      config.fixed_step_index = IndexForStep(1.0);
      if (with) config.reference_pose = FirstFrameReference(clip);
      const Encoded e = Encode(clip, config);
      EXPECT_EQ(e.header.reference_pose.size(),
                with ? static_cast<size_t>(clip.num_channels()) : 0u);
      EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction))
          << CodecModeName(mode) << " " << with;
      std::vector<size_t> intra;
      for (size_t i = 0; i < e.packets.size(); ++i) {
        if (!e.packets[i].intra) continue;
        intra.push_back(i);
        intra_bytes[with] += e.packets[i].bytes.size();
        const int64_t f = e.packets[i].first_frame;
        for (int c = 0; c < clip.num_channels(); ++c) {
          const double error = motion::WrappedDifference(e.reconstruction(f, c),
                                                         clip.frames(f, c));
          const double step = StepForIndex(config.fixed_step_index) *
                              (motion::IsRotation(clip.skeleton.channel(c).type)
                                   ? 1.0
                                   : TranslationUnitsPerDegree(clip.skeleton));
          ASSERT_LE(std::abs(error), 0.5 * step + 1e-9)
              << CodecModeName(mode) << " " << with << " frame " << f << " "
              << clip.skeleton.ChannelLabel(c);
        }
      }
      ASSERT_GE(intra.size(), 3u);
      intra_packets[with] = intra.size();
      // From the second intra packet on, a fresh decoder gives the same.
      const motion::FrameMatrix late = Decode(e, kAllGroups, intra[1]);
      const int64_t from = e.packets[intra[1]].first_frame;
      EXPECT_TRUE(BitEqual(late.bottomRows(late.rows() - from),
                           e.reconstruction.bottomRows(late.rows() - from)))
          << CodecModeName(mode) << " " << with;
    }
    // 8.3 s of the bundled clip (9 intra packets) at 1 degree: 1285 / 751
    // intra bytes in low-delay mode, 5372 / 4855 in block mode (whose intra
    // packets hold the interior of their block too): 59 and 57 bytes less
    // per intra packet, about 5 bits per rotation channel.
    ASSERT_EQ(intra_packets[0], intra_packets[1]);
    EXPECT_GT(static_cast<double>(intra_bytes[0]) - intra_bytes[1],
              40.0 * intra_packets[0])
        << CodecModeName(mode) << " " << intra_bytes[0] << " "
        << intra_bytes[1];
  }
}

// The bundled clip as files that give every joint position channels write
// it (the Bandai Namco clips of the development set do): three more
// channels per joint, held at the joint's offset.
motion::Clip WithPositionsOnEveryJoint(const motion::Clip& clip) {
  std::vector<motion::Joint> joints = clip.skeleton.joints();
  std::vector<std::vector<int>> source(joints.size());  // -1: an offset axis
  for (size_t j = 0; j < joints.size(); ++j) {
    const int first = clip.skeleton.first_channel(static_cast<int>(j));
    std::vector<motion::ChannelType> channels;
    const bool has_position = std::any_of(
        joints[j].channels.begin(), joints[j].channels.end(),
        [](motion::ChannelType t) { return !motion::IsRotation(t); });
    if (!has_position) {
      channels = {motion::ChannelType::kXPosition,
                  motion::ChannelType::kYPosition,
                  motion::ChannelType::kZPosition};
      source[j] = {-1, -2, -3};
    }
    for (size_t k = 0; k < joints[j].channels.size(); ++k) {
      channels.push_back(joints[j].channels[k]);
      source[j].push_back(first + static_cast<int>(k));
    }
    joints[j].channels = channels;
  }
  motion::Clip out;
  out.skeleton = motion::Skeleton::Create(joints).value();
  out.sample_rate_hz = clip.sample_rate_hz;
  out.frames.setZero(clip.num_frames(), out.skeleton.num_channels());
  for (int f = 0; f < clip.num_frames(); ++f) {
    int c = 0;
    for (size_t j = 0; j < joints.size(); ++j) {
      for (int from : source[j]) {
        out.frames(f, c++) =
            from >= 0 ? clip.frames(f, from) : joints[j].offset[-from - 1];
      }
    }
  }
  return out;
}

// Intra values of position channels are coded from the joint's offset, and
// with block keys and counts in contexts of their own: held at the offset,
// they cost next to nothing. The 90 channels added to the bundled clip at 30
// Hz and a 1 degree step cost 0.6 % more bits in low-delay mode and 2.6 % in
// block mode (a zero key and count per block); coded from the offset in the
// rotations' contexts 1.2 % and 5.0 %; coded from 0 (bitstream 6) 5.9 % and
// 9.9 %. The Bandai Namco guide clip (22 joints, all with position channels)
// went from 2308 to 2048 bit/s in low-delay mode at that step.
TEST(StreamCodecTest, PositionChannelsAtTheOffsetCostNextToNothing) {
  const motion::Clip clip = motion::Resample(BundledClip(), 30).value();
  const motion::Clip six = WithPositionsOnEveryJoint(clip);
  ASSERT_EQ(six.num_channels(), clip.num_channels() + 3 * 30);  // 31 joints
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    EncoderConfig c;
    c.mode = mode;
    c.fixed_step_index = IndexForStep(1.0);
    const Encoded plain = Encode(clip, c);
    const Encoded positions = Encode(six, c);
    EXPECT_LT(positions.bps,
              (mode == CodecMode::kLowDelay ? 1.03 : 1.045) * plain.bps)
        << CodecModeName(mode);
    EXPECT_TRUE(BitEqual(Decode(positions), positions.reconstruction));
    // The added channels (every position channel but the root's) come back
    // exactly at the offsets.
    double worst = 0;
    for (int f = 0; f < six.num_frames(); ++f) {
      for (int ch = 0; ch < six.num_channels(); ++ch) {
        const motion::ChannelInfo& info = six.skeleton.channel(ch);
        if (info.joint == 0 || motion::IsRotation(info.type)) continue;
        worst = std::max(worst, std::abs(positions.reconstruction(f, ch) -
                                         six.frames(f, ch)));
      }
    }
    EXPECT_EQ(worst, 0.0) << CodecModeName(mode);
  }
}

// A group whose channels are all +0.0 codes a lossless intra payload of
// zero deltas from +0.0, under 8 bits of zeros for a group of under 8
// channels: a stream of no bytes, which the packet must still carry (an
// empty payload at an intra frame is a lost group). cmu_01_01's neck_head
// is all zero in its first frame; lossless mode failed to decode it. Low
// delay and block, whose intra payloads start with 8 bits of step index,
// at index 0 (those bits zero) too.
TEST(StreamCodecTest, AnIntraPayloadOfZerosIsSent) {
  motion::Clip clip = BundledClip();
  int zeroed = -1;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    const std::vector<int>& channels = clip.skeleton.group_channels(g);
    bool rotations = !channels.empty();
    for (int c : channels) {
      rotations =
          rotations && motion::IsRotation(clip.skeleton.channel(c).type);
    }
    if (!rotations) continue;
    for (int c : channels) clip.frames.col(c).setZero();
    zeroed = static_cast<int>(g);
    break;
  }
  ASSERT_GE(zeroed, 0) << "no group of rotations only";
  for (CodecMode mode :
       {CodecMode::kLossless, CodecMode::kLowDelay, CodecMode::kBlock}) {
    EncoderConfig c = Config(mode, 0);
    if (mode != CodecMode::kLossless) c.fixed_step_index = 0;
    const Encoded e = Encode(clip, c);
    ASSERT_FALSE(e.packets.empty());
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction)) << CodecModeName(mode);
    // The zero group's payload in the first (intra) packet: one zero byte.
    const absl::StatusOr<PacketView> first =
        ParsePacket(AsBytes(e.packets[0].bytes));
    ASSERT_TRUE(first.ok()) << first.status();
    EXPECT_EQ(first->payloads[zeroed].size(), 1u) << CodecModeName(mode);
  }
}

// Constant quality: a fixed quantizer needs no target, every packet uses it
// (a finer one spends more and errs less), and nothing warns about a rate.
TEST(StreamCodecTest, FixedQuantizerNeedsNoTarget) {
  const motion::Clip clip = BundledClip();
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    double previous_mse = 1e300;
    int64_t previous_bytes = 0;
    for (double degrees : {4.0, 1.0, 0.25}) {
      EncoderConfig c = Config(mode, 0);
      c.fixed_step_index = IndexForStep(degrees);
      const Encoded e = Encode(clip, c);
      EXPECT_TRUE(e.warning.empty()) << e.warning;
      int64_t bytes = 0;
      for (const Packet& p : e.packets) bytes += p.bytes.size();
      const double mse =
          (clip.frames - e.reconstruction).array().square().mean();
      EXPECT_LT(mse, previous_mse) << CodecModeName(mode) << " " << degrees;
      EXPECT_GT(bytes, previous_bytes) << CodecModeName(mode) << " " << degrees;
      EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
      previous_mse = mse;
      previous_bytes = bytes;
    }
  }
}

// Low delay drops a payload whose one level of 1 removes less error than
// its bits are worth, and codes a larger change.
TEST(StreamCodecTest, LowDelayDropsAPayloadNotWorthItsBits) {
  const motion::Clip bundled = BundledClip();
  const int channel = 3;  // a rotation of the root
  ASSERT_TRUE(motion::IsRotation(bundled.skeleton.channel(channel).type));
  for (double change : {0.8, 3.0}) {
    motion::Clip still = bundled;
    still.frames = bundled.frames.topRows(40);
    for (int f = 0; f < 40; ++f) {
      still.frames.row(f) = bundled.frames.row(0);
      if (f >= 10) still.frames(f, channel) += change;
    }
    EncoderConfig c = Config(CodecMode::kLowDelay, 0);
    c.fixed_step_index = IndexForStep(1.0);
    const Encoded e = Encode(still, c);
    ASSERT_EQ(e.packets.size(), 40u);
    for (int f = 1; f < 10; ++f) EXPECT_TRUE(e.packets[f].bytes.empty()) << f;
    // 0.8 of a step: one level of 1 (0.8 is past the dead zone), dropped.
    // 3 steps: coded.
    EXPECT_EQ(e.packets[10].bytes.empty(), change < 1) << change;
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
    // Dropped or not, the error stays within the noise-feedback bound.
    for (int f = 10; f < 40; ++f) {
      EXPECT_LT(
          std::abs(e.reconstruction(f, channel) - still.frames(f, channel)),
          3.5)
          << change << " frame " << f;
    }
  }
}

TEST(StreamCodecTest, IndexForStepIsTheNearestStep) {
  EXPECT_EQ(IndexForStep(180), kMaxStepIndex);
  EXPECT_EQ(IndexForStep(1000), kMaxStepIndex);
  EXPECT_EQ(IndexForStep(1), 168);  // 180 * 2^(-60 / 8) = 1.0035
  EXPECT_NEAR(StepForIndex(IndexForStep(0.37)), 0.37, 0.37 * 0.05);
  EXPECT_EQ(IndexForStep(1e-30), 0);
  EXPECT_EQ(IndexForStep(0), -1);
  EXPECT_EQ(IndexForStep(-1), -1);
  EXPECT_EQ(IndexForStep(std::numeric_limits<double>::quiet_NaN()), -1);
}

TEST(EncoderConfigTest, GroupRatesParseAndRejectBadInput) {
  std::array<double, motion::kNumJointGroups> rates{};
  std::string error;
  ASSERT_TRUE(
      ParseGroupRates("left_hand=2000,right_arm=1500.5", &rates, &error))
      << error;
  EXPECT_EQ(rates[static_cast<int>(motion::JointGroup::kLeftHand)], 2000);
  EXPECT_EQ(rates[static_cast<int>(motion::JointGroup::kRightArm)], 1500.5);
  EXPECT_EQ(rates[static_cast<int>(motion::JointGroup::kRootTorso)], 0);
  const std::array<double, motion::kNumJointGroups> before = rates;
  for (const char* bad :
       {"", ",", "left_hand", "left_hand=", "left_hand=x", "left_hand=0",
        "left_hand=-1", "left_hand=nan", "left_hand=inf", "foo=100",
        "left_hand=1=2", "left_hand=1,left_hand=2"}) {
    error.clear();
    EXPECT_FALSE(ParseGroupRates(bad, &rates, &error)) << bad;
    EXPECT_FALSE(error.empty()) << bad;
    EXPECT_EQ(rates, before) << bad;  // untouched on error
  }
}

TEST(EncoderConfigTest, GroupListsParseAndRejectBadInput) {
  std::string error;
  EXPECT_EQ(ParseGroupList("all", &error), kAllGroups);
  EXPECT_EQ(ParseGroupList("left_arm,right_hand", &error),
            GroupBit(motion::JointGroup::kLeftArm) |
                GroupBit(motion::JointGroup::kRightHand));
  EXPECT_EQ(ParseGroupList("root_torso,,root_torso", &error),
            GroupBit(motion::JointGroup::kRootTorso));
  for (const char* bad : {"", ",", "foo", "left_arm,foo", "ALL", "left arm"}) {
    error.clear();
    EXPECT_EQ(ParseGroupList(bad, &error), std::nullopt) << bad;
    EXPECT_THAT(error, HasSubstr("root_torso neck_head")) << bad;
  }
  error.clear();
  ParseGroupList("left_arm,foo", &error);
  EXPECT_THAT(error, HasSubstr("unknown group 'foo'"));
}

TEST(EncoderConfigTest, ModesParseByTheirNames) {
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    EXPECT_EQ(ParseCodecMode(CodecModeName(mode)), mode);
  }
  EXPECT_EQ(ParseCodecMode("low-delay"), CodecMode::kLowDelay);
  for (const char* bad : {"", "fast", "Block", "low_delay", "lossless "}) {
    EXPECT_EQ(ParseCodecMode(bad), std::nullopt) << bad;
  }
}

// An interval a user means as "never" (1e30 s) is not an overflow: one
// intra packet, the first.
TEST(StreamCodecTest, HugeIntraIntervalMeansOneIntraPacket) {
  const motion::Clip clip = BundledClip();
  EncoderConfig c = Config(CodecMode::kLowDelay, 8000);
  c.intra_interval_s = 1e30;
  const Encoded e = Encode(clip, c);
  int intras = 0;
  for (const Packet& p : e.packets) intras += p.intra ? 1 : 0;
  EXPECT_EQ(intras, 1);
  EXPECT_TRUE(e.packets.front().intra);
}

TEST(StreamCodecTest, PerGroupTargets) {
  const motion::Clip clip = BundledClip();
  EncoderConfig c;
  c.group_target_bps[static_cast<int>(motion::JointGroup::kLeftArm)] = 3000;
  c.group_target_bps[static_cast<int>(motion::JointGroup::kRightArm)] = 1000;
  c.groups = GroupBit(motion::JointGroup::kLeftArm) |
             GroupBit(motion::JointGroup::kRightArm);
  const Encoded e = Encode(clip, c);
  int64_t left = 0, right = 0;
  for (const Packet& p : e.packets) {
    if (p.first_frame < clip.sample_rate_hz) continue;
    left +=
        SelectGroups(AsBytes(p.bytes), GroupBit(motion::JointGroup::kLeftArm))
            .value()
            .size();
    right +=
        SelectGroups(AsBytes(p.bytes), GroupBit(motion::JointGroup::kRightArm))
            .value()
            .size();
  }
  const double rest_s = clip.duration_s() - 1;
  // Each subset packet carries its own small header, so allow 15 %.
  EXPECT_NEAR(left * 8 / rest_s, 3000, 450);
  EXPECT_NEAR(right * 8 / rest_s, 1000, 150);
  EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
}

// Per-group targets hold like a stream target, in both modes: each group's
// bucket over every interval and its mean after the first S seconds within
// 5 %, counted as its controller counts them (payload and length byte).
TEST(StreamCodecTest, PerGroupTargetsHoldTheirRates) {
  const motion::Clip clip = motion::Resample(BundledClip(), 30).value();
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    EncoderConfig c;
    c.mode = mode;
    c.group_target_bps[static_cast<int>(motion::JointGroup::kLeftArm)] = 3000;
    c.group_target_bps[static_cast<int>(motion::JointGroup::kRightArm)] = 1000;
    c.groups = GroupBit(motion::JointGroup::kLeftArm) |
               GroupBit(motion::JointGroup::kRightArm);
    c.total_frames = clip.num_frames();
    const Encoded e = Encode(clip, c);
    ASSERT_TRUE(e.warning.empty()) << e.warning;
    for (auto [group, target] :
         {std::pair{motion::JointGroup::kLeftArm, 3000.0},
          std::pair{motion::JointGroup::kRightArm, 1000.0}}) {
      SCOPED_TRACE(absl::StrCat(CodecModeName(mode), " ",
                                motion::JointGroupName(group)));
      ExpectGroupOnTarget(e, clip, group, target);
    }
    EXPECT_TRUE(BitEqual(Decode(e), e.reconstruction));
  }
}

TEST(StreamCodecTest, HigherRateGivesHigherQuality) {
  const motion::Clip clip = BundledClip();
  for (CodecMode mode : {CodecMode::kLowDelay, CodecMode::kBlock}) {
    double previous = 1e300;
    for (double bps : {2000.0, 8000.0, 32000.0}) {
      const Encoded e = Encode(clip, Config(mode, bps));
      const double mse =
          (clip.frames - e.reconstruction).array().square().mean();
      EXPECT_LT(mse, previous) << CodecModeName(mode) << " " << bps;
      previous = mse;
    }
  }
}

// Every decoder entry point returns an error or some frames on truncated,
// corrupted and random bytes, and never crashes or reads out of bounds (run
// under AddressSanitizer in CI).
TEST(StreamCodecTest, CorruptPacketsNeverCrash) {
  const motion::Clip clip = BundledClip();
  std::mt19937 rng(1);
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    const Encoded e = Encode(clip, Config(mode, 8000));
    int errors = 0;
    for (int trial = 0; trial < 300; ++trial) {
      auto decoder = StreamDecoder::Create(e.header).value();
      motion::FrameMatrix frames;
      for (size_t i = 0; i < std::min<size_t>(e.packets.size(), 40); ++i) {
        std::string bytes = e.packets[i].bytes;
        switch (trial % 3) {
          case 0:  // truncate
            if (!bytes.empty()) bytes.resize(rng() % bytes.size());
            break;
          case 1:  // flip a byte
            if (!bytes.empty()) bytes[rng() % bytes.size()] ^= 1 + rng() % 255;
            break;
          default:  // random bytes
            bytes.resize(rng() % 64);
            for (char& b : bytes) b = static_cast<char>(rng());
        }
        absl::Status s = decoder->Decode(AsBytes(bytes), &frames);
        if (!s.ok()) {
          ++errors;
          continue;
        }
        ASSERT_TRUE(frames.allFinite());
      }
    }
    EXPECT_GT(errors, 0) << CodecModeName(mode);
  }
}

TEST(StreamHeaderTest, RoundTripAndBadBytes) {
  const motion::Clip clip = BundledClip("cmu-daz_16_36.bvh");
  EncoderConfig config = Config(CodecMode::kBlock, 4000);
  config.reference_pose = FirstFrameReference(clip);
  config.reference_pose[0] = 0.1;  // not a float32: rounded to one
  int rotation = 0;                // the first rotation channel
  while (!motion::IsRotation(clip.skeleton.channel(rotation).type)) ++rotation;
  config.reference_pose[rotation] = 370;  // wrapped: 10
  auto encoder =
      StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config).value();
  ASSERT_EQ(encoder->header().reference_pose.size(),
            static_cast<size_t>(clip.num_channels()));
  EXPECT_EQ(encoder->header().reference_pose[0], static_cast<float>(0.1));
  EXPECT_EQ(encoder->header().reference_pose[rotation], 10);
  const std::string bytes = SerializeStreamHeader(encoder->header());
  absl::StatusOr<StreamHeader> h = ParseStreamHeader(AsBytes(bytes));
  ASSERT_TRUE(h.ok()) << h.status();
  EXPECT_EQ(h->reference_pose, encoder->header().reference_pose);
  // The reference pose is the header's end: a flag, then float32 values.
  const size_t flag = bytes.size() - 4 * clip.num_channels() - 1;
  EXPECT_EQ(bytes[flag], 1);
  std::string bad_flag = bytes;
  bad_flag[flag] = 2;
  EXPECT_FALSE(ParseStreamHeader(AsBytes(bad_flag)).ok());
  std::string nan = bytes;
  const uint32_t nan_bits = std::bit_cast<uint32_t>(std::nanf(""));
  for (int b = 0; b < 4; ++b) {
    nan[flag + 1 + b] = static_cast<char>((nan_bits >> (8 * b)) & 0xFF);
  }
  EXPECT_THAT(std::string(ParseStreamHeader(AsBytes(nan)).status().message()),
              HasSubstr("reference pose"));
  // Without one, a 0 flag ends the header.
  auto plain = StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz,
                                     Config(CodecMode::kBlock, 4000))
                   .value();
  const std::string plain_bytes = SerializeStreamHeader(plain->header());
  EXPECT_EQ(plain_bytes.back(), 0);
  ASSERT_TRUE(ParseStreamHeader(AsBytes(plain_bytes)).ok());
  EXPECT_TRUE(ParseStreamHeader(AsBytes(plain_bytes))->reference_pose.empty());
  EXPECT_TRUE(h->skeleton.SameLayout(clip.skeleton));
  EXPECT_EQ(h->mode, CodecMode::kBlock);
  EXPECT_EQ(h->block_frames, encoder->header().block_frames);
  EXPECT_EQ(h->sample_rate_hz, clip.sample_rate_hz);
  for (int j = 0; j < clip.skeleton.num_joints(); ++j) {
    EXPECT_EQ(h->skeleton.joint_group(j), clip.skeleton.joint_group(j));
  }
  // Unknown major versions: the next one, version 9 (intra values from the
  // rest pose, no reference pose in the header), version 8 (a joint's block
  // interiors channel by channel), version 7 (its low-delay residuals
  // channel by channel), version 6 (position channels' intra values from 0),
  // version 5 (an undamped low-delay velocity), version 4 (mantissa bits one by
  // one), version 3 (models reset to 1/2), version 2 (whose low-delay predictor
  // breaks ties differently) and version 1 (whose lossless payload codes
  // differently).
  EXPECT_EQ(static_cast<uint8_t>(bytes[4]), kBitstreamMajorVersion);
  for (uint8_t major : {11, 9, 8, 7, 6, 5, 4, 3, 2, 1}) {
    std::string other = bytes;
    other[4] = static_cast<char>(major);
    EXPECT_THAT(ParseStreamHeader(AsBytes(other)).status().message(),
                HasSubstr(absl::StrCat("major version ", major)));
  }
  // A higher minor version is accepted.
  std::string minor = bytes;
  minor[5] = 9;
  EXPECT_TRUE(ParseStreamHeader(AsBytes(minor)).ok());
  for (size_t n = 0; n < bytes.size(); n += 7) {
    EXPECT_FALSE(ParseStreamHeader(AsBytes(bytes.substr(0, n))).ok()) << n;
  }
}

TEST(McsFileTest, RoundTripAndDamage) {
  const motion::Clip clip = BundledClip();
  const Encoded e = Encode(clip, Config(CodecMode::kLowDelay, 8000));
  const std::string file = WriteMcs(e.header, e.packets);
  absl::StatusOr<McsFile> read = ReadMcs(AsBytes(file));
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_TRUE(read->damage.ok());
  absl::Status damage;
  motion::Clip decoded = DecodeMcs(*read, &damage);
  EXPECT_TRUE(damage.ok()) << damage;
  EXPECT_TRUE(BitEqual(decoded.frames, e.reconstruction));

  // Truncated in the middle: the frames before the damage, and where.
  const std::string cut = file.substr(0, file.size() / 2);
  read = ReadMcs(AsBytes(cut));
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(read->damage.code(), absl::StatusCode::kDataLoss);
  decoded = DecodeMcs(*read, &damage);
  EXPECT_FALSE(damage.ok());
  EXPECT_GT(decoded.num_frames(), 100);
  EXPECT_LT(decoded.num_frames(), clip.num_frames());
  EXPECT_TRUE(
      BitEqual(decoded.frames, e.reconstruction.topRows(decoded.num_frames())));
  // A flipped byte in a packet: DataLoss at that packet.
  std::string flipped = file;
  flipped[file.size() * 3 / 4] ^= 0x40;
  read = ReadMcs(AsBytes(flipped));
  ASSERT_TRUE(read.ok());
  EXPECT_EQ(read->damage.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(read->damage.message()), HasSubstr("packet"));
  // Not a file at all.
  EXPECT_FALSE(ReadMcs(AsBytes(std::string("HIERARCHY\nROOT x"))).ok());
}

// Golden files: a format change (or a change of the coding decisions) makes
// these fail. Regenerate with MOCAST_UPDATE_GOLDEN=1 only on purpose, and
// bump the bitstream version if old files no longer decode.
TEST(GoldenTest, EncodedFilesAreStable) {
  motion::Clip clip = BundledClip();
  clip.frames.conservativeResize(240, Eigen::NoChange);
  struct Golden {
    const char* name;
    CodecMode mode;
    double bps;
  } goldens[] = {{"golden_low_delay_8k.mcs", CodecMode::kLowDelay, 8000},
                 {"golden_block_4k.mcs", CodecMode::kBlock, 4000},
                 {"golden_lossless.mcs", CodecMode::kLossless, 0}};
  for (const Golden& g : goldens) {
    EncoderConfig config = Config(g.mode, g.bps);
    // The lossy files with a reference pose (as `mocast encode` writes
    // them), the lossless one without.
    if (g.mode != CodecMode::kLossless)
      config.reference_pose = FirstFrameReference(clip);
    const Encoded e = Encode(clip, config);
    const std::string bytes = WriteMcs(e.header, e.packets);
    const std::string path = std::string(MOCAST_TEST_DATA_DIR) + "/" + g.name;
    if (std::getenv("MOCAST_UPDATE_GOLDEN")) {
      std::ofstream(path, std::ios::binary) << bytes;
    }
    std::ifstream in(path, std::ios::binary);
    ASSERT_TRUE(in) << path;
    std::stringstream golden;
    golden << in.rdbuf();
    EXPECT_EQ(golden.str(), bytes) << g.name << " changed";
    // The stored file decodes to the encoder's reconstruction.
    absl::StatusOr<McsFile> read = ReadMcs(AsBytes(golden.str()));
    ASSERT_TRUE(read.ok()) << read.status();
    absl::Status damage;
    const motion::Clip decoded = DecodeMcs(*read, &damage);
    EXPECT_TRUE(damage.ok());
    EXPECT_TRUE(BitEqual(decoded.frames, e.reconstruction)) << g.name;
  }
}

}  // namespace
}  // namespace mocast::codec
