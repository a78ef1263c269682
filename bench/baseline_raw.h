// The "raw" baseline of the codec benchmarks: every channel of every frame as
// an IEEE float32, with no compression. Lossless for the purposes of the
// benchmark (its stream VPSNR is taken as +inf); its rate is the reference
// the other codecs are compared with.
//
// Pure function; thread-safe.
#ifndef MOCAST_BENCH_BASELINE_RAW_H_
#define MOCAST_BENCH_BASELINE_RAW_H_

namespace mocast::bench {

// 32 * channels * sample_rate_hz bit/s (0 for non-positive inputs).
double RawBaselineBps(int channels, double sample_rate_hz);

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_BASELINE_RAW_H_
