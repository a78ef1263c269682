// The packet layout shared by the stream encoder, the stream decoder and the
// server (which forwards a subset of the groups without re-encoding). A
// packet holds one frame (low-delay and lossless modes) or one block of
// frames (block mode) as one payload per group. Byte layout: codec/FORMAT.md,
// "Packet".
#ifndef MOCAST_CODEC_PACKET_H_
#define MOCAST_CODEC_PACKET_H_

#include <array>
#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "codec/codec_config.h"
#include "motion/joint_group.h"

namespace mocast::codec {

// Flag bits of the packet's first byte.
inline constexpr uint8_t kPacketIntra = 0x01;
inline constexpr uint8_t kPacketShortBlock = 0x02;  // frame count follows
inline constexpr uint8_t kPacketKnownFlags = kPacketIntra | kPacketShortBlock;

// An encoded packet as the encoder emits it.
struct Packet {
  int64_t first_frame = 0;  // index of its first frame in the stream
  int num_frames = 0;
  bool intra = false;
  std::string bytes;  // what is sent; its size is what a rate counts
};

// A parsed packet; payload spans point into the parsed bytes.
struct PacketView {
  bool intra = false;
  // 0: the stream's frames per packet (1, or the block length).
  int short_block_frames = 0;
  GroupMask present = 0;
  std::array<absl::Span<const uint8_t>, motion::kNumJointGroups> payloads;
};

// Assembles a packet. Groups whose payload is empty are left out; a
// non-intra packet of a full block with no payload is 0 bytes.
std::string BuildPacket(
    bool intra, int short_block_frames,
    const std::array<std::string, motion::kNumJointGroups>& payloads);

// Parses a packet. DataLoss for truncated or malformed bytes (unknown flag
// bits, lengths past the end, trailing bytes).
absl::StatusOr<PacketView> ParsePacket(absl::Span<const uint8_t> bytes);

// The packet with only the groups in `keep`; bytes are copied, not
// re-encoded. DataLoss as ParsePacket.
absl::StatusOr<std::string> SelectGroups(absl::Span<const uint8_t> bytes,
                                         GroupMask keep);

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_PACKET_H_
