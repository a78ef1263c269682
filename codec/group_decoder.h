// GroupDecoder: reads the payloads GroupEncoder (codec/group_encoder.h)
// writes for one joint group and reconstructs its channels, bit for bit as
// the encoder did. An empty payload means "nothing sent": the reconstruction
// follows from the decoder's state alone.
//
// Corrupt input gives DataLoss (the group's state is then unreliable until
// the next intra frame) and never undefined behaviour. Not thread-safe.
#ifndef MOCAST_CODEC_GROUP_DECODER_H_
#define MOCAST_CODEC_GROUP_DECODER_H_

#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/types/span.h"
#include "codec/group_coder_shared.h"
#include "codec/stream_header.h"
#include "motion/clip.h"

namespace mocast::codec {

class GroupDecoder {
 public:
  // `basis`: the DST matrices' cache, shared with the stream's other group
  // decoders (null: one of its own).
  GroupDecoder(const StreamHeader& header, motion::JointGroup group,
               std::shared_ptr<DstBasis> basis = nullptr);

  const GroupLayout& layout() const { return layout_; }
  // True once an intra payload has been decoded.
  bool synchronized() const { return synchronized_; }
  // The step index of the last payload decoded.
  int coded_step() const { return coded_step_; }

  // Low-delay and lossless modes: one frame; writes the group's channels of
  // `recon` (a whole frame). FailedPrecondition for an inter payload before
  // the first intra one.
  absl::Status DecodeFrame(absl::Span<const uint8_t> payload, bool intra,
                           double* recon);

  // Block mode: `frames` frames; writes rows 0..frames-1 of *recon (which
  // must have at least that many rows).
  absl::Status DecodeBlock(absl::Span<const uint8_t> payload, bool intra,
                           int frames, motion::FrameMatrix* recon);

 private:
  // Marks the decoder as waiting for an intra payload and returns `status`.
  absl::Status Desynchronize(absl::Status status) {
    synchronized_ = false;
    return status;
  }
  absl::Status DecodeLossless(absl::Span<const uint8_t> payload, bool intra,
                              double* recon);

  GroupLayout layout_;
  double sample_rate_hz_;
  CodecMode mode_;
  GroupModels models_;
  int coded_step_ = 0;
  bool synchronized_ = false;
  std::vector<ChannelHistory> history_;
  std::vector<uint32_t> lossless_prev_;
  std::shared_ptr<DstBasis> basis_;
  std::vector<double> scratch_, dequantized_;
  std::vector<int64_t> levels_;
  // Low delay: reconstructed residuals (intra: values from the base), and
  // per joint of layout_.joints its covariance (JointBasis).
  std::vector<double> residuals_;
  std::vector<JointBasis> joints_;
  // Block mode: per channel its anchor, key and coefficient count, and the
  // coefficients (DecodeBlock's scratch).
  std::vector<int64_t> block_anchors_, block_keys_, block_coefficients_;
  std::vector<int32_t> block_lasts_;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_GROUP_DECODER_H_
