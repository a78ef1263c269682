#include "codec/group_decoder.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "codec/integer_decoder.h"
#include "codec/range_decoder.h"
#include "motion/angle.h"

namespace mocast::codec {

namespace {

absl::Status DecodeStep(RangeDecoder& dec, GroupModels& models, bool intra,
                        int* coded_step) {
  if (intra) {
    *coded_step = static_cast<int>(dec.DecodeBypass(8));
    if (*coded_step > kMaxStepIndex) {
      return absl::DataLossError("quantizer index out of range");
    }
  } else if (dec.DecodeBit(models.step_changed)) {
    const int64_t step =
        int64_t{*coded_step} + DecodeInteger(dec, models.step_delta, 0);
    if (step < 0 || step > kMaxStepIndex) {
      return absl::DataLossError(
          absl::StrCat("quantizer index ", step, " out of range"));
    }
    *coded_step = static_cast<int>(step);
  }
  return absl::OkStatus();
}

absl::Status Finish(const RangeDecoder& dec, motion::JointGroup group) {
  if (dec.ok()) return absl::OkStatus();
  return absl::DataLossError(absl::StrCat(
      "group ", motion::JointGroupName(group), ": ", dec.status().message()));
}

// Mirrors EncodeLevel of the group encoder.
int64_t DecodeLevel(RangeDecoder& dec, IntegerContext& ctx, int selector) {
  const int32_t coded = DecodeInteger(dec, ctx, selector);
  if (coded < kLevelEscape && coded > -kLevelEscape) return coded;
  const uint64_t hi = dec.DecodeBypass(20);
  const uint64_t lo = dec.DecodeBypass(20);
  return static_cast<int64_t>(hi << 20 | lo) - kMaxLevel - 1;
}

// A level that no encoder would write for a step (its reconstruction would
// not be finite or would be absurdly large).
bool Absurd(int64_t level, double step) {
  return std::abs(static_cast<double>(level) * step) > 1e12;
}

}  // namespace

GroupDecoder::GroupDecoder(const StreamHeader& header, motion::JointGroup group,
                           std::shared_ptr<DstBasis> basis)
    : layout_(header.skeleton, group,
              TranslationUnitsPerDegree(header.skeleton),
              header.reference_pose),
      sample_rate_hz_(header.sample_rate_hz),
      mode_(header.mode),
      history_(layout_.size()),
      lossless_prev_(layout_.size(), FloatToOrdered(0.0f)),
      levels_(layout_.size(), 0),
      residuals_(layout_.size(), 0.0),
      joints_(layout_.joints.size()) {
  basis_ = basis ? std::move(basis) : std::make_shared<DstBasis>();
}

absl::Status GroupDecoder::DecodeFrame(absl::Span<const uint8_t> payload,
                                       bool intra, double* recon) {
  if (layout_.size() == 0) return absl::OkStatus();
  if (!intra && !synchronized_) {
    return absl::FailedPreconditionError(
        "an inter frame before the first intra frame");
  }
  if (intra && payload.empty()) {
    return absl::DataLossError(
        absl::StrCat("group ", motion::JointGroupName(layout_.group),
                     ": intra frame without payload"));
  }
  if (mode_ == CodecMode::kLossless) {
    return DecodeLossless(payload, intra, recon);
  }
  const int n = layout_.size();
  if (intra) {
    models_.Reset();
    for (ChannelHistory& h : history_) h.Reset();
    for (JointBasis& b : joints_) b.Reset();
    synchronized_ = true;
  }
  std::fill(levels_.begin(), levels_.end(), 0);
  if (!payload.empty()) {
    RangeDecoder dec(payload);
    if (absl::Status s = DecodeStep(dec, models_, intra, &coded_step_);
        !s.ok()) {
      return Desynchronize(s);
    }
    uint32_t previous = 0;
    for (int i = 0; i < n; ++i) {
      IntegerContext& ctx = intra ? IntraContext(models_, layout_.rotation[i])
                                  : ResidualContext(models_, layout_, i);
      const int selector =
          intra ? IntegerMagnitudeBucket(previous)
                : ResidualSelector(history_[i].last_magnitude, previous);
      levels_[i] = DecodeLevel(dec, ctx, selector);
      previous = LevelMagnitude(levels_[i]);
      if (Absurd(levels_[i], layout_.Step(i, coded_step_))) {
        return Desynchronize(absl::DataLossError("residual out of range"));
      }
    }
    if (absl::Status s = Finish(dec, layout_.group); !s.ok()) {
      return Desynchronize(s);
    }
  }
  LowDelayResiduals(layout_, joints_, levels_.data(),
                    payload.empty() ? 0 : coded_step_, intra,
                    residuals_.data());
  for (int i = 0; i < n; ++i) {
    const int c = layout_.channels[i];
    const bool rot = layout_.rotation[i];
    const double base =
        intra ? layout_.intra_base[i] : history_[i].Predict(rot);
    double r = base + residuals_[i];
    if (rot) r = motion::WrapAngle(r);
    if (!std::isfinite(r)) {
      return Desynchronize(absl::DataLossError("decoded value is not finite"));
    }
    recon[c] = r;
    history_[i].Commit(r, rot);
    history_[i].last_magnitude = LevelMagnitude(levels_[i]);
    history_[i].quiet = residuals_[i] == 0;
  }
  if (!intra) {
    for (size_t j = 0; j < layout_.joints.size(); ++j) {
      joints_[j].Add(&residuals_[layout_.joints[j]]);
    }
  }
  return absl::OkStatus();
}

absl::Status GroupDecoder::DecodeLossless(absl::Span<const uint8_t> payload,
                                          bool intra, double* recon) {
  const int n = layout_.size();
  if (intra) {
    models_.Reset();
    std::fill(lossless_prev_.begin(), lossless_prev_.end(),
              FloatToOrdered(0.0f));
    for (ChannelHistory& h : history_) h.Reset();
    synchronized_ = true;
  }
  if (payload.empty()) {
    for (int i = 0; i < n; ++i) {
      recon[layout_.channels[i]] =
          static_cast<double>(OrderedToFloat(lossless_prev_[i]));
      history_[i].last_magnitude = 0;
    }
    return absl::OkStatus();
  }
  RangeDecoder dec(payload);
  uint32_t previous = 0;
  constexpr int32_t kEscape = int32_t{1} << 30;
  for (int i = 0; i < n; ++i) {
    const int32_t coded = DecodeWideInteger(
        dec, models_.lossless,
        ResidualSelector(history_[i].last_magnitude, previous));
    uint32_t o;
    if (coded >= kEscape || coded <= -kEscape) {
      o = dec.DecodeBypass(32);
    } else {
      o = static_cast<uint32_t>(static_cast<int64_t>(lossless_prev_[i]) +
                                coded);
    }
    previous = IntegerMagnitude(coded);
    history_[i].last_magnitude = previous;
    lossless_prev_[i] = o;
    const float v = OrderedToFloat(o);
    if (!std::isfinite(v)) {
      // The encoder takes finite values only.
      return Desynchronize(absl::DataLossError("decoded value is not finite"));
    }
    recon[layout_.channels[i]] = static_cast<double>(v);
  }
  if (absl::Status s = Finish(dec, layout_.group); !s.ok()) {
    return Desynchronize(s);
  }
  return absl::OkStatus();
}

absl::Status GroupDecoder::DecodeBlock(absl::Span<const uint8_t> payload,
                                       bool intra, int frames,
                                       motion::FrameMatrix* recon) {
  const int n = layout_.size();
  if (n == 0 || frames == 0) return absl::OkStatus();
  if (!intra && !synchronized_) {
    return absl::FailedPreconditionError(
        "an inter block before the first intra block");
  }
  if (intra && payload.empty()) {
    return absl::DataLossError(
        absl::StrCat("group ", motion::JointGroupName(layout_.group),
                     ": intra block without payload"));
  }
  if (intra) {
    models_.Reset();
    for (ChannelHistory& h : history_) h.Reset();
    synchronized_ = true;
  }
  const int m = BlockInteriorFrames(frames, intra);
  // Member scratch, so that decoding a block allocates nothing once the
  // first one has sized it.
  std::vector<int64_t>& anchors = block_anchors_;
  std::vector<int64_t>& keys = block_keys_;
  std::vector<int32_t>& lasts = block_lasts_;
  std::vector<int64_t>& coefficients = block_coefficients_;
  anchors.assign(n, 0);
  keys.assign(n, 0);
  lasts.assign(n, 0);
  coefficients.assign(static_cast<size_t>(n) * m, 0);
  if (!payload.empty()) {
    RangeDecoder dec(payload);
    if (absl::Status s = DecodeStep(dec, models_, intra, &coded_step_);
        !s.ok()) {
      return Desynchronize(s);
    }
    uint32_t previous_last = 0, previous_anchor = 0;
    for (int i = 0; i < n; ++i) {
      if (intra) {
        anchors[i] =
            DecodeLevel(dec, IntraContext(models_, layout_.rotation[i]),
                        IntegerMagnitudeBucket(previous_anchor));
        previous_anchor = LevelMagnitude(anchors[i]);
        if (frames == 1) continue;
      }
      keys[i] = DecodeLevel(dec, KeyContext(models_, layout_.rotation[i]),
                            IntegerMagnitudeBucket(history_[i].last_magnitude));
      const int32_t last = DecodeInteger(
          dec, LastContext(models_, layout_.rotation[i]),
          CoefficientSelector(previous_last, history_[i].previous_last));
      if (last < 0 || last > m) {
        return Desynchronize(absl::DataLossError(
            absl::StrCat("group ", motion::JointGroupName(layout_.group),
                         ": coefficient count ", last, " out of range")));
      }
      lasts[i] = last;
      previous_last = static_cast<uint32_t>(last);
      uint32_t previous = LevelMagnitude(keys[i]);
      for (int k = 0; k < last; ++k) {
        int64_t& v = coefficients[static_cast<size_t>(i) * m + k];
        v = DecodeLevel(
            dec, models_.coefficients[CoefficientContext(k)],
            CoefficientSelector(previous, history_[i].PreviousCoefficient(k)));
        previous = LevelMagnitude(v);
      }
      if (!dec.ok()) break;
    }
    if (absl::Status s = Finish(dec, layout_.group); !s.ok()) {
      return Desynchronize(s);
    }
  }
  // The dequantized interiors (a joint's back from its components).
  const int step_index = payload.empty() ? 0 : coded_step_;
  dequantized_.assign(static_cast<size_t>(n) * m, 0.0);
  for (int i = 0; i < n; ++i) {
    const double step = layout_.Step(i, step_index);
    if (Absurd(anchors[i], step) || Absurd(keys[i], step * kKeyStepScale)) {
      return Desynchronize(absl::DataLossError("value out of range"));
    }
    for (int k = 0; k < lasts[i]; ++k) {
      dequantized_[static_cast<size_t>(i) * m + k] =
          coefficients[static_cast<size_t>(i) * m + k] * step *
          CoefficientStepScale(k, m, sample_rate_hz_);
    }
  }
  JointInteriorsToChannels(layout_, keys.data(), step_index, m,
                           dequantized_.data());
  for (int i = 0; i < n; ++i) {
    const int c = layout_.channels[i];
    const bool rot = layout_.rotation[i];
    const double step = layout_.Step(i, step_index);
    const double anchor =
        intra ? layout_.intra_base[i] + anchors[i] * step : history_[i].r1;
    const double key = anchor + keys[i] * step * kKeyStepScale;
    ReconstructBlockChannel(anchor, key, intra, frames,
                            dequantized_.data() + static_cast<size_t>(i) * m, m,
                            rot, basis_.get(), &scratch_, recon->data() + c,
                            static_cast<int>(recon->cols()));
    if (!recon->col(c).head(frames).allFinite()) {
      return Desynchronize(absl::DataLossError("decoded value is not finite"));
    }
    history_[i].r1 = (*recon)(frames - 1, c);
    history_[i].frames = 1;
    history_[i].last_magnitude = LevelMagnitude(keys[i]);
    history_[i].previous_last = static_cast<uint32_t>(lasts[i]);
    history_[i].previous_block.assign(m, 0);
    for (int k = 0; k < lasts[i]; ++k) {
      history_[i].previous_block[k] =
          LevelMagnitude(coefficients[static_cast<size_t>(i) * m + k]);
    }
  }
  return absl::OkStatus();
}

}  // namespace mocast::codec
