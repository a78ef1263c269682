#include "client/ingest.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/grpc_channel.h"
#include "proto/convert.h"

namespace mocast::client {

ClipSource::ClipSource(motion::Clip clip, bool loop)
    : clip_(std::move(clip)), loop_(loop) {}

bool ClipSource::Next(std::vector<double>* values) {
  if (clip_.num_frames() == 0) return false;
  if (next_ >= clip_.num_frames()) {
    if (!loop_) return false;
    next_ = 0;
  }
  const auto row = clip_.frames.row(next_++);
  values->assign(row.data(), row.data() + row.size());
  return true;
}

SyntheticFrameSource::SyntheticFrameSource(motion::MotionType type,
                                           uint64_t seed)
    : source_(type, seed) {}

bool SyntheticFrameSource::Next(std::vector<double>* values) {
  values->resize(source_.skeleton().num_channels());
  source_.NextFrame(values->data());
  return true;
}

absl::StatusOr<motion::MotionType> ParseMotionType(const std::string& name) {
  if (name == "conversational") return motion::MotionType::kConversational;
  if (name == "dance") return motion::MotionType::kDance;
  return absl::InvalidArgumentError(absl::StrCat(
      "--synthetic must be conversational or dance, got \"", name, "\""));
}

absl::Status ValidateIngestOptions(const IngestOptions& options) {
  if (options.stream.empty()) {
    return absl::InvalidArgumentError("--stream must not be empty");
  }
  if (!std::isfinite(options.speed) || options.speed < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--speed must be a finite number >= 0 (0: as fast as possible), got ",
        options.speed));
  }
  if (options.batch < 1 || options.batch > kMaxBatch) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--batch must be in [1, ", kMaxBatch, "], got ", options.batch));
  }
  if (options.seconds.has_value() &&
      !(std::isfinite(*options.seconds) && *options.seconds > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--seconds must be a positive number, got ", *options.seconds));
  }
  for (double tier : options.tier_bitrates_bps) {
    if (!(std::isfinite(tier) && tier > 0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--tiers: every rate must be a positive number of bit/s, got ",
          tier));
    }
  }
  return absl::OkStatus();
}

int64_t FrameDueOffsetMicros(int64_t index, double sample_rate_hz,
                             double speed) {
  if (speed == 0) return 0;
  return std::llround(static_cast<double>(index) * 1e6 /
                      (sample_rate_hz * speed));
}

int64_t FramesInSeconds(double seconds, double sample_rate_hz) {
  const double frames = seconds * sample_rate_hz;
  const double nearest = std::round(frames);
  if (std::abs(frames - nearest) <= 0.01) {
    return static_cast<int64_t>(nearest);
  }
  return static_cast<int64_t>(std::ceil(frames));
}

namespace {

class SystemClock final : public IngestClock {
 public:
  int64_t NowMicros() override { return WallMicros(); }
  void SleepUntilMicros(int64_t time_us) override {
    const int64_t wait = time_us - WallMicros();
    if (wait > 0) std::this_thread::sleep_for(std::chrono::microseconds(wait));
  }
};

}  // namespace

IngestClock& SystemIngestClock() {
  static SystemClock* clock = new SystemClock;
  return *clock;
}

std::string FormatIngestProgress(const IngestProgress& progress) {
  return absl::StrFormat("%5d s  %6d frames/s  (%d sent)", progress.second,
                         progress.frames_in_second, progress.frames_total);
}

IngestResult RunIngest(FrameSource& source, const IngestOptions& options,
                       grpc::ClientWriterInterface<v1::PublishRequest>& writer,
                       IngestClock& clock, const IngestHooks& hooks) {
  IngestResult result;
  const double rate = source.sample_rate_hz();
  const int64_t limit = options.seconds.has_value()
                            ? FramesInSeconds(*options.seconds, rate)
                            : std::numeric_limits<int64_t>::max();
  auto stop_requested = [&hooks] { return hooks.stop && hooks.stop(); };

  // The first frame is taken before the header, which gives it as the
  // stream's reference pose (what the codec codes intra frames relative
  // to).
  std::vector<double> values;
  const bool have_first = limit > 0 && source.Next(&values);
  v1::PublishRequest request;
  {
    proto::StreamDescription description;
    description.name = options.stream;
    description.skeleton = source.skeleton();
    description.sample_rate_hz = rate;
    description.tier_bitrates_bps = options.tier_bitrates_bps;
    if (have_first) description.reference_pose = values;
    *request.mutable_header() = proto::StreamHeaderToProto(description);
  }
  bool stream_ok = writer.Write(request);

  const int64_t start_us = clock.NowMicros();
  int64_t next_report_us = start_us + 1'000'000;
  int64_t second = 0;
  int64_t frames_at_last_report = 0;
  auto report_due = [&](int64_t now_us) {
    while (now_us >= next_report_us) {
      ++second;
      if (hooks.progress) {
        hooks.progress({second, result.frames_sent - frames_at_last_report,
                        result.frames_sent});
      }
      frames_at_last_report = result.frames_sent;
      next_report_us += 1'000'000;
    }
  };

  request.Clear();
  v1::FrameBatch* batch = request.mutable_frames();
  auto flush = [&] {
    if (batch->frames_size() == 0 || !stream_ok) return;
    stream_ok = writer.Write(request);
    if (stream_ok) result.frames_sent += batch->frames_size();
    batch->clear_frames();
  };

  int64_t index = 0;
  while (stream_ok && index < limit) {
    // The frame is taken first so that the end of a clip ends the call at
    // once, not one frame period later.
    if (index == 0 ? !have_first : !source.Next(&values)) break;
    const int64_t due_us =
        start_us + FrameDueOffsetMicros(index, rate, options.speed);
    // Wake for every progress report and poll `stop` while waiting.
    int64_t now_us = clock.NowMicros();
    bool stopped = stop_requested();
    while (!stopped && now_us < due_us) {
      clock.SleepUntilMicros(std::min(due_us, next_report_us));
      now_us = clock.NowMicros();
      report_due(now_us);
      stopped = stop_requested();
    }
    if (stopped) break;
    proto::FrameToProto(values, static_cast<uint64_t>(index), now_us,
                        batch->add_frames());
    ++index;
    if (batch->frames_size() >= options.batch) flush();
    report_due(clock.NowMicros());
  }
  flush();
  if (stream_ok) writer.WritesDone();
  result.status = FromGrpcStatus(
      writer.Finish(), absl::StrCat("publish '", options.stream, "'"));
  return result;
}

}  // namespace mocast::client
