// StreamEncoder: encodes the frames of a motion stream (a skeleton at a
// sample rate) into packets, one GroupEncoder per coded joint group, at a
// target rate for the whole stream (one quantizer for all groups, which
// maximises the pooled VPSNR) or per group.
//
// Low-delay and lossless modes emit one packet per frame, when the frame
// arrives. Block mode emits one packet per block, when the block's last frame
// arrives (Flush() emits a partial one): each calendar second is cut into the
// fewest blocks of at most block_duration_s, of lengths that differ by at
// most one (15 + 15 frames at 30 Hz, 9 + 8 + 8 at 25 Hz), so that no block
// straddles two seconds; header().block_frames is the longest.
// Packets carry their frames' reconstruction: exactly what StreamDecoder
// (codec/stream_decoder.h) will output, for quality measurement without a
// second decode.
//
// Not thread-safe: one encoder per stream tier, used from one thread at a
// time.
#ifndef MOCAST_CODEC_STREAM_ENCODER_H_
#define MOCAST_CODEC_STREAM_ENCODER_H_

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "codec/codec_config.h"
#include "codec/group_encoder.h"
#include "codec/packet.h"
#include "codec/rate_controller.h"
#include "codec/stream_header.h"
#include "motion/clip.h"

namespace mocast::codec {

struct EncodedPacket {
  Packet packet;
  motion::FrameMatrix reconstruction;  // packet.num_frames x channels
};

// The clip's first frame as a reference pose (EncoderConfig::reference_pose),
// what `mocast encode` and `mocast ingest` give; empty for a clip without
// frames.
std::vector<double> FirstFrameReference(const motion::Clip& clip);

class StreamEncoder {
 public:
  // InvalidArgument for a rate that is not in (0, 2000] Hz, a target that is
  // not positive (lossy modes without a fixed quantizer), a fixed quantizer
  // index outside [-1, kMaxStepIndex], no group with channels selected, or
  // an intra interval or block duration that is not positive.
  static absl::StatusOr<std::unique_ptr<StreamEncoder>> Create(
      const motion::Skeleton& skeleton, double sample_rate_hz,
      const EncoderConfig& config);

  StreamEncoder(const StreamEncoder&) = delete;
  StreamEncoder& operator=(const StreamEncoder&) = delete;

  const StreamHeader& header() const { return header_; }
  const EncoderConfig& config() const { return config_; }

  // Encodes the next frame (skeleton().num_channels() finite values) and
  // appends the packets completed by it to *out. InvalidArgument for a wrong
  // value count or a non-finite value (nothing is encoded then).
  absl::Status Encode(absl::Span<const double> frame,
                      std::vector<EncodedPacket>* out);

  // Ends the stream. Block mode emits the frames of a partial block; in
  // every mode the rate control has the last word on reach (see
  // rate_warning()).
  void Flush(std::vector<EncodedPacket>* out);

  // The next packet starts with an intra frame (block mode: the next block).
  void RequestIntra() { intra_requested_ = true; }

  // Empty until the target is found out of reach: below what the coarsest
  // quantizer spends or above what the finest does (RateController::reach,
  // judged over windows of 2 s from 1 s on); from then on it says so and
  // gives the rate reached so far. Flush has the last word: it judges a
  // clip too short for a window, and withdraws a report when the promise
  // was kept after all (the mean after the first second within 5 %, every
  // whole second after the first two within 25 %).
  std::string rate_warning() const;
  // Bits per second spent on packets so far.
  double measured_bps() const;
  int64_t frames_encoded() const { return frames_in_; }
  // The quantizer index the next packet will use (of the stream, or of
  // `group` with per-group targets): step 0.0005 * 2^(i / 8) degrees.
  int step_index(int group = 0) const { return StepIndex(group); }

 private:
  StreamEncoder(StreamHeader header, EncoderConfig config);
  // How a predicted low-delay packet meets the bucket's cap
  // (RateController::CapBits).
  enum class CapFit {
    kFits,   // code it at the controller's index (which may have moved)
    kCoded,  // coded at the controller's index by the trial and kept
    kSkip,   // does not fit even at the coarsest: nothing is sent
  };
  // Low delay, an intra packet: moves the controllers' index for it (the
  // stream's, or each group's with a target of its own) coarser until it
  // fits their bucket (RateController::CapBits), tried on copies of the
  // group encoders.
  void FitIntraToCap(absl::Span<const double> frame);
  // Low delay, a predicted packet under stream rate control: codes it at the
  // controller's index on the group encoders (EncodeTrialFrame) and keeps it if
  // it fits (filling *payloads and the groups' channels of recon); else takes
  // it back and moves the controller's index for it 8, 16, 32... units coarser
  // (trials) until it fits.
  CapFit FitPacketToCap(
      absl::Span<const double> frame,
      std::array<std::string, motion::kNumJointGroups>* payloads,
      double* recon);
  // The same for group `g`'s payload under its own controller (low delay,
  // per-group targets); kSkip leaves the group's payload empty: nothing new
  // for it in this frame.
  CapFit FitGroupToCap(int g, absl::Span<const double> frame,
                       std::string* payload, double* recon);
  // The two above under `rate`: code_at(index, recon) codes the packet (or
  // payload) on the encoders themselves and returns its bits, take_back()
  // undoes it. `channels`: the frame's, for the coarser tries' scratch.
  CapFit CodeUnderCap(RateController& rate, int channels, double* recon,
                      const std::function<double(int, double*)>& code_at,
                      const std::function<void()>& take_back);
  // Notes, per group, whether `frame` equals the input frame before it on
  // every channel of the group (still_, over a block in block mode: see
  // RateController::Update), and with per-group targets tells each group's
  // controller how many of its channels moved in the last second (left a
  // still range, motion/still.h). still_ stays an exact repeat: a packet of
  // rounding noise is no repeat for the held-still rule, which would hold a
  // group at its own target coarser than the target pays for.
  void TrackInput(absl::Span<const double> frame);
  // Whether the packet being made is still for the stream's controller:
  // every coded group still.
  bool StreamStill() const;
  void EmitBlock(std::vector<EncodedPacket>* out);
  // Block mode: the index for the block of `frames` frames from `first`
  // under `rate`, tried with `bits_at` (its size at an index); sets it as
  // the controller's and as *last_index.
  int BlockIndex(RateController& rate, int64_t first, int frames,
                 int* last_index, const std::function<double(int)>& bits_at);
  int StepIndex(int group) const;
  // Low delay under a stream target: the step a predicted payload of
  // `group` is coded at when the controller asks for `index` (kStepHold).
  int HeldStep(int group, int index) const;
  void AccountPacket(
      const Packet& packet,
      const std::array<std::string, motion::kNumJointGroups>& payloads);
  // Unless a report is set, the first controller out of reach (the
  // stream's, or a group's with a target of its own) becomes it.
  void NoteReach();

  StreamHeader header_;
  EncoderConfig config_;
  int frames_per_intra_ = 1;
  std::vector<std::unique_ptr<GroupEncoder>> groups_;  // by JointGroup
  // One controller for the stream, or one per group with its own target.
  std::unique_ptr<RateController> stream_rate_;
  std::array<std::unique_ptr<RateController>, motion::kNumJointGroups>
      group_rate_;
  bool per_group_ = false;  // group_rate_ holds them (not at a fixed step)
  int64_t frames_in_ = 0;
  int64_t next_intra_frame_ = 0;
  bool intra_requested_ = true;
  motion::FrameMatrix block_;  // pending frames of the current block
  int block_fill_ = 0;
  int block_target_ = 0;  // frames of the current block (BlockFramesFrom)
  // Block mode, per group: encoders that held trials of earlier blocks,
  // for the next block's (GroupEncoder::AssignForBlockTrial).
  std::array<std::vector<std::unique_ptr<GroupEncoder>>,
             motion::kNumJointGroups>
      trial_pool_;
  // Block mode: the index of the last rate-controlled block, per group
  // (per-group targets) and for the stream (the last entry).
  std::array<int, motion::kNumJointGroups + 1> last_block_index_ = [] {
    std::array<int, motion::kNumJointGroups + 1> a;
    a.fill(-1);
    return a;
  }();
  int64_t total_bytes_ = 0;
  // The last input frame and, with per-group targets, per channel the last
  // frame at which it moved (RateController::SetGainChannels) and the
  // input's min and max since then.
  std::vector<double> previous_input_;
  std::vector<int64_t> last_moved_;
  std::vector<double> stretch_min_;
  std::vector<double> stretch_max_;
  // Per group: the packet being made (the frame, or every frame of the
  // block so far) repeats the input before it.
  std::array<bool, motion::kNumJointGroups> still_{};
  static constexpr int kNoWarning = -2;
  static constexpr int kStreamWarning = -1;
  int warning_group_ = kNoWarning;  // the group whose target is out of reach
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_STREAM_ENCODER_H_
