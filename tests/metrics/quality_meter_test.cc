#include "metrics/quality_meter.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "gtest/gtest.h"
#include "metrics/causal_vmse.h"
#include "metrics/clip_quality.h"
#include "metrics/error_measures.h"
#include "metrics/spectrum.h"
#include "motion/bvh.h"
#include "motion/clip.h"
#include "motion/skeleton.h"

namespace mocast::metrics {
namespace {

using motion::ChannelType;
using motion::JointGroup;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

// A skeleton of joints named "J0", "J1", ... (J0 the root, each later joint a
// child of the root) with the given channels and groups.
motion::Skeleton MakeSkeleton(
    const std::vector<std::vector<ChannelType>>& channels,
    const std::vector<JointGroup>& groups) {
  std::vector<motion::Joint> joints;
  for (size_t j = 0; j < channels.size(); ++j) {
    motion::Joint joint;
    joint.name = absl::StrCat("J", j);
    joint.parent = j == 0 ? -1 : 0;
    joint.channels = channels[j];
    joint.group = groups[j];
    joints.push_back(joint);
  }
  absl::StatusOr<motion::Skeleton> skeleton =
      motion::Skeleton::Create(std::move(joints));
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  return *skeleton;
}

// One rotation channel on the root.
motion::Skeleton OneRotation() {
  return MakeSkeleton({{ChannelType::kZRotation}}, {JointGroup::kRootTorso});
}

QualityMeter MakeMeter(const motion::Skeleton& skeleton, double rate_hz,
                       const QualityMeterOptions& options = {}) {
  absl::StatusOr<QualityMeter> meter =
      QualityMeter::Create(skeleton, rate_hz, options);
  EXPECT_TRUE(meter.ok()) << meter.status();
  return std::move(*meter);
}

void Feed(QualityMeter& meter, const std::vector<double>& original,
          const std::vector<double>& reconstructed) {
  ASSERT_TRUE(meter.AddFrame(original, reconstructed).ok());
}

double Db(double ratio) { return -10.0 * std::log10(ratio); }

// ---------------------------------------------------------------------------
// CausalVmseFilter

TEST(CausalVmseFilterTest, CreateRejectsBadArguments) {
  EXPECT_EQ(CausalVmseFilter::Create(VmseBands(), 0.0, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CausalVmseFilter::Create(VmseBands(), -30.0, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      CausalVmseFilter::Create(VmseBands(), std::nan(""), 1).status().code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CausalVmseFilter::Create(VmseBands(), kInf, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(CausalVmseFilter::Create(VmseBands(), 30.0, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  VmseBands too_few_weights;
  too_few_weights.weights = {1.0, 2.0};
  EXPECT_EQ(CausalVmseFilter::Create(too_few_weights, 30.0, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  VmseBands descending;
  descending.edges_hz = {3.0, 1.0, 7.0};
  EXPECT_EQ(CausalVmseFilter::Create(descending, 30.0, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  VmseBands zero_edge;
  zero_edge.edges_hz = {0.0, 3.0, 7.0};
  EXPECT_EQ(CausalVmseFilter::Create(zero_edge, 30.0, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  VmseBands nan_weight;
  nan_weight.weights[2] = std::nan("");
  EXPECT_EQ(CausalVmseFilter::Create(nan_weight, 30.0, 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(CausalVmseFilter::Create(VmseBands(), 30.0, 1).ok());
}

TEST(CausalVmseFilterTest, MagnitudeIsASmoothStepThroughTheWeights) {
  absl::StatusOr<CausalVmseFilter> filter =
      CausalVmseFilter::Create(VmseBands(), 120.0, 1);
  ASSERT_TRUE(filter.ok()) << filter.status();
  EXPECT_NEAR(filter->Magnitude(0.0), 0.25, 1e-12);
  EXPECT_NEAR(filter->Magnitude(0.2), 0.25, 1e-3);
  EXPECT_NEAR(filter->Magnitude(25.0), 2.25, 1e-3);
  EXPECT_NEAR(filter->Magnitude(60.0), 2.25, 1e-9);
  // On an edge: the mean of the two weights (the other crossovers add a
  // little).
  EXPECT_NEAR(filter->Magnitude(1.0), 0.375, 2e-3);
  EXPECT_NEAR(filter->Magnitude(3.0), 0.75, 5e-3);
  EXPECT_NEAR(filter->Magnitude(7.0), 1.625, 5e-3);
  // Inside the two narrow middle bands the neighbours leak in a little.
  EXPECT_NEAR(filter->Magnitude(1.75), 0.5, 0.05);
  EXPECT_NEAR(filter->Magnitude(4.6), 1.0, 0.1);
  // Monotone, as the weights are.
  for (double hz = 0.0; hz < 60.0; hz += 0.05) {
    EXPECT_LE(filter->Magnitude(hz), filter->Magnitude(hz + 0.05) + 1e-12)
        << hz;
  }
}

TEST(CausalVmseFilterTest, EdgesAtOrAboveNyquistAreDropped) {
  // At 10 Hz, Nyquist is 5 Hz: the 7 Hz edge and its weight 2.25 go.
  absl::StatusOr<CausalVmseFilter> filter =
      CausalVmseFilter::Create(VmseBands(), 10.0, 1);
  ASSERT_TRUE(filter.ok()) << filter.status();
  EXPECT_EQ(filter->active_edges_hz(), (std::vector<double>{1.0, 3.0}));
  EXPECT_NEAR(filter->Magnitude(5.0), 1.0, 1e-9);
  // At 6 Hz the 3 Hz edge is Nyquist itself: only the 1 Hz edge is left.
  absl::StatusOr<CausalVmseFilter> slow =
      CausalVmseFilter::Create(VmseBands(), 6.0, 1);
  ASSERT_TRUE(slow.ok()) << slow.status();
  EXPECT_EQ(slow->active_edges_hz(), (std::vector<double>{1.0}));
  EXPECT_NEAR(slow->Magnitude(3.0), 0.5, 1e-9);
  // No edge below Nyquist: a plain gain.
  absl::StatusOr<CausalVmseFilter> flat =
      CausalVmseFilter::Create(VmseBands(), 2.0, 2);
  ASSERT_TRUE(flat.ok()) << flat.status();
  EXPECT_TRUE(flat->active_edges_hz().empty());
  const double in[2] = {4.0, -2.0};
  double out[2];
  flat->Process(in, out);
  EXPECT_EQ(out[0], 1.0);
  EXPECT_EQ(out[1], -0.5);
}

TEST(CausalVmseFilterTest, ConstantInputHasNoStartTransient) {
  absl::StatusOr<CausalVmseFilter> filter =
      CausalVmseFilter::Create(VmseBands(), 30.0, 2);
  ASSERT_TRUE(filter.ok()) << filter.status();
  const double in[2] = {3.0, -8.0};
  for (int n = 0; n < 100; ++n) {
    double out[2];
    filter->Process(in, out);
    ASSERT_NEAR(out[0], 0.75, 1e-12) << n;
    ASSERT_NEAR(out[1], -2.0, 1e-12) << n;
  }
  // Reset starts again from the next value.
  filter->Reset();
  const double other[2] = {1.0, 0.0};
  double out[2];
  filter->Process(other, out);
  EXPECT_NEAR(out[0], 0.25, 1e-12);
  EXPECT_NEAR(out[1], 0.0, 1e-12);
}

TEST(CausalVmseFilterTest, SinusoidIsScaledByTheMagnitude) {
  // Each frequency on its own channel: the channels must not mix.
  const double rate = 120.0;
  const std::vector<double> hz = {0.2, 0.5, 1.0,  2.0,  3.0,
                                  5.0, 7.0, 12.0, 25.0, 50.0};
  const int channels = static_cast<int>(hz.size());
  absl::StatusOr<CausalVmseFilter> filter =
      CausalVmseFilter::Create(VmseBands(), rate, channels);
  ASSERT_TRUE(filter.ok()) << filter.status();
  // 20 s to settle, then 10 s (a whole number of periods of each) measured.
  std::vector<double> in(channels), out(channels), sum_in(channels, 0.0),
      sum_out(channels, 0.0);
  for (int n = 0; n < 30 * 120; ++n) {
    for (int c = 0; c < channels; ++c) {
      in[c] = std::sin(2.0 * kPi * hz[c] * n / rate + 0.3);
    }
    filter->Process(in.data(), out.data());
    if (n < 20 * 120) continue;
    for (int c = 0; c < channels; ++c) {
      sum_in[c] += in[c] * in[c];
      sum_out[c] += out[c] * out[c];
    }
  }
  for (int c = 0; c < channels; ++c) {
    const double gain = filter->Magnitude(hz[c]);
    EXPECT_NEAR(sum_out[c] / sum_in[c], gain * gain, 1e-6 * gain * gain)
        << hz[c] << " Hz";
  }
}

TEST(CausalVmseFilterTest, DecadeWideBandsGiveEachWeight) {
  // With bands a decade wide every band has frequencies well inside it.
  VmseBands bands;
  bands.edges_hz = {0.5, 5.0, 50.0};
  absl::StatusOr<CausalVmseFilter> filter =
      CausalVmseFilter::Create(bands, 1000.0, 1);
  ASSERT_TRUE(filter.ok()) << filter.status();
  EXPECT_NEAR(filter->Magnitude(0.05), 0.25, 1e-3);
  EXPECT_NEAR(filter->Magnitude(1.58), 0.5, 2e-3);
  EXPECT_NEAR(filter->Magnitude(15.8), 1.0, 2e-3);
  EXPECT_NEAR(filter->Magnitude(300.0), 2.25, 1e-3);
}

// Sum over one period of the steady-state output for `input` repeated
// periodically: sum_k |H(f_k)|^2 |E_k|^2 / N.
double PeriodicSumOfSquares(const CausalVmseFilter& filter,
                            const std::vector<double>& input) {
  const std::vector<std::complex<double>> spectrum = RealDft(input);
  const size_t n = input.size();
  double sum = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const double hz =
        static_cast<double>(std::min(k, n - k)) * filter.sample_rate_hz() / n;
    const double gain = filter.Magnitude(hz);
    sum += gain * gain * std::norm(spectrum[k]);
  }
  return sum / static_cast<double>(n);
}

TEST(CausalVmseFilterTest, PeriodicCorrectionGivesTheCircularSumOfSquares) {
  // Channel 0: a pseudo-random error; channel 1: a ramp (a large jump where
  // the period wraps); channel 2: a constant (no correction). Lengths below
  // and far above the filter's decay length, at two rates.
  for (double rate : {30.0, 120.0}) {
    const int64_t decay =
        CausalVmseFilter::Create(VmseBands(), rate, 1)->decay_frames();
    EXPECT_GT(decay, 301);
    for (int64_t frames : {int64_t{1}, int64_t{2}, int64_t{7}, int64_t{40},
                           int64_t{301}, decay + 100}) {
      absl::StatusOr<CausalVmseFilter> filter =
          CausalVmseFilter::Create(VmseBands(), rate, 3);
      ASSERT_TRUE(filter.ok()) << filter.status();
      std::vector<std::vector<double>> inputs(3);
      std::vector<double> sum_sq(3, 0.0);
      uint64_t seed = 12345;
      for (int n = 0; n < frames; ++n) {
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        const double in[3] = {static_cast<double>(seed >> 11) / 9.0e15 - 0.5,
                              0.01 * n, 2.5};
        double out[3];
        filter->Process(in, out);
        for (int c = 0; c < 3; ++c) {
          inputs[c].push_back(in[c]);
          sum_sq[c] += out[c] * out[c];
        }
      }
      EXPECT_EQ(filter->frames(), frames);
      double correction[3];
      filter->PeriodicCorrection(correction);
      for (int c = 0; c < 3; ++c) {
        const double expected = PeriodicSumOfSquares(*filter, inputs[c]);
        EXPECT_NEAR(sum_sq[c] + correction[c], expected, 1e-8 * expected)
            << rate << " Hz, " << frames << " frames, channel " << c;
      }
      EXPECT_NEAR(correction[2], 0.0, 1e-9);
    }
  }
}

TEST(CausalVmseFilterTest, ResetStartsTheBookkeepingAgain) {
  absl::StatusOr<CausalVmseFilter> filter =
      CausalVmseFilter::Create(VmseBands(), 30.0, 1);
  ASSERT_TRUE(filter.ok()) << filter.status();
  for (int n = 0; n < 50; ++n) {
    const double in = n * n * 0.01;
    double out;
    filter->Process(&in, &out);
  }
  filter->Reset();
  EXPECT_EQ(filter->frames(), 0);
  std::vector<double> inputs;
  double sum_sq = 0.0;
  for (int n = 0; n < 25; ++n) {
    const double in = std::sin(0.7 * n) + 0.1 * n;
    double out;
    filter->Process(&in, &out);
    inputs.push_back(in);
    sum_sq += out * out;
  }
  double correction;
  filter->PeriodicCorrection(&correction);
  const double expected = PeriodicSumOfSquares(*filter, inputs);
  EXPECT_NEAR(sum_sq + correction, expected, 1e-9 * expected);
}

// ---------------------------------------------------------------------------
// QualityMeter: construction and input checks

TEST(QualityMeterTest, CreateRejectsBadArguments) {
  const motion::Skeleton skeleton = OneRotation();
  EXPECT_EQ(QualityMeter::Create(motion::Skeleton(), 30.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  const motion::Skeleton no_channels =
      MakeSkeleton({{}}, {JointGroup::kRootTorso});
  EXPECT_EQ(QualityMeter::Create(no_channels, 30.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(QualityMeter::Create(skeleton, 0.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(QualityMeter::Create(skeleton, std::nan("")).status().code(),
            absl::StatusCode::kInvalidArgument);
  QualityMeterOptions options;
  options.window_s = 0.0;
  EXPECT_EQ(QualityMeter::Create(skeleton, 30.0, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.window_s = 0.02;  // less than a frame at 30 Hz
  EXPECT_EQ(QualityMeter::Create(skeleton, 30.0, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.window_s = kInf;
  EXPECT_EQ(QualityMeter::Create(skeleton, 30.0, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.window_s = std::nan("");
  EXPECT_EQ(QualityMeter::Create(skeleton, 30.0, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = QualityMeterOptions();
  options.window_blocks = 0;
  EXPECT_EQ(QualityMeter::Create(skeleton, 30.0, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = QualityMeterOptions();
  options.bands.weights.pop_back();
  EXPECT_EQ(QualityMeter::Create(skeleton, 30.0, options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(QualityMeterTest, WindowIsAWholeNumberOfBlocks) {
  const motion::Skeleton skeleton = OneRotation();
  QualityMeter at120 = MakeMeter(skeleton, 120.0);
  EXPECT_EQ(at120.window_frames(), 1200);
  EXPECT_EQ(at120.window_blocks(), 10);
  EXPECT_EQ(at120.block_frames(), 120);
  QualityMeter ntsc = MakeMeter(skeleton, 29.97);
  EXPECT_EQ(ntsc.window_frames(), 300);
  EXPECT_EQ(ntsc.block_frames(), 30);
  QualityMeterOptions short_window;
  short_window.window_s = 0.5;  // 5 frames at 10 Hz: 5 blocks of 1
  QualityMeter tiny = MakeMeter(skeleton, 10.0, short_window);
  EXPECT_EQ(tiny.window_frames(), 5);
  EXPECT_EQ(tiny.window_blocks(), 5);
  EXPECT_EQ(tiny.block_frames(), 1);
}

TEST(QualityMeterTest, AddFrameRejectsBadInputAndChangesNothing) {
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kXPosition, ChannelType::kZRotation}},
                   {JointGroup::kRootTorso});
  QualityMeter meter = MakeMeter(skeleton, 30.0);
  Feed(meter, {1.0, 10.0}, {1.5, 12.0});
  const QualityReport before = meter.Report();

  const std::vector<double> good = {2.0, 20.0};
  const double nan = std::nan("");
  struct Case {
    std::vector<double> original;
    std::vector<double> reconstructed;
    std::string message_part;
  };
  const std::vector<Case> cases = {
      {{2.0}, good, "1 original"},
      {good, {2.0, 20.0, 3.0}, "3 reconstructed"},
      {{}, {}, "0 original"},
      {{nan, 20.0}, good, "original channel 0 (J0.Xposition)"},
      {good, {2.0, nan}, "reconstructed channel 1 (J0.Zrotation)"},
      {{2.0, kInf}, good, "original channel 1"},
      {good, {-kInf, 20.0}, "reconstructed channel 0"},
  };
  for (const Case& c : cases) {
    const absl::Status status = meter.AddFrame(c.original, c.reconstructed);
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
    EXPECT_NE(status.message().find(c.message_part), std::string::npos)
        << status;
    EXPECT_NE(status.message().find("frame 1"), std::string::npos) << status;
  }
  const QualityReport after = meter.Report();
  EXPECT_EQ(after.frames, 1);
  EXPECT_EQ(after.window_frames, 1);
  EXPECT_EQ(after.ranges, before.ranges);
  EXPECT_EQ(after.dofs[0].total.mse, before.dofs[0].total.mse);
  EXPECT_EQ(after.dofs[1].total.vmse, before.dofs[1].total.vmse);
  // And it still takes good frames, whose filter state was not disturbed.
  EXPECT_TRUE(meter.AddFrame(good, good).ok());
  EXPECT_EQ(meter.frames(), 2);
}

TEST(QualityMeterTest, EmptyMeterReportsNothingDefined) {
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kXPosition, ChannelType::kZRotation}},
                   {JointGroup::kRootTorso});
  const QualityReport report = MakeMeter(skeleton, 30.0).Report();
  EXPECT_EQ(report.frames, 0);
  EXPECT_EQ(report.window_frames, 0);
  ASSERT_EQ(report.dofs.size(), 2u);
  EXPECT_EQ(report.dofs[1].total.mse, 0.0);
  EXPECT_FALSE(report.dofs[1].total.psnr_db.has_value());
  EXPECT_FALSE(report.stream.total.psnr_db.has_value());
  EXPECT_FALSE(report.translation.window.vpsnr_db.has_value());
}

// ---------------------------------------------------------------------------
// QualityMeter: hand-computed values

TEST(QualityMeterTest, ConstantErrorGivesAQuarterOfItInTheVmse) {
  // A rotation ramping 0..90 degrees and a translation ramping 0..10 units,
  // reconstructed with constant errors 3 and -0.5.
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kZRotation, ChannelType::kXPosition}},
                   {JointGroup::kRootTorso});
  QualityMeter meter = MakeMeter(skeleton, 30.0);
  const int frames = 91;
  for (int n = 0; n < frames; ++n) {
    const double rot = n;
    const double pos = n / 9.0;
    Feed(meter, {rot, pos}, {rot - 3.0, pos + 0.5});
  }
  const QualityReport r = meter.Report();
  EXPECT_EQ(r.frames, frames);
  EXPECT_EQ(r.window_frames, frames);  // shorter than the 10 s window
  EXPECT_DOUBLE_EQ(r.ranges[0], 90.0);
  EXPECT_DOUBLE_EQ(r.ranges[1], 10.0);

  const Quality& rot = r.dofs[0].total;
  EXPECT_NEAR(rot.mse, 9.0, 1e-9);
  EXPECT_NEAR(*rot.psnr_db, 10.0 * std::log10(8100.0 / 9.0), 1e-9);
  EXPECT_NEAR(rot.vmse, 0.5625, 1e-9);  // (0.25 * 3)^2
  EXPECT_NEAR(*rot.vpsnr_db, 10.0 * std::log10(8100.0 / 0.5625), 1e-9);
  EXPECT_NEAR(r.dofs[0].window.vmse, 0.5625, 1e-9);

  const Quality& pos = r.dofs[1].total;
  EXPECT_NEAR(pos.mse, 0.25, 1e-9);
  EXPECT_NEAR(pos.vmse, 0.015625, 1e-9);
  EXPECT_NEAR(*pos.psnr_db, 10.0 * std::log10(100.0 / 0.25), 1e-9);

  // The stream holds the rotation, the translation pool the translation.
  EXPECT_NEAR(*r.stream.total.psnr_db, *rot.psnr_db, 1e-9);
  EXPECT_NEAR(*r.stream.total.vpsnr_db, *rot.vpsnr_db, 1e-9);
  EXPECT_NEAR(*r.translation.total.psnr_db, *pos.psnr_db, 1e-9);
  EXPECT_NEAR(*r.translation.total.vpsnr_db, *pos.vpsnr_db, 1e-9);
  EXPECT_NEAR(*r.group(JointGroup::kRootTorso).total.psnr_db, *rot.psnr_db,
              1e-9);
  EXPECT_FALSE(r.group(JointGroup::kLeftArm).total.psnr_db.has_value());
}

TEST(QualityMeterTest, SinusoidWellInsideABandGivesItsWeightSquared) {
  // 0.2 Hz (band 1, alpha 0.25) and 25 Hz (band 4, alpha 2.25) at 120 Hz, of
  // amplitude 2: MSE 2, VMSE alpha^2 * 2. The window (the last 10 s of 30 s)
  // is past the start transient.
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kXRotation, ChannelType::kYRotation}},
                   {JointGroup::kRootTorso});
  QualityMeter meter = MakeMeter(skeleton, 120.0);
  for (int n = 0; n < 30 * 120; ++n) {
    const double t = n / 120.0;
    const double original[2] = {40.0 * std::sin(0.1 * t), 5.0 * std::cos(t)};
    const double reconstructed[2] = {
        original[0] - 2.0 * std::sin(2.0 * kPi * 0.2 * t),
        original[1] - 2.0 * std::sin(2.0 * kPi * 25.0 * t)};
    ASSERT_TRUE(meter.AddFrame(original, reconstructed).ok());
  }
  const QualityReport r = meter.Report();
  EXPECT_EQ(r.window_frames, 1200);
  EXPECT_NEAR(r.dofs[0].window.mse, 2.0, 1e-9);
  EXPECT_NEAR(r.dofs[0].window.vmse, 0.0625 * 2.0, 1e-3 * 0.125);
  EXPECT_NEAR(r.dofs[1].window.mse, 2.0, 1e-9);
  EXPECT_NEAR(r.dofs[1].window.vmse, 2.25 * 2.25 * 2.0, 1e-3 * 10.125);
  // Since the start: 30 s are whole periods of both, and the since-start
  // VMSE treats them as periodic, so the start transient does not count.
  EXPECT_NEAR(r.dofs[0].total.vmse, 0.125, 1e-3 * 0.125);
  EXPECT_NEAR(r.dofs[1].total.vmse, 10.125, 1e-3 * 10.125);
}

TEST(QualityMeterTest, UnitWeightsMakeTheTotalVmseTheMse) {
  // All weights 1: the filter bank is an all-pass, and the since-start VMSE
  // (periodic, as the offline DFT) is the MSE to rounding, however short or
  // irregular the error; the window VMSE is causal and only close to it.
  QualityMeterOptions options;
  options.bands.weights = {1.0, 1.0, 1.0, 1.0};
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kXPosition, ChannelType::kZRotation}},
                   {JointGroup::kRootTorso});
  for (int frames : {1, 3, 17, 500}) {
    QualityMeter meter = MakeMeter(skeleton, 60.0, options);
    for (int n = 0; n < frames; ++n) {
      const double jump = n % 7 == 3 ? 5.0 : 0.0;
      Feed(meter, {0.3 * n, 170.0 + 2.0 * n},
           {0.3 * n - 0.02 * n - jump, 170.0 + 2.0 * n + std::cos(n)});
    }
    const QualityReport r = meter.Report();
    for (int c = 0; c < 2; ++c) {
      EXPECT_NEAR(r.dofs[c].total.vmse, r.dofs[c].total.mse,
                  1e-9 * r.dofs[c].total.mse)
          << frames << " frames, channel " << c;
    }
  }
}

TEST(QualityMeterTest, WindowForgetsOldFramesAndTotalKeepsThem) {
  // 10 Hz, 10 s window: 10 blocks of 10 frames. 150 frames of error 2, then
  // 55 of error 1. The window then holds 9 full blocks (frames 111..200) and
  // the 5 frames of the block being filled: 40 frames of error 2 and 55 of
  // error 1.
  const motion::Skeleton skeleton = OneRotation();
  QualityMeter meter = MakeMeter(skeleton, 10.0);
  for (int n = 0; n < 205; ++n) {
    const double original = 0.5 * n;  // R = 102
    Feed(meter, {original}, {original - (n < 150 ? 2.0 : 1.0)});
  }
  QualityReport r = meter.Report();
  EXPECT_EQ(r.frames, 205);
  EXPECT_EQ(r.window_frames, 95);
  EXPECT_NEAR(r.dofs[0].window.mse, (40 * 4.0 + 55 * 1.0) / 95, 1e-9);
  EXPECT_NEAR(r.dofs[0].total.mse, (150 * 4.0 + 55 * 1.0) / 205, 1e-9);
  EXPECT_NEAR(*r.dofs[0].window.psnr_db,
              Db((40 * 4.0 + 55 * 1.0) / 95 / (102.0 * 102.0)), 1e-9);

  // 95 more frames of error 1: the window is the last 100 frames, all of
  // error 1, long after the step: MSE 1, VMSE 1/16.
  for (int n = 205; n < 300; ++n) {
    const double original = 0.5 * n;
    Feed(meter, {original}, {original - 1.0});
  }
  r = meter.Report();
  EXPECT_EQ(r.frames, 300);
  EXPECT_EQ(r.window_frames, 100);
  EXPECT_NEAR(r.dofs[0].window.mse, 1.0, 1e-9);
  EXPECT_NEAR(r.dofs[0].window.vmse, 0.0625, 1e-6);
  EXPECT_NEAR(r.dofs[0].total.mse, (150 * 4.0 + 150 * 1.0) / 300, 1e-9);
  // The total VMSE: 150 frames at 4/16, 150 at 1/16, plus the step's
  // transient.
  EXPECT_NEAR(r.dofs[0].total.vmse, (150 * 0.25 + 150 * 0.0625) / 300, 0.01);
  // The range R is since the start for the window values too.
  EXPECT_DOUBLE_EQ(r.ranges[0], 149.5);
  EXPECT_NEAR(*r.dofs[0].window.psnr_db, Db(1.0 / (149.5 * 149.5)), 1e-9);

  // One more frame opens a new block: the oldest block leaves the window.
  Feed(meter, {150.0}, {150.0});
  r = meter.Report();
  EXPECT_EQ(r.window_frames, 91);
  EXPECT_NEAR(r.dofs[0].window.mse, 90.0 / 91.0, 1e-9);
}

TEST(QualityMeterTest, ZeroRangeGivesNoPsnr) {
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kZRotation, ChannelType::kXPosition}},
                   {JointGroup::kRootTorso});
  QualityMeter meter = MakeMeter(skeleton, 30.0);
  for (int n = 0; n < 50; ++n) Feed(meter, {10.0, 4.0}, {11.0, 4.5});
  const QualityReport r = meter.Report();
  EXPECT_EQ(r.ranges[0], 0.0);
  EXPECT_NEAR(r.dofs[0].total.mse, 1.0, 1e-12);
  EXPECT_NEAR(r.dofs[0].total.vmse, 0.0625, 1e-12);
  for (const WindowedQuality* q :
       {&r.dofs[0], &r.dofs[1], &r.stream, &r.translation,
        &r.groups[static_cast<int>(JointGroup::kRootTorso)]}) {
    for (const Quality* v : {&q->window, &q->total}) {
      EXPECT_FALSE(v->psnr_db.has_value());
      EXPECT_FALSE(v->vpsnr_db.has_value());
    }
  }
  // A pool of still DOFs only pools nothing and reports their error.
  EXPECT_TRUE(r.stream.still);
  EXPECT_NEAR(r.stream.total.mse, 1.0, 1e-12);
}

TEST(QualityMeterTest, IdenticalFramesGiveInfinity) {
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kXPosition, ChannelType::kZRotation},
                    {ChannelType::kZRotation}},
                   {JointGroup::kRootTorso, JointGroup::kRightLeg});
  QualityMeter meter = MakeMeter(skeleton, 60.0);
  for (int n = 0; n < 100; ++n) {
    const std::vector<double> frame = {0.1 * n, 170.0 + n, -0.3 * n};
    Feed(meter, frame, frame);
  }
  const QualityReport r = meter.Report();
  for (const WindowedQuality* q :
       {&r.dofs[0], &r.dofs[1], &r.dofs[2], &r.stream, &r.translation,
        &r.groups[static_cast<int>(JointGroup::kRootTorso)],
        &r.groups[static_cast<int>(JointGroup::kRightLeg)]}) {
    for (const Quality* v : {&q->window, &q->total}) {
      EXPECT_EQ(v->mse, 0.0);
      EXPECT_EQ(v->vmse, 0.0);
      EXPECT_EQ(v->psnr_db, kInf);
      EXPECT_EQ(v->vpsnr_db, kInf);
    }
  }
  EXPECT_FALSE(r.group(JointGroup::kLeftArm).total.psnr_db.has_value());
}

TEST(QualityMeterTest, RotationErrorsWrapAndTranslationErrorsDoNot) {
  const motion::Skeleton skeleton =
      MakeSkeleton({{ChannelType::kXPosition, ChannelType::kZRotation}},
                   {JointGroup::kRootTorso});
  QualityMeter meter = MakeMeter(skeleton, 30.0);
  Feed(meter, {179.0, 179.0}, {-179.0, -179.0});
  Feed(meter, {-179.0, -179.0}, {179.0, 179.0});
  const QualityReport r = meter.Report();
  EXPECT_NEAR(r.dofs[0].total.mse, 358.0 * 358.0, 1e-6);
  EXPECT_NEAR(r.dofs[1].total.mse, 4.0, 1e-9);
  EXPECT_DOUBLE_EQ(r.ranges[1], 358.0);
}

TEST(QualityMeterTest, GroupsAndStreamPoolTheirRotationDofs) {
  // Joint 1 (left arm): two rotations with ranges 30 and 40 and constant
  // errors 1 and 2. Joint 2 (left arm too): a static rotation with error 5,
  // left out of the pools. Joint 0 (root): a rotation with range 20 and
  // error 4, and a translation.
  const motion::Skeleton skeleton = MakeSkeleton(
      {{ChannelType::kXPosition, ChannelType::kZRotation},
       {ChannelType::kXRotation, ChannelType::kYRotation},
       {ChannelType::kZRotation}},
      {JointGroup::kRootTorso, JointGroup::kLeftArm, JointGroup::kLeftArm});
  QualityMeter meter = MakeMeter(skeleton, 30.0);
  const int frames = 61;
  for (int n = 0; n < frames; ++n) {
    const double s = n / 60.0;  // 0..1
    const std::vector<double> original = {100.0 * s, 20.0 * s, 30.0 * s,
                                          40.0 * s, 7.0};
    const std::vector<double> reconstructed = {
        100.0 * s, 20.0 * s - 4.0, 30.0 * s - 1.0, 40.0 * s + 2.0, 2.0};
    Feed(meter, original, reconstructed);
  }
  const QualityReport r = meter.Report();
  const Quality& arm = r.group(JointGroup::kLeftArm).total;
  EXPECT_NEAR(arm.mse, 1.0 + 4.0, 1e-9);
  EXPECT_NEAR(arm.vmse, (1.0 + 4.0) / 16.0, 1e-9);
  EXPECT_NEAR(*arm.psnr_db, Db(5.0 / (900.0 + 1600.0)), 1e-9);
  EXPECT_NEAR(*arm.vpsnr_db, Db(5.0 / 16.0 / 2500.0), 1e-9);
  const Quality& root = r.group(JointGroup::kRootTorso).total;
  EXPECT_NEAR(*root.psnr_db, Db(16.0 / 400.0), 1e-9);
  const Quality& stream = r.stream.total;
  EXPECT_NEAR(stream.mse, 21.0, 1e-9);
  EXPECT_NEAR(*stream.psnr_db, Db(21.0 / 2900.0), 1e-9);
  EXPECT_NEAR(*stream.vpsnr_db, Db(21.0 / 16.0 / 2900.0), 1e-9);
  EXPECT_EQ(r.translation.total.psnr_db, kInf);
  // The static DOF still has its own MSE.
  EXPECT_NEAR(r.dofs[4].total.mse, 25.0, 1e-9);
  EXPECT_FALSE(r.dofs[4].total.psnr_db.has_value());
}

// ---------------------------------------------------------------------------
// Agreement with the offline measures (error_measures.h, clip_quality.h)

using Distortion = std::function<motion::Clip(const motion::Clip&)>;

motion::Clip Quantized(const motion::Clip& clip, double step) {
  motion::Clip out = clip;
  for (int n = 0; n < out.num_frames(); ++n) {
    for (int c = 0; c < out.num_channels(); ++c) {
      out.frames(n, c) = step * std::round(clip.frames(n, c) / step);
    }
  }
  return out;
}

motion::Clip Delayed(const motion::Clip& clip, int frames) {
  motion::Clip out = clip;
  for (int n = 0; n < out.num_frames(); ++n) {
    out.frames.row(n) = clip.frames.row(std::max(0, n - frames));
  }
  return out;
}

// A slow error with a mean: an offset of 1 plus a 0.3 Hz sinusoid of 0.5.
motion::Clip Drifted(const motion::Clip& clip) {
  motion::Clip out = clip;
  for (int n = 0; n < out.num_frames(); ++n) {
    const double t = n / clip.sample_rate_hz;
    out.frames.row(n).array() += 1.0 + 0.5 * std::sin(2.0 * kPi * 0.3 * t);
  }
  return out;
}

struct Agreement {
  double stream_psnr = 0;  // |live - offline|, dB
  double stream_vpsnr = 0;
  double group_psnr = 0;  // worst group
  double group_vpsnr = 0;
  std::string worst_vpsnr_group;
};

double Difference(const std::optional<double>& live,
                  const std::optional<double>& offline,
                  const std::string& what) {
  EXPECT_EQ(live.has_value(), offline.has_value()) << what;
  if (!live.has_value() || !offline.has_value()) return 0.0;
  if (std::isinf(*live) || std::isinf(*offline)) {
    EXPECT_EQ(*live, *offline) << what;
    return 0.0;
  }
  return std::abs(*live - *offline);
}

// Feeds `clip` against `distort(clip)` through a meter and compares its
// since-start values with MeasureClipQuality's. Prints one table row.
void ExpectAgreement(const std::string& path, const std::string& name,
                     const Distortion& distort) {
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(path);
  ASSERT_TRUE(clip.ok()) << clip.status();
  const motion::Clip approx = distort(*clip);
  absl::StatusOr<ClipQuality> offline = MeasureClipQuality(*clip, approx);
  ASSERT_TRUE(offline.ok()) << offline.status();

  QualityMeter meter = MakeMeter(clip->skeleton, clip->sample_rate_hz);
  const int channels = clip->num_channels();
  for (int n = 0; n < clip->num_frames(); ++n) {
    ASSERT_TRUE(
        meter
            .AddFrame(absl::MakeConstSpan(&clip->frames(n, 0), channels),
                      absl::MakeConstSpan(&approx.frames(n, 0), channels))
            .ok());
  }
  const QualityReport live = meter.Report();
  const std::string file = std::filesystem::path(path).filename().string();
  const std::string label = absl::StrCat(file, " / ", name);

  Agreement a;
  a.stream_psnr = Difference(live.stream.total.psnr_db,
                             offline->stream.rotation.psnr_db, label);
  a.stream_vpsnr = Difference(live.stream.total.vpsnr_db,
                              offline->stream.rotation.vpsnr_db, label);
  EXPECT_LE(a.stream_psnr, 0.1) << label;
  EXPECT_LE(a.stream_vpsnr, 1.0) << label;
  const double translation_psnr =
      Difference(live.translation.total.psnr_db,
                 offline->stream.translation.psnr_db, label + " translation");
  const double translation_vpsnr =
      Difference(live.translation.total.vpsnr_db,
                 offline->stream.translation.vpsnr_db, label + " translation");
  EXPECT_LE(translation_psnr, 0.1) << label;
  EXPECT_LE(translation_vpsnr, 1.0) << label;
  for (JointGroup g : motion::kAllJointGroups) {
    const std::string group = std::string(motion::JointGroupName(g));
    const double psnr =
        Difference(live.group(g).total.psnr_db,
                   offline->group(g).rotation.psnr_db, label + " " + group);
    const double vpsnr =
        Difference(live.group(g).total.vpsnr_db,
                   offline->group(g).rotation.vpsnr_db, label + " " + group);
    EXPECT_LE(psnr, 0.1) << label << " " << group;
    a.group_psnr = std::max(a.group_psnr, psnr);
    if (vpsnr >= a.group_vpsnr) {
      a.group_vpsnr = vpsnr;
      a.worst_vpsnr_group = group;
    }
  }
  // Per DOF, the MSE is the same sum.
  for (int c = 0; c < channels; ++c) {
    EXPECT_NEAR(live.dofs[c].total.mse, offline->dofs[c].mse,
                1e-9 * (1.0 + offline->dofs[c].mse))
        << label << " channel " << c;
  }
  auto show = [](const std::optional<double>& db) {
    return db.has_value() ? absl::StrCat(*db) : std::string("-");
  };
  std::printf(
      "%-50s %-9s rot PSNR %7.3f/%7.3f VPSNR %7.3f/%7.3f (d %.3f) | "
      "trans PSNR %s/%s VPSNR %s/%s | worst group dPSNR %.3f dVPSNR %.3f "
      "(%s)\n",
      file.c_str(), name.c_str(), *offline->stream.rotation.psnr_db,
      *live.stream.total.psnr_db, *offline->stream.rotation.vpsnr_db,
      *live.stream.total.vpsnr_db, a.stream_vpsnr,
      show(offline->stream.translation.psnr_db).c_str(),
      show(live.translation.total.psnr_db).c_str(),
      show(offline->stream.translation.vpsnr_db).c_str(),
      show(live.translation.total.vpsnr_db).c_str(), a.group_psnr,
      a.group_vpsnr, a.worst_vpsnr_group.c_str());
}

void ExpectAgreementOnFile(const std::string& path) {
  ExpectAgreement(path, "quant1.5",
                  [](const motion::Clip& c) { return Quantized(c, 1.5); });
  ExpectAgreement(path, "delay2",
                  [](const motion::Clip& c) { return Delayed(c, 2); });
  ExpectAgreement(path, "drift", Drifted);
}

TEST(QualityMeterAgreementTest, BundledClips) {
  for (const char* file : {"cmu-daz_16_36.bvh", "cmu-max_131_01.bvh"}) {
    ExpectAgreementOnFile(absl::StrCat(MOCAST_TEST_DATA_DIR, "/", file));
  }
}

TEST(QualityMeterAgreementTest, DevelopmentClips) {
  const std::filesystem::path dir(MOCAST_DEV_BVH_DIR);
  if (!std::filesystem::is_directory(dir)) {
    GTEST_SKIP() << "no development clips at " << dir;
  }
  std::vector<std::string> paths;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() == ".bvh") paths.push_back(entry.path());
  }
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) GTEST_SKIP() << "no .bvh files in " << dir;
  for (const std::string& path : paths) ExpectAgreementOnFile(path);
}

}  // namespace
}  // namespace mocast::metrics
