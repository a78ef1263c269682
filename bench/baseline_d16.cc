#include "bench/baseline_d16.h"

#include <array>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "bench/dct.h"
#include "codec/laplace_model.h"
#include "codec/range_decoder.h"
#include "codec/range_encoder.h"
#include "motion/angle.h"
#include "motion/status_macros.h"

namespace mocast::bench {
namespace {

constexpr int kN = kD16SegmentFrames;
using Segment = std::array<double, kN>;

absl::Status ValidateOptions(const D16BaselineOptions& options) {
  RETURN_IF_ERROR(
      ValidateSteps(options.step, options.translation_units_per_degree));
  if (!std::isfinite(options.ac_step_ratio) || options.ac_step_ratio <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("D16 AC step ratio must be finite and positive, got ",
                     options.ac_step_ratio));
  }
  return absl::OkStatus();
}

int SegmentCount(int frames) { return (frames + kN - 1) / kN; }

// The state both sides keep: steps, previous DCs and the models.
class D16State {
 public:
  D16State(const motion::Skeleton& skeleton, const D16BaselineOptions& options)
      : dct_(kN),
        steps_(ChannelSteps(skeleton, options.step,
                            options.translation_units_per_degree)),
        ac_ratio_(options.ac_step_ratio),
        rotation_(skeleton.num_channels()),
        previous_dc_(skeleton.num_channels(), 0.0),
        per_channel_(options.sharing ==
                     D16BaselineOptions::ModelSharing::kPerChannelAndIndex),
        first_dc_(ModelOptions(options)),
        models_(
            static_cast<size_t>(per_channel_ ? skeleton.num_channels() : 1) *
                kN,
            codec::LaplaceModel(ModelOptions(options))) {
    for (int c = 0; c < skeleton.num_channels(); ++c) {
      rotation_[c] = motion::IsRotation(skeleton.channel(c).type);
    }
  }

  const DctBasis& dct() const { return dct_; }
  bool rotation(int c) const { return rotation_[c]; }

  codec::LaplaceModel& Model(int segment, int c, int k) {
    if (segment == 0 && k == 0) return first_dc_;
    return models_[(per_channel_ ? c * kN : 0) + k];
  }

  // Quantizes coefficients `x` of channel c (updating nothing).
  std::array<int32_t, kN> Quantize(int c, const Segment& x) const {
    std::array<int32_t, kN> q;
    q[0] = QuantizeToInt(x[0] - previous_dc_[c], steps_[c]);
    for (int k = 1; k < kN; ++k) {
      q[k] = QuantizeToInt(x[k], steps_[c] * ac_ratio_);
    }
    return q;
  }

  // Dequantizes, makes the DC the next prediction and returns the
  // reconstructed (unwrapped) segment.
  Segment Reconstruct(int c, const std::array<int32_t, kN>& q) {
    Segment coefficients;
    coefficients[0] = previous_dc_[c] + q[0] * steps_[c];
    previous_dc_[c] = coefficients[0];
    for (int k = 1; k < kN; ++k) {
      coefficients[k] = q[k] * (steps_[c] * ac_ratio_);
    }
    Segment out;
    dct_.Inverse(coefficients.data(), out.data());
    return out;
  }

 private:
  static codec::LaplaceModel::Options ModelOptions(
      const D16BaselineOptions& options) {
    codec::LaplaceModel::Options o;
    o.adaptation_shift = options.adaptation_shift;
    return o;
  }

  DctBasis dct_;
  std::vector<double> steps_;
  double ac_ratio_;
  std::vector<bool> rotation_;
  std::vector<double> previous_dc_;
  bool per_channel_;
  codec::LaplaceModel first_dc_;
  std::vector<codec::LaplaceModel> models_;
};

// Writes the real frames of a reconstructed segment into `out`.
void StoreSegment(const Segment& values, bool rotation, int first_frame, int c,
                  motion::FrameMatrix* out) {
  for (int i = 0; i < kN && first_frame + i < out->rows(); ++i) {
    (*out)(first_frame + i, c) =
        rotation ? motion::WrapAngle(values[i]) : values[i];
  }
}

}  // namespace

absl::StatusOr<BaselineEncoding> EncodeD16Baseline(
    const motion::Clip& clip, const D16BaselineOptions& options) {
  RETURN_IF_ERROR(ValidateOptions(options));
  RETURN_IF_ERROR(motion::ValidateClip(clip));
  const int frames = clip.num_frames();
  const int channels = clip.num_channels();
  D16State state(clip.skeleton, options);

  // Unwrapped rotations.
  motion::FrameMatrix u = clip.frames;
  for (int c = 0; c < channels; ++c) {
    if (!state.rotation(c)) continue;
    for (int f = 1; f < frames; ++f) {
      u(f, c) = u(f - 1, c) + motion::WrappedDifference(clip.frames(f, c),
                                                        clip.frames(f - 1, c));
    }
  }

  BaselineEncoding out;
  out.payloads.resize(SegmentCount(frames));
  out.reconstruction.resize(frames, channels);
  for (int s = 0; s < SegmentCount(frames); ++s) {
    codec::RangeEncoder encoder(&out.payloads[s]);
    const int first = s * kN;
    for (int c = 0; c < channels; ++c) {
      Segment x;
      for (int i = 0; i < kN; ++i) x[i] = u(std::min(first + i, frames - 1), c);
      Segment coefficients;
      state.dct().Forward(x.data(), coefficients.data());
      const std::array<int32_t, kN> q = state.Quantize(c, coefficients);
      for (int k = 0; k < kN; ++k) state.Model(s, c, k).Encode(encoder, q[k]);
      StoreSegment(state.Reconstruct(c, q), state.rotation(c), first, c,
                   &out.reconstruction);
    }
    encoder.Finish();
  }
  return out;
}

absl::StatusOr<motion::FrameMatrix> DecodeD16Baseline(
    const motion::Skeleton& skeleton, const D16BaselineOptions& options,
    int num_frames, absl::Span<const std::vector<uint8_t>> payloads) {
  RETURN_IF_ERROR(ValidateOptions(options));
  if (num_frames < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("D16 baseline: negative frame count ", num_frames));
  }
  if (static_cast<int64_t>(payloads.size()) != SegmentCount(num_frames)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "D16 baseline: ", num_frames, " frames need ", SegmentCount(num_frames),
        " payloads, got ", payloads.size()));
  }
  D16State state(skeleton, options);
  motion::FrameMatrix out(num_frames, skeleton.num_channels());
  for (int s = 0; s < SegmentCount(num_frames); ++s) {
    codec::RangeDecoder decoder(payloads[s]);
    for (int c = 0; c < skeleton.num_channels(); ++c) {
      std::array<int32_t, kN> q;
      for (int k = 0; k < kN; ++k) q[k] = state.Model(s, c, k).Decode(decoder);
      StoreSegment(state.Reconstruct(c, q), state.rotation(c), s * kN, c, &out);
    }
    if (!decoder.ok()) {
      return absl::DataLossError(absl::StrCat("D16 baseline: segment ", s, ": ",
                                              decoder.status().message()));
    }
  }
  return out;
}

}  // namespace mocast::bench
