// The "D16" baseline of the codec benchmarks: MPEG-4-style transform coding
// of every channel on its own, in segments of 16 frames.
//
//  - Rotation channels are unwrapped first (u(0) = x(0), u(n) = u(n - 1) +
//    motion::WrappedDifference(x(n), x(n - 1))), so a segment never holds a
//    jump of 360 degrees; translations are taken as they are.
//  - Each channel's segment (frames 16 s .. 16 s + 15) gets the orthonormal
//    DCT-II (bench/dct.h). A last partial segment is padded by repeating its
//    last frame; the padding is dropped on output.
//  - Uniform quantizers with mid-point reconstruction: the DC coefficient
//    with step q_c, predicted from the previous segment's reconstructed DC of
//    the same channel (0 before the first segment); the AC coefficients with
//    step q_c * ac_step_ratio (1/3). q_c = step for rotations and
//    step * translation_units_per_degree for translations.
//  - Every quantized value is coded by an adaptive arithmetic coder with a
//    Laplacian model (codec::LaplaceModel): one model per (channel,
//    coefficient index), or one per coefficient index shared by all channels
//    (ModelSharing). The DC values of the first segment, which are the
//    channel means themselves rather than residuals, have one model of their
//    own.
//  - One payload per segment (one range-coded stream, RangeEncoder::Finish
//    per segment); the rate counts all payload bytes.
//  - The reconstruction is the inverse DCT of the dequantized coefficients;
//    rotations are wrapped into [-180, 180) on output.
//
// Pure functions; thread-safe.
#ifndef MOCAST_BENCH_BASELINE_D16_H_
#define MOCAST_BENCH_BASELINE_D16_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "bench/baseline_shared.h"
#include "motion/clip.h"
#include "motion/skeleton.h"

namespace mocast::bench {

inline constexpr int kD16SegmentFrames = 16;

struct D16BaselineOptions {
  enum class ModelSharing {
    kPerChannelAndIndex,  // channels * 16 models
    kPerIndex,            // 16 models shared by all channels
  };

  double step = 0.1;  // q: the DC step in degrees
  double translation_units_per_degree = 1.0;
  double ac_step_ratio = 1.0 / 3.0;
  // The defaults are the better choices on the development clips
  // (/work/shared/data/bvh, native and 30 Hz): per (channel, index) models
  // with a memory of ~8 segments cost 15-35 % fewer bytes than per-index
  // ones at every step tried; shifts 2 and 3 tie, 4 and more cost more.
  ModelSharing sharing = ModelSharing::kPerChannelAndIndex;
  int adaptation_shift = 3;  // of every codec::LaplaceModel
};

// InvalidArgument for a step, scale or AC ratio that is not finite and
// positive, or an invalid clip (motion::ValidateClip). One payload per
// segment: ceil(frames / 16) of them.
absl::StatusOr<BaselineEncoding> EncodeD16Baseline(
    const motion::Clip& clip, const D16BaselineOptions& options);

// Decodes `num_frames` frames from ceil(num_frames / 16) payloads.
// InvalidArgument for bad options, a negative frame count or a wrong payload
// count; DataLoss naming the segment for a payload that is certainly corrupt
// or truncated.
absl::StatusOr<motion::FrameMatrix> DecodeD16Baseline(
    const motion::Skeleton& skeleton, const D16BaselineOptions& options,
    int num_frames, absl::Span<const std::vector<uint8_t>> payloads);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_BASELINE_D16_H_
