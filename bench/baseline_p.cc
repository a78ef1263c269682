#include "bench/baseline_p.h"

#include "absl/strings/str_cat.h"
#include "codec/laplace_model.h"
#include "codec/range_decoder.h"
#include "codec/range_encoder.h"
#include "motion/angle.h"
#include "motion/status_macros.h"

namespace mocast::bench {
namespace {

// The state both sides keep: the last reconstruction and the models.
struct PState {
  PState(const motion::Skeleton& skeleton, const PBaselineOptions& options)
      : steps(ChannelSteps(skeleton, options.step,
                           options.translation_units_per_degree)),
        rotation(skeleton.num_channels()),
        previous(skeleton.num_channels(), 0.0),
        intra(ModelOptions(options)),
        inter(skeleton.num_channels(),
              codec::LaplaceModel(ModelOptions(options))) {
    for (int c = 0; c < skeleton.num_channels(); ++c) {
      rotation[c] = motion::IsRotation(skeleton.channel(c).type);
    }
  }

  static codec::LaplaceModel::Options ModelOptions(
      const PBaselineOptions& options) {
    codec::LaplaceModel::Options o;
    o.adaptation_shift = options.adaptation_shift;
    return o;
  }

  codec::LaplaceModel& Model(int frame, int channel) {
    return frame == 0 ? intra : inter[channel];
  }

  // Reconstructs channel c from k and makes it the next prediction.
  double Reconstruct(int c, int32_t k) {
    double r = previous[c] + k * steps[c];
    if (rotation[c]) r = motion::WrapAngle(r);
    previous[c] = r;
    return r;
  }

  std::vector<double> steps;
  std::vector<bool> rotation;
  std::vector<double> previous;  // 0 before frame 0: intra from 0
  codec::LaplaceModel intra;
  std::vector<codec::LaplaceModel> inter;
};

}  // namespace

absl::StatusOr<BaselineEncoding> EncodePBaseline(
    const motion::Clip& clip, const PBaselineOptions& options) {
  RETURN_IF_ERROR(
      ValidateSteps(options.step, options.translation_units_per_degree));
  RETURN_IF_ERROR(motion::ValidateClip(clip));
  PState state(clip.skeleton, options);
  BaselineEncoding out;
  out.payloads.resize(clip.num_frames());
  out.reconstruction.resize(clip.num_frames(), clip.num_channels());
  for (int f = 0; f < clip.num_frames(); ++f) {
    codec::RangeEncoder encoder(&out.payloads[f]);
    for (int c = 0; c < clip.num_channels(); ++c) {
      const double x = clip.frames(f, c);
      const double residual =
          state.rotation[c] ? motion::WrappedDifference(x, state.previous[c])
                            : x - state.previous[c];
      const int32_t k = QuantizeToInt(residual, state.steps[c]);
      state.Model(f, c).Encode(encoder, k);
      out.reconstruction(f, c) = state.Reconstruct(c, k);
    }
    encoder.Finish();
  }
  return out;
}

absl::StatusOr<motion::FrameMatrix> DecodePBaseline(
    const motion::Skeleton& skeleton, const PBaselineOptions& options,
    absl::Span<const std::vector<uint8_t>> payloads) {
  RETURN_IF_ERROR(
      ValidateSteps(options.step, options.translation_units_per_degree));
  PState state(skeleton, options);
  const int frames = static_cast<int>(payloads.size());
  motion::FrameMatrix out(frames, skeleton.num_channels());
  for (int f = 0; f < frames; ++f) {
    codec::RangeDecoder decoder(payloads[f]);
    for (int c = 0; c < skeleton.num_channels(); ++c) {
      const int32_t k = state.Model(f, c).Decode(decoder);
      out(f, c) = state.Reconstruct(c, k);
    }
    if (!decoder.ok()) {
      return absl::DataLossError(absl::StrCat("P baseline: frame ", f, ": ",
                                              decoder.status().message()));
    }
  }
  return out;
}

}  // namespace mocast::bench
