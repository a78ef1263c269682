// QualityMeter: the live quality of a reconstructed motion stream against its
// original, fed one (original, reconstructed) frame pair at a time. It
// reports the MSE, PSNR, visual MSE and visual PSNR of the seed's chapter 6
// (metrics/error_measures.h defines them offline) per DOF, per joint group
// and for the stream, over a sliding window and since the start.
//
// Per DOF j: e(n) = theta(n) - theta'(n) (motion::WrappedDifference for
// rotations), MSE_j = mean e^2, VMSE_j = mean y^2 with y the band-weighted
// error of a CausalVmseFilter (metrics/causal_vmse.h), R_j the range
// (max - min) of the original since the start (used for the window values
// too), PSNR_j = -10 log10(MSE_j / R_j^2), VPSNR_j likewise. A DOF is still
// when R_j is below motion::kStillRange (motion/still.h; R_j since the start
// bounds the range over the window, so the rule holds for both): R_j is then
// taken as 0 and its PSNR_j and VPSNR_j are std::nullopt. A group or the
// stream pools the rotation DOFs (the translation values: the translation
// DOFs) that are not still: MSE = sum MSE_j, VMSE = sum VMSE_j,
// PSNR = -10 log10(MSE / sum R_j^2), VPSNR = -10 log10(VMSE / sum R_j^2).
// A PSNR that pools no DOF is std::nullopt; a zero error gives +infinity.
// A DOF, group, stream or translation pool whose channels are all still
// (the group: rotations and translations) says so in WindowedQuality::still.
// A pool whose DOFs are all still reports the sums of their MSE and VMSE
// (and each DOF its own), so that a codec that moved a still channel is seen.
//
// Window and since-start VMSE differ in how they treat the ends. The window
// VMSE is the mean of the causal filter output over the window's frames. The
// since-start VMSE is, like the offline measure (error_measures.h), that of
// the sequence so far taken as one period of a periodic signal: the causal
// sum of y^2 plus CausalVmseFilter::PeriodicCorrection, so that it equals
// sum_k |H(f_k)|^2 |E_k|^2 / N^2 over the N-point DFT of the error. It then
// differs from the offline value only by |H| against the ideal step of
// weights: on the clips of tests/metrics/quality_meter_test.cc (quantized,
// delayed and drifting copies) the stream VPSNR by at most 0.5 dB, typically
// 0.1 dB. The since-start MSE and PSNR are the offline ones to rounding.
//
// The window is a whole number of blocks (about a tenth of the window each);
// a ring of per-block partial sums makes the cost per frame independent of
// the window length. It holds the newest frames: at least (blocks - 1) *
// block_frames + 1 of them, window_frames() once that many have arrived.
//
// Allocation-free per frame after Create() (Report() allocates its result).
// The meter holds a copy of the skeleton. Not thread-safe: one meter per rate
// tier, used by one thread at a time.
#ifndef MOCAST_METRICS_QUALITY_METER_H_
#define MOCAST_METRICS_QUALITY_METER_H_

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "metrics/causal_vmse.h"
#include "metrics/vmse_bands.h"
#include "motion/joint_group.h"
#include "motion/skeleton.h"

namespace mocast::metrics {

// The four measures of one DOF or one pool of DOFs over some frames.
struct Quality {
  double mse = 0;                  // 6-1 (pooled: sum over the DOFs)
  std::optional<double> psnr_db;   // 6-6
  double vmse = 0;                 // 6-15 (pooled: sum over the DOFs)
  std::optional<double> vpsnr_db;  // 6-17
};

// A measure over the sliding window and since the start.
struct WindowedQuality {
  Quality window;
  Quality total;
  // At least one frame, channels, and every channel still: the PSNR-type
  // values are nullopt because nothing moves, not for want of frames.
  bool still = false;
};

// A snapshot of a meter.
struct QualityReport {
  int64_t frames = 0;                 // frames since the start
  int64_t window_frames = 0;          // frames the window values cover
  std::vector<double> ranges;         // R_j, one per channel
  std::vector<WindowedQuality> dofs;  // one per channel
  // Rotation DOFs of each group, indexed by static_cast<int>(JointGroup).
  std::array<WindowedQuality, motion::kNumJointGroups> groups;
  WindowedQuality stream;       // rotation DOFs of the whole skeleton
  WindowedQuality translation;  // translation DOFs of the whole skeleton

  const WindowedQuality& group(motion::JointGroup g) const {
    return groups[static_cast<int>(g)];
  }
};

struct QualityMeterOptions {
  double window_s = 10.0;
  // Blocks per window: the window slides by one block at a time.
  int window_blocks = 10;
  VmseBands bands;
};

class QualityMeter {
 public:
  // InvalidArgument for a skeleton without channels, a sample rate that is
  // not finite and positive, a window shorter than one frame or not finite,
  // fewer than one block, or bad bands (as CausalVmseFilter::Create).
  static absl::StatusOr<QualityMeter> Create(
      const motion::Skeleton& skeleton, double sample_rate_hz,
      const QualityMeterOptions& options = QualityMeterOptions());

  QualityMeter(QualityMeter&&) = default;
  QualityMeter& operator=(QualityMeter&&) = default;
  QualityMeter(const QualityMeter&) = delete;
  QualityMeter& operator=(const QualityMeter&) = delete;

  // Adds one frame pair: skeleton.num_channels() values each, in skeleton
  // channel order. InvalidArgument (and the meter unchanged) when a size is
  // not the channel count or a value is not finite (naming the frame, the
  // side and the channel).
  absl::Status AddFrame(absl::Span<const double> original,
                        absl::Span<const double> reconstructed);

  // A snapshot of every value. Allocates; costs O(channels * (blocks +
  // s^2)) for the filter's state size s (44 with the default bands).
  QualityReport Report() const;

  int64_t frames() const { return frames_; }
  // The window length actually used: window_blocks() * block_frames(), a
  // whole number of blocks close to options.window_s * sample_rate_hz.
  int64_t window_frames() const {
    return static_cast<int64_t>(num_blocks_) * block_frames_;
  }
  int block_frames() const { return block_frames_; }
  int window_blocks() const { return num_blocks_; }
  double sample_rate_hz() const { return sample_rate_hz_; }
  const motion::Skeleton& skeleton() const { return skeleton_; }

 private:
  QualityMeter(const motion::Skeleton& skeleton, double sample_rate_hz,
               CausalVmseFilter filter, int num_blocks, int block_frames);

  // Moves the filled partial block into the ring and the since-start sums.
  void CloseBlock();

  motion::Skeleton skeleton_;
  double sample_rate_hz_;
  int num_channels_;
  std::vector<char> is_rotation_;  // per channel
  std::vector<int> group_;         // per channel
  CausalVmseFilter filter_;
  int num_blocks_;
  int block_frames_;

  int64_t frames_ = 0;
  std::vector<double> min_;  // of the original, per channel
  std::vector<double> max_;
  std::vector<double> error_;     // scratch: e(n)
  std::vector<double> weighted_;  // scratch: y(n)
  // The block being filled: sums of e^2 and y^2 per channel.
  int partial_frames_ = 0;
  std::vector<double> partial_sq_;
  std::vector<double> partial_vsq_;
  // The last num_blocks_ - 1 full blocks: slot s, channel c at
  // s * num_channels_ + c; ring_size_ of them filled, the newest at
  // ring_head_ - 1.
  int ring_size_ = 0;
  int ring_head_ = 0;
  std::vector<double> ring_sq_;
  std::vector<double> ring_vsq_;
  // Sums over every full block since the start.
  std::vector<double> closed_sq_;
  std::vector<double> closed_vsq_;
};

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_QUALITY_METER_H_
