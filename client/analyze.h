// `mocast analyze`: the chapter-5 statistics of a clip (metrics/statistics.h,
// correlation.h, histogram.h, psd.h) per DOF and per joint group, as text
// tables, as JSON and as gnuplot plots.
//
// Signals. Tables 5-2 to 5-4 describe each DOF's values as stored. The
// temporal measures (stationarity, autocovariance, PSD) use the continuous
// signal: a rotation DOF is unwrapped (each step is motion::WrappedDifference
// of consecutive values, so a crossing of +-180 degrees is not a 360 degree
// jump); first differences are wrapped differences. Euler flips (jumps of a
// joint's three angles that leave its rotation unchanged) are left as they
// are: they are in the data a codec sees.
//
// Pooling per group. A DOF "moves" when it is not still (its range is at
// least motion::kStillRange, motion/still.h). The unitless
// group measures (stationarity deviations, the eq. 5-8 fit) pool every moving
// DOF of the group. The measures with units (the Laplace scale of the
// difference PDF, the long-term PSD and its cut-offs) pool the group's moving
// rotation DOFs (degrees), or its moving position DOFs when it has no moving
// rotation: averaging degrees^2 with (skeleton unit)^2 has no meaning.
// The fit is of the mean normalised autocovariance of the pooled DOFs.
//
// JSON shape (metrics/README.md, "Statistics (chapter 5)", documents it):
//   {"source", "frames", "sample_rate_hz", "duration_s", "channels",
//    "settings": {...}, "bits_per_frame", "bits_per_second",
//    "dofs": [D, ...], "groups": [G, ...]}   (groups in Table 5-1 order)
//   D = {"joint", "channel", "group", "min", "max", "range", "still", "mean",
//        "stddev", "noise_sigma", "hardware_bits", "bits", "bits_exact",
//        "stationarity": {"segments", "mean_deviation",
//                         "autocovariance_deviation"} | null,
//        "fit": {"alpha", "lambda", "points"} | null}
//   G = {"group", "dofs", "moving_dofs", "pooled_dofs", "pooled_kind",
//        "bits_per_frame", "stationarity_mean_deviation",
//        "stationarity_autocovariance_deviation", "fit": {...} | null,
//        "laplace": {"location", "scale"} | null,
//        "cutoff_40db_hz", "cutoff_50db_hz"}
// A value that is not defined is null; nothing is NaN.
//
// Pure functions except WriteAnalysisPlots (files and a gnuplot process);
// thread-compatible.
#ifndef MOCAST_CLIENT_ANALYZE_H_
#define MOCAST_CLIENT_ANALYZE_H_

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "metrics/correlation.h"
#include "metrics/histogram.h"
#include "metrics/psd.h"
#include "metrics/statistics.h"
#include "motion/clip.h"
#include "nlohmann/json.hpp"

namespace mocast::client {

struct AnalyzeOptions {
  metrics::ResolutionParams resolution;
  int stationarity_segments = 4;  // non-overlapping time origins
  int fit_lags = 10;              // eq. 5-8 is fitted for m < fit_lags
  // Blackman-Tukey maximum lag in seconds (rounded to frames, at least 1 and
  // at most N / 4): 8 s puts the Parzen window's first null 0.25 Hz from a
  // line and its leakage below -55 dB 4 Hz away, at any frame rate. Clips
  // shorter than 32 s get a shorter lag and a coarser resolution.
  double max_lag_s = 8.0;
  metrics::LagWindow window = metrics::LagWindow::kParzen;
  int histogram_bins = 64;
  int plot_lags = 40;  // lags of the pooled autocovariance kept for plots
};

// InvalidArgument naming the bad setting.
absl::Status ValidateAnalyzeOptions(const AnalyzeOptions& options);

// The values of one channel, frame by frame.
std::vector<double> ChannelValues(const motion::Clip& clip, int channel);

// u(0) = x(0), u(n) = u(n-1) + WrappedDifference(x(n), x(n-1)): degrees made
// continuous. Empty in, empty out.
std::vector<double> UnwrapAngles(absl::Span<const double> degrees);

// ChannelValues, unwrapped for a rotation channel.
std::vector<double> TemporalSignal(const motion::Clip& clip, int channel);

struct DofAnalysis {
  metrics::DofSummary summary;  // of the stored values
  double noise_sigma = 0;
  int hardware_bits = 0;
  double bits = 0;  // metrics::ResolutionBits: fractional
  int whole_bits() const { return static_cast<int>(bits); }
  metrics::StationarityCheck stationarity;
  metrics::GaussianCorrelationFit fit;
};

struct GroupAnalysis {
  motion::JointGroup group = motion::JointGroup::kRootTorso;
  int dofs = 0;
  std::vector<int> moving;       // channels that are not still
  std::vector<int> pooled;       // channels of the measures with units
  bool pooled_rotations = true;  // false: pooled are positions
  int bits_per_frame = 0;        // sum of whole bits
  // Max over moving DOFs with a defined check; nullopt when none has one.
  std::optional<double> mean_deviation;
  std::optional<double> autocovariance_deviation;
  // Mean normalised autocovariance of the moving DOFs, lags 0..plot_lags.
  std::vector<double> mean_autocovariance;
  metrics::GaussianCorrelationFit fit;
  metrics::LaplaceFit laplace;  // of the pooled first differences
  std::optional<metrics::Histogram> difference_histogram;
  std::optional<metrics::Psd> psd;  // long-term: mean of the pooled PSDs
  std::optional<double> cutoff_40db_hz;
  std::optional<double> cutoff_50db_hz;
};

struct ClipAnalysis {
  AnalyzeOptions options;
  int frames = 0;
  double sample_rate_hz = 0;
  int max_lag = 0;  // Blackman-Tukey lag in frames
  int fft_size = 0;
  int bits_per_frame = 0;
  std::vector<DofAnalysis> dofs;      // one per channel
  std::vector<GroupAnalysis> groups;  // the eight groups, Table 5-1 order
};

// Called with the fraction of the work done, in [0, 1].
using ProgressCallback = std::function<void(double fraction)>;

// Analyses every channel and group. InvalidArgument for bad options or a
// clip that fails motion::ValidateClip or has no frames.
absl::StatusOr<ClipAnalysis> AnalyzeClip(const motion::Clip& clip,
                                         const AnalyzeOptions& options = {},
                                         const ProgressCallback& progress = {});

// The JSON above. `source` names the input (a file name).
nlohmann::json AnalysisJson(const ClipAnalysis& analysis,
                            const motion::Skeleton& skeleton,
                            const std::string& source);

// The text tables: a header, a Table 5-2 style summary per DOF, a Table 5-4
// style resolution table (moving DOFs), and the per-group measures.
std::string FormatAnalysisTables(const ClipAnalysis& analysis,
                                 const motion::Skeleton& skeleton,
                                 const std::string& source);

// The two pooled rotation DOFs for the joint-PDF plot: the two with the
// largest standard deviation in the first group (in the order left arm,
// right arm, left leg, right leg, neck/head, root/torso, left hand, right
// hand) that pools at least two rotations; nullopt if no group does.
std::optional<std::pair<int, int>> JointPdfChannels(
    const ClipAnalysis& analysis);

// Writes PNG plots into `dir` (created if missing) with gnuplot: per group
// with pooled DOFs psd_<group>.png, value_pdf_<group>.png,
// diff_pdf_<group>.png, acf_<group>.png; joint_pdf.png (JointPdfChannels)
// and short_term_psd.png (a root/torso DOF over 2 s segments), plus the
// script analyze.gp and its data files. Returns the PNG paths written.
// FailedPrecondition if gnuplot is missing; Internal if it fails.
absl::StatusOr<std::vector<std::string>> WriteAnalysisPlots(
    const ClipAnalysis& analysis, const motion::Clip& clip,
    const std::string& dir, const std::string& gnuplot = "gnuplot");

}  // namespace mocast::client

#endif  // MOCAST_CLIENT_ANALYZE_H_
