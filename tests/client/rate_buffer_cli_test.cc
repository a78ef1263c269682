// mocast encode --rate-buffer: the bucket's buffer reaches the encoder, and a
// buffer outside [0.25, 10] s is refused with a message naming it.
#include <filesystem>
#include <string>
#include <vector>

#include "codec/byte_io.h"
#include "codec/mcs_file.h"
#include "gtest/gtest.h"
#include "tests/client/run_mocast.h"
#include "tests/codec/rate_bucket.h"

namespace mocast::client {
namespace {

std::string Quoted(const std::filesystem::path& p) {
  return "'" + p.string() + "'";
}

std::string ClipPath() {
  return std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh";
}

TEST(RateBufferCliTest, TheBufferBoundsTheFile) {
  const auto dir = TempDir("rate_buffer");
  for (const char* s : {"0.25", "4"}) {
    const auto mcs = dir / (std::string("b") + s + ".mcs");
    const RunResult run =
        RunMocast("encode " + Quoted(ClipPath()) + " -o " + Quoted(mcs) +
                      " --rate 4000 --rate-buffer " + s,
                  dir);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const std::string bytes = ReadFile(mcs);
    absl::StatusOr<codec::McsFile> file = codec::ReadMcs(codec::AsBytes(bytes));
    ASSERT_TRUE(file.ok()) << file.status();
    // Low delay (the default): packet k holds frame k, the rate counts its
    // bytes.
    std::vector<codec::Packet> packets;
    for (const std::string& p : file->packets) {
      codec::Packet packet;
      packet.first_frame = static_cast<int64_t>(packets.size());
      packet.num_frames = 1;
      // The file marks a packet of no bytes with two zero bytes.
      packet.bytes = p == std::string(2, '\0') ? std::string() : p;
      packets.push_back(std::move(packet));
    }
    EXPECT_LE(codec::BucketExcessBits(packets, file->header.sample_rate_hz,
                                      4000, std::stod(s)),
              codec::kBucketSlackBits)
        << s;
  }
}

TEST(RateBufferCliTest, ABufferOutOfRangeIsRefused) {
  const auto dir = TempDir("rate_buffer");
  for (const char* s : {"0.1", "11", "0"}) {
    const RunResult run =
        RunMocast("encode " + Quoted(ClipPath()) + " -o " +
                      Quoted(dir / "x.mcs") + " --rate-buffer " + s,
                  dir);
    EXPECT_NE(run.exit_code, 0) << s;
    EXPECT_NE(run.err.find("rate buffer"), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.mcs")) << s;
  }
}

}  // namespace
}  // namespace mocast::client
