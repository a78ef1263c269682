#include "client/analyze.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/compare.h"
#include "client/plot.h"
#include "motion/angle.h"
#include "motion/status_macros.h"
#include "motion/still.h"

namespace mocast::client {
namespace {

using metrics::GaussianCorrelationFit;
using metrics::Psd;
using motion::JointGroup;

std::optional<double> FitAlpha(const GaussianCorrelationFit& fit) {
  return fit.defined ? std::optional<double>(fit.alpha) : std::nullopt;
}

nlohmann::json FitJson(const GaussianCorrelationFit& fit) {
  if (!fit.defined) return nullptr;
  return {{"alpha", MeasureJson(fit.alpha)},
          {"lambda", MeasureJson(fit.lambda)},
          {"points", fit.points}};
}

// Channels of `group` sorted by decreasing standard deviation.
std::vector<int> ByStddev(const ClipAnalysis& analysis,
                          std::vector<int> channels) {
  std::stable_sort(channels.begin(), channels.end(), [&](int a, int b) {
    return analysis.dofs[a].summary.stddev > analysis.dofs[b].summary.stddev;
  });
  return channels;
}

std::string Fixed(std::optional<double> value, const char* format = "%.3f") {
  if (!value.has_value() || !std::isfinite(*value)) return "n/a";
  return absl::StrFormat(format, *value);
}

// A cut-off for the table: "n/a" without a PSD, ">fs/2" when the PSD does not
// fall that far below its peak.
std::string Cutoff(const GroupAnalysis& g, std::optional<double> hz) {
  if (!g.psd.has_value()) return "n/a";
  if (!hz.has_value())
    return absl::StrFormat(">%.4g", g.psd->sample_rate_hz / 2);
  return absl::StrFormat("%.2f", *hz);
}

}  // namespace

absl::Status ValidateAnalyzeOptions(const AnalyzeOptions& options) {
  RETURN_IF_ERROR(metrics::ValidateResolutionParams(options.resolution));
  if (options.stationarity_segments < 2 || options.stationarity_segments > 64) {
    return absl::InvalidArgumentError(
        absl::StrCat("stationarity segments must be in [2, 64], got ",
                     options.stationarity_segments));
  }
  if (options.fit_lags < 2 || options.fit_lags > 1000) {
    return absl::InvalidArgumentError(
        absl::StrCat("fit lags must be in [2, 1000], got ", options.fit_lags));
  }
  if (!std::isfinite(options.max_lag_s) || options.max_lag_s <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("PSD max lag must be a positive number of seconds, got ",
                     options.max_lag_s));
  }
  if (options.histogram_bins < 1 || options.histogram_bins > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "histogram bins must be in [1, 100000], got ", options.histogram_bins));
  }
  if (options.plot_lags < 0 || options.plot_lags > 100000) {
    return absl::InvalidArgumentError(absl::StrCat(
        "plot lags must be in [0, 100000], got ", options.plot_lags));
  }
  return absl::OkStatus();
}

std::vector<double> ChannelValues(const motion::Clip& clip, int channel) {
  std::vector<double> values(clip.num_frames());
  for (int f = 0; f < clip.num_frames(); ++f)
    values[f] = clip.frames(f, channel);
  return values;
}

std::vector<double> UnwrapAngles(absl::Span<const double> degrees) {
  std::vector<double> out(degrees.size());
  for (size_t n = 0; n < degrees.size(); ++n) {
    out[n] = n == 0 ? degrees[0]
                    : out[n - 1] +
                          motion::WrappedDifference(degrees[n], degrees[n - 1]);
  }
  return out;
}

std::vector<double> TemporalSignal(const motion::Clip& clip, int channel) {
  std::vector<double> values = ChannelValues(clip, channel);
  if (!motion::IsRotation(clip.skeleton.channel(channel).type)) return values;
  return UnwrapAngles(values);
}

absl::StatusOr<ClipAnalysis> AnalyzeClip(const motion::Clip& clip,
                                         const AnalyzeOptions& options,
                                         const ProgressCallback& progress) {
  RETURN_IF_ERROR(ValidateAnalyzeOptions(options));
  RETURN_IF_ERROR(motion::ValidateClip(clip));
  if (clip.num_frames() == 0) {
    return absl::InvalidArgumentError("the clip has no frames");
  }
  const motion::Skeleton& skeleton = clip.skeleton;
  const int frames = clip.num_frames();
  const int channels = clip.num_channels();
  const double rate = clip.sample_rate_hz;

  ClipAnalysis analysis;
  analysis.options = options;
  analysis.frames = frames;
  analysis.sample_rate_hz = rate;
  // At most N / 4 lags: beyond that the biased estimate's implicit taper
  // (1 - m / N) shapes the spectral window as much as the lag window does,
  // and its kink at m = 0 leaks 1/f^2 sidelobes.
  analysis.max_lag = frames < 2 ? 0
                                : static_cast<int>(std::clamp<double>(
                                      std::round(options.max_lag_s * rate), 1.0,
                                      std::max(1, frames / 4)));
  metrics::BlackmanTukeyOptions bt;
  bt.max_lag = analysis.max_lag;
  bt.window = options.window;
  analysis.fft_size = metrics::ResolvedFftSize(bt);

  // Pass 1: the per-DOF summaries, which decide what moves and what pools.
  analysis.dofs.resize(channels);
  for (int c = 0; c < channels; ++c) {
    const motion::ChannelInfo& info = skeleton.channel(c);
    DofAnalysis& d = analysis.dofs[c];
    d.summary = metrics::Summarize(ChannelValues(clip, c));
    d.noise_sigma =
        metrics::NoiseSigma(options.resolution, info.type, info.group);
    d.hardware_bits = metrics::HardwareBits(options.resolution, info.group);
    d.bits = metrics::ResolutionBits(d.summary.range, d.noise_sigma,
                                     d.hardware_bits);
    analysis.bits_per_frame += d.whole_bits();
  }
  std::vector<bool> pooled(channels, false);
  for (JointGroup g : motion::kAllJointGroups) {
    GroupAnalysis group;
    group.group = g;
    std::vector<int> rotations, positions;
    for (int c : skeleton.group_channels(g)) {
      ++group.dofs;
      group.bits_per_frame += analysis.dofs[c].whole_bits();
      if (motion::IsStill(analysis.dofs[c].summary.range)) continue;
      group.moving.push_back(c);
      (motion::IsRotation(skeleton.channel(c).type) ? rotations : positions)
          .push_back(c);
    }
    group.pooled_rotations = !rotations.empty() || positions.empty();
    group.pooled = group.pooled_rotations ? rotations : positions;
    for (int c : group.pooled) pooled[c] = true;
    analysis.groups.push_back(std::move(group));
  }

  // Pass 2: the temporal measures of every moving DOF.
  const int rho_lags = std::max(options.plot_lags, options.fit_lags - 1);
  std::vector<std::vector<double>> rho(channels);
  std::vector<std::optional<Psd>> psd(channels);
  for (int c = 0; c < channels; ++c) {
    DofAnalysis& d = analysis.dofs[c];
    if (!motion::IsStill(d.summary.range)) {
      const std::vector<double> signal = TemporalSignal(clip, c);
      d.stationarity = metrics::CheckStationarity(
          signal, options.stationarity_segments, options.fit_lags - 1);
      rho[c] = metrics::NormalizedAutocovariance(signal, rho_lags);
      d.fit = metrics::FitGaussianCorrelation(rho[c], options.fit_lags);
      if (pooled[c]) {
        ASSIGN_OR_RETURN(psd[c], metrics::BlackmanTukeyPsd(signal, rate, bt));
      }
    }
    if (progress) progress(0.9 * (c + 1) / channels);
  }

  // Pass 3: pooling per group.
  for (GroupAnalysis& group : analysis.groups) {
    std::vector<double> sum_rho;
    int rho_count = 0;
    for (int c : group.moving) {
      const DofAnalysis& d = analysis.dofs[c];
      if (d.stationarity.defined) {
        group.mean_deviation = std::max(group.mean_deviation.value_or(0.0),
                                        d.stationarity.mean_deviation);
        group.autocovariance_deviation =
            std::max(group.autocovariance_deviation.value_or(0.0),
                     d.stationarity.autocovariance_deviation);
      }
      if (rho[c].empty()) continue;
      if (sum_rho.empty()) sum_rho.assign(rho[c].size(), 0.0);
      for (size_t m = 0; m < sum_rho.size(); ++m) sum_rho[m] += rho[c][m];
      ++rho_count;
    }
    for (double& v : sum_rho) v /= rho_count;
    group.mean_autocovariance = std::move(sum_rho);
    group.fit = metrics::FitGaussianCorrelation(group.mean_autocovariance,
                                                options.fit_lags);
    if (group.pooled.empty()) continue;

    std::vector<double> differences;
    std::vector<Psd> psds;
    for (int c : group.pooled) {
      const std::vector<double> d = metrics::FirstDifferences(
          ChannelValues(clip, c), motion::IsRotation(skeleton.channel(c).type));
      differences.insert(differences.end(), d.begin(), d.end());
      psds.push_back(*psd[c]);
    }
    group.laplace = metrics::FitLaplace(differences);
    if (!differences.empty()) {
      // The plot range is +-8 Laplace scales around the median: the PDF of
      // the bulk, not of the rare large steps (Euler flips) at the edges.
      absl::StatusOr<metrics::Histogram> h =
          group.laplace.defined
              ? metrics::MakeHistogram(
                    differences, options.histogram_bins,
                    group.laplace.location - 8 * group.laplace.scale,
                    group.laplace.location + 8 * group.laplace.scale)
              : metrics::MakeHistogram(differences, options.histogram_bins);
      if (h.ok()) group.difference_histogram = *std::move(h);
    }
    ASSIGN_OR_RETURN(group.psd, metrics::AveragePsd(psds));
    group.cutoff_40db_hz = metrics::CutoffFrequency(*group.psd, 40);
    group.cutoff_50db_hz = metrics::CutoffFrequency(*group.psd, 50);
  }
  if (progress) progress(1.0);
  return analysis;
}

nlohmann::json AnalysisJson(const ClipAnalysis& analysis,
                            const motion::Skeleton& skeleton,
                            const std::string& source) {
  const AnalyzeOptions& o = analysis.options;
  nlohmann::json out;
  out["source"] = source;
  out["frames"] = analysis.frames;
  out["sample_rate_hz"] = analysis.sample_rate_hz;
  out["duration_s"] = analysis.frames / analysis.sample_rate_hz;
  out["channels"] = static_cast<int>(analysis.dofs.size());
  out["settings"] = {
      {"angle_sigma_deg", o.resolution.angle_sigma_deg},
      {"position_sigma", o.resolution.position_sigma},
      {"glove_sigma_deg", o.resolution.glove_sigma_deg},
      {"body_bits", o.resolution.body_bits},
      {"glove_bits", o.resolution.glove_bits},
      {"stationarity_segments", o.stationarity_segments},
      {"fit_lags", o.fit_lags},
      {"psd_window", std::string(metrics::LagWindowName(o.window))},
      {"psd_max_lag_frames", analysis.max_lag},
      {"psd_fft_size", analysis.fft_size}};
  out["bits_per_frame"] = analysis.bits_per_frame;
  out["bits_per_second"] = analysis.bits_per_frame * analysis.sample_rate_hz;

  nlohmann::json dofs = nlohmann::json::array();
  for (int c = 0; c < static_cast<int>(analysis.dofs.size()); ++c) {
    const motion::ChannelInfo& info = skeleton.channel(c);
    const DofAnalysis& d = analysis.dofs[c];
    nlohmann::json j;
    j["joint"] = skeleton.joint(info.joint).name;
    j["channel"] = std::string(motion::ChannelTypeName(info.type));
    j["group"] = std::string(motion::JointGroupName(info.group));
    j["min"] = MeasureJson(d.summary.min);
    j["max"] = MeasureJson(d.summary.max);
    j["range"] = MeasureJson(d.summary.range);
    j["still"] = motion::IsStill(d.summary.range);
    j["mean"] = MeasureJson(d.summary.mean);
    j["stddev"] = MeasureJson(d.summary.stddev);
    j["noise_sigma"] = MeasureJson(d.noise_sigma);
    j["hardware_bits"] = d.hardware_bits;
    j["bits"] = d.whole_bits();
    j["bits_exact"] = MeasureJson(d.bits);
    if (d.stationarity.defined) {
      j["stationarity"] = {
          {"segments", d.stationarity.segments},
          {"mean_deviation", MeasureJson(d.stationarity.mean_deviation)},
          {"autocovariance_deviation",
           MeasureJson(d.stationarity.autocovariance_deviation)}};
    } else {
      j["stationarity"] = nullptr;
    }
    j["fit"] = FitJson(d.fit);
    dofs.push_back(std::move(j));
  }
  out["dofs"] = std::move(dofs);

  nlohmann::json groups = nlohmann::json::array();
  for (const GroupAnalysis& g : analysis.groups) {
    nlohmann::json j;
    j["group"] = std::string(motion::JointGroupName(g.group));
    j["dofs"] = g.dofs;
    j["moving_dofs"] = static_cast<int>(g.moving.size());
    j["pooled_dofs"] = static_cast<int>(g.pooled.size());
    j["pooled_kind"] = g.pooled.empty()     ? "none"
                       : g.pooled_rotations ? "rotation"
                                            : "position";
    j["bits_per_frame"] = g.bits_per_frame;
    j["stationarity_mean_deviation"] = MeasureJson(g.mean_deviation);
    j["stationarity_autocovariance_deviation"] =
        MeasureJson(g.autocovariance_deviation);
    j["fit"] = FitJson(g.fit);
    if (g.laplace.defined) {
      j["laplace"] = {{"location", MeasureJson(g.laplace.location)},
                      {"scale", MeasureJson(g.laplace.scale)}};
    } else {
      j["laplace"] = nullptr;
    }
    j["cutoff_40db_hz"] = MeasureJson(g.cutoff_40db_hz);
    j["cutoff_50db_hz"] = MeasureJson(g.cutoff_50db_hz);
    groups.push_back(std::move(j));
  }
  out["groups"] = std::move(groups);
  return out;
}

std::string FormatAnalysisTables(const ClipAnalysis& analysis,
                                 const motion::Skeleton& skeleton,
                                 const std::string& source) {
  const AnalyzeOptions& o = analysis.options;
  std::string out;
  absl::StrAppendFormat(
      &out, "source: %s\nframes: %d at %g Hz (%.2f s), %d channels\n\n", source,
      analysis.frames, analysis.sample_rate_hz,
      analysis.frames / analysis.sample_rate_hz,
      static_cast<int>(analysis.dofs.size()));

  absl::StrAppend(&out,
                  "Table 5-2: per-DOF summary (rotations in degrees, positions "
                  "in skeleton units; std dev is the population form)\n");
  constexpr char kSummaryRow[] = "%-24s %-10s %-11s %11s %11s %11s %11s %11s\n";
  absl::StrAppendFormat(&out, kSummaryRow, "joint", "channel", "group", "min",
                        "max", "range", "mean", "std dev");
  for (int c = 0; c < static_cast<int>(analysis.dofs.size()); ++c) {
    const motion::ChannelInfo& info = skeleton.channel(c);
    const metrics::DofSummary& s = analysis.dofs[c].summary;
    absl::StrAppendFormat(&out, kSummaryRow, skeleton.joint(info.joint).name,
                          motion::ChannelTypeName(info.type),
                          motion::JointGroupName(info.group), Fixed(s.min),
                          Fixed(s.max), Fixed(s.range), Fixed(s.mean),
                          Fixed(s.stddev));
  }

  absl::StrAppendFormat(
      &out,
      "\nTable 5-4: resolution in bits, floor(log2(range / noise sigma)) "
      "capped at the hardware bits\n(noise sigma %g deg body, %g deg glove, "
      "%g units position; hardware %d bits body, %d bits glove); still DOFs "
      "(range < %g) have 0 bits and are not listed\n",
      o.resolution.angle_sigma_deg, o.resolution.glove_sigma_deg,
      o.resolution.position_sigma, o.resolution.body_bits,
      o.resolution.glove_bits, motion::kStillRange);
  constexpr char kBitsRow[] = "%-24s %-10s %-11s %11s %9s %7s %5s\n";
  absl::StrAppendFormat(&out, kBitsRow, "joint", "channel", "group", "range",
                        "sigma", "hw bits", "bits");
  int still = 0;
  for (int c = 0; c < static_cast<int>(analysis.dofs.size()); ++c) {
    const motion::ChannelInfo& info = skeleton.channel(c);
    const DofAnalysis& d = analysis.dofs[c];
    if (motion::IsStill(d.summary.range)) {
      ++still;
      continue;
    }
    absl::StrAppendFormat(
        &out, kBitsRow, skeleton.joint(info.joint).name,
        motion::ChannelTypeName(info.type), motion::JointGroupName(info.group),
        Fixed(d.summary.range), absl::StrFormat("%g", d.noise_sigma),
        absl::StrCat(d.hardware_bits), absl::StrCat(d.whole_bits()));
  }
  absl::StrAppendFormat(&out,
                        "%d still DOFs omitted; %d bits/frame, %g bits/s at "
                        "%g Hz\n",
                        still, analysis.bits_per_frame,
                        analysis.bits_per_frame * analysis.sample_rate_hz,
                        analysis.sample_rate_hz);

  absl::StrAppendFormat(
      &out,
      "\nPer group: stationarity = largest deviation over %d segments of the "
      "segment mean (fraction of the range) and of the normalised "
      "autocovariance (lags < %d);\nalpha, lambda = eq. 5-8 fit "
      "lambda exp(-alpha m^2) of the mean normalised autocovariance for m < "
      "%d; laplace b = ML scale of the pooled first differences;\ncut-offs = "
      "where the long-term PSD (%s window, max lag %d frames, FFT %d) stays "
      "40 / 50 dB below its peak\n",
      o.stationarity_segments, o.fit_lags, o.fit_lags,
      metrics::LagWindowName(o.window), analysis.max_lag, analysis.fft_size);
  constexpr char kGroupRow[] =
      "%-11s %4s %6s %6s %4s %8s %8s %10s %7s %9s %-5s %8s %8s\n";
  absl::StrAppendFormat(&out, kGroupRow, "group", "dofs", "moving", "pooled",
                        "bits", "wss mean", "wss acov", "alpha", "lambda",
                        "laplace b", "unit", "-40dB Hz", "-50dB Hz");
  for (const GroupAnalysis& g : analysis.groups) {
    absl::StrAppendFormat(
        &out, kGroupRow, motion::JointGroupName(g.group), absl::StrCat(g.dofs),
        absl::StrCat(g.moving.size()), absl::StrCat(g.pooled.size()),
        absl::StrCat(g.bits_per_frame), Fixed(g.mean_deviation),
        Fixed(g.autocovariance_deviation), Fixed(FitAlpha(g.fit), "%.3e"),
        Fixed(g.fit.defined ? std::optional<double>(g.fit.lambda)
                            : std::nullopt),
        Fixed(g.laplace.defined ? std::optional<double>(g.laplace.scale)
                                : std::nullopt,
              "%.4g"),
        g.pooled.empty() ? "-" : (g.pooled_rotations ? "deg" : "units"),
        Cutoff(g, g.cutoff_40db_hz), Cutoff(g, g.cutoff_50db_hz));
  }
  absl::StrAppendFormat(
      &out,
      "(a cut-off >%.4g: the PSD does not stay that far below "
      "its peak up to fs/2)\n",
      analysis.sample_rate_hz / 2);
  return out;
}

std::optional<std::pair<int, int>> JointPdfChannels(
    const ClipAnalysis& analysis) {
  for (JointGroup g :
       {JointGroup::kLeftArm, JointGroup::kRightArm, JointGroup::kLeftLeg,
        JointGroup::kRightLeg, JointGroup::kNeckHead, JointGroup::kRootTorso,
        JointGroup::kLeftHand, JointGroup::kRightHand}) {
    const GroupAnalysis& group = analysis.groups[static_cast<int>(g)];
    if (!group.pooled_rotations || group.pooled.size() < 2) continue;
    const std::vector<int> sorted = ByStddev(analysis, group.pooled);
    return std::pair<int, int>(sorted[0], sorted[1]);
  }
  return std::nullopt;
}

namespace {

// The script and data of the plots; `dir` ends without a slash.
class PlotWriter {
 public:
  PlotWriter(const ClipAnalysis& analysis, const motion::Clip& clip,
             std::string dir)
      : analysis_(analysis), clip_(clip), dir_(std::move(dir)) {
    script_ =
        "set terminal pngcairo size 900,600 font ',10' noenhanced\n"
        "set grid\n"
        "set key top right\n";
  }

  absl::Status AddGroup(const GroupAnalysis& g) {
    const std::string name(motion::JointGroupName(g.group));
    const std::string unit = g.pooled_rotations ? "deg" : "units";
    if (g.psd.has_value()) RETURN_IF_ERROR(AddPsd(g, name));
    RETURN_IF_ERROR(AddValuePdf(g, name, unit));
    if (g.difference_histogram.has_value()) {
      RETURN_IF_ERROR(AddDifferencePdf(g, name, unit));
    }
    if (!g.mean_autocovariance.empty())
      RETURN_IF_ERROR(AddAutocovariance(g, name));
    return absl::OkStatus();
  }

  absl::Status AddJointPdf(int cx, int cy) {
    const std::vector<double> x = ChannelValues(clip_, cx);
    const std::vector<double> y = ChannelValues(clip_, cy);
    const metrics::DofSummary& sx = analysis_.dofs[cx].summary;
    const metrics::DofSummary& sy = analysis_.dofs[cy].summary;
    constexpr int kBins = 64;
    ASSIGN_OR_RETURN(metrics::Histogram2D h,
                     metrics::MakeHistogram2D(x, y, kBins, kBins, sx.min,
                                              sx.max, sy.min, sy.max));
    std::string data;
    const double wx = (sx.max - sx.min) / kBins, wy = (sy.max - sy.min) / kBins;
    for (int iy = 0; iy < kBins; ++iy) {
      for (int ix = 0; ix < kBins; ++ix) {
        absl::StrAppendFormat(&data, "%.9g %.9g %.9g\n",
                              sx.min + (ix + 0.5) * wx,
                              sy.min + (iy + 0.5) * wy, h.Density(ix, iy));
      }
      data += "\n";
    }
    RETURN_IF_ERROR(WriteData("joint_pdf.dat", data));
    const std::string lx = clip_.skeleton.ChannelLabel(cx);
    const std::string ly = clip_.skeleton.ChannelLabel(cy);
    absl::StrAppend(
        &script_, "set output ", Path("joint_pdf.png"), "\n", "set title ",
        GnuplotQuote("Joint PDF of " + lx + " and " + ly), "\n", "set xlabel ",
        GnuplotQuote(lx + " [deg]"), "\nset ylabel ",
        GnuplotQuote(ly + " [deg]"), "\n",
        "set palette gray negative\nset cblabel 'density'\nunset key\n"
        "set autoscale xfix\nset autoscale yfix\n",
        "plot ", Path("joint_pdf.dat"), " using 1:2:3 with image\n",
        "set autoscale\nunset cblabel\nset key top right\n");
    outputs_.push_back(FilePath("joint_pdf.png"));
    return absl::OkStatus();
  }

  absl::Status AddShortTermPsd() {
    const GroupAnalysis& root =
        analysis_.groups[static_cast<int>(JointGroup::kRootTorso)];
    if (root.moving.empty()) return absl::OkStatus();
    // The seed's Figures 5-13/5-14 show a root position; else the root/torso
    // DOF that moves most.
    int channel = ByStddev(analysis_, root.moving)[0];
    for (int c : root.moving) {
      if (!motion::IsRotation(clip_.skeleton.channel(c).type)) {
        channel = c;
        break;
      }
    }
    const int segment =
        static_cast<int>(std::round(2.0 * analysis_.sample_rate_hz));
    if (segment < 2 || segment > analysis_.frames) return absl::OkStatus();
    metrics::BlackmanTukeyOptions bt;
    bt.max_lag = segment / 2;
    bt.window = analysis_.options.window;
    ASSIGN_OR_RETURN(
        metrics::Spectrogram st,
        metrics::ShortTermPsd(TemporalSignal(clip_, channel),
                              analysis_.sample_rate_hz, segment, bt));
    double peak = 0;
    for (const Psd& p : st.segments) {
      for (double v : p.power) peak = std::max(peak, v);
    }
    std::string data;
    for (size_t s = 0; s < st.segments.size(); ++s) {
      const Psd& p = st.segments[s];
      for (int k = 0; k < p.bins(); ++k) {
        const double db =
            peak > 0 && p.power[k] > 0
                ? std::max(-80.0, 10 * std::log10(p.power[k] / peak))
                : -80.0;
        absl::StrAppendFormat(&data, "%.9g %.9g %.4f\n",
                              st.segment_start_s[s] + st.segment_duration_s / 2,
                              p.frequency_hz[k], db);
      }
      data += "\n";
    }
    RETURN_IF_ERROR(WriteData("short_term_psd.dat", data));
    const std::string label = clip_.skeleton.ChannelLabel(channel);
    absl::StrAppend(
        &script_, "set output ", Path("short_term_psd.png"), "\n", "set title ",
        GnuplotQuote("Short-term PSD of " + label + " (2 s segments)"), "\n",
        "set xlabel 'time [s]'\nset ylabel 'frequency [Hz]'\n"
        "set cblabel 'dB below peak'\nset palette rgbformulae 33,13,10\n"
        "unset key\nset autoscale xfix\nset autoscale yfix\n",
        "plot ", Path("short_term_psd.dat"), " using 1:2:3 with image\n",
        "set autoscale\nunset cblabel\nset key top right\n");
    outputs_.push_back(FilePath("short_term_psd.png"));
    return absl::OkStatus();
  }

  absl::StatusOr<std::vector<std::string>> Run(const std::string& gnuplot) {
    const std::string script = FilePath("analyze.gp");
    RETURN_IF_ERROR(WriteTextFile(script, script_ + "unset output\n"));
    RETURN_IF_ERROR(RunGnuplot(script, FilePath("gnuplot.log"), gnuplot));
    for (const std::string& png : outputs_) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(png, ec)) {
        return absl::InternalError(absl::StrCat("gnuplot did not write ", png));
      }
    }
    return outputs_;
  }

 private:
  std::string FilePath(const std::string& name) const {
    return dir_ + "/" + name;
  }
  std::string Path(const std::string& name) const {
    return GnuplotQuote(FilePath(name));
  }
  absl::Status WriteData(const std::string& name, const std::string& data) {
    return WriteTextFile(FilePath(name), data);
  }

  absl::Status AddPsd(const GroupAnalysis& g, const std::string& name) {
    const std::vector<double> db = metrics::DecibelsBelowPeak(*g.psd, -100);
    std::string data;
    for (int k = 0; k < g.psd->bins(); ++k) {
      absl::StrAppendFormat(&data, "%.9g %.4f\n", g.psd->frequency_hz[k],
                            db[k]);
    }
    RETURN_IF_ERROR(WriteData("psd_" + name + ".dat", data));
    const std::string png = "psd_" + name + ".png";
    absl::StrAppend(&script_, "set output ", Path(png), "\n", "set title ",
                    GnuplotQuote(absl::StrFormat(
                        "Long-term PSD, %s (%d DOFs), -40 dB at %s Hz, -50 dB "
                        "at %s Hz",
                        name, g.pooled.size(), Fixed(g.cutoff_40db_hz, "%.2f"),
                        Fixed(g.cutoff_50db_hz, "%.2f"))),
                    "\n",
                    "set xlabel 'frequency [Hz]'\nset ylabel 'dB below peak'\n"
                    "set yrange [-100:5]\n",
                    "plot ", Path("psd_" + name + ".dat"),
                    " using 1:2 with lines lw 2 title 'PSD', -40 with lines dt "
                    "2 title '-40 dB', -50 with lines dt 3 title '-50 dB'\n",
                    "set autoscale y\n");
    outputs_.push_back(FilePath(png));
    return absl::OkStatus();
  }

  absl::Status AddValuePdf(const GroupAnalysis& g, const std::string& name,
                           const std::string& unit) {
    std::vector<int> shown = ByStddev(analysis_, g.pooled);
    if (shown.size() > 4) shown.resize(4);
    if (shown.empty()) return absl::OkStatus();
    std::string data, plot;
    for (size_t i = 0; i < shown.size(); ++i) {
      ASSIGN_OR_RETURN(
          metrics::Histogram h,
          metrics::MakeHistogram(ChannelValues(clip_, shown[i]),
                                 analysis_.options.histogram_bins));
      for (int b = 0; b < h.bins(); ++b) {
        absl::StrAppendFormat(&data, "%.9g %.9g\n", h.BinCenter(b),
                              h.Density(b));
      }
      data += "\n\n";
      absl::StrAppend(&plot, i == 0 ? "plot " : ", ",
                      Path("value_pdf_" + name + ".dat"), " index ", i,
                      " using 1:2 with steps lw 2 title ",
                      GnuplotQuote(clip_.skeleton.ChannelLabel(shown[i])));
    }
    RETURN_IF_ERROR(WriteData("value_pdf_" + name + ".dat", data));
    const std::string png = "value_pdf_" + name + ".png";
    absl::StrAppend(&script_, "set output ", Path(png), "\n", "set title ",
                    GnuplotQuote("Value PDF, " + name), "\n", "set xlabel ",
                    GnuplotQuote("value [" + unit + "]"),
                    "\nset ylabel 'density'\n", plot, "\n");
    outputs_.push_back(FilePath(png));
    return absl::OkStatus();
  }

  absl::Status AddDifferencePdf(const GroupAnalysis& g, const std::string& name,
                                const std::string& unit) {
    const metrics::Histogram& h = *g.difference_histogram;
    std::string data;
    for (int b = 0; b < h.bins(); ++b) {
      const double x = h.BinCenter(b);
      absl::StrAppendFormat(&data, "%.9g %.9g %.9g\n", x, h.Density(b),
                            g.laplace.Density(x));
    }
    RETURN_IF_ERROR(WriteData("diff_pdf_" + name + ".dat", data));
    const std::string png = "diff_pdf_" + name + ".png";
    const std::string dat = Path("diff_pdf_" + name + ".dat");
    absl::StrAppend(
        &script_, "set output ", Path(png), "\n", "set title ",
        GnuplotQuote(absl::StrFormat(
            "First-difference PDF, %s (%d DOFs pooled), Laplace b = %s %s",
            name, g.pooled.size(),
            Fixed(g.laplace.defined ? std::optional<double>(g.laplace.scale)
                                    : std::nullopt,
                  "%.4g"),
            unit)),
        "\n", "set xlabel ", GnuplotQuote("d(n) [" + unit + "/frame]"),
        "\nset ylabel 'density'\n", "plot ", dat,
        " using 1:2 with steps lw 2 title 'histogram'",
        g.laplace.defined
            ? ", " + dat + " using 1:3 with lines lw 2 title 'Laplace fit'"
            : "",
        "\n");
    outputs_.push_back(FilePath(png));
    return absl::OkStatus();
  }

  absl::Status AddAutocovariance(const GroupAnalysis& g,
                                 const std::string& name) {
    std::string data;
    for (size_t m = 0; m < g.mean_autocovariance.size(); ++m) {
      absl::StrAppendFormat(&data, "%d %.9g %.9g\n", static_cast<int>(m),
                            g.mean_autocovariance[m],
                            g.fit.Evaluate(static_cast<double>(m)));
    }
    RETURN_IF_ERROR(WriteData("acf_" + name + ".dat", data));
    const std::string png = "acf_" + name + ".png";
    const std::string dat = Path("acf_" + name + ".dat");
    absl::StrAppend(
        &script_, "set output ", Path(png), "\n", "set title ",
        GnuplotQuote(absl::StrFormat(
            "Normalised autocovariance, %s (mean of %d DOFs); fit for m < %d: "
            "lambda = %s, alpha = %s",
            name, g.moving.size(), analysis_.options.fit_lags,
            Fixed(g.fit.defined ? std::optional<double>(g.fit.lambda)
                                : std::nullopt),
            Fixed(FitAlpha(g.fit), "%.3e"))),
        "\n",
        "set xlabel 'lag m [frames]'\nset ylabel 'rho(m)'\n"
        "set yrange [-1:1.05]\n",
        "plot ", dat, " using 1:2 with linespoints lw 2 title 'measured'",
        g.fit.defined ? ", " + dat +
                            " using 1:3 with lines lw 2 dt 2 title "
                            "'lambda exp(-alpha m^2)'"
                      : "",
        "\nset autoscale y\n");
    outputs_.push_back(FilePath(png));
    return absl::OkStatus();
  }

  const ClipAnalysis& analysis_;
  const motion::Clip& clip_;
  const std::string dir_;
  std::string script_;
  std::vector<std::string> outputs_;
};

}  // namespace

absl::StatusOr<std::vector<std::string>> WriteAnalysisPlots(
    const ClipAnalysis& analysis, const motion::Clip& clip,
    const std::string& dir, const std::string& gnuplot) {
  if (dir.empty()) return absl::InvalidArgumentError("empty plot directory");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir, ec)) {
    return absl::InternalError(
        absl::StrCat("cannot create plot directory ", dir, ": ", ec.message()));
  }
  std::string base = dir;
  while (base.size() > 1 && base.back() == '/') base.pop_back();
  PlotWriter writer(analysis, clip, base);
  for (const GroupAnalysis& g : analysis.groups) {
    if (g.pooled.empty()) continue;
    RETURN_IF_ERROR(writer.AddGroup(g));
  }
  if (auto pair = JointPdfChannels(analysis); pair.has_value()) {
    RETURN_IF_ERROR(writer.AddJointPdf(pair->first, pair->second));
  }
  RETURN_IF_ERROR(writer.AddShortTermPsd());
  return writer.Run(gnuplot);
}

}  // namespace mocast::client
