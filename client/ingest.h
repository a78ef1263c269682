// `mocast ingest`: publishes motion to mocastd. A FrameSource yields frames
// (a clip, optionally looped, or the synthetic source of chapter 5); RunIngest
// writes the Publish stream (the header, then frame batches), paced at the
// source's rate times a speed factor by an IngestClock, and reports progress
// once per second of clock time.
//
// RunIngest and the sources are not thread-safe: one ingest per thread. The
// clock and the writer are borrowed for the duration of the call.
#ifndef MOCAST_CLIENT_INGEST_H_
#define MOCAST_CLIENT_INGEST_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "grpcpp/support/sync_stream.h"
#include "mocast/v1/mocast.pb.h"
#include "motion/clip.h"
#include "motion/synthetic.h"

namespace mocast::client {

// Where frames come from. Values are in skeleton channel order.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual const motion::Skeleton& skeleton() const = 0;
  virtual double sample_rate_hz() const = 0;
  // Writes the next frame (skeleton().num_channels() values) into *values,
  // resizing it; false when the source has ended.
  virtual bool Next(std::vector<double>* values) = 0;
};

// The frames of a clip, once or (loop) over and over. A clip without frames
// ends at once even when looping.
class ClipSource : public FrameSource {
 public:
  ClipSource(motion::Clip clip, bool loop);

  const motion::Skeleton& skeleton() const override { return clip_.skeleton; }
  double sample_rate_hz() const override { return clip_.sample_rate_hz; }
  bool Next(std::vector<double>* values) override;

 private:
  motion::Clip clip_;
  bool loop_;
  int next_ = 0;
};

// The endless synthetic source (motion/synthetic.h) at 30 Hz.
class SyntheticFrameSource : public FrameSource {
 public:
  SyntheticFrameSource(motion::MotionType type, uint64_t seed);

  const motion::Skeleton& skeleton() const override {
    return source_.skeleton();
  }
  double sample_rate_hz() const override {
    return motion::SyntheticSource::kSampleRateHz;
  }
  bool Next(std::vector<double>* values) override;

 private:
  motion::SyntheticSource source_;
};

// Parses "conversational" or "dance"; InvalidArgument otherwise.
absl::StatusOr<motion::MotionType> ParseMotionType(const std::string& name);

struct IngestOptions {
  std::string stream;
  // 1: real time; 2: twice as fast; 0: as fast as the server takes frames.
  double speed = 1.0;
  // The rate tiers asked for, bit/s; empty: the server's default ladder.
  std::vector<double> tier_bitrates_bps;
  // Frames per FrameBatch message.
  int batch = 1;
  // Stop after this many seconds of motion (ceil(seconds * rate) frames);
  // nullopt: until the source ends.
  std::optional<double> seconds;
};

// InvalidArgument naming the option: a speed that is negative or not
// finite, a batch outside [1, kMaxBatch], seconds that are not positive, a
// tier rate that is not finite and positive, an empty stream name.
inline constexpr int kMaxBatch = 10000;
absl::Status ValidateIngestOptions(const IngestOptions& options);

// When frame `index` (0-based) is due, in microseconds after the first
// frame: round(index * 1e6 / (rate * speed)); 0 for every frame when speed
// is 0. Requires rate > 0 and speed >= 0.
int64_t FrameDueOffsetMicros(int64_t index, double sample_rate_hz,
                             double speed);

// Frames in `seconds` of motion at `sample_rate_hz`: ceil(seconds * rate),
// where a product within 0.01 of an integer counts as that integer (BVH
// frame times are rounded: 3 s of a 120.0005 Hz clip are 360 frames).
int64_t FramesInSeconds(double seconds, double sample_rate_hz);

// Time for the pacing loop. The system clock sleeps; a test clock advances.
class IngestClock {
 public:
  virtual ~IngestClock() = default;
  // Microseconds since the Unix epoch (capture_time_us is stamped with it).
  virtual int64_t NowMicros() = 0;
  // Returns at `time_us` or later (at once if it has passed).
  virtual void SleepUntilMicros(int64_t time_us) = 0;
};

// The wall clock (WallMicros() and a real sleep). Thread-safe.
IngestClock& SystemIngestClock();

// One progress report: frames written in second `second` (1, 2, ...) of
// clock time since the header was sent, and in all.
struct IngestProgress {
  int64_t second = 0;
  int64_t frames_in_second = 0;
  int64_t frames_total = 0;
};

// The text of one report line: "   3 s  120 frames/s  (360 sent)".
std::string FormatIngestProgress(const IngestProgress& progress);

struct IngestHooks {
  // Polled before every frame and while waiting; true ends the ingest
  // early (a clean end: WritesDone, then Finish).
  std::function<bool()> stop;
  // Called once per second of clock time while frames are sent.
  std::function<void(const IngestProgress&)> progress;
};

// What RunIngest did before the stream ended.
struct IngestResult {
  int64_t frames_sent = 0;
  // The call's final status (OK, or the server's error, e.g. INVALID_ARGUMENT
  // for a bad header or ALREADY_EXISTS for a live name).
  absl::Status status;
};

// Publishes the source: the header (stream name, skeleton, rate and the
// tiers of `options`), then frames in batches of options.batch, sequence
// numbers 0, 1, 2, ... across loops, capture_time_us = clock.NowMicros()
// when the frame is due, paced by FrameDueOffsetMicros. Then WritesDone and
// Finish. `writer` is the call's stream (stub.Publish(...)); when a write
// fails (the server ended the call) the loop stops and Finish gives the
// status. Options must be valid (ValidateIngestOptions).
IngestResult RunIngest(FrameSource& source, const IngestOptions& options,
                       grpc::ClientWriterInterface<v1::PublishRequest>& writer,
                       IngestClock& clock, const IngestHooks& hooks = {});

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_INGEST_H_
