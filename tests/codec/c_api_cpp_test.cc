// The decoder's C API (codec/c_api.h) against StreamDecoder: the same frames
// bit for bit in every mode, for all groups and a subset, and no allocation
// while decoding (malloc interposed in this test binary).
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "codec/byte_io.h"
#include "codec/mcs_file.h"
#include "codec/packet.h"
#include "codec/stream_decoder.h"
#include "codec/stream_encoder.h"
#include "codec/stream_header.h"
#include "gtest/gtest.h"
#include "mocast/c_api.h"
#include "motion/bvh.h"

#if defined(__SANITIZE_ADDRESS__)
#define MOCAST_NO_MALLOC_HOOK 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define MOCAST_NO_MALLOC_HOOK 1
#endif
#endif

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};

}  // namespace

#ifndef MOCAST_NO_MALLOC_HOOK
// Counts every malloc of the process (the shared library's and Eigen's
// included) while `counting` is set; glibc's own functions do the work.
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t n, size_t size);
void* __libc_realloc(void* p, size_t size);
void* malloc(size_t size) {
  if (counting.load(std::memory_order_relaxed)) ++allocations;
  return __libc_malloc(size);
}
void* calloc(size_t n, size_t size) {
  if (counting.load(std::memory_order_relaxed)) ++allocations;
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t size) {
  if (counting.load(std::memory_order_relaxed)) ++allocations;
  return __libc_realloc(p, size);
}
}
#endif

namespace mocast::codec {
namespace {

struct Encoded {
  StreamHeader header;
  std::vector<Packet> packets;
};

Encoded Encode(const motion::Clip& clip, CodecMode mode, double bps) {
  EncoderConfig config;
  config.mode = mode;
  config.target_bps = bps;
  auto encoder =
      StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config).value();
  Encoded e;
  e.header = encoder->header();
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
  return e;
}

motion::Clip BundledClip() {
  return motion::ReadBvhFile(std::string(MOCAST_TEST_DATA_DIR) +
                             "/cmu-max_131_01.bvh")
      .value();
}

struct DecoderDeleter {
  void operator()(mocast_decoder* d) const { mocast_decoder_destroy(d); }
};
using CDecoder = std::unique_ptr<mocast_decoder, DecoderDeleter>;

CDecoder CreateC(const std::string& header, uint32_t groups) {
  mocast_decoder* d = nullptr;
  char error[256] = "";
  EXPECT_EQ(mocast_decoder_create(AsBytes(header).data(), header.size(), groups,
                                  &d, error, sizeof error),
            MOCAST_OK)
      << error;
  return CDecoder(d);
}

// Decodes `packets` with StreamDecoder and with the C API (double and float
// output) and expects the same frames, bit for bit (float: the double
// rounded). Returns the frames decoded.
long CompareDecoders(const StreamHeader& header,
                     const std::vector<std::string>& packets,
                     GroupMask groups) {
  auto cpp = StreamDecoder::Create(header, groups).value();
  const std::string bytes = SerializeStreamHeader(header);
  CDecoder cd = CreateC(bytes, groups);
  CDecoder cf = CreateC(bytes, groups);
  if (!cd || !cf) return -1;
  EXPECT_EQ(mocast_decoder_channels(cd.get()), header.skeleton.num_channels());
  EXPECT_EQ(mocast_decoder_sample_rate(cd.get()), header.sample_rate_hz);
  EXPECT_EQ(mocast_decoder_max_frames(cd.get()), header.block_frames);
  EXPECT_EQ(mocast_decoder_groups(cd.get()), cpp->groups());
  EXPECT_EQ(mocast_decoder_joints(cd.get()), header.skeleton.num_joints());
  for (int j = 0; j < header.skeleton.num_joints(); ++j) {
    const motion::Joint& joint = header.skeleton.joint(j);
    EXPECT_STREQ(mocast_decoder_joint_name(cd.get(), j), joint.name.c_str());
    EXPECT_EQ(mocast_decoder_joint_parent(cd.get(), j), joint.parent);
    EXPECT_EQ(mocast_decoder_joint_first_channel(cd.get(), j),
              header.skeleton.first_channel(j));
    EXPECT_EQ(mocast_decoder_joint_channels(cd.get(), j),
              static_cast<int>(joint.channels.size()));
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      EXPECT_EQ(mocast_decoder_joint_channel(cd.get(), j, static_cast<int>(c)),
                static_cast<int>(joint.channels[c]) + 1);
    }
    double offset[3] = {-1, -1, -1};
    EXPECT_EQ(mocast_decoder_joint_offset(cd.get(), j, offset), MOCAST_OK);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(offset[i], joint.offset[i]);
  }
  const size_t capacity =
      static_cast<size_t>(header.block_frames) * header.skeleton.num_channels();
  std::vector<double> d_out(capacity);
  std::vector<float> f_out(capacity);
  motion::FrameMatrix frames;
  long total = 0;
  for (size_t i = 0; i < packets.size(); ++i) {
    const absl::Span<const uint8_t> p = AsBytes(packets[i]);
    const absl::Status s = cpp->Decode(p, &frames);
    int nd = -1, nf = -1;
    const mocast_status sd = mocast_decoder_decode_double(
        cd.get(), p.data(), p.size(), d_out.data(), capacity, &nd);
    const mocast_status sf = mocast_decoder_decode(cf.get(), p.data(), p.size(),
                                                   f_out.data(), capacity, &nf);
    EXPECT_TRUE(s.ok()) << s << " packet " << i;
    EXPECT_EQ(sd, MOCAST_OK) << mocast_last_error(cd.get());
    EXPECT_EQ(sf, MOCAST_OK) << mocast_last_error(cf.get());
    if (!s.ok() || sd != MOCAST_OK || sf != MOCAST_OK) return -1;
    EXPECT_EQ(nd, frames.rows());
    EXPECT_EQ(nf, frames.rows());
    EXPECT_EQ(std::memcmp(d_out.data(), frames.data(),
                          sizeof(double) * frames.size()),
              0)
        << "packet " << i;
    for (Eigen::Index v = 0; v < frames.size(); ++v) {
      const float want = static_cast<float>(frames.data()[v]);
      if (std::memcmp(&f_out[v], &want, sizeof want) != 0) {
        ADD_FAILURE() << "packet " << i << " value " << v << ": " << f_out[v]
                      << " vs " << want;
        return -1;
      }
    }
    total += nd;
  }
  return total;
}

std::vector<std::string> Bytes(const std::vector<Packet>& packets,
                               GroupMask keep = kAllGroups) {
  std::vector<std::string> out;
  for (const Packet& p : packets) {
    out.push_back(keep == kAllGroups
                      ? p.bytes
                      : SelectGroups(AsBytes(p.bytes), keep).value());
  }
  return out;
}

TEST(CApiCppTest, SameFramesAsStreamDecoderInEveryMode) {
  const motion::Clip clip = BundledClip();
  const GroupMask arms = GroupBit(motion::JointGroup::kLeftArm) |
                         GroupBit(motion::JointGroup::kRightHand);
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    const Encoded e = Encode(clip, mode, 8000);
    SCOPED_TRACE(std::string(CodecModeName(mode)));
    EXPECT_EQ(CompareDecoders(e.header, Bytes(e.packets), kAllGroups),
              clip.num_frames());
    // A subscription to two groups: the server sends only their payloads.
    EXPECT_EQ(CompareDecoders(e.header, Bytes(e.packets, arms), arms),
              clip.num_frames());
  }
}

TEST(CApiCppTest, SameFramesAsStreamDecoderOnGoldenFiles) {
  for (const char* name : {"golden_low_delay_8k.mcs", "golden_block_4k.mcs",
                           "golden_lossless.mcs"}) {
    std::ifstream in(std::string(MOCAST_TEST_DATA_DIR) + "/" + name,
                     std::ios::binary);
    std::stringstream bytes;
    bytes << in.rdbuf();
    const std::string file = bytes.str();
    absl::StatusOr<McsFile> mcs = ReadMcs(AsBytes(file));
    ASSERT_TRUE(mcs.ok()) << name << ": " << mcs.status();
    EXPECT_EQ(CompareDecoders(mcs->header, mcs->packets, kAllGroups), 240)
        << name;
  }
}

TEST(CApiCppTest, DecodingAllocatesNothing) {
#ifdef MOCAST_NO_MALLOC_HOOK
  GTEST_SKIP() << "malloc is the sanitizer's in this build";
#else
  const motion::Clip clip = BundledClip();
  for (CodecMode mode :
       {CodecMode::kLowDelay, CodecMode::kBlock, CodecMode::kLossless}) {
    const Encoded e = Encode(clip, mode, 8000);
    const std::string header = SerializeStreamHeader(e.header);
    CDecoder d = CreateC(header, kAllGroups);
    ASSERT_TRUE(d);
    const size_t capacity = static_cast<size_t>(e.header.block_frames) *
                            e.header.skeleton.num_channels();
    std::vector<float> out(capacity);
    // Full packets only (a short last block resizes the decoder's
    // scratch), counted from the third: the first intra and the first inter
    // packet size it.
    long frames = 0;
    int index = 0;
    allocations = 0;
    for (const Packet& p : e.packets) {
      if (p.num_frames != e.header.block_frames) continue;
      counting = ++index > 2;
      int n = 0;
      if (mocast_decoder_decode(d.get(), AsBytes(p.bytes).data(),
                                p.bytes.size(), out.data(), capacity,
                                &n) != MOCAST_OK) {
        break;
      }
      frames += n;
    }
    counting = false;
    EXPECT_GT(frames, clip.num_frames() - 2 * e.header.block_frames)
        << CodecModeName(mode);
    EXPECT_EQ(allocations.load(), 0) << CodecModeName(mode);
  }
  // The counter counts: creating a decoder allocates.
  const Encoded e = Encode(clip, CodecMode::kLowDelay, 8000);
  const std::string header = SerializeStreamHeader(e.header);
  allocations = 0;
  counting = true;
  CDecoder d = CreateC(header, kAllGroups);
  counting = false;
  EXPECT_GT(allocations.load(), 0);
#endif
}

}  // namespace
}  // namespace mocast::codec
