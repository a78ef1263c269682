// Batched delivery (SubscribeRequest.max_delay_ms) against a real server on
// loopback: a publisher at real rate (30 Hz, capture time = send time), one
// subscriber batching and one not, in both delivery formats.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "codec/stream_decoder.h"
#include "codec/stream_header.h"
#include "gtest/gtest.h"
#include "motion/resample.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using testing::Header;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::Received;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForSubscribers;

constexpr int kFrames = 60;  // 2 s at 30 Hz
constexpr int kMaxDelayMs = 150;
// What the server may take on a loaded machine beyond max_delay_ms between
// the publisher's send and its write of the batch.
constexpr int64_t kSlackUs = 200000;

int64_t NowUs() { return absl::ToUnixMicros(absl::Now()); }

motion::Clip Clip30() {
  absl::StatusOr<motion::Clip> clip = motion::Resample(LoadTestClip(), 30.0);
  EXPECT_TRUE(clip.ok()) << clip.status();
  return clip.ok() ? *std::move(clip) : motion::Clip();
}

// Publishes kFrames frames one per 1/30 s, each stamped when sent.
void PublishAtRealRate(Publisher* publisher, const motion::Clip& clip) {
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kFrames; ++i) {
    std::this_thread::sleep_until(start + i * std::chrono::microseconds(33333));
    v1::PublishRequest request;
    proto::FrameToProto(
        absl::MakeConstSpan(clip.frames.row(i).data(), clip.frames.cols()),
        static_cast<uint64_t>(i), NowUs(),
        request.mutable_frames()->add_frames());
    ASSERT_TRUE(publisher->SendRaw(request));
  }
}

v1::SubscribeRequest Batching(const std::string& stream, v1::Delivery delivery,
                              uint32_t max_delay_ms) {
  v1::SubscribeRequest request = SubscribeTo(stream, 0, delivery);
  request.set_max_delay_ms(max_delay_ms);
  return request;
}

// Decodes the packets of an encoded subscription (single packets and
// batches split by their sizes) into frames, one row per frame, with their
// sequence numbers.
struct Decoded {
  motion::FrameMatrix frames;
  std::vector<uint64_t> sequences;
};

Decoded Decode(const Received& received) {
  Decoded out;
  const v1::SubscriptionStart* start = received.start();
  EXPECT_NE(start, nullptr);
  if (start == nullptr) return out;
  const std::string& h = start->codec_header();
  absl::StatusOr<codec::StreamHeader> header =
      codec::ParseStreamHeader(absl::MakeConstSpan(
          reinterpret_cast<const uint8_t*>(h.data()), h.size()));
  EXPECT_TRUE(header.ok()) << header.status();
  if (!header.ok()) return out;
  absl::StatusOr<std::unique_ptr<codec::StreamDecoder>> decoder =
      codec::StreamDecoder::Create(*header, header->groups);
  EXPECT_TRUE(decoder.ok()) << decoder.status();
  if (!decoder.ok()) return out;
  std::vector<std::vector<double>> rows;
  auto decode = [&](const char* data, size_t size, uint64_t sequence) {
    motion::FrameMatrix frames;
    const absl::Status status = (*decoder)->Decode(
        absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(data), size),
        &frames);
    EXPECT_TRUE(status.ok()) << status << " at frame " << sequence;
    for (Eigen::Index r = 0; r < frames.rows(); ++r) {
      rows.emplace_back(frames.row(r).data(),
                        frames.row(r).data() + frames.cols());
      out.sequences.push_back(sequence + r);
    }
  };
  for (const v1::SubscribeResponse& m : received.messages) {
    if (m.has_packet()) {
      decode(m.packet().data().data(), m.packet().data().size(),
             m.packet().first_sequence());
    } else if (m.has_batch()) {
      size_t offset = 0;
      uint64_t sequence = m.batch().first_sequence();
      for (uint32_t size : m.batch().sizes()) {
        decode(m.batch().data().data() + offset, size, sequence);
        offset += size;
        ++sequence;  // low-delay packets hold one frame each
      }
    }
  }
  if (!rows.empty()) {
    out.frames.resize(static_cast<Eigen::Index>(rows.size()),
                      static_cast<Eigen::Index>(rows[0].size()));
    for (size_t r = 0; r < rows.size(); ++r) {
      for (size_t c = 0; c < rows[r].size(); ++c) {
        out.frames(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) =
            rows[r][c];
      }
    }
  }
  return out;
}

TEST(BatchingTest, EncodedBatchesHoldNoFrameTooLongAndDecodeAsUnbatched) {
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  const motion::Clip clip = Clip30();
  ASSERT_GE(clip.num_frames(), kFrames);

  Subscription batched(stub.get(), Batching("b", v1::ENCODED, kMaxDelayMs));
  Subscription plain(stub.get(), Batching("b", v1::ENCODED, 0));
  Publisher publisher(stub.get(), Header("b", clip, {8000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "b", 2));
  PublishAtRealRate(&publisher, clip);
  ASSERT_TRUE(publisher.Finish().ok());

  const Received& b = batched.Wait();
  const Received& p = plain.Wait();
  ASSERT_TRUE(b.status.ok()) << b.status.error_message();
  ASSERT_TRUE(p.status.ok()) << p.status.error_message();
  ASSERT_NE(b.start(), nullptr);
  EXPECT_TRUE(b.packets().empty()) << "a batching subscriber got a Packet";

  // Every frame once and in order, from the first delivered to the last
  // published; no frame held past max_delay_ms (plus the slack).
  uint64_t next = b.start()->first_sequence();
  int batches = 0, multi = 0;
  for (const v1::SubscribeResponse& m : b.messages) {
    if (!m.has_batch()) continue;
    const v1::PacketBatch& batch = m.batch();
    ++batches;
    EXPECT_EQ(batch.first_sequence(), next);
    EXPECT_EQ(static_cast<uint64_t>(batch.sizes_size()),
              batch.last_sequence() - batch.first_sequence() + 1);
    uint64_t total = 0;
    for (uint32_t size : batch.sizes()) total += size;
    EXPECT_EQ(total, batch.data().size());
    if (batch.sizes_size() > 1) ++multi;
    next = batch.last_sequence() + 1;
    EXPECT_LE(batch.server_time_us() - batch.first_capture_time_us(),
              kMaxDelayMs * 1000 + kSlackUs)
        << "frames " << batch.first_sequence() << ".." << batch.last_sequence();
    EXPECT_LE(batch.first_capture_time_us(), batch.capture_time_us());
  }
  EXPECT_EQ(next, static_cast<uint64_t>(kFrames));
  EXPECT_TRUE(b.gaps().empty());
  // Batching happened: at 30 Hz and 150 ms, most batches hold 3 or 4.
  EXPECT_GT(multi, batches / 2) << multi << " of " << batches;

  // The concatenated packets decode to the frames the single ones do.
  const Decoded db = Decode(b);
  const Decoded dp = Decode(p);
  ASSERT_FALSE(db.sequences.empty());
  ASSERT_FALSE(dp.sequences.empty());
  // Both started at an intra frame; compare from the later start.
  const uint64_t from = std::max(db.sequences.front(), dp.sequences.front());
  int compared = 0;
  for (size_t i = 0; i < db.sequences.size(); ++i) {
    if (db.sequences[i] < from) continue;
    const size_t j = db.sequences[i] - dp.sequences.front();
    ASSERT_LT(j, dp.sequences.size());
    ASSERT_EQ(dp.sequences[j], db.sequences[i]);
    EXPECT_EQ(db.frames.row(static_cast<Eigen::Index>(i)),
              dp.frames.row(static_cast<Eigen::Index>(j)))
        << "frame " << db.sequences[i];
    ++compared;
  }
  EXPECT_GT(compared, kFrames / 2);
}

TEST(BatchingTest, DecodedDeliveryBatchesFramesInOrder) {
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  const motion::Clip clip = Clip30();
  Subscription batched(stub.get(), Batching("d", v1::DECODED, kMaxDelayMs));
  Publisher publisher(stub.get(), Header("d", clip, {8000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "d", 1));
  PublishAtRealRate(&publisher, clip);
  ASSERT_TRUE(publisher.Finish().ok());
  const Received& b = batched.Wait();
  ASSERT_TRUE(b.status.ok()) << b.status.error_message();
  ASSERT_NE(b.start(), nullptr);

  uint64_t next = b.start()->first_sequence();
  int messages = 0, multi = 0;
  for (const v1::SubscribeResponse& m : b.messages) {
    if (!m.has_frames()) continue;
    ++messages;
    if (m.frames().frames_size() > 1) ++multi;
    for (const v1::Frame& f : m.frames().frames()) {
      EXPECT_EQ(f.sequence(), next++);
      EXPECT_LE(m.frames().server_time_us() - f.capture_time_us(),
                kMaxDelayMs * 1000 + kSlackUs)
          << "frame " << f.sequence();
    }
  }
  EXPECT_EQ(next, static_cast<uint64_t>(kFrames));
  EXPECT_GT(multi, messages / 2) << multi << " of " << messages;
}

TEST(BatchingTest, MaxDelayOverTheMostIsInvalidArgument) {
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  Subscription bad(stub.get(), Batching("x", v1::ENCODED, 1001));
  const Received& r = bad.Wait();
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(r.status.error_message().find("max_delay_ms 1001"),
            std::string::npos)
      << r.status.error_message();
  EXPECT_TRUE(r.messages.empty());
}

}  // namespace
}  // namespace mocast::server
