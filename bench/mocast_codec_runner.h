// Runs mocast's own codec over a whole clip for the benchmarks: encodes
// frame by frame, decodes every packet, checks that the decoder's output
// equals the encoder's reconstruction, and measures the rate (every byte of
// every packet, not the one-time stream header) and the stream quality
// (metrics/clip_quality.h).
#ifndef MOCAST_BENCH_MOCAST_CODEC_RUNNER_H_
#define MOCAST_BENCH_MOCAST_CODEC_RUNNER_H_

#include <array>
#include <string>

#include "absl/status/statusor.h"
#include "codec/codec_config.h"
#include "motion/clip.h"
#include "motion/joint_group.h"

namespace mocast::bench {

struct CodecRun {
  double bps = 0;           // packet bytes * 8 / clip duration
  double bps_after_1s = 0;  // the same, not counting the first second
  double psnr_db = 0;       // stream (rotation DOFs) PSNR; inf if exact
  double vpsnr_db = 0;      // stream VPSNR
  double translation_vpsnr_db = 0;
  int64_t bytes = 0;
  int64_t framing_bytes = 0;  // packet bytes outside the group payloads
  int64_t payloads = 0;       // non-empty group payloads
  // Packet bits by the second their first frame falls in (the last entry
  // may be a partial second).
  std::vector<double> bits_per_second;
  // Every packet's first frame, bytes and whether it is intra, in order.
  struct PacketRecord {
    int64_t first_frame = 0;
    int64_t bytes = 0;
    bool intra = false;
  };
  std::vector<PacketRecord> packets;
  // Per group (by JointGroup), after the first second: payload bytes plus
  // a length byte for each non-empty payload, x 8, over the time (what a
  // per-group rate controller counts).
  std::array<double, motion::kNumJointGroups> group_bps_after_1s{};
  std::string rate_warning;
  motion::Clip decoded;
};

// Codes `clip` with `config`, its first frame the reference pose unless the
// config gives one. InvalidArgument for a bad config; Internal if the
// decoder's output differs from the encoder's reconstruction.
absl::StatusOr<CodecRun> RunMocastCodec(const motion::Clip& clip,
                                        const codec::EncoderConfig& config);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_MOCAST_CODEC_RUNNER_H_
