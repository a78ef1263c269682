#include "bench/baseline_raw.h"

namespace mocast::bench {

double RawBaselineBps(int channels, double sample_rate_hz) {
  if (channels <= 0 || !(sample_rate_hz > 0)) return 0;
  return 32.0 * channels * sample_rate_hz;
}

}  // namespace mocast::bench
