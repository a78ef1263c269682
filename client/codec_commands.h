// `mocast encode` and `mocast decode`: a BVH clip to a .mcs file at a rate,
// and back. The logic is here as functions so tests can call it.
#ifndef MOCAST_CLIENT_CODEC_COMMANDS_H_
#define MOCAST_CLIENT_CODEC_COMMANDS_H_

#include <string>

#include "absl/status/statusor.h"
#include "codec/codec_config.h"
#include "motion/clip.h"

namespace mocast::client {

struct EncodeSummary {
  int64_t frames = 0;
  int64_t packet_bytes = 0;  // all packets (what a rate counts)
  int64_t file_bytes = 0;    // the .mcs file, with header and framing
  double bps = 0;            // packet_bytes * 8 / duration
  // The mean after the first second (the rate promise's measure): packet
  // bytes from frame ceil(rate) on, over their duration; 0 for a clip of a
  // second or less.
  double bps_after_1s = 0;
  // Packets of 0 bytes (a frame with nothing to send; stored in the file as
  // the two bytes 00 00, FORMAT.md).
  int64_t empty_packets = 0;
  double psnr_db = 0;  // stream (rotation DOFs); inf if exact
  double vpsnr_db = 0;
  double translation_psnr_db = 0;
  double translation_vpsnr_db = 0;
  // When config.groups leaves out a group that has channels (those decode
  // as 0, so the stream measures above count them as errors): the rotation
  // PSNR and VPSNR pooled over the coded groups' DOFs alone, and their
  // names. Empty names otherwise.
  std::string coded_groups;
  double coded_psnr_db = 0;
  double coded_vpsnr_db = 0;
  bool coded_still = false;  // every coded rotation DOF is still: no PSNR
  std::string rate_warning;
};

// Encodes `clip` and writes the .mcs file to `out_path`; measures the
// reconstruction against the clip. The encoder is told the clip's length
// (unless `config.total_frames` is set), which lands the mean rate of short
// clips (codec::EncoderConfig::total_frames). InvalidArgument for a bad
// config.
absl::StatusOr<EncodeSummary> EncodeClipToFile(
    const motion::Clip& clip, const codec::EncoderConfig& config,
    const std::string& out_path);

// Reads a .mcs file and decodes it. A damaged file decodes up to the damage:
// the clip holds those frames and *damage says where (OK otherwise).
absl::StatusOr<motion::Clip> DecodeFile(const std::string& path,
                                        absl::Status* damage);

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_CODEC_COMMANDS_H_
