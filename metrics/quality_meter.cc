#include "metrics/quality_meter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "metrics/error_measures.h"
#include "motion/angle.h"
#include "motion/status_macros.h"
#include "motion/still.h"

namespace mocast::metrics {

namespace {

// The PSNR-type values of a (pooled) MSE and VMSE, with SnrDb of the offline
// measures so that both share the conventions (nullopt without a range,
// +infinity for no error).
Quality MakeQuality(double mse, double vmse, double range_sq) {
  auto peak = [range_sq](double mean_square) -> std::optional<double> {
    if (!(range_sq > 0.0)) return std::nullopt;
    return mean_square / range_sq;
  };
  return Quality{mse, SnrDb(peak(mse)), vmse, SnrDb(peak(vmse))};
}

// Sums of DOF measures pooled over the DOFs that are not still. A pool
// whose DOFs are all still reports the sums of their MSE and VMSE, with no
// PSNR: an error on a still channel stays visible.
struct Pool {
  double mse = 0;
  double vmse = 0;
  double range_sq = 0;
  int pooled = 0;
  double still_mse = 0;
  double still_vmse = 0;

  void Add(double dof_mse, double dof_vmse, double range) {
    if (motion::IsStill(range)) {
      still_mse += dof_mse;
      still_vmse += dof_vmse;
      return;
    }
    ++pooled;
    mse += dof_mse;
    vmse += dof_vmse;
    range_sq += range * range;
  }
  Quality ToQuality() const {
    if (pooled == 0) return MakeQuality(still_mse, still_vmse, 0.0);
    return MakeQuality(mse, vmse, range_sq);
  }
};

// Whether a set of channels is still: some offered, each one still.
struct StillTally {
  int channels = 0;
  int still = 0;

  void Add(double range) {
    ++channels;
    still += motion::IsStill(range) ? 1 : 0;
  }
  bool AllStill(int64_t frames) const {
    return frames > 0 && channels > 0 && still == channels;
  }
};

}  // namespace

absl::StatusOr<QualityMeter> QualityMeter::Create(
    const motion::Skeleton& skeleton, double sample_rate_hz,
    const QualityMeterOptions& options) {
  if (skeleton.num_channels() < 1) {
    return absl::InvalidArgumentError(
        "quality meter: skeleton has no channels");
  }
  ASSIGN_OR_RETURN(CausalVmseFilter filter,
                   CausalVmseFilter::Create(options.bands, sample_rate_hz,
                                            skeleton.num_channels()));
  const double window = options.window_s * sample_rate_hz;
  if (!std::isfinite(window) || window < 1.0 ||
      window > static_cast<double>(std::numeric_limits<int>::max())) {
    return absl::InvalidArgumentError(absl::StrCat(
        "quality meter: window of ", options.window_s, " s at ", sample_rate_hz,
        " Hz is not between one frame and 2^31 frames"));
  }
  if (options.window_blocks < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "quality meter: ", options.window_blocks, " window blocks, need >= 1"));
  }
  const double frames = std::round(window);
  const int blocks =
      static_cast<int>(std::min<double>(options.window_blocks, frames));
  const int block_frames =
      std::max(1, static_cast<int>(std::lround(frames / blocks)));
  return QualityMeter(skeleton, sample_rate_hz, std::move(filter), blocks,
                      block_frames);
}

QualityMeter::QualityMeter(const motion::Skeleton& skeleton,
                           double sample_rate_hz, CausalVmseFilter filter,
                           int num_blocks, int block_frames)
    : skeleton_(skeleton),
      sample_rate_hz_(sample_rate_hz),
      num_channels_(skeleton.num_channels()),
      filter_(std::move(filter)),
      num_blocks_(num_blocks),
      block_frames_(block_frames) {
  const size_t n = num_channels_;
  is_rotation_.resize(n);
  group_.resize(n);
  for (size_t c = 0; c < n; ++c) {
    is_rotation_[c] = motion::IsRotation(skeleton_.channel(c).type);
    group_[c] = static_cast<int>(skeleton_.channel(c).group);
  }
  min_.assign(n, 0.0);
  max_.assign(n, 0.0);
  error_.assign(n, 0.0);
  weighted_.assign(n, 0.0);
  partial_sq_.assign(n, 0.0);
  partial_vsq_.assign(n, 0.0);
  ring_sq_.assign(n * (num_blocks_ - 1), 0.0);
  ring_vsq_.assign(n * (num_blocks_ - 1), 0.0);
  closed_sq_.assign(n, 0.0);
  closed_vsq_.assign(n, 0.0);
}

absl::Status QualityMeter::AddFrame(absl::Span<const double> original,
                                    absl::Span<const double> reconstructed) {
  const size_t n = num_channels_;
  if (original.size() != n || reconstructed.size() != n) {
    return absl::InvalidArgumentError(absl::StrCat(
        "quality meter: frame ", frames_, " has ", original.size(),
        " original and ", reconstructed.size(), " reconstructed values; the ",
        "skeleton has ", n, " channels"));
  }
  for (size_t c = 0; c < n; ++c) {
    if (!std::isfinite(original[c]) || !std::isfinite(reconstructed[c])) {
      const bool bad_original = !std::isfinite(original[c]);
      return absl::InvalidArgumentError(
          absl::StrCat("quality meter: frame ", frames_, ", ",
                       bad_original ? "original" : "reconstructed", " channel ",
                       c, " (", skeleton_.ChannelLabel(static_cast<int>(c)),
                       ") is ", bad_original ? original[c] : reconstructed[c]));
    }
  }

  if (partial_frames_ == block_frames_) CloseBlock();
  if (frames_ == 0) {
    std::copy(original.begin(), original.end(), min_.begin());
    std::copy(original.begin(), original.end(), max_.begin());
  }
  for (size_t c = 0; c < n; ++c) {
    const double o = original[c];
    const double r = reconstructed[c];
    min_[c] = std::min(min_[c], o);
    max_[c] = std::max(max_[c], o);
    const double e = is_rotation_[c] ? motion::WrappedDifference(o, r) : o - r;
    error_[c] = e;
    partial_sq_[c] += e * e;
  }
  filter_.Process(error_.data(), weighted_.data());
  for (size_t c = 0; c < n; ++c) {
    partial_vsq_[c] += weighted_[c] * weighted_[c];
  }
  ++partial_frames_;
  ++frames_;
  return absl::OkStatus();
}

void QualityMeter::CloseBlock() {
  const size_t n = num_channels_;
  for (size_t c = 0; c < n; ++c) {
    closed_sq_[c] += partial_sq_[c];
    closed_vsq_[c] += partial_vsq_[c];
  }
  if (num_blocks_ > 1) {
    double* sq = ring_sq_.data() + static_cast<size_t>(ring_head_) * n;
    double* vsq = ring_vsq_.data() + static_cast<size_t>(ring_head_) * n;
    std::copy(partial_sq_.begin(), partial_sq_.end(), sq);
    std::copy(partial_vsq_.begin(), partial_vsq_.end(), vsq);
    ring_head_ = (ring_head_ + 1) % (num_blocks_ - 1);
    ring_size_ = std::min(ring_size_ + 1, num_blocks_ - 1);
  }
  std::fill(partial_sq_.begin(), partial_sq_.end(), 0.0);
  std::fill(partial_vsq_.begin(), partial_vsq_.end(), 0.0);
  partial_frames_ = 0;
}

QualityReport QualityMeter::Report() const {
  const size_t n = num_channels_;
  QualityReport report;
  report.frames = frames_;
  report.window_frames =
      static_cast<int64_t>(ring_size_) * block_frames_ + partial_frames_;
  report.ranges.resize(n);
  report.dofs.resize(n);

  std::array<Pool, motion::kNumJointGroups> group_window;
  std::array<Pool, motion::kNumJointGroups> group_total;
  Pool stream_window, stream_total, translation_window, translation_total;
  std::array<StillTally, motion::kNumJointGroups> group_still;
  StillTally stream_still, translation_still;
  const double window_count = static_cast<double>(report.window_frames);
  const double total_count = static_cast<double>(frames_);
  std::vector<double> periodic(n);
  filter_.PeriodicCorrection(periodic.data());
  for (size_t c = 0; c < n; ++c) {
    double window_sq = partial_sq_[c];
    double window_vsq = partial_vsq_[c];
    for (int s = 0; s < ring_size_; ++s) {
      window_sq += ring_sq_[s * n + c];
      window_vsq += ring_vsq_[s * n + c];
    }
    const double total_sq = closed_sq_[c] + partial_sq_[c];
    double total_vsq = closed_vsq_[c] + partial_vsq_[c];
    // The offline DFT treats the sequence as periodic.
    total_vsq = std::max(0.0, total_vsq + periodic[c]);
    const double range = frames_ > 0 ? max_[c] - min_[c] : 0.0;
    const double w_mse = window_count > 0 ? window_sq / window_count : 0.0;
    const double w_vmse = window_count > 0 ? window_vsq / window_count : 0.0;
    const double t_mse = total_count > 0 ? total_sq / total_count : 0.0;
    const double t_vmse = total_count > 0 ? total_vsq / total_count : 0.0;

    report.ranges[c] = range;
    const double dof_range_sq = motion::IsStill(range) ? 0.0 : range * range;
    report.dofs[c].window = MakeQuality(w_mse, w_vmse, dof_range_sq);
    report.dofs[c].total = MakeQuality(t_mse, t_vmse, dof_range_sq);
    report.dofs[c].still = frames_ > 0 && motion::IsStill(range);
    group_still[group_[c]].Add(range);
    stream_still.Add(range);
    if (is_rotation_[c]) {
      group_window[group_[c]].Add(w_mse, w_vmse, range);
      group_total[group_[c]].Add(t_mse, t_vmse, range);
      stream_window.Add(w_mse, w_vmse, range);
      stream_total.Add(t_mse, t_vmse, range);
    } else {
      translation_window.Add(w_mse, w_vmse, range);
      translation_total.Add(t_mse, t_vmse, range);
      translation_still.Add(range);
    }
  }
  for (int g = 0; g < motion::kNumJointGroups; ++g) {
    report.groups[g].window = group_window[g].ToQuality();
    report.groups[g].total = group_total[g].ToQuality();
    report.groups[g].still = group_still[g].AllStill(frames_);
  }
  report.stream = {stream_window.ToQuality(), stream_total.ToQuality(),
                   stream_still.AllStill(frames_)};
  report.translation = {translation_window.ToQuality(),
                        translation_total.ToQuality(),
                        translation_still.AllStill(frames_)};
  return report;
}

}  // namespace mocast::metrics
