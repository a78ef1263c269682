// The encoded clip file (.mcs): the container of codec/container.h holding
// the serialized StreamHeader as its header blob and one codec packet per
// container packet (an empty codec packet is stored as the two bytes
// 00 00, which decode as "nothing sent"). See codec/FORMAT.md.
#ifndef MOCAST_CODEC_MCS_FILE_H_
#define MOCAST_CODEC_MCS_FILE_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "codec/packet.h"
#include "codec/stream_header.h"
#include "motion/clip.h"

namespace mocast::codec {

// The bytes of a .mcs file holding `packets` in order.
std::string WriteMcs(const StreamHeader& header,
                     const std::vector<Packet>& packets);

struct McsFile {
  StreamHeader header;
  std::vector<std::string> packets;  // every intact packet, in order
  // OK, or DataLoss saying where the file is damaged (the packets before
  // the damage are in `packets`).
  absl::Status damage;
};

// Parses a file. An error status if the preamble or the header is bad (not
// a .mcs file, unknown version, damaged header); damage after the header is
// reported in McsFile::damage.
absl::StatusOr<McsFile> ReadMcs(absl::Span<const uint8_t> bytes);

// Decodes every packet of `file` into a clip (the skeleton and rate of its
// header). Decoding stops at the first packet that does not decode; its
// status is returned in *damage together with the file's own damage (first
// one wins), and the frames before it are in the clip.
motion::Clip DecodeMcs(const McsFile& file, absl::Status* damage);

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_MCS_FILE_H_
