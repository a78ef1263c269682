// GroupEncoder: codes the channels of one joint group into one payload per
// packet. Low-delay mode: closed-loop prediction from the group's own
// reconstructions (backward-adaptive first/second order, codec/
// group_coder_shared.h), dead-zone quantization with noise feedback that
// moves the quantization error towards low frequencies (which the VMSE
// weighs least), context-adaptive binary arithmetic coding. Block mode: per
// channel a keyframe at the block's end predicted from the previous block's
// last reconstruction, and the interior as the DST-I of the residual from the
// straight line between them, each coefficient quantized with a step
// inversely proportional to its VMSE band weight. Lossless mode: float32 bit
// patterns, order-preserving, predicted from the previous frame.
//
// The payload of a frame (block) in which nothing needs sending is empty; the
// decoder then reconstructs from its prediction alone. The encoder's
// reconstruction is exactly what GroupDecoder (codec/group_decoder.h) will
// output.
//
// Not thread-safe. Holds its own copy of everything it needs.
#ifndef MOCAST_CODEC_GROUP_ENCODER_H_
#define MOCAST_CODEC_GROUP_ENCODER_H_

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "codec/group_coder_shared.h"
#include "codec/range_encoder.h"
#include "codec/stream_header.h"
#include "motion/clip.h"

namespace mocast::codec {

// Where a level's coding starts in a low-delay payload.
struct CodePoint {
  RangeEncoder::Snapshot coder;
  size_t journal = 0;
};

class GroupEncoder {
 public:
  // `basis`: the DST matrices' cache, shared with the stream's other group
  // coders (null: one of its own).
  GroupEncoder(const StreamHeader& header, motion::JointGroup group,
               std::shared_ptr<DstBasis> basis = nullptr);
  GroupEncoder(const GroupEncoder&) = default;  // a snapshot, for trials
  GroupEncoder& operator=(const GroupEncoder&) = default;

  const GroupLayout& layout() const { return layout_; }
  // Low delay: whether predicted payloads may have a level or two moved
  // one step, to end a byte shorter for a little error or to fill the bits
  // their last byte pays for anyway with less error (the byte trim in the
  // .cc; on by default). The stream encoder turns it off in a second on
  // course to fall short of its budget anyway (kByteTrimCourse): the
  // bundled clip at 24 Hz and 750 bit/s, in a second opening with an intra
  // packet of 37 % of the budget and a still half second, ended 27.5 %
  // under with it on (18.9 % before the trim).
  void set_byte_trim(bool on) { byte_trim_ = on; }

  // Low-delay and lossless modes: codes the group's channels of `frame` (a
  // whole frame) at quantizer index `step_index`, writes their
  // reconstruction into the same channels of `recon` and replaces *payload.
  void EncodeFrame(const double* frame, bool intra, int step_index,
                   double* recon, std::string* payload);
  // Low-delay mode, a predicted frame: sends nothing (an empty payload); the
  // reconstruction is the prediction, as the decoder's is.
  void SkipFrame(const double* frame, double* recon);

  // Low delay (in the other modes an EncodeFrame that TakeBack cannot
  // undo), a predicted frame under a packet cap: EncodeFrame(frame,
  // false, step_index, recon, payload) that TakeBack() can undo (the models
  // along a journal, the predictors from a copy) until the next frame is
  // coded. The stream encoder tries a packet on the encoders themselves and
  // keeps it when it fits, instead of coding it on copies and then again
  // (the copies and the second coding took 61 % of low-delay encoding at 64
  // kbit/s on the Bandai Namco dance).
  void EncodeTrialFrame(const double* frame, int step_index, double* recon,
                        std::string* payload);
  // Undoes the last EncodeTrialFrame; nothing without one, or on a copy of
  // the encoder that coded it.
  void TakeBack();
  // The step index the decoder knows (the last payload's); -1 before the
  // first intra frame.
  int coded_step() const { return coded_step_; }

  // Block mode: codes frames.rows() frames (at most the stream's block
  // length) as one block. With recon null only *payload is made (for a
  // trial of the payload's size): the encoder's state is then usable only
  // after FinishBlock.
  void EncodeBlock(const motion::FrameMatrix& frames, bool intra,
                   int step_index, motion::FrameMatrix* recon,
                   std::string* payload);
  // Block mode, after EncodeBlock with recon null: the rest of it (the
  // reconstruction into *recon and the predictors for the next block), so
  // that a trial that wins is kept instead of coded again; the encoder's
  // state is then what EncodeBlock with recon would have left. Nothing
  // otherwise.
  void FinishBlock(motion::FrameMatrix* recon);

  // Block mode: this encoder becomes `from` (an encoder of the same group
  // and stream, of which this one was once a copy) as far as block coding
  // reads it: the block models, the step the decoder knows, the
  // predictors, the last input and the prepared block. The low-delay and
  // lossless models and every scratch buffer are left as they are (block
  // coding never reads them before it writes them), and vectors keep their
  // memory: for the trials of a block, a whole copy (34 KB of models, most
  // of them low delay's, and an allocation per vector) took a third of
  // block encoding at 16 kbit/s.
  void AssignForBlockTrial(const GroupEncoder& from);

  // Block mode: does the part of EncodeBlock(frames, intra, ...) that does
  // not depend on the quantizer (unwrapping, the DSTs of the interior), so
  // that trial encodes of one block on copies of this encoder share it. Used
  // by the next EncodeBlock (which computes it itself otherwise); only for
  // that block, and at most once per block (it moves the encoder's record of
  // the last input frame on; for an intra block it restarts the models and
  // predictors, so the next EncodeBlock must be of the same block).
  void PrepareBlock(const motion::FrameMatrix& frames, bool intra);

 private:
  void CodeFrame(const double* frame, bool intra, int step_index, bool skip,
                 double* recon, std::string* payload);
  void EncodeLossless(const double* frame, bool intra, double* recon,
                      std::string* payload);
  // Low delay: codes the step index and levels_ into *out (replaced),
  // updating the models (and recording them in *journal if not null; with
  // `points`, also where each level starts, in points_, which needs the
  // journal_).
  void CodeLevels(bool intra, int step_index, std::vector<uint8_t>* out,
                  ModelJournal* journal, bool points);
  // A byte trim's try: bytes_ coded again from level `first` on (levels_
  // as they are now, the models as they were there: journal_ taken back to
  // points_[first]), into *out, recording in journal_ and trial_points_.
  void CodeLevelsFrom(int first, std::vector<uint8_t>* out);
  void CodeLevelsOn(RangeEncoder& enc, bool intra, int first,
                    std::vector<CodePoint>* points);

  GroupLayout layout_;
  double sample_rate_hz_;
  CodecMode mode_;
  GroupModels models_;
  int coded_step_ = -1;  // the step index the decoder knows; -1 before intra
  std::vector<ChannelHistory> history_;
  std::vector<double> feedback_;       // low delay: last reconstruction error
  std::vector<double> last_original_;  // block: previous block's last input
  std::vector<uint32_t> lossless_prev_;
  std::vector<uint8_t> bytes_;
  std::vector<uint8_t> trial_bytes_;  // low delay: a byte trim's try
  uint64_t coded_bits_ = 0;  // CodeLevels: the coder's bits before its flush
  bool byte_trim_ = true;
  // Low delay: the models coding a payload changed (for trials to undo),
  // and the states to go forward to after the tries of a byte trim.
  ModelJournal journal_, coded_redo_, trial_redo_, best_redo_;
  std::vector<uint8_t> best_bytes_;
  // A byte trim's try: level `index` at `level`, its estimated gain.
  struct ByteTry {
    int index;
    int64_t level;
    double gain;
  };
  std::vector<ByteTry> candidates_;
  // Shared with trial copies and the stream's other group coders (a cache
  // of fixed matrices).
  std::shared_ptr<DstBasis> basis_;
  // PrepareBlock's results: per channel the origin (an inter block's
  // anchor, an intra block's wrapped first value), the key's offset from it
  // and the m DST coefficients of the interior minus it; the DSTs of the
  // line's unit ramp (t + 1) / span and of ones.
  struct PreparedBlock {
    bool intra = false;
    int m = 0;
    std::vector<double> origin;
    std::vector<double> ones;
    std::vector<double> key_offset;
    std::vector<double> interior;  // channels x m
    std::vector<double> ramp;
    std::vector<double> weight;  // 1 / CoefficientStepScale(k)
  };
  // Null when not prepared; shared, read-only, with trial copies.
  std::shared_ptr<const PreparedBlock> prepared_;
  // PrepareBlock of an intra block has restarted the models and predictors
  // (for the next EncodeBlock).
  bool intra_reset_ = false;
  // Block mode: the levels of the block EncodeBlock coded, until it (or
  // FinishBlock) has reconstructed it.
  struct CodedChannel {
    int64_t anchor = 0, key = 0;
    int32_t last = 0;
    std::vector<int64_t> coefficients;
  };
  struct CodedBlock {
    bool pending = false;  // coded, not reconstructed yet
    bool intra = false, any = false;
    int frames = 0, m = 0;
    std::vector<CodedChannel> channels;
  };
  CodedBlock coded_;
  std::vector<double> scratch_;
  std::vector<double> trim_;       // block: |coefficient| / step of a channel
  std::vector<double> interior_;   // block: a joint's three interiors
  std::vector<double> component_;  // block: one of its components
  // Block, per channel: an intra anchor's offset from the prepared origin,
  // the key level and its dequantized offset, and the dequantized interior
  // (n x m).
  std::vector<double> shift_, key_offset_, dequantized_;
  std::vector<int64_t> keys_;
  // Low delay, this frame: predictions, quantizer inputs (the residual plus
  // the noise feedback), reconstructed residuals (intra: values from the
  // base), levels (joints: of their components).
  std::vector<double> predictions_;
  std::vector<double> targets_;
  std::vector<double> unit_targets_;  // what each level quantized, in steps
  std::vector<double> residuals_;
  std::vector<int64_t> levels_;
  // Where each level's coding starts (the coder, the journal's size): of
  // bytes_, of a byte trim's try and of its best try.
  std::vector<CodePoint> points_, trial_points_, best_points_;
  // Low delay: per joint of layout_.joints, its residuals' covariance and
  // basis.
  std::vector<JointBasis> joints_;
  // EncodeTrialFrame: what TakeBack restores.
  bool keep_journal_ = false;
  ModelJournal trial_journal_;  // the trial's model updates
  struct BeforeTrial {
    const GroupEncoder* owner = nullptr;  // the encoder the trial coded on
    int coded_step = -1;
    std::vector<ChannelHistory> history;
    std::vector<double> feedback;
    std::vector<JointBasis> joints;
  };
  BeforeTrial before_trial_;
};

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_GROUP_ENCODER_H_
