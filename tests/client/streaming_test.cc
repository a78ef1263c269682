// Tests of the streaming commands of `mocast` (ingest, play, monitor,
// streams): the pacing and percentile arithmetic, the ingest loop against a
// fake Publish stream and clock, the Player on hand-made and codec-made
// messages, the table formatting, and the real binaries against a real
// mocastd on loopback (skipped when mocastd is not built).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_split.h"
#include "client/ingest.h"
#include "client/monitor.h"
#include "client/play.h"
#include "codec/stream_encoder.h"
#include "codec/stream_header.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "proto/convert.h"

namespace mocast::client {
namespace {

using motion::ChannelType;
using motion::Clip;
using motion::JointGroup;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Root (X, Z position, Z rotation; root_torso) and Arm (Z rotation;
// left_arm): 4 channels.
motion::Skeleton SmallSkeleton() {
  std::vector<motion::Joint> joints(2);
  joints[0].name = "Root";
  joints[0].channels = {ChannelType::kXPosition, ChannelType::kZPosition,
                        ChannelType::kZRotation};
  joints[0].group = JointGroup::kRootTorso;
  joints[1].name = "Arm";
  joints[1].parent = 0;
  joints[1].offset = Eigen::Vector3d(0, 1, 0);
  joints[1].channels = {ChannelType::kZRotation};
  joints[1].group = JointGroup::kLeftArm;
  joints[1].end_site = Eigen::Vector3d(0, 0.5, 0);
  auto skeleton = motion::Skeleton::Create(std::move(joints));
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  return *skeleton;
}

// Frame n is (n, 2n, 10n, -n) / 4: exact in float.
Clip SmallClip(int frames, double rate_hz) {
  Clip clip;
  clip.skeleton = SmallSkeleton();
  clip.sample_rate_hz = rate_hz;
  clip.frames.resize(frames, 4);
  for (int n = 0; n < frames; ++n) {
    clip.frames.row(n) << n / 4.0, 2 * n / 4.0, 10 * n / 4.0, -n / 4.0;
  }
  return clip;
}

// ---------------------------------------------------------------- pacing

TEST(FrameDueOffsetMicrosTest, HandComputed) {
  EXPECT_EQ(FrameDueOffsetMicros(0, 120, 1), 0);
  EXPECT_EQ(FrameDueOffsetMicros(1, 120, 1), 8333);   // 8333.33
  EXPECT_EQ(FrameDueOffsetMicros(2, 120, 1), 16667);  // 16666.67
  EXPECT_EQ(FrameDueOffsetMicros(120, 120, 1), 1'000'000);
  EXPECT_EQ(FrameDueOffsetMicros(3, 30, 2), 50'000);    // 3 / 60 s
  EXPECT_EQ(FrameDueOffsetMicros(1, 30, 0.5), 66'667);  // 1 / 15 s
  // A day of frames at 120 Hz does not drift: computed from the index.
  EXPECT_EQ(FrameDueOffsetMicros(120 * 86400, 120, 1), 86'400'000'000);
}

TEST(FrameDueOffsetMicrosTest, SpeedZeroIsAlwaysDue) {
  EXPECT_EQ(FrameDueOffsetMicros(0, 120, 0), 0);
  EXPECT_EQ(FrameDueOffsetMicros(1000, 120, 0), 0);
}

TEST(FramesInSecondsTest, HandComputed) {
  EXPECT_EQ(FramesInSeconds(1, 120), 120);
  EXPECT_EQ(FramesInSeconds(0.5, 30), 15);
  EXPECT_EQ(FramesInSeconds(0.1, 30), 3);   // 3.0000000000000004
  EXPECT_EQ(FramesInSeconds(0.11, 30), 4);  // 3.3, rounded up
  EXPECT_EQ(FramesInSeconds(0.001, 30), 1);
  // The bundled clip's rate, from its rounded frame time: 360.0014 frames.
  EXPECT_EQ(FramesInSeconds(3, 120.00048000192), 360);
  EXPECT_EQ(FramesInSeconds(3, 120.01), 361);  // 360.03
}

TEST(ValidateIngestOptionsTest, AcceptsDefaultsAndRejectsEachBadOption) {
  IngestOptions good;
  good.stream = "s";
  EXPECT_TRUE(ValidateIngestOptions(good).ok());
  good.speed = 0;
  good.seconds = 1;
  good.tier_bitrates_bps = {4000, 16000};
  good.batch = kMaxBatch;
  EXPECT_TRUE(ValidateIngestOptions(good).ok());

  auto expect_bad = [&](auto change, const std::string& names) {
    IngestOptions options = good;
    change(options);
    absl::Status status = ValidateIngestOptions(options);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << names;
    EXPECT_THAT(std::string(status.message()), HasSubstr(names));
  };
  expect_bad([](IngestOptions& o) { o.stream.clear(); }, "--stream");
  expect_bad([](IngestOptions& o) { o.speed = -1; }, "--speed");
  expect_bad([](IngestOptions& o) { o.speed = kNaN; }, "--speed");
  expect_bad([](IngestOptions& o) { o.speed = kInf; }, "--speed");
  expect_bad([](IngestOptions& o) { o.batch = 0; }, "--batch");
  expect_bad([](IngestOptions& o) { o.batch = kMaxBatch + 1; }, "--batch");
  expect_bad([](IngestOptions& o) { o.seconds = 0; }, "--seconds");
  expect_bad([](IngestOptions& o) { o.seconds = -2; }, "--seconds");
  expect_bad([](IngestOptions& o) { o.seconds = kNaN; }, "--seconds");
  expect_bad(
      [](IngestOptions& o) {
        o.tier_bitrates_bps = {4000, 0};
      },
      "--tiers");
  expect_bad([](IngestOptions& o) { o.tier_bitrates_bps = {kInf}; }, "--tiers");
}

TEST(ParseMotionTypeTest, KnownAndUnknown) {
  EXPECT_EQ(*ParseMotionType("conversational"),
            motion::MotionType::kConversational);
  EXPECT_EQ(*ParseMotionType("dance"), motion::MotionType::kDance);
  EXPECT_EQ(ParseMotionType("Dance").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseMotionType("").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(FormatIngestProgressTest, Line) {
  EXPECT_EQ(FormatIngestProgress({3, 120, 360}),
            "    3 s     120 frames/s  (360 sent)");
}

// ---------------------------------------------------------------- sources

TEST(ClipSourceTest, OnceThenEnds) {
  ClipSource source(SmallClip(3, 30), /*loop=*/false);
  EXPECT_EQ(source.skeleton().num_channels(), 4);
  EXPECT_EQ(source.sample_rate_hz(), 30);
  std::vector<double> values;
  ASSERT_TRUE(source.Next(&values));
  EXPECT_THAT(values, ElementsAre(0, 0, 0, 0));
  ASSERT_TRUE(source.Next(&values));
  EXPECT_THAT(values, ElementsAre(0.25, 0.5, 2.5, -0.25));
  ASSERT_TRUE(source.Next(&values));
  EXPECT_FALSE(source.Next(&values));
  EXPECT_FALSE(source.Next(&values));
}

TEST(ClipSourceTest, LoopsForever) {
  ClipSource source(SmallClip(3, 30), /*loop=*/true);
  std::vector<double> values;
  std::vector<double> first_channel;
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE(source.Next(&values));
    first_channel.push_back(values[0]);
  }
  EXPECT_THAT(first_channel, ElementsAre(0, 0.25, 0.5, 0, 0.25, 0.5, 0));
}

TEST(ClipSourceTest, EmptyClipEndsEvenWhenLooping) {
  ClipSource source(SmallClip(0, 30), /*loop=*/true);
  std::vector<double> values;
  EXPECT_FALSE(source.Next(&values));
}

TEST(SyntheticFrameSourceTest, EndlessThesisFrames) {
  SyntheticFrameSource source(motion::MotionType::kDance, 7);
  EXPECT_EQ(source.sample_rate_hz(), 30);
  std::vector<double> values;
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(source.Next(&values));
  EXPECT_EQ(static_cast<int>(values.size()),
            motion::ThesisSkeleton().num_channels());
}

// ---------------------------------------------------------------- ingest

// A clock that only moves when slept on.
class FakeClock final : public IngestClock {
 public:
  explicit FakeClock(int64_t now_us) : now_us_(now_us) {}
  int64_t NowMicros() override { return now_us_; }
  void SleepUntilMicros(int64_t time_us) override {
    ++sleeps_;
    now_us_ = std::max(now_us_, time_us);
  }
  int sleeps() const { return sleeps_; }

 private:
  int64_t now_us_;
  int sleeps_ = 0;
};

// Records what is written; fails the write numbered `fail_at` (0: the
// header) and every later one when set.
class FakePublishWriter final
    : public grpc::ClientWriterInterface<v1::PublishRequest> {
 public:
  bool Write(const v1::PublishRequest& request,
             grpc::WriteOptions /*options*/) override {
    if (fail_at.has_value() && attempts_++ >= *fail_at) return false;
    requests.push_back(request);
    return true;
  }
  bool WritesDone() override {
    writes_done = true;
    return true;
  }
  grpc::Status Finish() override {
    ++finishes;
    return finish_status;
  }

  std::optional<int> fail_at;
  grpc::Status finish_status = grpc::Status::OK;
  std::vector<v1::PublishRequest> requests;
  bool writes_done = false;
  int finishes = 0;

 private:
  int attempts_ = 0;
};

// The frames of every batch written, in order.
std::vector<v1::Frame> WrittenFrames(const FakePublishWriter& writer) {
  std::vector<v1::Frame> frames;
  for (const v1::PublishRequest& request : writer.requests) {
    if (!request.has_frames()) continue;
    for (const v1::Frame& f : request.frames().frames()) frames.push_back(f);
  }
  return frames;
}

constexpr int64_t kStart = 1'700'000'000'000'000;  // a plausible epoch time

TEST(RunIngestTest, RealTimePacingStampsAndReports) {
  ClipSource source(SmallClip(4, 2), /*loop=*/false);  // 2 Hz: 0.5 s apart
  IngestOptions options;
  options.stream = "walk";
  options.tier_bitrates_bps = {4000, 16000};
  FakePublishWriter writer;
  FakeClock clock(kStart);
  std::vector<IngestProgress> reports;
  IngestHooks hooks;
  hooks.progress = [&](const IngestProgress& p) { reports.push_back(p); };

  const IngestResult result = RunIngest(source, options, writer, clock, hooks);
  ASSERT_TRUE(result.status.ok()) << result.status;
  EXPECT_EQ(result.frames_sent, 4);
  EXPECT_TRUE(writer.writes_done);
  EXPECT_EQ(writer.finishes, 1);

  ASSERT_EQ(writer.requests.size(), 5u);  // header + 4 single-frame batches
  ASSERT_TRUE(writer.requests[0].has_header());
  const v1::StreamHeader& header = writer.requests[0].header();
  EXPECT_EQ(header.stream(), "walk");
  EXPECT_EQ(header.sample_rate_hz(), 2);
  EXPECT_THAT(header.tier_bitrates_bps(), ElementsAre(4000, 16000));
  ASSERT_EQ(header.skeleton().joints_size(), 2);
  EXPECT_EQ(header.skeleton().joints(1).name(), "Arm");

  const std::vector<v1::Frame> frames = WrittenFrames(writer);
  ASSERT_EQ(frames.size(), 4u);
  // The header gives the first frame as the reference pose, and that frame
  // is still sent, first.
  ASSERT_EQ(header.reference_pose_size(), 4);
  for (int c = 0; c < 4; ++c) {
    EXPECT_EQ(header.reference_pose(c), frames[0].values(c)) << c;
  }
  for (int n = 0; n < 4; ++n) {
    EXPECT_EQ(frames[n].sequence(), static_cast<uint64_t>(n));
    EXPECT_EQ(frames[n].capture_time_us(), kStart + n * 500'000);
    ASSERT_EQ(frames[n].values_size(), 4);
    EXPECT_EQ(frames[n].values(2), 10 * n / 4.0f);
  }
  // The clip ends at 1.5 s: one full second reported, with the 2 frames
  // sent before it (at 0 and 0.5 s).
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].second, 1);
  EXPECT_EQ(reports[0].frames_in_second, 2);
  EXPECT_EQ(reports[0].frames_total, 2);
  EXPECT_EQ(clock.NowMicros(), kStart + 1'500'000);
}

TEST(RunIngestTest, SpeedTwoHalvesTheSchedule) {
  ClipSource source(SmallClip(3, 2), /*loop=*/false);
  IngestOptions options;
  options.stream = "fast";
  options.speed = 2;
  FakePublishWriter writer;
  FakeClock clock(kStart);
  ASSERT_TRUE(RunIngest(source, options, writer, clock).status.ok());
  const std::vector<v1::Frame> frames = WrittenFrames(writer);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[1].capture_time_us(), kStart + 250'000);
  EXPECT_EQ(frames[2].capture_time_us(), kStart + 500'000);
}

TEST(RunIngestTest, SpeedZeroNeverSleeps) {
  ClipSource source(SmallClip(50, 120), /*loop=*/false);
  IngestOptions options;
  options.stream = "burst";
  options.speed = 0;
  FakePublishWriter writer;
  FakeClock clock(kStart);
  const IngestResult result = RunIngest(source, options, writer, clock);
  EXPECT_EQ(result.frames_sent, 50);
  EXPECT_EQ(clock.sleeps(), 0);
  for (const v1::Frame& f : WrittenFrames(writer)) {
    EXPECT_EQ(f.capture_time_us(), kStart);
  }
}

TEST(RunIngestTest, BatchesHoldUpToNFramesAndFlushTheRest) {
  ClipSource source(SmallClip(7, 30), /*loop=*/false);
  IngestOptions options;
  options.stream = "batched";
  options.batch = 3;
  FakePublishWriter writer;
  FakeClock clock(kStart);
  const IngestResult result = RunIngest(source, options, writer, clock);
  EXPECT_EQ(result.frames_sent, 7);
  ASSERT_EQ(writer.requests.size(), 4u);  // header, 3, 3, 1
  EXPECT_EQ(writer.requests[1].frames().frames_size(), 3);
  EXPECT_EQ(writer.requests[2].frames().frames_size(), 3);
  EXPECT_EQ(writer.requests[3].frames().frames_size(), 1);
  EXPECT_EQ(writer.requests[3].frames().frames(0).sequence(), 6u);
}

TEST(RunIngestTest, LoopWithSecondsKeepsSequencesIncreasing) {
  ClipSource source(SmallClip(4, 2), /*loop=*/true);
  IngestOptions options;
  options.stream = "loop";
  options.seconds = 5;  // 10 frames at 2 Hz
  FakePublishWriter writer;
  FakeClock clock(kStart);
  const IngestResult result = RunIngest(source, options, writer, clock);
  EXPECT_EQ(result.frames_sent, 10);
  const std::vector<v1::Frame> frames = WrittenFrames(writer);
  ASSERT_EQ(frames.size(), 10u);
  std::vector<float> first_channel;
  for (int n = 0; n < 10; ++n) {
    EXPECT_EQ(frames[n].sequence(), static_cast<uint64_t>(n));
    first_channel.push_back(frames[n].values(0));
  }
  EXPECT_THAT(first_channel,
              ElementsAre(0, 0.25, 0.5, 0.75, 0, 0.25, 0.5, 0.75, 0, 0.25));
}

TEST(RunIngestTest, SyntheticSourceEndsOnlyWithSeconds) {
  SyntheticFrameSource source(motion::MotionType::kConversational, 1);
  IngestOptions options;
  options.stream = "synthetic";
  options.speed = 0;
  options.seconds = 2;  // 60 frames at 30 Hz
  options.batch = 16;
  FakePublishWriter writer;
  FakeClock clock(kStart);
  const IngestResult result = RunIngest(source, options, writer, clock);
  EXPECT_EQ(result.frames_sent, 60);
  EXPECT_EQ(writer.requests[0].header().sample_rate_hz(), 30);
  EXPECT_EQ(WrittenFrames(writer).back().sequence(), 59u);
}

TEST(RunIngestTest, FailedWriteEndsWithTheServersStatus) {
  ClipSource source(SmallClip(10, 30), /*loop=*/false);
  IngestOptions options;
  options.stream = "rejected";
  FakePublishWriter writer;
  writer.fail_at = 3;  // header and 2 frames go through
  writer.finish_status =
      grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "frame 2: bad value");
  FakeClock clock(kStart);
  const IngestResult result = RunIngest(source, options, writer, clock);
  EXPECT_EQ(result.frames_sent, 2);
  EXPECT_EQ(result.status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(result.status.message()),
              HasSubstr("publish 'rejected': frame 2: bad value"));
  EXPECT_FALSE(writer.writes_done);  // the call is already over
  EXPECT_EQ(writer.finishes, 1);
}

TEST(RunIngestTest, RejectedHeaderSendsNoFrames) {
  ClipSource source(SmallClip(10, 30), /*loop=*/false);
  IngestOptions options;
  options.stream = "taken";
  FakePublishWriter writer;
  writer.fail_at = 0;
  writer.finish_status =
      grpc::Status(grpc::StatusCode::ALREADY_EXISTS, "stream taken is live");
  FakeClock clock(kStart);
  const IngestResult result = RunIngest(source, options, writer, clock);
  EXPECT_EQ(result.frames_sent, 0);
  EXPECT_EQ(result.status.code(), absl::StatusCode::kAlreadyExists);
  EXPECT_TRUE(writer.requests.empty());
}

TEST(RunIngestTest, StopHookEndsCleanly) {
  ClipSource source(SmallClip(4, 30), /*loop=*/true);
  IngestOptions options;
  options.stream = "stopped";
  FakePublishWriter writer;
  FakeClock clock(kStart);
  IngestHooks hooks;
  hooks.stop = [&writer] { return writer.requests.size() >= 3; };
  const IngestResult result = RunIngest(source, options, writer, clock, hooks);
  EXPECT_TRUE(result.status.ok());
  EXPECT_EQ(result.frames_sent, 2);
  EXPECT_TRUE(writer.writes_done);
}

// ---------------------------------------------------------------- percentile

TEST(PercentileTest, NearestRankByHand) {
  const std::vector<double> ten = {7, 1, 10, 3, 2, 9, 4, 6, 5, 8};
  EXPECT_EQ(Percentile(ten, 50), 5);   // ceil(5) = 5th smallest
  EXPECT_EQ(Percentile(ten, 99), 10);  // ceil(9.9) = 10th
  EXPECT_EQ(Percentile(ten, 10), 1);   // ceil(1) = 1st
  EXPECT_EQ(Percentile(ten, 11), 2);   // ceil(1.1) = 2nd
  EXPECT_EQ(Percentile(ten, 0), 1);
  EXPECT_EQ(Percentile(ten, 100), 10);
  const std::vector<double> four = {4, 1, 3, 2};
  EXPECT_EQ(Percentile(four, 50), 2);  // ceil(2) = 2nd
  EXPECT_EQ(Percentile(four, 51), 3);  // ceil(2.04) = 3rd
  EXPECT_EQ(Percentile(four, 99), 4);
}

TEST(PercentileTest, EdgeCases) {
  EXPECT_TRUE(std::isnan(Percentile({}, 50)));
  EXPECT_EQ(Percentile({42}, 0), 42);
  EXPECT_EQ(Percentile({42}, 50), 42);
  EXPECT_EQ(Percentile({42}, 100), 42);
  EXPECT_EQ(Percentile({1, 2, 3}, 150), 3);  // clamped to 100
  EXPECT_EQ(Percentile({1, 2, 3}, -5), 1);   // clamped to 0
  EXPECT_EQ(Percentile({-3, -1, -2}, 50), -2);
}

// ---------------------------------------------------------------- player

v1::SubscribeResponse StartMessage(const Clip& clip, uint64_t first_sequence,
                                   const std::string& codec_header = "") {
  v1::SubscribeResponse response;
  v1::SubscriptionStart* start = response.mutable_start();
  proto::StreamDescription description;
  description.name = "test";
  description.skeleton = clip.skeleton;
  description.sample_rate_hz = clip.sample_rate_hz;
  *start->mutable_header() = proto::StreamHeaderToProto(description);
  start->set_tier_bitrate_bps(4000);
  start->set_codec_header(codec_header);
  start->set_first_sequence(first_sequence);
  return response;
}

// DECODED delivery: the frames of `clip` with the given sequence numbers,
// captured at 1000 us * (sequence + 1), sent at `server_us`.
v1::SubscribeResponse FramesMessage(const Clip& clip,
                                    const std::vector<uint64_t>& sequences,
                                    int64_t server_us) {
  v1::SubscribeResponse response;
  v1::DecodedFrames* frames = response.mutable_frames();
  for (uint64_t s : sequences) {
    const auto row = clip.frames.row(static_cast<Eigen::Index>(s));
    proto::FrameToProto(absl::MakeConstSpan(row.data(), row.size()), s,
                        1000 * static_cast<int64_t>(s + 1),
                        frames->add_frames());
  }
  frames->set_server_time_us(server_us);
  return response;
}

TEST(PlayerTest, DataBeforeStartIsAnError) {
  Player player(true);
  const Clip clip = SmallClip(2, 30);
  EXPECT_EQ(player.Consume(FramesMessage(clip, {0}, 1), 2).code(),
            absl::StatusCode::kFailedPrecondition);
  EXPECT_FALSE(player.started());
  EXPECT_EQ(player.clip().status().code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(PlayerTest, SecondStartIsAnError) {
  Player player(true);
  const Clip clip = SmallClip(2, 30);
  ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
  EXPECT_EQ(player.Consume(StartMessage(clip, 0), 2).code(),
            absl::StatusCode::kFailedPrecondition);
}

TEST(PlayerTest, BadStartMessages) {
  const Clip clip = SmallClip(2, 30);
  {
    Player player(true);
    v1::SubscribeResponse start = StartMessage(clip, 0);
    start.mutable_start()->mutable_header()->set_sample_rate_hz(0);
    EXPECT_EQ(player.Consume(start, 1).code(),
              absl::StatusCode::kInvalidArgument);
    EXPECT_FALSE(player.started());
  }
  {
    Player player(true);
    v1::SubscribeResponse start = StartMessage(clip, 0);
    start.mutable_start()->add_groups("left_tail");
    const absl::Status status = player.Consume(start, 1);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(status.message()), HasSubstr("left_tail"));
  }
  {
    Player player(true);
    const absl::Status status =
        player.Consume(StartMessage(clip, 0, "not a codec header"), 1);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(status.message()), HasSubstr("codec header"));
  }
}

TEST(PlayerTest, DecodedFramesCountsGapsAndLatency) {
  const Clip clip = SmallClip(8, 30);
  Player player(true);
  ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 100).ok());
  EXPECT_TRUE(player.started());
  EXPECT_EQ(player.skeleton().num_channels(), 4);
  EXPECT_EQ(player.sample_rate_hz(), 30);

  // Frames 0 and 1: captured at 1000, 2000 us; server 3000; received 6000.
  const v1::SubscribeResponse first = FramesMessage(clip, {0, 1}, 3000);
  ASSERT_TRUE(player.Consume(first, 6000).ok());
  // Frame 4 (2 and 3 lost without a Gap message): captured 5000 us.
  ASSERT_TRUE(player.Consume(FramesMessage(clip, {4}, 6000), 9000).ok());

  PlayStats window = player.TakeWindow();
  EXPECT_EQ(window.frames, 3);
  EXPECT_EQ(window.gaps, 1);
  EXPECT_EQ(window.frames_skipped, 2);
  EXPECT_EQ(window.decode_errors, 0);
  EXPECT_EQ(window.bytes,
            static_cast<int64_t>(
                first.frames().ByteSizeLong() +
                FramesMessage(clip, {4}, 6000).frames().ByteSizeLong()));
  // Per message, from the last frame's capture time: (3000 - 2000) us and
  // (6000 - 5000) us at the server, (6000 - 2000), (9000 - 5000) here.
  EXPECT_THAT(window.server_latency_ms, ElementsAre(1.0, 1.0));
  EXPECT_THAT(window.receive_latency_ms, ElementsAre(4.0, 4.0));
  EXPECT_EQ(player.TakeWindow().frames, 0);  // reset
  EXPECT_EQ(player.totals().frames, 3);      // totals stay

  // A Gap message: 2 frames skipped, resume at 7.
  v1::SubscribeResponse gap;
  gap.mutable_gap()->set_frames_skipped(2);
  gap.mutable_gap()->set_resume_sequence(7);
  ASSERT_TRUE(player.Consume(gap, 10000).ok());
  ASSERT_TRUE(player.Consume(FramesMessage(clip, {7}, 9000), 10000).ok());
  EXPECT_EQ(player.totals().frames, 4);
  EXPECT_EQ(player.totals().gaps, 2);
  EXPECT_EQ(player.totals().frames_skipped, 4);

  // The clip: sequences 0..7, lost ones holding the previous frame.
  absl::StatusOr<Clip> out = player.clip();
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->num_frames(), 8);
  EXPECT_EQ(player.held_frames(), 4);
  const std::vector<int> source_row = {0, 1, 1, 1, 4, 4, 4, 7};
  for (int r = 0; r < 8; ++r) {
    EXPECT_EQ(out->frames.row(r), clip.frames.row(source_row[r])) << r;
  }
}

TEST(PlayerTest, DecodedFramesThatDoNotFitAreErrors) {
  const Clip clip = SmallClip(4, 30);
  {
    Player player(false);
    ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
    v1::SubscribeResponse frames = FramesMessage(clip, {0}, 1);
    frames.mutable_frames()->mutable_frames(0)->add_values(1);  // 5 values
    EXPECT_EQ(player.Consume(frames, 2).code(),
              absl::StatusCode::kInvalidArgument);
  }
  {
    Player player(false);
    ASSERT_TRUE(player.Consume(StartMessage(clip, 2), 1).ok());
    const absl::Status status = player.Consume(FramesMessage(clip, {1}, 1), 2);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(status.message()), HasSubstr("backwards"));
  }
  {
    Player player(false);
    ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
    v1::SubscribeResponse frames = FramesMessage(clip, {0}, 1);
    frames.mutable_frames()->mutable_frames(0)->set_values(
        1, std::numeric_limits<float>::infinity());
    EXPECT_EQ(player.Consume(frames, 2).code(),
              absl::StatusCode::kInvalidArgument);
  }
  {
    // A packet without a codec header in the start message.
    Player player(false);
    ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
    v1::SubscribeResponse packet;
    packet.mutable_packet()->set_last_sequence(0);
    EXPECT_EQ(player.Consume(packet, 2).code(),
              absl::StatusCode::kInvalidArgument);
  }
  {
    // Without keep_frames there is no clip.
    Player player(false);
    ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
    EXPECT_EQ(player.clip().status().code(),
              absl::StatusCode::kFailedPrecondition);
  }
}

TEST(PlayerTest, CaptureTimeZeroGivesNoLatencySample) {
  const Clip clip = SmallClip(2, 30);
  Player player(false);
  ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
  v1::SubscribeResponse frames = FramesMessage(clip, {0}, 5000);
  frames.mutable_frames()->mutable_frames(0)->set_capture_time_us(0);
  ASSERT_TRUE(player.Consume(frames, 6000).ok());
  EXPECT_EQ(player.totals().frames, 1);
  EXPECT_TRUE(player.totals().server_latency_ms.empty());
  EXPECT_TRUE(player.totals().receive_latency_ms.empty());
}

TEST(PlayerTest, UnknownMessageKindIsIgnored) {
  const Clip clip = SmallClip(2, 30);
  Player player(false);
  ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
  EXPECT_TRUE(player.Consume(v1::SubscribeResponse(), 2).ok());
  EXPECT_EQ(player.totals().frames, 0);
}

// Packets of `clip` from the real encoder (low delay, intra every 3 frames
// at 30 Hz), with their reconstruction.
struct EncodedClip {
  std::string codec_header;
  std::vector<codec::EncodedPacket> packets;
};

EncodedClip Encode(const Clip& clip) {
  codec::EncoderConfig config;
  config.mode = codec::CodecMode::kLowDelay;
  config.target_bps = 4000;
  config.intra_interval_s = 0.1;
  auto encoder =
      codec::StreamEncoder::Create(clip.skeleton, clip.sample_rate_hz, config);
  EXPECT_TRUE(encoder.ok()) << encoder.status();
  EncodedClip out;
  out.codec_header = codec::SerializeStreamHeader((*encoder)->header());
  for (int n = 0; n < clip.num_frames(); ++n) {
    const auto row = clip.frames.row(n);
    EXPECT_TRUE(
        (*encoder)
            ->Encode(absl::MakeConstSpan(row.data(), row.size()), &out.packets)
            .ok());
  }
  (*encoder)->Flush(&out.packets);
  return out;
}

v1::SubscribeResponse PacketMessage(const codec::EncodedPacket& encoded,
                                    int64_t capture_us, int64_t server_us) {
  v1::SubscribeResponse response;
  v1::Packet* packet = response.mutable_packet();
  packet->set_data(encoded.packet.bytes);
  packet->set_first_sequence(static_cast<uint64_t>(encoded.packet.first_frame));
  packet->set_last_sequence(static_cast<uint64_t>(
      encoded.packet.first_frame + encoded.packet.num_frames - 1));
  packet->set_intra(encoded.packet.intra);
  packet->set_capture_time_us(capture_us);
  packet->set_server_time_us(server_us);
  return response;
}

TEST(PlayerTest, EncodedPacketsDecodeToTheEncodersReconstruction) {
  const Clip clip = SmallClip(12, 30);
  const EncodedClip encoded = Encode(clip);
  ASSERT_EQ(encoded.packets.size(), 12u);
  Player player(true);
  ASSERT_TRUE(
      player.Consume(StartMessage(clip, 0, encoded.codec_header), 1).ok());
  int64_t bytes = 0;
  for (const codec::EncodedPacket& p : encoded.packets) {
    bytes += static_cast<int64_t>(p.packet.bytes.size());
    ASSERT_TRUE(player.Consume(PacketMessage(p, 1000, 3000), 4000).ok());
  }
  EXPECT_EQ(player.totals().frames, 12);
  EXPECT_EQ(player.totals().frames_skipped, 0);
  EXPECT_EQ(player.totals().gaps, 0);
  EXPECT_EQ(player.totals().bytes, bytes);
  EXPECT_EQ(player.totals().server_latency_ms.size(), 12u);
  EXPECT_EQ(Percentile(player.totals().server_latency_ms, 50), 2.0);
  EXPECT_EQ(Percentile(player.totals().receive_latency_ms, 99), 3.0);
  absl::StatusOr<Clip> out = player.clip();
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->num_frames(), 12);
  for (int n = 0; n < 12; ++n) {
    EXPECT_EQ(out->frames.row(n), encoded.packets[n].reconstruction.row(0))
        << "frame " << n;
  }
}

TEST(PlayerTest, JoiningBetweenIntraPacketsWaitsForOne) {
  const Clip clip = SmallClip(12, 30);
  const EncodedClip encoded = Encode(clip);
  ASSERT_TRUE(encoded.packets[0].packet.intra);
  ASSERT_FALSE(encoded.packets[1].packet.intra);
  ASSERT_FALSE(encoded.packets[2].packet.intra);
  ASSERT_TRUE(encoded.packets[3].packet.intra);
  Player player(true);
  ASSERT_TRUE(
      player.Consume(StartMessage(clip, 1, encoded.codec_header), 1).ok());
  for (size_t i = 1; i < encoded.packets.size(); ++i) {
    ASSERT_TRUE(
        player.Consume(PacketMessage(encoded.packets[i], 1, 1), 1).ok());
  }
  EXPECT_EQ(player.totals().frames, 9);          // 3..11
  EXPECT_EQ(player.totals().frames_skipped, 2);  // 1 and 2: no intra yet
  EXPECT_EQ(player.totals().decode_errors, 0);
  absl::StatusOr<Clip> out = player.clip();
  ASSERT_TRUE(out.ok());
  ASSERT_EQ(out->num_frames(), 9);
  EXPECT_EQ(out->frames.row(0), encoded.packets[3].reconstruction.row(0));
}

TEST(PlayerTest, CorruptAndInconsistentPackets) {
  const Clip clip = SmallClip(6, 30);
  const EncodedClip encoded = Encode(clip);
  {
    // A corrupt packet is counted and skipped; the next intra resyncs.
    Player player(true);
    ASSERT_TRUE(
        player.Consume(StartMessage(clip, 0, encoded.codec_header), 1).ok());
    v1::SubscribeResponse bad = PacketMessage(encoded.packets[0], 1, 1);
    bad.mutable_packet()->set_data("\xff\xff\xff\xff garbage");
    ASSERT_TRUE(player.Consume(bad, 1).ok());
    for (size_t i = 1; i < encoded.packets.size(); ++i) {
      ASSERT_TRUE(
          player.Consume(PacketMessage(encoded.packets[i], 1, 1), 1).ok());
    }
    EXPECT_EQ(player.totals().decode_errors, 1);
    EXPECT_EQ(player.totals().frames_skipped, 3);  // 0 (corrupt), 1, 2
    EXPECT_EQ(player.totals().frames, 3);          // 3, 4, 5
  }
  {
    // A packet claiming 3 frames that decodes to 1.
    Player player(true);
    ASSERT_TRUE(
        player.Consume(StartMessage(clip, 0, encoded.codec_header), 1).ok());
    v1::SubscribeResponse wrong = PacketMessage(encoded.packets[0], 1, 1);
    wrong.mutable_packet()->set_last_sequence(2);
    EXPECT_EQ(player.Consume(wrong, 1).code(), absl::StatusCode::kDataLoss);
  }
  {
    Player player(true);
    ASSERT_TRUE(
        player.Consume(StartMessage(clip, 0, encoded.codec_header), 1).ok());
    v1::SubscribeResponse reversed = PacketMessage(encoded.packets[0], 1, 1);
    reversed.mutable_packet()->set_first_sequence(5);
    reversed.mutable_packet()->set_last_sequence(4);
    EXPECT_EQ(player.Consume(reversed, 1).code(), absl::StatusCode::kDataLoss);
  }
  {
    // A repeated packet goes backwards.
    Player player(true);
    ASSERT_TRUE(
        player.Consume(StartMessage(clip, 0, encoded.codec_header), 1).ok());
    ASSERT_TRUE(
        player.Consume(PacketMessage(encoded.packets[0], 1, 1), 1).ok());
    EXPECT_EQ(player.Consume(PacketMessage(encoded.packets[0], 1, 1), 1).code(),
              absl::StatusCode::kInvalidArgument);
  }
}

TEST(PlayerTest, WritesTheReceivedFramesAsBvh) {
  const Clip clip = SmallClip(5, 30);
  Player player(true);
  ASSERT_TRUE(player.Consume(StartMessage(clip, 0), 1).ok());
  ASSERT_TRUE(player.Consume(FramesMessage(clip, {0, 1, 2}, 1), 1).ok());
  ASSERT_TRUE(player.Consume(FramesMessage(clip, {4}, 1), 1).ok());
  absl::StatusOr<Clip> out = player.clip();
  ASSERT_TRUE(out.ok());
  const std::string path =
      ::testing::TempDir() + "/player_out_" + std::to_string(getpid()) + ".bvh";
  ASSERT_TRUE(motion::WriteBvhFile(*out, path).ok());
  absl::StatusOr<Clip> back = motion::ReadBvhFile(path);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_TRUE(back->skeleton.SameLayout(clip.skeleton));
  EXPECT_NEAR(back->sample_rate_hz, 30, 1e-9);
  ASSERT_EQ(back->num_frames(), 5);
  EXPECT_EQ(back->frames.row(2), clip.frames.row(2));
  EXPECT_EQ(back->frames.row(3), clip.frames.row(2));  // held
  EXPECT_EQ(back->frames.row(4), clip.frames.row(4));
}

TEST(FormatPlayTest, HeaderAndLine) {
  EXPECT_THAT(FormatPlayHeader(false), HasSubstr("codec packet data"));
  EXPECT_THAT(FormatPlayHeader(true), HasSubstr("DecodedFrames"));
  EXPECT_THAT(FormatPlayHeader(false),
              HasSubstr("srv = server_time - capture_time"));
  PlayStats window;
  window.frames = 120;
  window.gaps = 1;
  window.frames_skipped = 7;
  window.bytes = 500;  // 4000 bit over 1 s
  window.server_latency_ms = {1, 2, 3, 4};
  window.receive_latency_ms = {5};
  EXPECT_EQ(FormatPlayLine(3, window, 1),
            "    3.0     120     1        7      4.00      2.0      4.0      "
            "5.0      5.0");
  PlayStats empty;
  EXPECT_EQ(FormatPlayLine(1, empty, 2),
            "    1.0       0     0        0      0.00        -        -      "
            "  -        -");
  // 500 bytes over 2 s: 2 kbit/s.
  EXPECT_THAT(FormatPlayLine(1, window, 2), HasSubstr(" 2.00 "));
}

// ---------------------------------------------------------------- monitor

v1::StreamStats MakeStats(const std::string& name, uint64_t frames,
                          std::vector<double> tiers) {
  v1::StreamStats stats;
  stats.set_stream(name);
  stats.set_frames_ingested(frames);
  stats.set_subscribers(static_cast<uint32_t>(tiers.size()));
  for (double bps : tiers) {
    v1::TierStats* tier = stats.add_tiers();
    tier->set_bitrate_bps(bps);
    tier->set_measured_bitrate_bps(bps * 0.99);
    tier->set_subscribers(1);
    tier->set_frames_skipped(3);
    v1::GroupQuality* all = tier->mutable_all();
    all->set_group("all");
    all->set_psnr_db(40.04);
    all->set_vpsnr_db(kInf);
    all->set_total_psnr_db(kNaN);
    all->set_total_vpsnr_db(30.06);
    v1::GroupQuality* arm = tier->add_groups();
    arm->set_group("left_arm");
    arm->set_psnr_db(50);
    arm->set_vpsnr_db(45);
    arm->set_total_psnr_db(49);
    arm->set_total_vpsnr_db(44);
  }
  return stats;
}

std::vector<std::string> Lines(const std::string& text) {
  return absl::StrSplit(text, '\n', absl::SkipEmpty());
}

TEST(FormatDbTest, Values) {
  EXPECT_EQ(FormatDb(38.04), "38.0");
  EXPECT_EQ(FormatDb(38.06), "38.1");
  EXPECT_EQ(FormatDb(kInf), "inf");
  EXPECT_EQ(FormatDb(-kInf), "-inf");
  EXPECT_EQ(FormatDb(kNaN), "-");
  EXPECT_EQ(FormatKbps(4000), "4.00");
  EXPECT_EQ(FormatKbps(15840), "15.84");
}

TEST(FormatStatsTableTest, NoStreams) {
  const std::vector<std::string> lines = Lines(FormatStatsTable({}));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_THAT(lines[0], HasSubstr("VPSNR tot"));
  EXPECT_EQ(lines[2], "(no live streams)");
}

TEST(FormatStatsTableTest, OneRowPerTier) {
  const std::vector<v1::StreamStats> streams = {
      MakeStats("demo", 1234, {4000, 16000})};
  const std::vector<std::string> lines = Lines(FormatStatsTable(streams));
  ASSERT_EQ(lines.size(), 4u);  // 2 header lines + 2 tiers
  EXPECT_EQ(lines[2],
            "demo        1234     2 | 4.00              3.96     1    40.0 "
            "    inf        -      30.1        3");
  EXPECT_EQ(lines[3],
            "                       | 16.00            15.84     1    40.0 "
            "    inf        -      30.1        3");
  // The header's columns line up with the rows'.
  EXPECT_EQ(lines[0].find('|'), lines[2].find('|'));
  EXPECT_EQ(lines[0].size(), lines[2].size());
}

TEST(FormatStatsTableTest, ATargetOutOfReachIsShownUnderItsTier) {
  std::vector<v1::StreamStats> streams = {MakeStats("demo", 1234, {20, 4000})};
  streams[0].mutable_tiers(0)->set_rate_warning(
      "target 20 bit/s is below what this skeleton needs");
  const std::vector<std::string> lines = Lines(FormatStatsTable(streams));
  ASSERT_EQ(lines.size(), 5u);  // 2 header lines, 2 tiers, 1 warning
  EXPECT_THAT(lines[2], HasSubstr("| 0.02 "));
  EXPECT_EQ(lines[3],
            "                       |   out of reach: target 20 bit/s is "
            "below what this skeleton needs");
  EXPECT_THAT(lines[4], HasSubstr("| 4.00 "));
}

TEST(FormatStatsTableTest, PerGroupRows) {
  const std::vector<v1::StreamStats> streams = {
      MakeStats("demo", 1234, {4000})};
  const std::vector<std::string> lines =
      Lines(FormatStatsTable(streams, /*per_group=*/true));
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_THAT(lines[3], HasSubstr("  left_arm"));
  EXPECT_THAT(lines[3], HasSubstr("50.0    45.0     49.0      44.0"));
}

TEST(FormatStatsTableTest, StreamWithoutTiersAndLongNames) {
  const std::string long_name(60, 'x');
  const std::vector<v1::StreamStats> streams = {MakeStats("idle", 0, {}),
                                                MakeStats(long_name, 1, {})};
  const std::vector<std::string> lines = Lines(FormatStatsTable(streams));
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_THAT(lines[2], HasSubstr("| -"));
  EXPECT_THAT(lines[2], Not(HasSubstr("nan")));
  // Names are cut to 40 characters.
  EXPECT_THAT(lines[3], HasSubstr(std::string(37, 'x') + "..."));
  EXPECT_THAT(lines[3], Not(HasSubstr(std::string(38, 'x'))));
  EXPECT_EQ(lines[2].find('|'), lines[3].find('|'));
}

TEST(FormatStreamListTest, Rows) {
  const std::vector<v1::StreamStats> streams = {
      MakeStats("demo", 1234, {4000, 16000}), MakeStats("idle", 0, {})};
  const std::vector<std::string> lines = Lines(FormatStreamList(streams));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "stream     frames subscribers  tiers (kbit/s)");
  EXPECT_EQ(lines[1], "demo         1234           2  4, 16");
  EXPECT_EQ(lines[2], "idle            0           0  -");
  EXPECT_THAT(FormatStreamList({}), HasSubstr("(no live streams)"));
}

// ---------------------------------------------------------------- binaries

std::string ReadFile(const std::string& path) {
  std::ifstream file(path);
  std::stringstream text;
  text << file.rdbuf();
  return text.str();
}

// Starts `argv` with stdout and stderr to files; returns its pid.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& out,
            const std::string& err) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int out_fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err_fd = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(out_fd, STDOUT_FILENO);
    dup2(err_fd, STDERR_FILENO);
    std::vector<char*> args;
    for (const std::string& a : argv)
      args.push_back(const_cast<char*>(a.data()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  return pid;
}

// The exit code, or -1 after killing it when it ran past `timeout`.
int WaitExit(pid_t pid, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct ProcessResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

const std::string& MocastBinary() {
  static const std::string path =
      std::string(MOCAST_BINARY_DIR) + "/client/mocast";
  return path;
}

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "/streaming_test_" + std::to_string(getpid()) +
         "_" + name;
}

// Runs `mocast args...` to completion (killed after 60 s).
ProcessResult RunMocast(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {MocastBinary()};
  argv.insert(argv.end(), args.begin(), args.end());
  static int counter = 0;
  const std::string out = TempPath("run" + std::to_string(++counter) + ".out");
  const std::string err = out + ".err";
  ProcessResult run;
  run.exit_code = WaitExit(Spawn(argv, out, err), std::chrono::seconds(60));
  run.out = ReadFile(out);
  run.err = ReadFile(err);
  std::remove(out.c_str());
  std::remove(err.c_str());
  return run;
}

// A background `mocast` process, killed when it goes out of scope.
class Background {
 public:
  explicit Background(const std::vector<std::string>& args)
      : out_(TempPath("bg" + std::to_string(++counter_) + ".out")) {
    std::vector<std::string> argv = {MocastBinary()};
    argv.insert(argv.end(), args.begin(), args.end());
    pid_ = Spawn(argv, out_, out_ + ".err");
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  ~Background() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    std::remove(out_.c_str());
    std::remove((out_ + ".err").c_str());
  }
  void Signal(int signal_number) { kill(pid_, signal_number); }
  ProcessResult Wait(std::chrono::seconds timeout) {
    ProcessResult run;
    run.exit_code = WaitExit(pid_, timeout);
    pid_ = -1;
    run.out = ReadFile(out_);
    run.err = ReadFile(out_ + ".err");
    return run;
  }
  std::string out() const { return ReadFile(out_); }

 private:
  static inline int counter_ = 0;
  std::string out_;
  pid_t pid_ = -1;
};

// One mocastd on 127.0.0.1 port 0 for the whole suite.
class StreamingBinaryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string server =
        std::string(MOCAST_BINARY_DIR) + "/server/mocastd";
    if (!std::filesystem::exists(server) ||
        !std::filesystem::exists(MocastBinary())) {
      return;
    }
    server_out_ = new std::string(TempPath("mocastd.out"));
    // A deep subscriber queue and no rate limit: --speed 0 ingests seconds
    // of motion at once.
    server_pid_ =
        Spawn({server, "--listen", "127.0.0.1:0", "--metrics-listen", "",
               "--subscriber-queue", "120", "--max-rate-factor", "0"},
              *server_out_, *server_out_ + ".err");
    const std::regex listening("mocastd listening on (\\S+)");
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (std::chrono::steady_clock::now() < deadline) {
      std::smatch match;
      const std::string out = ReadFile(*server_out_);
      if (std::regex_search(out, match, listening)) {
        address_ = new std::string(match[1]);
        return;
      }
      if (waitpid(server_pid_, nullptr, WNOHANG) != 0) break;  // it died
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    start_error_ = new std::string(
        "mocastd did not print its address: " + ReadFile(*server_out_) +
        ReadFile(*server_out_ + ".err"));
  }

  static void TearDownTestSuite() {
    if (server_pid_ > 0) {
      kill(server_pid_, SIGTERM);
      if (WaitExit(server_pid_, std::chrono::seconds(20)) != 0) {
        ADD_FAILURE() << "mocastd did not stop cleanly on SIGTERM";
      }
      server_pid_ = -1;
    }
    if (server_out_ != nullptr) {
      std::remove(server_out_->c_str());
      std::remove((*server_out_ + ".err").c_str());
    }
  }

  void SetUp() override {
    if (server_pid_ <= 0) {
      GTEST_SKIP() << "needs " << MOCAST_BINARY_DIR << "/server/mocastd and "
                   << MocastBinary()
                   << ": build the mocastd and mocast targets";
    }
    ASSERT_NE(address_, nullptr) << *start_error_;
  }

  static const std::string& address() { return *address_; }

  static inline pid_t server_pid_ = -1;
  static inline std::string* server_out_ = nullptr;
  static inline std::string* address_ = nullptr;
  static inline std::string* start_error_ = nullptr;
};

std::string BundledClip() {
  return std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh";
}

// Polls `mocast streams` until `name` is listed (at most 20 s).
bool WaitForStream(const std::string& address, const std::string& name) {
  for (int i = 0; i < 100; ++i) {
    const ProcessResult run = RunMocast({"streams", "--server", address});
    if (run.exit_code == 0 && run.out.find(name) != std::string::npos) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

TEST_F(StreamingBinaryTest, IngestAtFullSpeedWhilePlayWritesBvh) {
  const std::string stream = "ingest-play";
  const std::string bvh = TempPath("played.bvh");
  struct RemoveAtEnd {
    std::string path;
    ~RemoveAtEnd() { std::remove(path.c_str()); }
  } remove_played{bvh};
  Background play({"play", "--server", address(), "--stream", stream, "--wait",
                   "--out", bvh});
  // Let the subscription reach the server before the stream exists (it
  // would still pass if it joined late: see first_sequence below).
  for (int i = 0; i < 100 && play.out().find("waiting") == std::string::npos;
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));

  const ProcessResult ingest =
      RunMocast({"ingest", "--server", address(), "--stream", stream, "--speed",
                 "0", "--batch", "8", BundledClip()});
  ASSERT_EQ(ingest.exit_code, 0) << ingest.out << ingest.err;
  EXPECT_THAT(ingest.out, HasSubstr("994 frames sent, 994 accepted"));

  const ProcessResult played = play.Wait(std::chrono::seconds(60));
  ASSERT_EQ(played.exit_code, 0) << played.out << played.err;
  EXPECT_THAT(played.out, HasSubstr("encoded delivery"));
  EXPECT_THAT(played.out, HasSubstr("srv = server_time - capture_time"));
  std::smatch match;
  ASSERT_TRUE(
      std::regex_search(played.out, match, std::regex("first frame (\\d+)")))
      << played.out;
  const int first = std::stoi(match[1]);
  ASSERT_TRUE(std::regex_search(
      played.out, match, std::regex("done: (\\d+) frames, (\\d+) gaps")));
  const int frames = std::stoi(match[1]);
  const int gaps = std::stoi(match[2]);

  absl::StatusOr<Clip> clip = motion::ReadBvhFile(bvh);
  ASSERT_TRUE(clip.ok()) << clip.status() << "\n" << played.out;
  absl::StatusOr<Clip> original = motion::ReadBvhFile(BundledClip());
  ASSERT_TRUE(original.ok());
  EXPECT_TRUE(clip->skeleton.SameLayout(original->skeleton));
  EXPECT_NEAR(clip->sample_rate_hz, original->sample_rate_hz, 1e-6);
  if (gaps == 0) {
    EXPECT_EQ(frames, 994 - first) << played.out;
    EXPECT_EQ(clip->num_frames(), 994 - first) << played.out;
  } else {
    EXPECT_LE(clip->num_frames(), 994 - first) << played.out;
  }
  EXPECT_EQ(first, 0) << "play joined late (slow machine?)\n" << played.out;
}

TEST_F(StreamingBinaryTest, DecodedPlayWithFrameLimit) {
  const std::string stream = "decoded-limit";
  Background ingest({"ingest", "--server", address(), "--stream", stream,
                     "--loop", "--speed", "4", "--seconds", "60",
                     BundledClip()});
  ASSERT_TRUE(WaitForStream(address(), stream)) << ingest.out();
  const std::string bvh = TempPath("decoded.bvh");
  struct RemoveAtEnd {
    std::string path;
    ~RemoveAtEnd() { std::remove(path.c_str()); }
  } remove_decoded{bvh};
  const ProcessResult played =
      RunMocast({"play", "--server", address(), "--stream", stream, "--decoded",
                 "--rate", "16000", "--frames", "200", "--out", bvh});
  ASSERT_EQ(played.exit_code, 0) << played.out << played.err;
  EXPECT_THAT(played.out, HasSubstr("decoded delivery"));
  absl::StatusOr<Clip> clip = motion::ReadBvhFile(bvh);
  ASSERT_TRUE(clip.ok()) << clip.status();
  EXPECT_EQ(clip->num_frames(), 200);

  // At least one progress line before the signal (4x real time: 1 s).
  for (int i = 0; i < 500 && ingest.out().find("frames/s") == std::string::npos;
       ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ingest.Signal(SIGINT);
  const ProcessResult ingested = ingest.Wait(std::chrono::seconds(30));
  EXPECT_EQ(ingested.exit_code, 0) << ingested.out << ingested.err;
  EXPECT_THAT(ingested.out, HasSubstr("accepted by the server"));
  EXPECT_THAT(ingested.out, HasSubstr("frames/s"));
}

TEST_F(StreamingBinaryTest, PlayUnknownStreamIsNotFound) {
  const ProcessResult run =
      RunMocast({"play", "--server", address(), "--stream", "no-such-stream"});
  EXPECT_EQ(run.exit_code, 1) << run.out << run.err;
  EXPECT_THAT(run.err, HasSubstr("NOT_FOUND"));
  EXPECT_THAT(run.err, HasSubstr("no-such-stream"));
}

TEST_F(StreamingBinaryTest, MonitorAndStreamsShowALiveStream) {
  const std::string stream = "monitored";
  Background ingest({"ingest", "--server", address(), "--stream", stream,
                     "--synthetic", "dance", "--tiers", "4000,16k", "--seconds",
                     "120"});
  ASSERT_TRUE(WaitForStream(address(), stream)) << ingest.out();

  const ProcessResult once =
      RunMocast({"monitor", "--server", address(), "--once"});
  ASSERT_EQ(once.exit_code, 0) << once.err;
  EXPECT_THAT(once.out, HasSubstr(stream));
  EXPECT_THAT(once.out, HasSubstr("VPSNR"));
  EXPECT_THAT(once.out, HasSubstr("16.00"));

  const ProcessResult listed = RunMocast({"streams", "--server", address()});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_THAT(listed.out, HasSubstr("4, 16"));

  const ProcessResult one = RunMocast(
      {"monitor", "--server", address(), "--once", "--stream", stream});
  ASSERT_EQ(one.exit_code, 0) << one.err;
  EXPECT_THAT(one.out, HasSubstr(stream));

  const ProcessResult live =
      RunMocast({"monitor", "--server", address(), "--seconds", "2", "--stream",
                 stream, "--groups"});
  ASSERT_EQ(live.exit_code, 0) << live.err;
  // Not a terminal: plain tables appended, no escapes.
  EXPECT_THAT(live.out, HasSubstr("mocast monitor"));
  EXPECT_THAT(live.out, HasSubstr("right_leg"));
  EXPECT_THAT(live.out, Not(HasSubstr("\x1b[")));

  const ProcessResult missing =
      RunMocast({"monitor", "--server", address(), "--once", "--stream",
                 "no-such-stream"});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("NOT_FOUND"));

  ingest.Signal(SIGTERM);
  EXPECT_EQ(ingest.Wait(std::chrono::seconds(30)).exit_code, 0);
}

TEST_F(StreamingBinaryTest, IngestErrors) {
  // A second publisher of a live name.
  const std::string stream = "taken";
  Background first({"ingest", "--server", address(), "--stream", stream,
                    "--synthetic", "conversational", "--seconds", "120"});
  ASSERT_TRUE(WaitForStream(address(), stream)) << first.out();
  const ProcessResult second =
      RunMocast({"ingest", "--server", address(), "--stream", stream,
                 "--synthetic", "dance"});
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_THAT(second.err, HasSubstr("ALREADY_EXISTS"));
  first.Signal(SIGINT);
  EXPECT_EQ(first.Wait(std::chrono::seconds(30)).exit_code, 0);

  // Bad input never reaches the server.
  const ProcessResult missing_file = RunMocast(
      {"ingest", "--server", address(), "--stream", "x", "/no/such.bvh"});
  EXPECT_EQ(missing_file.exit_code, 1);
  EXPECT_THAT(missing_file.err, HasSubstr("/no/such.bvh"));
  const ProcessResult bad_speed =
      RunMocast({"ingest", "--server", address(), "--stream", "x", "--speed",
                 "-1", BundledClip()});
  EXPECT_EQ(bad_speed.exit_code, 1);
  EXPECT_THAT(bad_speed.err, HasSubstr("--speed"));
  const ProcessResult both =
      RunMocast({"ingest", "--server", address(), "--stream", "x",
                 "--synthetic", "dance", BundledClip()});
  EXPECT_EQ(both.exit_code, 1);
  const ProcessResult bad_tiers =
      RunMocast({"ingest", "--server", address(), "--stream", "x", "--tiers",
                 "4000,fast", BundledClip()});
  EXPECT_EQ(bad_tiers.exit_code, 1);
  EXPECT_THAT(bad_tiers.err, HasSubstr("fast"));
  const ProcessResult bad_groups =
      RunMocast({"play", "--server", address(), "--stream", "x", "--groups",
                 "left_tail"});
  EXPECT_EQ(bad_groups.exit_code, 1);
  EXPECT_THAT(bad_groups.err, HasSubstr("left_tail"));
}

TEST(StreamingCommandTest, UnreachableServerIsUnavailable) {
  if (!std::filesystem::exists(MocastBinary())) {
    GTEST_SKIP() << MocastBinary() << " is missing: build the mocast target";
  }
  // Port 1 on loopback: nothing listens there.
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{
           {"play", "--server", "127.0.0.1:1", "--stream", "x"},
           {"monitor", "--server", "127.0.0.1:1", "--once"},
           {"streams", "--server", "127.0.0.1:1"},
           {"ingest", "--server", "127.0.0.1:1", "--stream", "x", "--synthetic",
            "dance"}}) {
    const ProcessResult run = RunMocast(args);
    EXPECT_EQ(run.exit_code, 1) << args[0] << ": " << run.err;
    EXPECT_THAT(run.err, HasSubstr("UNAVAILABLE")) << args[0];
    EXPECT_THAT(run.err, HasSubstr("127.0.0.1:1")) << args[0];
  }
}

}  // namespace
}  // namespace mocast::client
