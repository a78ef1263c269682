// Integration tests of the streaming server: a real MocastServer on
// 127.0.0.1 (ports the OS picks), driven through the generated C++ stub.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "codec/codec_config.h"
#include "codec/packet.h"
#include "codec/stream_decoder.h"
#include "codec/stream_encoder.h"
#include "codec/stream_header.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/joint_group.h"
#include "tests/server/server_test_util.h"

namespace mocast::server {
namespace {

using testing::Deadline;
using ::testing::ElementsAre;
using testing::FloatRounded;
using ::testing::HasSubstr;
using testing::LoadTestClip;
using testing::LoopbackConfig;
using testing::NewStub;
using testing::Publisher;
using testing::Received;
using testing::StartServer;
using testing::SubscribeTo;
using testing::Subscription;
using testing::WaitForStats;
using testing::WaitForSubscribers;

absl::Span<const uint8_t> Bytes(const std::string& s) {
  return absl::MakeConstSpan(reinterpret_cast<const uint8_t*>(s.data()),
                             s.size());
}

std::unique_ptr<codec::StreamDecoder> DecoderFor(
    const v1::SubscriptionStart& start) {
  absl::StatusOr<codec::StreamHeader> header =
      codec::ParseStreamHeader(Bytes(start.codec_header()));
  EXPECT_TRUE(header.ok()) << header.status();
  if (!header.ok()) return nullptr;
  absl::StatusOr<std::unique_ptr<codec::StreamDecoder>> decoder =
      codec::StreamDecoder::Create(*header);
  EXPECT_TRUE(decoder.ok()) << decoder.status();
  return decoder.ok() ? *std::move(decoder) : nullptr;
}

// Decodes every packet of a subscription: sequence -> decoded values.
std::map<uint64_t, std::vector<double>> DecodeAll(const Received& received) {
  std::map<uint64_t, std::vector<double>> out;
  const v1::SubscriptionStart* start = received.start();
  EXPECT_NE(start, nullptr);
  if (start == nullptr) return out;
  std::unique_ptr<codec::StreamDecoder> decoder = DecoderFor(*start);
  if (decoder == nullptr) return out;
  motion::FrameMatrix frames;
  for (const v1::Packet* packet : received.packets()) {
    absl::Status status = decoder->Decode(Bytes(packet->data()), &frames);
    EXPECT_TRUE(status.ok())
        << "sequence " << packet->first_sequence() << ": " << status;
    if (!status.ok()) continue;
    for (int r = 0; r < frames.rows(); ++r) {
      out[packet->first_sequence() + r] = std::vector<double>(
          frames.row(r).data(), frames.row(r).data() + frames.cols());
    }
  }
  return out;
}

std::vector<uint64_t> PacketSequences(const Received& received) {
  std::vector<uint64_t> out;
  for (const v1::Packet* p : received.packets()) {
    out.push_back(p->first_sequence());
  }
  return out;
}

std::vector<uint64_t> Iota(uint64_t first, uint64_t count) {
  std::vector<uint64_t> out(count);
  for (uint64_t i = 0; i < count; ++i) out[i] = first + i;
  return out;
}

codec::GroupMask SkeletonGroups(const motion::Skeleton& skeleton) {
  codec::GroupMask mask = 0;
  for (motion::JointGroup g : motion::kAllJointGroups) {
    if (!skeleton.group_channels(g).empty()) mask |= codec::GroupBit(g);
  }
  return mask;
}

std::vector<std::string> StartGroups(const v1::SubscriptionStart& start) {
  return std::vector<std::string>(start.groups().begin(), start.groups().end());
}

// ------------------------------------------------- encoded and decoded

TEST(StreamingTest, EncodedAndDecodedMatchAnOfflineEncoderAtTheTierRate) {
  const motion::Clip clip = LoadTestClip();
  ASSERT_EQ(clip.num_frames(), 994);
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Subscription encoded(stub.get(), SubscribeTo("clip", 4000, v1::ENCODED));
  Subscription decoded(stub.get(), SubscribeTo("clip", 4000, v1::DECODED));
  // With the first frame as the reference pose, as mocast ingest sends it.
  v1::StreamHeader header = testing::Header("clip", clip, {4000});
  for (int c = 0; c < clip.num_channels(); ++c) {
    header.add_reference_pose(static_cast<float>(clip.frames(0, c)));
  }
  Publisher publisher(stub.get(), header);
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "clip", 2));
  ASSERT_TRUE(publisher.SendAll(clip.frames, 10));
  const grpc::Status published = publisher.Finish();
  ASSERT_TRUE(published.ok()) << published.error_message();
  EXPECT_EQ(publisher.response().frames_accepted(), 994u);

  const Received& e = encoded.Wait();
  ASSERT_TRUE(e.status.ok()) << e.status.error_message();
  ASSERT_NE(e.start(), nullptr);
  ASSERT_TRUE(e.messages.front().has_start());
  EXPECT_EQ(e.start()->tier_bitrate_bps(), 4000);
  EXPECT_EQ(e.start()->first_sequence(), 0u);
  EXPECT_EQ(e.start()->header().stream(), "clip");
  EXPECT_EQ(e.start()->header().sample_rate_hz(), clip.sample_rate_hz);
  EXPECT_EQ(StartGroups(*e.start()),
            proto::GroupNames(SkeletonGroups(clip.skeleton)));
  EXPECT_TRUE(e.gaps().empty());

  // The server's packets are exactly those of an offline encoder fed the
  // float-rounded frames, with the same reference pose, and decode to its
  // reconstruction.
  const motion::FrameMatrix frames = FloatRounded(clip.frames);
  codec::EncoderConfig config;
  config.mode = codec::CodecMode::kLowDelay;
  config.target_bps = 4000;
  config.intra_interval_s = 0;  // live tiers: intra packets on demand only
  config.reference_pose.assign(frames.row(0).data(),
                               frames.row(0).data() + frames.cols());
  auto offline =
      codec::StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config);
  ASSERT_TRUE(offline.ok()) << offline.status();
  std::unique_ptr<codec::StreamDecoder> decoder = DecoderFor(*e.start());
  ASSERT_NE(decoder, nullptr);
  const std::vector<const v1::Packet*> packets = e.packets();
  ASSERT_EQ(packets.size(), 994u);
  EXPECT_TRUE(packets.front()->intra());
  motion::FrameMatrix reconstruction(clip.num_frames(), clip.num_channels());
  int mismatched_packets = 0;
  double max_error = 0;
  for (int i = 0; i < clip.num_frames(); ++i) {
    std::vector<codec::EncodedPacket> out;
    ASSERT_TRUE(
        (*offline)
            ->Encode(absl::MakeConstSpan(frames.row(i).data(), frames.cols()),
                     &out)
            .ok());
    ASSERT_EQ(out.size(), 1u);
    const v1::Packet& packet = *packets[i];
    EXPECT_EQ(packet.first_sequence(), static_cast<uint64_t>(i));
    EXPECT_EQ(packet.last_sequence(), static_cast<uint64_t>(i));
    EXPECT_EQ(packet.capture_time_us(), 1000 * i);
    EXPECT_EQ(packet.intra(), out[0].packet.intra) << "frame " << i;
    if (packet.data() != out[0].packet.bytes) ++mismatched_packets;
    motion::FrameMatrix got;
    ASSERT_TRUE(decoder->Decode(Bytes(packet.data()), &got).ok());
    ASSERT_EQ(got.rows(), 1);
    max_error = std::max(
        max_error,
        (got.row(0) - out[0].reconstruction.row(0)).cwiseAbs().maxCoeff());
    reconstruction.row(i) = got.row(0);
  }
  EXPECT_EQ(mismatched_packets, 0);
  EXPECT_EQ(max_error, 0.0);

  // DECODED delivery carries the decoder's output (as float).
  const Received& d = decoded.Wait();
  ASSERT_TRUE(d.status.ok()) << d.status.error_message();
  ASSERT_NE(d.start(), nullptr);
  const std::vector<const v1::Frame*> decoded_frames = d.frames();
  ASSERT_EQ(decoded_frames.size(), 994u);
  int mismatched_values = 0;
  for (int i = 0; i < clip.num_frames(); ++i) {
    const v1::Frame& frame = *decoded_frames[i];
    ASSERT_EQ(frame.sequence(), static_cast<uint64_t>(i));
    ASSERT_EQ(frame.values_size(), clip.num_channels());
    for (int c = 0; c < clip.num_channels(); ++c) {
      if (frame.values(c) != static_cast<float>(reconstruction(i, c))) {
        ++mismatched_values;
      }
    }
  }
  EXPECT_EQ(mismatched_values, 0);
}

// ------------------------------------------------------ tiers and groups

TEST(StreamingTest, SubscribersJoinTheRightTierAndGetOnlyTheirGroups) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.stream.max_tiers = 2;  // no tier beyond the ladder
  config.hub.stream.default_tiers_bps = {4000};
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Subscription highest(stub.get(), SubscribeTo("tiers", 0));
  Subscription middle(stub.get(), SubscribeTo("tiers", 5000));
  Subscription below(stub.get(), SubscribeTo("tiers", 100));
  Subscription arms(stub.get(), SubscribeTo("tiers", 8000, v1::ENCODED,
                                            {"right_leg", "left_arm"}));
  Subscription arms_decoded(stub.get(), SubscribeTo("tiers", 9000, v1::DECODED,
                                                    {"left_arm", "right_leg"}));
  Publisher publisher(stub.get(), testing::Header("tiers", clip, {8000, 2000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "tiers", 5));
  v1::StreamStats stats;
  ASSERT_TRUE(testing::GetStats(stub.get(), "tiers", &stats).ok());
  ASSERT_EQ(stats.tiers_size(), 2);
  EXPECT_EQ(stats.tiers(0).bitrate_bps(), 2000);
  EXPECT_EQ(stats.tiers(0).subscribers(), 2u);
  EXPECT_EQ(stats.tiers(1).bitrate_bps(), 8000);
  EXPECT_EQ(stats.tiers(1).subscribers(), 3u);

  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(300), 12));
  ASSERT_TRUE(publisher.Finish().ok());

  const Received& h = highest.Wait();
  const Received& m = middle.Wait();
  const Received& b = below.Wait();
  const Received& a = arms.Wait();
  const Received& ad = arms_decoded.Wait();
  for (const Received* r : {&h, &m, &b, &a, &ad}) {
    ASSERT_TRUE(r->status.ok()) << r->status.error_message();
    ASSERT_NE(r->start(), nullptr);
  }
  EXPECT_EQ(h.start()->tier_bitrate_bps(), 8000);
  EXPECT_EQ(m.start()->tier_bitrate_bps(), 2000);
  EXPECT_EQ(b.start()->tier_bitrate_bps(), 2000);
  EXPECT_EQ(a.start()->tier_bitrate_bps(), 8000);
  EXPECT_EQ(ad.start()->tier_bitrate_bps(), 8000);
  EXPECT_THAT(StartGroups(*a.start()), ElementsAre("left_arm", "right_leg"));
  EXPECT_THAT(StartGroups(*ad.start()), ElementsAre("left_arm", "right_leg"));

  // One tier, one encoder: the same packets for all of its subscribers.
  ASSERT_EQ(m.packets().size(), 300u);
  ASSERT_EQ(b.packets().size(), 300u);
  ASSERT_EQ(h.packets().size(), 300u);
  ASSERT_EQ(a.packets().size(), 300u);
  for (size_t i = 0; i < 300; ++i) {
    EXPECT_EQ(m.packets()[i]->data(), b.packets()[i]->data()) << i;
  }
  int differing = 0;
  for (size_t i = 0; i < 300; ++i) {
    differing += h.packets()[i]->data() != m.packets()[i]->data();
  }
  EXPECT_GT(differing, 0) << "the two tiers sent identical packets";

  // The group subset holds only its groups, and decodes to the full
  // subscription's values there (0 elsewhere).
  const codec::GroupMask wanted =
      codec::GroupBit(motion::JointGroup::kLeftArm) |
      codec::GroupBit(motion::JointGroup::kRightLeg);
  int full_mask_packets = 0;
  for (const v1::Packet* packet : a.packets()) {
    auto view = codec::ParsePacket(Bytes(packet->data()));
    ASSERT_TRUE(view.ok()) << view.status();
    EXPECT_EQ(view->present & ~wanted, 0) << packet->first_sequence();
    full_mask_packets += view->present == wanted;
  }
  EXPECT_GT(full_mask_packets, 0);
  const auto full = DecodeAll(h);
  const auto subset = DecodeAll(a);
  ASSERT_EQ(full.size(), 300u);
  ASSERT_EQ(subset.size(), 300u);
  const std::vector<const v1::Frame*> subset_frames = ad.frames();
  ASSERT_EQ(subset_frames.size(), 300u);
  int wrong = 0;
  int wrong_decoded = 0;
  for (uint64_t s = 0; s < 300; ++s) {
    for (int c = 0; c < clip.num_channels(); ++c) {
      const bool in_groups =
          codec::HasGroup(wanted, clip.skeleton.channel(c).group);
      const double expected = in_groups ? full.at(s)[c] : 0.0;
      wrong += subset.at(s)[c] != expected;
      wrong_decoded +=
          subset_frames[s]->values(c) != static_cast<float>(expected);
    }
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(wrong_decoded, 0);
}

TEST(StreamingTest, ATargetBetweenTiersCreatesATierWhileThereIsRoom) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.stream.max_tiers = 3;
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Publisher publisher(stub.get(), testing::Header("grow", clip, {2000, 8000}));
  ASSERT_TRUE(WaitForStats(stub.get(), "grow", [](const v1::StreamStats& s) {
    return s.tiers_size() == 2;
  }));
  Subscription created(stub.get(), SubscribeTo("grow", 3000));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "grow", 1));
  Subscription full(stub.get(), SubscribeTo("grow", 2500));
  Subscription same(stub.get(), SubscribeTo("grow", 3000));
  Subscription above(stub.get(), SubscribeTo("grow", 1e6));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "grow", 4));
  v1::StreamStats stats;
  ASSERT_TRUE(testing::GetStats(stub.get(), "grow", &stats).ok());
  ASSERT_EQ(stats.tiers_size(), 3);
  EXPECT_EQ(stats.tiers(0).bitrate_bps(), 2000);
  EXPECT_EQ(stats.tiers(1).bitrate_bps(), 3000);
  EXPECT_EQ(stats.tiers(2).bitrate_bps(), 8000);
  EXPECT_EQ(stats.tiers(0).subscribers(), 1u);
  EXPECT_EQ(stats.tiers(1).subscribers(), 2u);
  EXPECT_EQ(stats.tiers(2).subscribers(), 1u);

  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(130), 10));
  ASSERT_TRUE(publisher.Finish().ok());
  EXPECT_EQ(created.Wait().start()->tier_bitrate_bps(), 3000);
  EXPECT_EQ(full.Wait().start()->tier_bitrate_bps(), 2000);
  EXPECT_EQ(same.Wait().start()->tier_bitrate_bps(), 3000);
  EXPECT_EQ(above.Wait().start()->tier_bitrate_bps(), 8000);
  // The new tier's encoder started with the stream's next frame.
  EXPECT_EQ(created.Wait().packets().size(), 130u);
}

// ------------------------------------------------------------ late joiner

TEST(StreamingTest, ALateJoinerStartsAtAnIntraFrameAndDecodesFromThere) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Subscription early(stub.get(), SubscribeTo("late", 4000));
  Publisher publisher(stub.get(), testing::Header("late", clip, {4000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "late", 1));
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(200), 10));
  ASSERT_TRUE(WaitForStats(stub.get(), "late", [](const v1::StreamStats& s) {
    return s.frames_ingested() == 200;
  }));
  // Frame 200 is 80 frames after the last regular intra frame (120) and 40
  // before the next (240): the joiner's request makes frame 200 intra.
  Subscription late(stub.get(), SubscribeTo("late", 4000, v1::ENCODED, {},
                                            /*wait=*/false));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "late", 2));
  motion::FrameMatrix rest = clip.frames.topRows(600);
  for (int first = 200; first < 600; first += 10) {
    ASSERT_TRUE(publisher.Send(rest, first, 10));
  }
  ASSERT_TRUE(publisher.Finish().ok());

  const Received& e = early.Wait();
  const Received& l = late.Wait();
  ASSERT_TRUE(l.status.ok()) << l.status.error_message();
  ASSERT_NE(l.start(), nullptr);
  EXPECT_EQ(l.start()->first_sequence(), 200u);
  const std::vector<const v1::Packet*> packets = l.packets();
  ASSERT_EQ(packets.size(), 400u);
  EXPECT_TRUE(packets.front()->intra());
  EXPECT_EQ(packets.front()->first_sequence(), 200u);
  EXPECT_EQ(PacketSequences(l), Iota(200, 400));
  // Same tier: the early subscriber got the same packets, and both decode
  // them to the same values.
  ASSERT_EQ(e.packets().size(), 600u);
  EXPECT_TRUE(e.packets()[200]->intra());
  EXPECT_FALSE(e.packets()[199]->intra());
  for (size_t i = 0; i < 400; ++i) {
    EXPECT_EQ(packets[i]->data(), e.packets()[200 + i]->data()) << i;
  }
  const auto early_values = DecodeAll(e);
  const auto late_values = DecodeAll(l);
  ASSERT_EQ(late_values.size(), 400u);
  for (const auto& [sequence, values] : late_values) {
    EXPECT_EQ(values, early_values.at(sequence)) << sequence;
  }
}

// ------------------------------------------------------- slow subscriber

TEST(StreamingTest, ASubscriberThatStopsReadingGetsAGapWhileOthersGetAll) {
  const motion::Clip clip = LoadTestClip();
  ServerConfig config = LoopbackConfig();
  config.hub.stream.tier.subscriber_queue_s = 2.0;  // 240 frames
  auto server = StartServer(config);
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());
  // The slow subscriber's own connection, with a small flow-control window,
  // so that the server's writes to it stall soon after it stops reading.
  grpc::ChannelArguments slow_args;
  slow_args.SetInt(GRPC_ARG_HTTP2_BDP_PROBE, 0);
  slow_args.SetInt(GRPC_ARG_HTTP2_STREAM_LOOKAHEAD_BYTES, 4096);
  slow_args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto slow_stub = NewStub(server->address(), slow_args);

  Subscription reader1(stub.get(), SubscribeTo("slow", 16000));
  Subscription reader2(stub.get(), SubscribeTo("slow", 16000, v1::DECODED));
  Subscription slow(slow_stub.get(), SubscribeTo("slow", 16000), false);
  Publisher publisher(stub.get(), testing::Header("slow", clip, {16000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "slow", 3));

  // Two passes over the clip, 12 frames every 40 ms (2.5x real time): a
  // reader that keeps up has 0.8 s of slack in its 2 s queue.
  const int passes = 2;
  const int total = passes * clip.num_frames();
  motion::FrameMatrix frames(total, clip.num_channels());
  for (int p = 0; p < passes; ++p) {
    frames.middleRows(p * clip.num_frames(), clip.num_frames()) = clip.frames;
  }
  for (int first = 0; first < total; first += 12) {
    ASSERT_TRUE(publisher.Send(frames, first, std::min(12, total - first)));
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  ASSERT_TRUE(
      WaitForStats(stub.get(), "slow", [total](const v1::StreamStats& s) {
        return s.frames_ingested() == static_cast<uint64_t>(total);
      }));
  v1::StreamStats stats;
  ASSERT_TRUE(testing::GetStats(stub.get(), "slow", &stats).ok());
  ASSERT_EQ(stats.tiers_size(), 1);
  EXPECT_GT(stats.tiers(0).frames_skipped(), 0u);
  const uint64_t skipped_in_stats = stats.tiers(0).frames_skipped();
  const std::string metrics = server->exporter().SerializeText();
  EXPECT_THAT(metrics,
              HasSubstr("mocast_frames_skipped_total{stream=\"slow\",tier="
                        "\"16000\"} " +
                        std::to_string(skipped_in_stats)));
  ASSERT_TRUE(publisher.Finish().ok());

  // The readers got every frame, without a gap.
  const Received& r1 = reader1.Wait();
  const Received& r2 = reader2.Wait();
  ASSERT_TRUE(r1.status.ok()) << r1.status.error_message();
  ASSERT_TRUE(r2.status.ok()) << r2.status.error_message();
  EXPECT_TRUE(r1.gaps().empty());
  EXPECT_TRUE(r2.gaps().empty());
  EXPECT_EQ(PacketSequences(r1), Iota(0, total));
  ASSERT_EQ(r2.frames().size(), static_cast<size_t>(total));

  // The slow one: gaps, each followed by the intra packet it names, and
  // every frame is either received or counted in a gap (but for a skip that
  // the end of the stream cut short).
  slow.ReadAll();
  const Received& s = slow.Wait();
  ASSERT_TRUE(s.status.ok()) << s.status.error_message();
  ASSERT_FALSE(s.gaps().empty());
  uint64_t gap_frames = 0;
  for (size_t i = 0; i < s.messages.size(); ++i) {
    if (!s.messages[i].has_gap()) continue;
    const v1::Gap& gap = s.messages[i].gap();
    EXPECT_GT(gap.frames_skipped(), 0u);
    gap_frames += gap.frames_skipped();
    ASSERT_LT(i + 1, s.messages.size());
    ASSERT_TRUE(s.messages[i + 1].has_packet());
    EXPECT_TRUE(s.messages[i + 1].packet().intra());
    EXPECT_EQ(s.messages[i + 1].packet().first_sequence(),
              gap.resume_sequence());
  }
  const std::vector<uint64_t> received = PacketSequences(s);
  ASSERT_FALSE(received.empty());
  EXPECT_EQ(received.front(), 0u);
  // Every frame was either written to it or skipped (counted in the stats);
  // the gaps report all but a skip the end of the stream cut short.
  EXPECT_EQ(received.size() + skipped_in_stats, static_cast<size_t>(total));
  EXPECT_LE(gap_frames, skipped_in_stats);
  EXPECT_TRUE(std::is_sorted(received.begin(), received.end()));
  // What it got decodes to what the readers decoded.
  const auto all_values = DecodeAll(r1);
  const auto slow_values = DecodeAll(s);
  ASSERT_EQ(slow_values.size(), received.size());
  int wrong = 0;
  for (const auto& [sequence, values] : slow_values) {
    wrong += values != all_values.at(sequence);
  }
  EXPECT_EQ(wrong, 0);
}

// --------------------------------------------------------------- errors

grpc::Status PublishHeaderOnly(v1::MotionService::Stub* stub,
                               const v1::StreamHeader& header) {
  Publisher publisher(stub, header);
  return publisher.Finish();
}

TEST(StreamingErrorsTest, BadRequestsFailAloneWhileTheServerServesOthers) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  // A healthy stream runs through all of it.
  Subscription healthy_sub(stub.get(), SubscribeTo("healthy", 4000));
  Publisher healthy(stub.get(), testing::Header("healthy", clip, {4000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "healthy", 1));
  ASSERT_TRUE(healthy.Send(clip.frames, 0, 100));

  {  // unknown stream
    Subscription unknown(stub.get(),
                         SubscribeTo("nobody", 0, v1::ENCODED, {}, false));
    const Received& r = unknown.Wait();
    EXPECT_EQ(r.status.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_THAT(r.status.error_message(), HasSubstr("nobody"));
    EXPECT_TRUE(r.messages.empty());
  }
  {  // duplicate publisher
    const grpc::Status status =
        PublishHeaderOnly(stub.get(), testing::Header("healthy", clip));
    EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  }
  struct BadHeader {
    const char* what;
    v1::StreamHeader header;
  };
  std::vector<BadHeader> bad_headers;
  bad_headers.push_back({"empty name", testing::Header("", clip)});
  bad_headers.push_back(
      {"129-character name", testing::Header(std::string(129, 'a'), clip)});
  bad_headers.push_back(
      {"non-printable name", testing::Header("bad\x01name", clip)});
  bad_headers.push_back(
      {"non-ASCII name", testing::Header("caf\xc3\xa9", clip)});
  {
    v1::StreamHeader h = testing::Header("noskeleton", clip);
    h.clear_skeleton();
    bad_headers.push_back({"empty skeleton", h});
  }
  {
    v1::StreamHeader h = testing::Header("duplicatejoint", clip);
    h.mutable_skeleton()->mutable_joints(2)->set_name(
        h.skeleton().joints(1).name());
    bad_headers.push_back({"duplicate joint name", h});
  }
  {
    v1::StreamHeader h = testing::Header("badoffset", clip);
    h.mutable_skeleton()->mutable_joints(1)->mutable_offset()->RemoveLast();
    bad_headers.push_back({"offset of 2 values", h});
  }
  {
    v1::StreamHeader h = testing::Header("badchannel", clip);
    h.mutable_skeleton()->mutable_joints(1)->set_channels(
        0, v1::CHANNEL_UNSPECIFIED);
    bad_headers.push_back({"unspecified channel", h});
  }
  {
    v1::StreamHeader h = testing::Header("badgroup", clip);
    h.mutable_skeleton()->mutable_joints(1)->set_group("tail");
    bad_headers.push_back({"unknown group", h});
  }
  for (double rate : {0.0, -120.0, 2001.0, std::nan("")}) {
    v1::StreamHeader h = testing::Header("badrate", clip);
    h.set_sample_rate_hz(rate);
    bad_headers.push_back({"bad rate", h});
  }
  {
    v1::StreamHeader h = testing::Header("badtier", clip, {4000, -1});
    bad_headers.push_back({"negative tier", h});
  }
  {
    v1::StreamHeader h =
        testing::Header("manytiers", clip, {1000, 2000, 3000, 4000, 5000});
    bad_headers.push_back({"more tiers than the limit", h});
  }
  for (const BadHeader& bad : bad_headers) {
    const grpc::Status status = PublishHeaderOnly(stub.get(), bad.header);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << bad.what << ": " << status.error_message();
  }
  {  // the message names the joint
    v1::StreamHeader h = testing::Header("badoffset2", clip);
    h.mutable_skeleton()->mutable_joints(1)->mutable_offset()->RemoveLast();
    const grpc::Status status = PublishHeaderOnly(stub.get(), h);
    EXPECT_THAT(status.error_message(), HasSubstr(clip.skeleton.joint(1).name));
  }
  {  // a frame batch before the header, and no message at all
    grpc::ClientContext context;
    v1::PublishResponse response;
    auto writer = stub->Publish(&context, &response);
    v1::PublishRequest request;
    request.mutable_frames();
    writer->Write(request);
    writer->WritesDone();
    EXPECT_EQ(writer->Finish().error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
    grpc::ClientContext context2;
    auto writer2 = stub->Publish(&context2, &response);
    writer2->WritesDone();
    EXPECT_EQ(writer2->Finish().error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
  {  // bad subscriptions
    Subscription group(stub.get(), SubscribeTo("healthy", 0, v1::ENCODED,
                                               {"left_arm", "tail"}));
    EXPECT_EQ(group.Wait().status.error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
    Subscription rate(stub.get(), SubscribeTo("healthy", -5));
    EXPECT_EQ(rate.Wait().status.error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }

  // Bad frames: each ends its own call and its stream's subscribers with
  // INVALID_ARGUMENT naming the frame.
  struct BadFrame {
    const char* what;
    std::function<void(v1::FrameBatch*)> spoil;
    const char* message;
  };
  const std::vector<BadFrame> bad_frames = {
      {"a value too few",
       [](v1::FrameBatch* b) {
         b->mutable_frames(3)->mutable_values()->RemoveLast();
       },
       "frame 3: 95 values"},
      {"a value too many",
       [](v1::FrameBatch* b) { b->mutable_frames(3)->add_values(1); },
       "frame 3: 97 values"},
      {"NaN",
       [](v1::FrameBatch* b) {
         b->mutable_frames(4)->set_values(7, std::nanf(""));
       },
       "frame 4, channel 7"},
      {"infinity",
       [](v1::FrameBatch* b) { b->mutable_frames(4)->set_values(7, INFINITY); },
       "frame 4, channel 7"},
      {"repeated sequence",
       [](v1::FrameBatch* b) { b->mutable_frames(5)->set_sequence(4); },
       "sequence 4, not greater than the previous frame's 4"},
      {"decreasing sequence",
       [](v1::FrameBatch* b) { b->mutable_frames(5)->set_sequence(1); },
       "sequence 1, not greater than the previous frame's 4"},
  };
  ASSERT_EQ(clip.num_channels(), 96);
  int n = 0;
  for (const BadFrame& bad : bad_frames) {
    const std::string name = "badframe" + std::to_string(n++);
    Subscription sub(stub.get(), SubscribeTo(name, 4000));
    Publisher publisher(stub.get(), testing::Header(name, clip, {4000}));
    ASSERT_TRUE(WaitForSubscribers(stub.get(), name, 1)) << bad.what;
    v1::PublishRequest request;
    for (int i = 0; i < 8; ++i) {
      proto::FrameToProto(
          absl::MakeConstSpan(clip.frames.row(i).data(), clip.num_channels()),
          i, 0, request.mutable_frames()->add_frames());
    }
    bad.spoil(request.mutable_frames());
    publisher.SendRaw(request);
    const grpc::Status status = publisher.Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << bad.what;
    EXPECT_THAT(status.error_message(), HasSubstr(bad.message)) << bad.what;
    const Received& r = sub.Wait();
    EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << bad.what;
    EXPECT_EQ(r.status.error_message(), status.error_message());
    EXPECT_TRUE(r.packets().empty()) << bad.what;
  }
  {  // a sequence not above the previous batch's last
    Publisher publisher(stub.get(), testing::Header("badbatch", clip));
    ASSERT_TRUE(publisher.Send(clip.frames, 0, 10));
    ASSERT_TRUE(WaitForStats(
        stub.get(), "badbatch",
        [](const v1::StreamStats& s) { return s.frames_ingested() == 10; }));
    publisher.Send(clip.frames, 5, 10);
    const grpc::Status status = publisher.Finish();
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_THAT(status.error_message(), HasSubstr("frame 0 of the batch"));
    EXPECT_EQ(publisher.response().frames_accepted(), 0u);
  }
  {  // the name of a stream that failed is free again
    Publisher again(stub.get(), testing::Header("badframe0", clip));
    ASSERT_TRUE(again.Send(clip.frames, 0, 10));
    const grpc::Status status = again.Finish();
    EXPECT_TRUE(status.ok()) << status.error_message();
    EXPECT_EQ(again.response().frames_accepted(), 10u);
  }

  // The healthy stream was not affected.
  ASSERT_TRUE(healthy.Send(clip.frames, 100, 100));
  ASSERT_TRUE(healthy.Finish().ok());
  EXPECT_EQ(healthy.response().frames_accepted(), 200u);
  const Received& r = healthy_sub.Wait();
  EXPECT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(PacketSequences(r), Iota(0, 200));
}

TEST(StreamingErrorsTest, WaitForStreamWaitsAndUnknownStatsAreNotFound) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  v1::StreamStats stats;
  EXPECT_EQ(testing::GetStats(stub.get(), "later", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
  Subscription waiting(stub.get(), SubscribeTo("later", 0));
  // The waiting subscription is not a stream.
  {
    grpc::ClientContext context;
    v1::ListStreamsResponse list;
    ASSERT_TRUE(
        stub->ListStreams(&context, v1::ListStreamsRequest(), &list).ok());
    EXPECT_EQ(list.streams_size(), 0);
  }
  Publisher publisher(stub.get(), testing::Header("later", clip, {4000}));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "later", 1));
  {
    grpc::ClientContext context;
    v1::ListStreamsResponse list;
    ASSERT_TRUE(
        stub->ListStreams(&context, v1::ListStreamsRequest(), &list).ok());
    ASSERT_EQ(list.streams_size(), 1);
    EXPECT_EQ(list.streams(0).stream(), "later");
    EXPECT_EQ(list.streams(0).subscribers(), 1u);
  }
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(50)));
  ASSERT_TRUE(publisher.Finish().ok());
  const Received& r = waiting.Wait();
  EXPECT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_EQ(PacketSequences(r), Iota(0, 50));
  // Gone once ended.
  EXPECT_EQ(testing::GetStats(stub.get(), "later", &stats).error_code(),
            grpc::StatusCode::NOT_FOUND);
}

// ---------------------------------------------------------- statistics

TEST(StreamingStatsTest, StatsReportQualityAndWatchStatsFollowsChanges) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Publisher publisher(stub.get(), testing::Header("watched", clip));
  ASSERT_TRUE(WaitForStats(stub.get(), "watched",
                           [](const v1::StreamStats&) { return true; }));
  grpc::ClientContext watch_context;
  watch_context.set_deadline(Deadline(60));
  v1::WatchStatsRequest watch_request;
  watch_request.set_stream("watched");
  watch_request.set_interval_s(30);  // only changes make the later messages
  auto watch = stub->WatchStats(&watch_context, watch_request);
  v1::StreamStats message;
  ASSERT_TRUE(watch->Read(&message));  // the first comes at once
  EXPECT_EQ(message.stream(), "watched");
  EXPECT_EQ(message.subscribers(), 0u);
  // The default ladder.
  ASSERT_EQ(message.tiers_size(), 3);
  EXPECT_EQ(message.tiers(0).bitrate_bps(), 1000);
  EXPECT_EQ(message.tiers(1).bitrate_bps(), 4000);
  EXPECT_EQ(message.tiers(2).bitrate_bps(), 16000);

  Subscription sub(stub.get(), SubscribeTo("watched", 4000));
  ASSERT_TRUE(watch->Read(&message));  // a subscriber was added
  EXPECT_EQ(message.subscribers(), 1u);
  EXPECT_EQ(message.tiers(1).subscribers(), 1u);

  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(600), 20));
  ASSERT_TRUE(WaitForStats(stub.get(), "watched", [](const v1::StreamStats& s) {
    return s.frames_ingested() == 600;
  }));
  v1::StreamStats stats;
  ASSERT_TRUE(testing::GetStats(stub.get(), "watched", &stats).ok());
  EXPECT_EQ(stats.frames_ingested(), 600u);
  const motion::Skeleton& skeleton = clip.skeleton;
  for (const v1::TierStats& tier : stats.tiers()) {
    EXPECT_EQ(tier.all().group(), "all");
    EXPECT_TRUE(std::isfinite(tier.all().psnr_db())) << tier.bitrate_bps();
    EXPECT_TRUE(std::isfinite(tier.all().vpsnr_db())) << tier.bitrate_bps();
    EXPECT_GT(tier.all().mse(), 0);
    EXPECT_GT(tier.measured_bitrate_bps(), 0);
    int groups = 0;
    for (motion::JointGroup g : motion::kAllJointGroups) {
      groups += !skeleton.group_channels(g).empty();
    }
    EXPECT_EQ(tier.groups_size(), groups);
  }
  // More rate, more quality.
  EXPECT_LT(stats.tiers(0).all().psnr_db(), stats.tiers(2).all().psnr_db());
  EXPECT_LT(stats.tiers(0).all().total_vpsnr_db(),
            stats.tiers(2).all().total_vpsnr_db());

  // The stream's end ends the watch, OK.
  ASSERT_TRUE(publisher.Finish().ok());
  int more = 0;
  while (watch->Read(&message) && more < 1000) ++more;
  const grpc::Status watch_status = watch->Finish();
  EXPECT_TRUE(watch_status.ok()) << watch_status.error_message();

  grpc::ClientContext unknown_context;
  watch_request.set_stream("nobody");
  auto unknown = stub->WatchStats(&unknown_context, watch_request);
  EXPECT_FALSE(unknown->Read(&message));
  EXPECT_EQ(unknown->Finish().error_code(), grpc::StatusCode::NOT_FOUND);
}

// ------------------------------------------------------------- shutdown

TEST(StreamingShutdownTest, ShutdownEndsSubscribersWithUnavailable) {
  const motion::Clip clip = LoadTestClip();
  auto server = StartServer(LoopbackConfig());
  ASSERT_NE(server, nullptr);
  auto stub = NewStub(server->address());

  Subscription live(stub.get(), SubscribeTo("live", 4000));
  Subscription waiting(stub.get(), SubscribeTo("absent", 4000));
  Subscription stalled(stub.get(), SubscribeTo("live", 4000), false);
  Publisher publisher(stub.get(), testing::Header("live", clip));
  ASSERT_TRUE(WaitForSubscribers(stub.get(), "live", 2));
  ASSERT_TRUE(publisher.SendAll(clip.frames.topRows(100)));
  ASSERT_TRUE(WaitForStats(stub.get(), "live", [](const v1::StreamStats& s) {
    return s.frames_ingested() == 100;
  }));

  server->Shutdown();
  EXPECT_EQ(live.Wait().status.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(waiting.Wait().status.error_code(), grpc::StatusCode::UNAVAILABLE);
  stalled.ReadAll();
  EXPECT_EQ(stalled.Wait().status.error_code(), grpc::StatusCode::UNAVAILABLE);
  const grpc::Status published = publisher.Finish();
  EXPECT_FALSE(published.ok());
}

}  // namespace
}  // namespace mocast::server
