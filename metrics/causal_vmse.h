// CausalVmseFilter: the causal filter bank of the live visual MSE (seed eq.
// 6-15). Per channel it turns the error e(n) into the band-weighted error
// y(n) = sum_m alpha_m e_m(n), whose mean square is the VMSE, one frame at a
// time, with no look-ahead.
//
// The bands are split by a chain of Linkwitz-Riley crossovers of order 8
// (Butterworth order 4, squared; bilinear transform prewarped to the edge),
// one per band edge, lowest first: band m is the high-pass output of the
// crossovers below it and the low-pass output of its own, passed through the
// all-pass of every crossover above it so that all bands share one phase.
// The bands then add up to an all-pass, and the weighted sum has the
// magnitude response
//
//   |H(f)| = sum_m alpha_m g_m(f),  g_m(f) >= 0,  sum_m g_m(f) = 1,
//
// a smooth step through the alphas: alpha_m well inside band m, the mean of
// the two alphas on an edge, 48 dB per octave transitions. The mean square
// of y depends on |H| only, so the VMSE differs from the offline one (an
// ideal step on the DFT bins, metrics/error_measures.h) by the width of the
// transitions and by how the start and end of the sequence are treated.
// 0 Hz is in the first band: |H(0)| = alpha_1. An edge at or above Nyquist
// is dropped (the band above it holds no frequency of the signal).
//
// The start and end: the first frame after construction or Reset() starts
// every channel's state as if its input had always been that frame's value,
// so a constant error c gives y = alpha_1 c from the first frame on. The
// offline DFT instead treats the sequence as one period of a periodic
// signal; PeriodicCorrection() gives, for the frames so far, what turns the
// causal sum of y^2 into that periodic one, so that a since-start VMSE can
// match the offline measure up to |H| versus the ideal step.
//
// Allocation-free per frame after Create() (PeriodicCorrection allocates).
// Not thread-safe: one filter per thread.
#ifndef MOCAST_METRICS_CAUSAL_VMSE_H_
#define MOCAST_METRICS_CAUSAL_VMSE_H_

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "Eigen/Core"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "metrics/vmse_bands.h"

namespace mocast::metrics {

class CausalVmseFilter {
 public:
  // InvalidArgument for a sample rate that is not finite and positive, a
  // channel count below 1, or bad bands (ValidateVmseBands).
  static absl::StatusOr<CausalVmseFilter> Create(const VmseBands& bands,
                                                 double sample_rate_hz,
                                                 int num_channels);

  CausalVmseFilter(CausalVmseFilter&&) = default;
  CausalVmseFilter& operator=(CausalVmseFilter&&) = default;
  CausalVmseFilter(const CausalVmseFilter&) = delete;
  CausalVmseFilter& operator=(const CausalVmseFilter&) = delete;

  int num_channels() const { return num_channels_; }
  double sample_rate_hz() const { return sample_rate_hz_; }
  // The band edges in use (those below Nyquist).
  const std::vector<double>& active_edges_hz() const { return edges_hz_; }
  // Frames processed since construction or Reset().
  int64_t frames() const { return frames_; }
  // Frames after which the state no longer remembers the start (to 1e-9):
  // PeriodicCorrection's bookkeeping stops, and it gets cheaper, there.
  int64_t decay_frames() const {
    return std::max(decay_frames_, matrix_decay_frames_);
  }

  // Filters one frame: `error` and `weighted` point at num_channels() values
  // each (they may be the same array).
  void Process(const double* error, double* weighted);

  // Forgets the history: the next Process() starts as the first one does.
  void Reset();

  // |H(f)| at `hz` (0 to Nyquist): what a sinusoid of that frequency is
  // scaled by once the transient has died out.
  double Magnitude(double hz) const;

  // Writes num_channels() values: for each channel, P - sum_n y(n)^2, where
  // the sum is over the N = frames() frames so far and P is the sum over one
  // period of the output for the N inputs repeated periodically (in steady
  // state). P / N is the mean square of the circular filtering the offline
  // measure does, with |H| in place of the ideal step. Costs
  // O(num_channels * s^2) for a state of s = 4 * (4 * edges - 1) values per
  // channel, plus O(s^3 log N) while N is below the filter's decay length.
  void PeriodicCorrection(double* out) const;

 private:
  // y = b0 x + s1; s1 <- b1 x - a1 y + s2; s2 <- b2 x - a2 y (transposed
  // direct form II).
  struct Biquad {
    double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
  };
  // A Linkwitz-Riley crossover of order 4 * kSections at one edge: the
  // Butterworth low-pass of order 2 * kSections (kSections biquads, run twice
  // in cascade) and the all-pass that its low and high outputs sum to.
  static constexpr int kSections = 2;
  static constexpr double kSectionDamping[kSections] = {0.76536686473017954,
                                                        1.8477590650225735};
  struct Crossover {
    std::array<Biquad, kSections> low_pass;
    std::array<Biquad, kSections> all_pass;
  };

  CausalVmseFilter() = default;

  // The stages and buffers, without the state-space model.
  static CausalVmseFilter Build(const VmseBands& bands, double sample_rate_hz,
                                int num_channels);
  // Derives the per-channel state-space model s(n+1) = A s(n) + b e(n),
  // y(n) = c s(n) + d e(n) (state: s1, s2 of each stage in processing
  // order) from the stages, and what depends on it.
  void BuildStateSpace();
  // Runs all stages over all channels (Process without the bookkeeping).
  void RunStages(const double* error, double* weighted);
  // Where state value `index` (2 * stage, + 1 for s2) of `channel` is.
  size_t StateIndex(int channel, int index) const {
    return (static_cast<size_t>(channel / kLanes) * state_size_ + index) *
               kLanes +
           channel % kLanes;
  }

  int num_channels_ = 0;
  double sample_rate_hz_ = 0;
  std::vector<double> edges_hz_;
  std::vector<double> weights_;  // edges_hz_.size() + 1 values
  std::vector<Crossover> crossovers_;
  int num_stages_ = 0;
  int state_size_ = 0;  // 2 * num_stages_

  // Channels are filtered kLanes at a time (SIMD): the state is stored by
  // lane group, then by state index, then by lane.
  static constexpr int kLanes = 4;
  int num_groups_ = 0;
  std::vector<double> state_;
  // The input and output padded to whole lane groups.
  std::vector<double> padded_in_;
  std::vector<double> padded_out_;

  // The state-space model, and the steady state for a constant input of 1.
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_;
  Eigen::RowVectorXd c_;
  double d_ = 0;
  Eigen::VectorXd unit_state_;
  // Frames after which c A^n has died out (below 1e-9 of its peak), and the
  // smallest power of two after which A^n has.
  int64_t decay_frames_ = 0;
  int64_t matrix_decay_frames_ = 0;

  // Since the start: frames, each channel's first input, and for n below
  // decay_frames_: basis_ = c A^n, cross_ (channel-major, state_size_ per
  // channel) = sum_n y(n) c A^n, gram_ = sum_n (c A^n)^T (c A^n).
  int64_t frames_ = 0;
  std::vector<double> first_input_;
  std::vector<double> basis_;
  std::vector<double> next_basis_;
  std::vector<double> cross_;
  Eigen::MatrixXd gram_;
};

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_CAUSAL_VMSE_H_
