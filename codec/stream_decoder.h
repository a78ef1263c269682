// StreamDecoder: decodes the packets of a stream described by a
// StreamHeader, for all groups or a subset. Given the same packets (or only
// the payloads of its groups, codec/packet.h SelectGroups), its output for
// those groups equals the encoder's reconstruction bit for bit. It can start
// at any intra packet.
//
// Channels of groups it does not decode are output as 0. Not thread-safe.
#ifndef MOCAST_CODEC_STREAM_DECODER_H_
#define MOCAST_CODEC_STREAM_DECODER_H_

#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "codec/codec_config.h"
#include "codec/group_decoder.h"
#include "codec/stream_header.h"
#include "motion/clip.h"

namespace mocast::codec {

class StreamDecoder {
 public:
  // Decodes the groups in `groups` that the stream has.
  static absl::StatusOr<std::unique_ptr<StreamDecoder>> Create(
      const StreamHeader& header, GroupMask groups = kAllGroups);

  StreamDecoder(const StreamDecoder&) = delete;
  StreamDecoder& operator=(const StreamDecoder&) = delete;

  const StreamHeader& header() const { return header_; }
  GroupMask groups() const { return groups_; }
  // True once an intra packet has been decoded (and no error since).
  bool synchronized() const { return synchronized_; }

  // Decodes one packet into *frames (resized to its frames x channels).
  // FailedPrecondition for an inter packet while not synchronized (wait for
  // an intra packet); DataLoss for a corrupt packet, after which the decoder
  // waits for the next intra packet. A packet has no checksum (the
  // container's CRC-32 and the transport catch damage): a damaged one is
  // DataLoss where its structure breaks and otherwise decodes to frames that
  // differ from the encoder's, but never crashes, hangs or reads out of
  // bounds (codec/FORMAT.md, "Packet").
  absl::Status Decode(absl::Span<const uint8_t> packet,
                      motion::FrameMatrix* frames);

 private:
  StreamDecoder(StreamHeader header, GroupMask groups);

  StreamHeader header_;
  GroupMask groups_;
  std::vector<std::unique_ptr<GroupDecoder>> decoders_;  // by JointGroup
  bool synchronized_ = false;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_STREAM_DECODER_H_
