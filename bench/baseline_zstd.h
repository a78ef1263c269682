// The "zstd" baseline of the codec benchmarks: a general-purpose compressor
// over the quantized clip, offline.
//
//  - Every value x of channel c becomes k = round(x / q_c) (QuantizeToInt;
//    q_c = step for rotations, step * translation_units_per_degree for
//    translations) and is reconstructed as k * q_c.
//  - The integers are serialized frame-major (frame 0 channel 0, frame 0
//    channel 1, ...) either as int32 little-endian or as zigzag LEB128
//    varints, and the whole clip is compressed with zstd (ZSTD_compress) at
//    level 19, as `zstd -19` does. kBest tries both forms and keeps the
//    smaller (the baseline's best case).
//  - One payload for the whole clip: one byte naming the form, then the zstd
//    frame. The rate counts all of it.
//
// Pure functions; thread-safe.
#ifndef MOCAST_BENCH_BASELINE_ZSTD_H_
#define MOCAST_BENCH_BASELINE_ZSTD_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "bench/baseline_shared.h"
#include "motion/clip.h"
#include "motion/skeleton.h"

namespace mocast::bench {

struct ZstdBaselineOptions {
  // Values are part of the payload's first byte.
  enum class Form : uint8_t {
    kInt32 = 0,
    kZigzagVarint = 1,
    kBest = 255,  // encoder only: the smaller of the two
  };

  double step = 0.1;  // degrees
  double translation_units_per_degree = 1.0;
  Form form = Form::kBest;
  int level = 19;
};

// InvalidArgument for a step or scale that is not finite and positive, an
// invalid clip (motion::ValidateClip) or an unknown form; Internal if zstd
// fails. One payload.
absl::StatusOr<BaselineEncoding> EncodeZstdBaseline(
    const motion::Clip& clip, const ZstdBaselineOptions& options);

// The quantized integers of `payload` (frame-major), without dequantizing.
// DataLoss for a payload that is not one this encoder writes (unknown form,
// zstd error, a truncated varint or trailing bytes).
absl::StatusOr<std::vector<int32_t>> DecodeZstdBaselineIntegers(
    absl::Span<const uint8_t> payload);

// Decodes `num_frames` frames (options.form is not used: the payload says).
// InvalidArgument for bad options or not exactly one payload; DataLoss as
// DecodeZstdBaselineIntegers or when the value count is not num_frames *
// channels.
absl::StatusOr<motion::FrameMatrix> DecodeZstdBaseline(
    const motion::Skeleton& skeleton, const ZstdBaselineOptions& options,
    int num_frames, absl::Span<const std::vector<uint8_t>> payloads);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_BASELINE_ZSTD_H_
