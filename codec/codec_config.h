// Configuration of the motion codec: the coding mode, the rate target and
// the groups to code. Plain values; see codec/FORMAT.md for what reaches the
// bitstream.
#ifndef MOCAST_CODEC_CODEC_CONFIG_H_
#define MOCAST_CODEC_CODEC_CONFIG_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/string_view.h"
#include "motion/joint_group.h"

namespace mocast::codec {

// Values are part of the bitstream: never reuse one.
enum class CodecMode : uint8_t {
  // Predictive: the packet for frame n is emitted when frame n arrives.
  kLowDelay = 0,
  // Transform over a block of frames: one packet per block, one block delay.
  kBlock = 1,
  // float32 values back bit for bit; no rate target.
  kLossless = 2,
};

absl::string_view CodecModeName(CodecMode mode);  // "low-delay", ...
std::optional<CodecMode> ParseCodecMode(absl::string_view name);

// Bit g set: JointGroup g (motion/joint_group.h) is present / wanted.
using GroupMask = uint8_t;
inline constexpr GroupMask kAllGroups = 0xFF;
inline constexpr GroupMask GroupBit(motion::JointGroup g) {
  return static_cast<GroupMask>(1u << static_cast<int>(g));
}
inline bool HasGroup(GroupMask mask, motion::JointGroup g) {
  return (mask & GroupBit(g)) != 0;
}
// Parses "left_arm,right_hand" (or "all"); InvalidArgument-style message in
// `error` and nullopt for an unknown name or a list that names no group
// ("" or ",").
std::optional<GroupMask> ParseGroupList(absl::string_view list,
                                        std::string* error);

// Parses per-group targets "left_hand=2000,right_hand=1500" (bit/s, each
// finite and positive, each group at most once) into `rates` (by
// JointGroup; the groups not named stay 0). nullopt-style false with a
// message in `error` otherwise.
bool ParseGroupRates(absl::string_view list,
                     std::array<double, motion::kNumJointGroups>* rates,
                     std::string* error);

struct EncoderConfig {
  CodecMode mode = CodecMode::kLowDelay;
  // Target for the whole stream in bit/s, allocated across the groups so as
  // to maximise the stream VPSNR (one quantizer for all groups: the pooled
  // measure sums absolute errors, so equal slopes are optimal).
  double target_bps = 4000;
  // Per-group targets in bit/s. If any is > 0 each group has its own rate
  // controller and target_bps is ignored; a coded group whose target is 0
  // then gets the coarsest quantizer.
  std::array<double, motion::kNumJointGroups> group_target_bps{};
  // Groups to code; the others are not in the stream.
  GroupMask groups = kAllGroups;
  // Seconds between periodic intra frames (a decoder can start at any of
  // them), at least one frame; 0: none, only the first packet and those
  // asked for (StreamEncoder::RequestIntra).
  double intra_interval_s = 1.0;
  // The rate's buffer S in seconds, in [0.25, 10]: for every interval of the
  // stream the bits sent are at most target x (its length + S)
  // (RateController). With per-group targets, each group's payloads keep
  // their own bucket.
  double rate_buffer_s = 2.0;
  // Constant quality instead of a target rate: if in [0, kMaxStepIndex]
  // (codec/group_coder_shared.h), every group of every packet uses this
  // quantizer index, step 180 * 2^((i - 228) / 8) degrees (IndexForStep
  // maps degrees to it), and the rate follows the motion; target_bps and
  // group_target_bps are then ignored. -1: rate control.
  int fixed_step_index = -1;
  // Block mode: the longest block in seconds (at most max(4, floor(rate * s))
  // frames; every second is cut into the fewest such blocks, of lengths
  // that differ by at most one: StreamEncoder).
  double block_duration_s = 0.5;
  // The stream's length in frames when it is known before the first frame
  // (a file), else 0 (a live stream). Not in the bitstream. The rate loop
  // then lands the mean after the first rate_buffer_s seconds on the target
  // (RateController::SetEndFrame). Frames past it are still coded.
  int64_t total_frames = 0;
  // What intra values are coded relative to, one value per channel (e.g.
  // the stream's first frame, which `mocast encode` and the server's
  // publishers give); empty: the rest pose (0 for rotations, the joint's
  // offset for translations). Sent once in the stream header, as float32
  // (the encoder rounds it so). A clip whose channels hold far from 0 (a
  // rest pose unlike the capture's; a skeleton with still joints at
  // nonzero angles) then pays for its pose once instead of in every intra
  // frame: at a fixed step of 1 degree, 0.5 to 17.5 % fewer bits (7 % as
  // the geometric mean) on the development clips at 30 Hz, VPSNR within
  // 0.2 dB (bench/README.md, History 2026-12-21).
  std::vector<double> reference_pose;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_CODEC_CONFIG_H_
