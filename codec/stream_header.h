// StreamHeader: what a decoder needs before the first packet (the skeleton,
// the sample rate, the mode and its parameters, the coded groups), and its
// serialization (codec/FORMAT.md, "Stream header").
#ifndef MOCAST_CODEC_STREAM_HEADER_H_
#define MOCAST_CODEC_STREAM_HEADER_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "codec/codec_config.h"
#include "motion/skeleton.h"

namespace mocast::codec {

// Bitstream version: a decoder rejects another major version and accepts
// any minor version of its own major (minor versions only add what old
// decoders may ignore).
inline constexpr uint8_t kBitstreamMajorVersion = 10;
inline constexpr uint8_t kBitstreamMinorVersion = 0;

struct StreamHeader {
  motion::Skeleton skeleton;
  double sample_rate_hz = 0;
  CodecMode mode = CodecMode::kLowDelay;
  int block_frames = 1;  // frames per packet in block mode; 1 otherwise
  GroupMask groups = kAllGroups;  // groups present in the stream
  // What intra values are coded relative to, one per channel, each a
  // float32 value; empty: the rest pose (EncoderConfig::reference_pose).
  std::vector<double> reference_pose;
};

std::string SerializeStreamHeader(const StreamHeader& header);

// InvalidArgument for an unknown major version or an invalid skeleton,
// DataLoss for truncated or malformed bytes.
absl::StatusOr<StreamHeader> ParseStreamHeader(absl::Span<const uint8_t> bytes);

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_STREAM_HEADER_H_
