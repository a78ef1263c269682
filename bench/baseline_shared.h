// What the four baseline codecs of the benchmarks (bench/baseline_*.h) have
// in common: the per-channel quantizer steps, the result of encoding a clip
// (its payloads and the encoder's reconstruction), rounding to integers, and
// the measurement of a run with the same measure mocast is judged by
// (metrics::MeasureClipQuality, stream rotation VPSNR).
//
// Pure functions and plain values; thread-safe.
#ifndef MOCAST_BENCH_BASELINE_SHARED_H_
#define MOCAST_BENCH_BASELINE_SHARED_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "bench/mocast_codec_runner.h"
#include "motion/clip.h"
#include "motion/skeleton.h"

namespace mocast::bench {

// A clip as a baseline encodes it: the payloads (the rate counts every byte
// of every one of them; side information that a real system would send once,
// such as the step, is not counted, as mocast's stream header is not) and
// exactly what the baseline's decoder outputs for them.
struct BaselineEncoding {
  std::vector<std::vector<uint8_t>> payloads;
  motion::FrameMatrix reconstruction;  // frames x channels

  int64_t bytes() const;
};

// The quantizer step of every channel of `skeleton`: `rotation_step` degrees
// for rotations, rotation_step * translation_units_per_degree skeleton units
// for translations (mocast scales its translation steps by
// codec::TranslationUnitsPerDegree, codec/group_coder_shared.h).
std::vector<double> ChannelSteps(const motion::Skeleton& skeleton,
                                 double rotation_step,
                                 double translation_units_per_degree);

// InvalidArgument unless the step and the scale are finite and positive.
absl::Status ValidateSteps(double rotation_step,
                           double translation_units_per_degree);

// round(x / step), halves away from zero, clamped to [-(2^31 - 1), 2^31 - 1].
int32_t QuantizeToInt(double x, double step);

// Measures a baseline run: Internal unless `decoded` equals
// encoding.reconstruction exactly; then the rate (every payload byte * 8 /
// clip duration) and the stream quality of the reconstruction against
// `clip` (CodecRun's fields as RunMocastCodec fills them; bps_after_1s is
// the whole-clip rate and rate_warning is empty).
absl::StatusOr<CodecRun> MeasureBaseline(const motion::Clip& clip,
                                         const BaselineEncoding& encoding,
                                         const motion::FrameMatrix& decoded);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_BASELINE_SHARED_H_
