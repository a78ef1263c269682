// `mocast play`: the receiving end of a subscription. A Player consumes the
// SubscribeResponse messages of one Subscribe call in order: the start
// message (skeleton, tier, codec header), then codec packets (ENCODED
// delivery, decoded here with codec::StreamDecoder) or decoded frames
// (DECODED delivery), packet batches (ENCODED with max_delay_ms: the packets
// split by their sizes and decoded in turn), and gaps. It counts frames,
// skipped frames and bytes,
// samples the latency of every message, and keeps the frames (for a BVH
// file) when asked to.
//
// Two latencies are measured from the publisher's capture time of the last
// frame of a message: at the server (server_time_us - capture_time_us) and
// at the receiver (receive time - capture_time_us). Both assume the
// publisher's, the server's and this machine's clocks agree (true on one
// host). Messages whose capture time is 0 (unknown) give no sample.
//
// Not thread-safe: guard a Player shared between threads with a mutex.
#ifndef MOCAST_CLIENT_PLAY_H_
#define MOCAST_CLIENT_PLAY_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "codec/stream_decoder.h"
#include "mocast/v1/mocast.pb.h"
#include "motion/clip.h"

namespace mocast::client {

// The nearest-rank percentile: the smallest value v of `values` such that
// at least `percent`% of the values are <= v, i.e. the sorted value at
// index ceil(percent / 100 * n) - 1 (index 0 for percent 0). NaN for an
// empty input; `percent` is clamped to [0, 100].
double Percentile(std::vector<double> values, double percent);

// What was received over a span of time (one second, or the whole call).
struct PlayStats {
  int64_t frames = 0;          // frames delivered (decoded)
  int64_t gaps = 0;            // Gap messages and sequence discontinuities
  int64_t frames_skipped = 0;  // frames lost to gaps and resynchronisation
  // Bytes of packet data (ENCODED) or of the serialized DecodedFrames
  // messages (DECODED).
  int64_t bytes = 0;
  int64_t decode_errors = 0;  // corrupt packets (DataLoss from the decoder)
  // Latency samples in milliseconds, one per message.
  std::vector<double> server_latency_ms;
  std::vector<double> receive_latency_ms;

  // Adds `other`'s counts and samples to these.
  void Merge(const PlayStats& other);
};

class Player {
 public:
  // keep_frames: keep every decoded frame for clip().
  explicit Player(bool keep_frames);
  Player(const Player&) = delete;
  Player& operator=(const Player&) = delete;

  // Consumes the next message of the call, received at `receive_time_us`
  // (microseconds since the Unix epoch). FailedPrecondition for anything
  // before the start message or a second start; InvalidArgument for a start
  // with a bad header, codec header or group list, or for decoded frames
  // that do not fit the skeleton or go backwards; DataLoss when a packet's
  // frame count disagrees with its sequence numbers. After an error the
  // Player should not be fed further. A packet the decoder cannot use (it
  // waits for an intra packet, or the packet is corrupt) is not an error:
  // its frames count as skipped (in a batch, it and the rest of the
  // batch). DataLoss also when a batch's sizes do not add up to its data.
  absl::Status Consume(const v1::SubscribeResponse& response,
                       int64_t receive_time_us);

  bool started() const { return started_; }
  // Valid once started().
  const v1::SubscriptionStart& start() const { return start_; }
  const motion::Skeleton& skeleton() const { return skeleton_; }
  double sample_rate_hz() const { return sample_rate_hz_; }

  // Counts of the whole call so far (latency samples included).
  const PlayStats& totals() const { return totals_; }
  // The counts since the previous call (or the start), then resets them.
  PlayStats TakeWindow();

  // The kept frames (keep_frames) as a clip with the start message's
  // skeleton and rate: one row per sequence number from the first frame
  // delivered to the last, a frame lost to a gap holding the last frame
  // before it, so the clip keeps the stream's timing. FailedPrecondition
  // before the start message or without keep_frames.
  absl::StatusOr<motion::Clip> clip() const;
  // Rows of clip() that repeat a frame in place of a lost one.
  int64_t held_frames() const { return held_frames_; }
  // The decoder's message for the first corrupt packet; empty if none.
  const std::string& first_decode_error() const { return first_decode_error_; }

 private:
  absl::Status Start(const v1::SubscriptionStart& start);
  absl::Status ConsumePacket(const v1::Packet& packet, int64_t receive_us);
  absl::Status ConsumeBatch(const v1::PacketBatch& batch, int64_t receive_us);
  // Checks a packet's (or batch's) sequence numbers against next_sequence_
  // and counts the frames missed before it.
  absl::Status CheckSequences(uint64_t first, uint64_t last);
  absl::Status ConsumeFrames(const v1::DecodedFrames& frames,
                             int64_t receive_us);
  void ConsumeGap(const v1::Gap& gap);
  // Counts `count` frames as lost.
  void Skip(uint64_t count);
  // Appends one delivered frame with sequence number `sequence`.
  void Deliver(uint64_t sequence, const double* values);
  void SampleLatency(int64_t capture_us, int64_t server_us, int64_t receive_us);
  absl::Status ResetDecoder();

  bool keep_frames_;
  bool started_ = false;
  v1::SubscriptionStart start_;
  motion::Skeleton skeleton_;
  double sample_rate_hz_ = 0;
  codec::StreamHeader codec_header_;
  codec::GroupMask groups_ = codec::kAllGroups;
  std::unique_ptr<codec::StreamDecoder> decoder_;
  // The sequence number the next message should start at.
  uint64_t next_sequence_ = 0;
  // Last sequence number delivered, once one was.
  std::optional<uint64_t> last_delivered_;

  PlayStats window_;
  PlayStats totals_;
  std::vector<double> kept_;  // row-major frames of clip()
  int64_t held_frames_ = 0;
  std::string first_decode_error_;
  motion::FrameMatrix scratch_;
  std::vector<double> values_;
};

// The line that explains the columns of FormatPlayLine, for the delivery.
std::string FormatPlayHeader(bool decoded_delivery);

// One line of per-second output: the time since the start in seconds, the
// window's frames, gaps (with skipped frames), bit rate (bytes * 8 /
// window_s) and the p50/p99 of both latencies ("-" without samples).
std::string FormatPlayLine(double elapsed_s, const PlayStats& window,
                           double window_s);

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_PLAY_H_
