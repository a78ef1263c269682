#include "codec/stream_decoder.h"

#include "absl/strings/str_cat.h"
#include "codec/packet.h"
#include "motion/status_macros.h"

namespace mocast::codec {

using motion::kNumJointGroups;

absl::StatusOr<std::unique_ptr<StreamDecoder>> StreamDecoder::Create(
    const StreamHeader& header, GroupMask groups) {
  if (!(header.sample_rate_hz > 0) || header.skeleton.num_joints() == 0 ||
      header.block_frames < 1) {
    return absl::InvalidArgumentError("invalid stream header");
  }
  return std::unique_ptr<StreamDecoder>(new StreamDecoder(
      header, static_cast<GroupMask>(groups & header.groups)));
}

StreamDecoder::StreamDecoder(StreamHeader header, GroupMask groups)
    : header_(std::move(header)), groups_(groups) {
  decoders_.resize(kNumJointGroups);
  const auto basis = std::make_shared<DstBasis>();
  for (motion::JointGroup g : motion::kAllJointGroups) {
    if (HasGroup(groups_, g)) {
      decoders_[static_cast<int>(g)] =
          std::make_unique<GroupDecoder>(header_, g, basis);
    }
  }
}

absl::Status StreamDecoder::Decode(absl::Span<const uint8_t> packet,
                                   motion::FrameMatrix* frames) {
  absl::StatusOr<PacketView> view = ParsePacket(packet);
  if (!view.ok()) {
    synchronized_ = false;
    return view.status();
  }
  if (!view->intra && !synchronized_) {
    return absl::FailedPreconditionError(
        "waiting for an intra packet to start decoding");
  }
  if (view->present & ~header_.groups) {
    synchronized_ = false;
    return absl::DataLossError("packet holds a group the stream does not have");
  }
  const bool block = header_.mode == CodecMode::kBlock;
  if (view->short_block_frames > 0 &&
      (!block || view->short_block_frames > header_.block_frames)) {
    synchronized_ = false;
    return absl::DataLossError("bad frame count in packet");
  }
  const int count = view->short_block_frames > 0 ? view->short_block_frames
                                                 : header_.block_frames;
  frames->setZero(count, header_.skeleton.num_channels());
  for (int g = 0; g < kNumJointGroups; ++g) {
    if (!decoders_[g]) continue;
    absl::Status status =
        block ? decoders_[g]->DecodeBlock(view->payloads[g], view->intra, count,
                                          frames)
              : decoders_[g]->DecodeFrame(view->payloads[g], view->intra,
                                          frames->data());
    if (!status.ok()) {
      synchronized_ = false;
      return status;
    }
  }
  synchronized_ = true;
  return absl::OkStatus();
}

}  // namespace mocast::codec
