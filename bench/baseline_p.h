// The "P" baseline of the codec benchmarks: MPEG-4-style predictive coding
// of every channel on its own.
//
//  - Frame 0 (intra) is coded as the residual from 0; frame n > 0 as the
//    residual from the reconstruction of frame n - 1 (closed loop).
//  - Rotation residuals are wrapped (motion::WrappedDifference) and the
//    reconstruction of a rotation is wrapped into [-180, 180).
//  - One uniform quantizer: residual r of channel c becomes
//    k = round(r / step_c) (QuantizeToInt) and is reconstructed as k * step_c
//    (mid-point), with step_c = step for rotations and
//    step * translation_units_per_degree for translations.
//  - k is coded by an adaptive arithmetic coder with a Laplacian model whose
//    scale tracks the running mean of |k| (codec::LaplaceModel): one model
//    per channel for the inter residuals and one shared model for the intra
//    frame (whose values are the angles themselves, not residuals; giving
//    them their own model keeps them from inflating the inter models'
//    scales).
//  - One packet per frame: each frame is one range-coded payload
//    (RangeEncoder::Finish per frame); the rate counts all payload bytes.
//
// Pure functions; thread-safe.
#ifndef MOCAST_BENCH_BASELINE_P_H_
#define MOCAST_BENCH_BASELINE_P_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "bench/baseline_shared.h"
#include "motion/clip.h"
#include "motion/skeleton.h"

namespace mocast::bench {

struct PBaselineOptions {
  double step = 0.1;  // degrees
  // Translation step = step * this (codec::TranslationUnitsPerDegree of the
  // skeleton gives mocast's scaling).
  double translation_units_per_degree = 1.0;
  // codec::LaplaceModel::Options::adaptation_shift of every model. 3 (a
  // memory of ~8 frames) is the best on the development clips
  // (/work/shared/data/bvh, native and 30 Hz) by 1-2 % over 2 and 4.
  int adaptation_shift = 3;
};

// InvalidArgument for a step or scale that is not finite and positive, or an
// invalid clip (motion::ValidateClip).
absl::StatusOr<BaselineEncoding> EncodePBaseline(
    const motion::Clip& clip, const PBaselineOptions& options);

// Decodes one payload per frame. InvalidArgument as EncodePBaseline for the
// options; DataLoss naming the frame for a payload that is certainly corrupt
// or truncated.
absl::StatusOr<motion::FrameMatrix> DecodePBaseline(
    const motion::Skeleton& skeleton, const PBaselineOptions& options,
    absl::Span<const std::vector<uint8_t>> payloads);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_BASELINE_P_H_
