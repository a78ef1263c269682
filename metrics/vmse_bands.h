// The frequency bands and weights of the visual mean square error (seed eq.
// 6-15): the error signal is split into bands with edges at 1, 3 and 7 Hz
// (bandwidths 1, 2, 4 and 8 Hz: at 30 Hz sampling they fill 0 to 15 Hz; at
// other rates the last band runs from 7 Hz to Nyquist), weighted by
// alpha = {0.25, 0.5, 1, 2.25}, summed, squared and averaged.
//
// Shared by the offline measure (error_measures.h) and the live QualityMeter.
#ifndef MOCAST_METRICS_VMSE_BANDS_H_
#define MOCAST_METRICS_VMSE_BANDS_H_

#include <vector>

namespace mocast::metrics {

struct VmseBands {
  // Upper edges of all bands but the last, ascending, in Hz. The first band
  // starts at 0 Hz (it includes the mean), the last ends at Nyquist.
  std::vector<double> edges_hz = {1.0, 3.0, 7.0};
  // One weight per band: edges_hz.size() + 1 values.
  std::vector<double> weights = {0.25, 0.5, 1.0, 2.25};

  // The weight of frequency `hz`: a frequency exactly on an edge belongs to
  // the band above it.
  double WeightAt(double hz) const {
    size_t band = 0;
    while (band < edges_hz.size() && hz >= edges_hz[band]) ++band;
    return weights[band];
  }
};

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_VMSE_BANDS_H_
