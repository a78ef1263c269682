// The Player on PacketBatch messages (batched ENCODED delivery): the
// concatenated packets decode to the frames the same packets give one by
// one, and a batch whose sizes do not add up is DataLoss.
#include <string>
#include <vector>

#include "client/play.h"
#include "codec/stream_encoder.h"
#include "codec/stream_header.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "proto/convert.h"

namespace mocast::client {
namespace {

struct Encoded {
  motion::Clip clip;
  std::string codec_header;
  std::vector<codec::EncodedPacket> packets;
};

Encoded EncodeTestClip(int frames) {
  Encoded out;
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(
      std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh");
  if (clip.ok()) clip = motion::Resample(*clip, 30.0);
  EXPECT_TRUE(clip.ok()) << clip.status();
  out.clip = *std::move(clip);
  codec::EncoderConfig config;
  config.mode = codec::CodecMode::kLowDelay;
  config.target_bps = 4000;
  auto encoder = codec::StreamEncoder::Create(out.clip.skeleton,
                                              out.clip.sample_rate_hz, config);
  EXPECT_TRUE(encoder.ok()) << encoder.status();
  out.codec_header = codec::SerializeStreamHeader((*encoder)->header());
  for (int n = 0; n < frames; ++n) {
    const auto row = out.clip.frames.row(n);
    EXPECT_TRUE(
        (*encoder)
            ->Encode(absl::MakeConstSpan(row.data(), row.size()), &out.packets)
            .ok());
  }
  return out;
}

v1::SubscribeResponse Start(const Encoded& e) {
  v1::SubscribeResponse response;
  proto::StreamDescription description;
  description.name = "b";
  description.skeleton = e.clip.skeleton;
  description.sample_rate_hz = e.clip.sample_rate_hz;
  *response.mutable_start()->mutable_header() =
      proto::StreamHeaderToProto(description);
  response.mutable_start()->set_codec_header(e.codec_header);
  return response;
}

// Packets [first, first + count) as one batch.
v1::SubscribeResponse Batch(const Encoded& e, int first, int count) {
  v1::SubscribeResponse response;
  v1::PacketBatch* batch = response.mutable_batch();
  for (int i = first; i < first + count; ++i) {
    batch->mutable_data()->append(e.packets[i].packet.bytes);
    batch->add_sizes(static_cast<uint32_t>(e.packets[i].packet.bytes.size()));
  }
  batch->set_first_sequence(static_cast<uint64_t>(first));
  batch->set_last_sequence(static_cast<uint64_t>(first + count - 1));
  batch->set_first_capture_time_us(1000);
  batch->set_capture_time_us(2000);
  batch->set_server_time_us(3000);
  return response;
}

TEST(PlayerBatchTest, BatchesDecodeToThePacketsFrames) {
  const Encoded e = EncodeTestClip(20);
  ASSERT_EQ(e.packets.size(), 20u);
  Player batched(true);
  ASSERT_TRUE(batched.Consume(Start(e), 1).ok());
  // Batches of 1, 3, 4, 5 and 7 packets.
  int first = 0;
  for (int count : {1, 3, 4, 5, 7}) {
    ASSERT_TRUE(batched.Consume(Batch(e, first, count), 4000).ok());
    first += count;
  }
  EXPECT_EQ(batched.totals().frames, 20);
  EXPECT_EQ(batched.totals().frames_skipped, 0);
  EXPECT_EQ(batched.totals().decode_errors, 0);
  EXPECT_EQ(batched.totals().receive_latency_ms.size(), 5u);
  absl::StatusOr<motion::Clip> clip = batched.clip();
  ASSERT_TRUE(clip.ok()) << clip.status();
  ASSERT_EQ(clip->num_frames(), 20);
  for (int n = 0; n < 20; ++n) {
    EXPECT_EQ(clip->frames.row(n), e.packets[n].reconstruction.row(0))
        << "frame " << n;
  }
}

TEST(PlayerBatchTest, SizesThatDoNotAddUpAreDataLoss) {
  const Encoded e = EncodeTestClip(4);
  Player player(false);
  ASSERT_TRUE(player.Consume(Start(e), 1).ok());
  v1::SubscribeResponse bad = Batch(e, 0, 4);
  bad.mutable_batch()->set_sizes(0, bad.batch().sizes(0) + 1);
  const absl::Status status = player.Consume(bad, 2);
  EXPECT_EQ(status.code(), absl::StatusCode::kDataLoss) << status;
  EXPECT_EQ(player.totals().frames, 0);
}

TEST(PlayerBatchTest, AMissingBatchCountsItsFramesAsSkipped) {
  const Encoded e = EncodeTestClip(10);
  Player player(false);
  ASSERT_TRUE(player.Consume(Start(e), 1).ok());
  ASSERT_TRUE(player.Consume(Batch(e, 0, 3), 2).ok());
  // Frames 3..5 never arrive; 6..9 cannot be decoded without them (not
  // intra): all of 3..9 are lost, none is an error.
  ASSERT_TRUE(player.Consume(Batch(e, 6, 4), 3).ok());
  EXPECT_EQ(player.totals().frames, 3);
  EXPECT_EQ(player.totals().frames_skipped, 7);
  EXPECT_EQ(player.totals().gaps, 1);
}

}  // namespace
}  // namespace mocast::client
