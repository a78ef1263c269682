// Round trips and hand-computed cases of the four benchmark baselines.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "bench/baseline_d16.h"
#include "bench/baseline_p.h"
#include "bench/baseline_raw.h"
#include "bench/baseline_shared.h"
#include "bench/baseline_zstd.h"
#include "codec/group_coder_shared.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "motion/angle.h"
#include "motion/bvh.h"

namespace mocast::bench {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

motion::Clip BundledClip() {
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(
      std::string(MOCAST_TEST_DATA_DIR) + "/cmu-daz_16_36.bvh");
  EXPECT_TRUE(clip.ok()) << clip.status();
  return *std::move(clip);
}

// One joint with the given channels; frames given row by row.
motion::Clip SmallClip(std::vector<motion::ChannelType> channels,
                       const std::vector<std::vector<double>>& rows) {
  motion::Joint root;
  root.name = "root";
  root.channels = std::move(channels);
  root.end_site = Eigen::Vector3d(0, 10, 0);
  absl::StatusOr<motion::Skeleton> skeleton = motion::Skeleton::Create({root});
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  motion::Clip clip;
  clip.skeleton = *skeleton;
  clip.sample_rate_hz = 30;
  clip.frames.resize(static_cast<int>(rows.size()),
                     clip.skeleton.num_channels());
  for (size_t f = 0; f < rows.size(); ++f) {
    for (size_t c = 0; c < rows[f].size(); ++c) clip.frames(f, c) = rows[f][c];
  }
  return clip;
}

std::vector<double> Column(const motion::FrameMatrix& m, int c) {
  std::vector<double> out;
  for (int f = 0; f < m.rows(); ++f) out.push_back(m(f, c));
  return out;
}

// The largest error of `approx` against `clip`, rotations wrapped, each
// channel's error divided by its step scale (1 for rotations,
// translation_units_per_degree for translations).
double MaxScaledError(const motion::Clip& clip,
                      const motion::FrameMatrix& approx,
                      double translation_units_per_degree) {
  double worst = 0;
  for (int c = 0; c < clip.num_channels(); ++c) {
    const bool rotation = motion::IsRotation(clip.skeleton.channel(c).type);
    for (int f = 0; f < clip.num_frames(); ++f) {
      const double e =
          rotation ? motion::WrappedDifference(clip.frames(f, c), approx(f, c))
                   : (clip.frames(f, c) - approx(f, c)) /
                         translation_units_per_degree;
      worst = std::max(worst, std::abs(e));
    }
  }
  return worst;
}

// ---- shared ----

TEST(QuantizeToIntTest, RoundsHalvesAwayFromZeroAndClamps) {
  EXPECT_EQ(QuantizeToInt(0.25, 0.5), 1);
  EXPECT_EQ(QuantizeToInt(-0.25, 0.5), -1);
  EXPECT_EQ(QuantizeToInt(0.24, 0.5), 0);
  EXPECT_EQ(QuantizeToInt(-0.74, 0.5), -1);
  EXPECT_EQ(QuantizeToInt(1e300, 1), std::numeric_limits<int32_t>::max());
  EXPECT_EQ(QuantizeToInt(-1e300, 1), -std::numeric_limits<int32_t>::max());
  EXPECT_EQ(QuantizeToInt(std::nan(""), 1),
            -std::numeric_limits<int32_t>::max());
}

TEST(ChannelStepsTest, ScalesTranslationsOnly) {
  const motion::Clip clip = SmallClip(
      {motion::ChannelType::kXPosition, motion::ChannelType::kZRotation,
       motion::ChannelType::kYPosition},
      {{0, 0, 0}});
  EXPECT_THAT(ChannelSteps(clip.skeleton, 0.5, 4), ElementsAre(2.0, 0.5, 2.0));
}

TEST(ValidateStepsTest, RejectsNonPositiveAndNonFinite) {
  EXPECT_TRUE(ValidateSteps(0.1, 1).ok());
  for (double bad : {0.0, -1.0, kInf, std::nan("")}) {
    EXPECT_EQ(ValidateSteps(bad, 1).code(), absl::StatusCode::kInvalidArgument);
    EXPECT_EQ(ValidateSteps(1, bad).code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(MeasureBaselineTest, RateAndExactQuality) {
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation}, {{0}, {10}, {20}});  // 0.1 s
  BaselineEncoding encoding;
  encoding.payloads = {{1, 2, 3}, {4}};
  encoding.reconstruction = clip.frames;
  absl::StatusOr<CodecRun> run = MeasureBaseline(clip, encoding, clip.frames);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_EQ(run->bytes, 4);
  EXPECT_NEAR(run->bps, 4 * 8 / 0.1, 1e-9);
  EXPECT_EQ(run->vpsnr_db, kInf);
  EXPECT_EQ(run->psnr_db, kInf);
}

TEST(MeasureBaselineTest, DecoderMismatchIsInternal) {
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation}, {{0}, {10}, {20}});
  BaselineEncoding encoding;
  encoding.reconstruction = clip.frames;
  motion::FrameMatrix decoded = clip.frames;
  decoded(2, 0) = 20.000001;
  EXPECT_EQ(MeasureBaseline(clip, encoding, decoded).status().code(),
            absl::StatusCode::kInternal);
  EXPECT_EQ(MeasureBaseline(clip, encoding, decoded.topRows(2)).status().code(),
            absl::StatusCode::kInternal);
}

// ---- raw ----

TEST(RawBaselineTest, Float32PerChannelSample) {
  EXPECT_DOUBLE_EQ(RawBaselineBps(96, 120), 32.0 * 96 * 120);
  EXPECT_DOUBLE_EQ(RawBaselineBps(132, 30), 126720);
  EXPECT_EQ(RawBaselineBps(0, 30), 0);
  EXPECT_EQ(RawBaselineBps(10, 0), 0);
}

// ---- P ----

TEST(PBaselineTest, HandComputedClosedLoopWithWrapping) {
  // step 0.5: 10 -> k 20 (recon 10); 10.26 - 10 = 0.26 -> k 1 (10.5);
  // 179.9 - 10.5 = 169.4 -> k 339 (10.5 + 169.5 = 180, wrapped to -180);
  // -179.9 - (-180) = 0.1 -> k 0 (-180); 170 - (-180) wraps to -10 ->
  // k -20 (-190, wrapped to 170).
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation},
                {{10}, {10.26}, {179.9}, {-179.9}, {170}});
  PBaselineOptions options;
  options.step = 0.5;
  absl::StatusOr<BaselineEncoding> encoding = EncodePBaseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  EXPECT_THAT(Column(encoding->reconstruction, 0),
              ElementsAre(10.0, 10.5, -180.0, -180.0, 170.0));
  EXPECT_EQ(encoding->payloads.size(), 5u);
  absl::StatusOr<motion::FrameMatrix> decoded =
      DecodePBaseline(clip.skeleton, options, encoding->payloads);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_THAT(Column(*decoded, 0),
              ElementsAre(10.0, 10.5, -180.0, -180.0, 170.0));
}

TEST(PBaselineTest, TranslationsAreNotWrappedAndUseTheScaledStep) {
  // Step 0.5 * 4 = 2 units: 300 -> k 150 (300); 301.2 -> k 1 (302).
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXPosition}, {{300}, {301.2}});
  PBaselineOptions options;
  options.step = 0.5;
  options.translation_units_per_degree = 4;
  absl::StatusOr<BaselineEncoding> encoding = EncodePBaseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  EXPECT_THAT(Column(encoding->reconstruction, 0), ElementsAre(300.0, 302.0));
}

TEST(PBaselineTest, RoundTripsARealClip) {
  const motion::Clip clip = BundledClip();
  PBaselineOptions options;
  options.step = 0.2;
  options.translation_units_per_degree =
      codec::TranslationUnitsPerDegree(clip.skeleton);
  absl::StatusOr<BaselineEncoding> encoding = EncodePBaseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  ASSERT_EQ(encoding->payloads.size(), static_cast<size_t>(clip.num_frames()));
  absl::StatusOr<motion::FrameMatrix> decoded =
      DecodePBaseline(clip.skeleton, options, encoding->payloads);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_TRUE((decoded->array() == encoding->reconstruction.array()).all());
  // Closed loop: every error within half a step.
  EXPECT_LE(
      MaxScaledError(clip, *decoded, options.translation_units_per_degree),
      0.1 + 1e-9);
  absl::StatusOr<CodecRun> run = MeasureBaseline(clip, *encoding, *decoded);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_GT(run->bps, 0);
  EXPECT_LT(run->bps, RawBaselineBps(clip.num_channels(), clip.sample_rate_hz));
}

TEST(PBaselineTest, TinyStepIsNearLossless) {
  const motion::Clip clip = BundledClip();
  PBaselineOptions options;
  options.step = 1e-5;
  absl::StatusOr<BaselineEncoding> encoding = EncodePBaseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  EXPECT_LE(MaxScaledError(clip, encoding->reconstruction, 1), 0.5e-5 + 1e-9);
  absl::StatusOr<CodecRun> run =
      MeasureBaseline(clip, *encoding, encoding->reconstruction);
  ASSERT_TRUE(run.ok()) << run.status();
  EXPECT_GT(run->vpsnr_db, 100);
}

TEST(PBaselineTest, CoarserStepsCostFewerBytes) {
  const motion::Clip clip = BundledClip();
  int64_t previous = std::numeric_limits<int64_t>::max();
  for (double step : {0.01, 0.1, 1.0}) {
    PBaselineOptions options;
    options.step = step;
    absl::StatusOr<BaselineEncoding> encoding = EncodePBaseline(clip, options);
    ASSERT_TRUE(encoding.ok()) << encoding.status();
    EXPECT_LT(encoding->bytes(), previous) << "step " << step;
    previous = encoding->bytes();
  }
}

TEST(PBaselineTest, BadInput) {
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation}, {{1}, {2}});
  PBaselineOptions options;
  options.step = 0;
  EXPECT_EQ(EncodePBaseline(clip, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePBaseline(clip.skeleton, options, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  options.step = 1;
  motion::Clip bad = clip;
  bad.frames(1, 0) = std::nan("");
  EXPECT_EQ(EncodePBaseline(bad, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A byte of ones makes the decoder read far past the end of the payload
  // (an all-zero tail, in contrast, is a valid stream of zeros).
  const std::vector<std::vector<uint8_t>> truncated = {{0xFF}};
  const motion::Clip wide = BundledClip();
  absl::StatusOr<motion::FrameMatrix> decoded =
      DecodePBaseline(wide.skeleton, options, truncated);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(decoded.status().message()), HasSubstr("frame 0"));
}

// ---- D16 ----

TEST(D16BaselineTest, ConstantChannelIsExactAtItsDc) {
  // 16 frames of 5 degrees: DC = 4 * 5 = 20 = 20 steps of 1; ACs 0.
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation},
                std::vector<std::vector<double>>(16, {5.0}));
  D16BaselineOptions options;
  options.step = 1;
  absl::StatusOr<BaselineEncoding> encoding = EncodeD16Baseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  ASSERT_EQ(encoding->payloads.size(), 1u);
  for (int f = 0; f < 16; ++f) {
    EXPECT_NEAR(encoding->reconstruction(f, 0), 5.0, 1e-12);
  }
}

TEST(D16BaselineTest, PartialSegmentIsPaddedAndDropped) {
  // 20 frames: two segments, the second one 4 frames + 12 copies of the
  // last; a constant clip stays constant.
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kYPosition},
                std::vector<std::vector<double>>(20, {-3.0}));
  D16BaselineOptions options;
  options.step = 0.25;
  absl::StatusOr<BaselineEncoding> encoding = EncodeD16Baseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  EXPECT_EQ(encoding->payloads.size(), 2u);
  ASSERT_EQ(encoding->reconstruction.rows(), 20);
  for (int f = 0; f < 20; ++f) {
    EXPECT_NEAR(encoding->reconstruction(f, 0), -3.0, 1e-12);
  }
  absl::StatusOr<motion::FrameMatrix> decoded =
      DecodeD16Baseline(clip.skeleton, options, 20, encoding->payloads);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_TRUE((decoded->array() == encoding->reconstruction.array()).all());
}

TEST(D16BaselineTest, UnwrapsAnglesBeforeTheTransform) {
  // A ramp of 4 degrees per frame crossing +-180 (stored wrapped, so with a
  // jump of 360) costs what the same ramp stored without the jump costs: both
  // unwrap to ramps with the same AC coefficients and DCs of +-720. The
  // same values as a translation (not unwrapped) cost far more. Rotations
  // come back wrapped, within the quantizer's error bound.
  std::vector<std::vector<double>> crossing, unwrapped;
  for (int f = 0; f < 16; ++f) {
    crossing.push_back({motion::WrapAngle(150.0 + 4 * f)});
    unwrapped.push_back({-210.0 + 4 * f});
  }
  D16BaselineOptions options;
  options.step = 1;
  const motion::Clip a = SmallClip({motion::ChannelType::kZRotation}, crossing);
  const motion::Clip b =
      SmallClip({motion::ChannelType::kZRotation}, unwrapped);
  const motion::Clip t = SmallClip({motion::ChannelType::kZPosition}, crossing);
  absl::StatusOr<BaselineEncoding> ea = EncodeD16Baseline(a, options);
  absl::StatusOr<BaselineEncoding> eb = EncodeD16Baseline(b, options);
  absl::StatusOr<BaselineEncoding> et = EncodeD16Baseline(t, options);
  ASSERT_TRUE(ea.ok() && eb.ok() && et.ok());
  EXPECT_LE(ea->bytes(), eb->bytes() + 1);
  EXPECT_GT(et->bytes(), ea->bytes() + 4);
  // Each coefficient is off by at most half its step (DC 1/2, AC 1/6), and
  // each basis value is at most sqrt(2/16).
  const double bound = (0.5 + 15.0 / 6) * std::sqrt(2.0 / 16);
  EXPECT_LE(MaxScaledError(a, ea->reconstruction, 1), bound);
  for (int f = 0; f < 16; ++f) {
    EXPECT_GE(ea->reconstruction(f, 0), -180.0);
    EXPECT_LT(ea->reconstruction(f, 0), 180.0);
  }
}

TEST(D16BaselineTest, DcIsPredictedFromThePreviousSegment) {
  // Two segments of the same constant: the second DC residual is 0, so the
  // second payload is smaller than the first.
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation},
                std::vector<std::vector<double>>(32, {45.0}));
  D16BaselineOptions options;
  options.step = 0.01;
  absl::StatusOr<BaselineEncoding> encoding = EncodeD16Baseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  ASSERT_EQ(encoding->payloads.size(), 2u);
  EXPECT_LT(encoding->payloads[1].size(), encoding->payloads[0].size());
}

TEST(D16BaselineTest, RoundTripsARealClipWithBothModelSharings) {
  const motion::Clip clip = BundledClip();
  for (auto sharing : {D16BaselineOptions::ModelSharing::kPerIndex,
                       D16BaselineOptions::ModelSharing::kPerChannelAndIndex}) {
    D16BaselineOptions options;
    options.step = 0.3;
    options.sharing = sharing;
    options.translation_units_per_degree =
        codec::TranslationUnitsPerDegree(clip.skeleton);
    absl::StatusOr<BaselineEncoding> encoding =
        EncodeD16Baseline(clip, options);
    ASSERT_TRUE(encoding.ok()) << encoding.status();
    EXPECT_EQ(encoding->payloads.size(),
              static_cast<size_t>((clip.num_frames() + 15) / 16));
    absl::StatusOr<motion::FrameMatrix> decoded = DecodeD16Baseline(
        clip.skeleton, options, clip.num_frames(), encoding->payloads);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_TRUE((decoded->array() == encoding->reconstruction.array()).all());
  }
}

TEST(D16BaselineTest, TinyStepIsNearLossless) {
  const motion::Clip clip = BundledClip();
  D16BaselineOptions options;
  options.step = 1e-5;
  absl::StatusOr<BaselineEncoding> encoding = EncodeD16Baseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  EXPECT_LE(MaxScaledError(clip, encoding->reconstruction, 1), 1e-5);
}

TEST(D16BaselineTest, BadInput) {
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation}, {{1}, {2}});
  D16BaselineOptions options;
  options.ac_step_ratio = 0;
  EXPECT_EQ(EncodeD16Baseline(clip, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = D16BaselineOptions();
  options.step = -1;
  EXPECT_EQ(EncodeD16Baseline(clip, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = D16BaselineOptions();
  absl::StatusOr<BaselineEncoding> encoding = EncodeD16Baseline(clip, options);
  ASSERT_TRUE(encoding.ok());
  // 17 frames need two payloads; -1 frames is not a count.
  EXPECT_EQ(DecodeD16Baseline(clip.skeleton, options, 17, encoding->payloads)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeD16Baseline(clip.skeleton, options, -1, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(DecodeD16Baseline(clip.skeleton, options, 0, {}).ok());
  const motion::Clip wide = BundledClip();
  const std::vector<std::vector<uint8_t>> truncated = {{0xFF}};
  absl::StatusOr<motion::FrameMatrix> decoded =
      DecodeD16Baseline(wide.skeleton, options, 16, truncated);
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(decoded.status().message()), HasSubstr("segment 0"));
}

// ---- zstd ----

TEST(ZstdBaselineTest, HandComputedIntegers) {
  // Step 0.5 for the rotation, 0.5 * 2 = 1 for the translation; frame-major.
  const motion::Clip clip = SmallClip(
      {motion::ChannelType::kXRotation, motion::ChannelType::kXPosition},
      {{0.26, 2.4}, {-0.26, -2.6}, {1.0, 0.0}});
  for (auto form : {ZstdBaselineOptions::Form::kInt32,
                    ZstdBaselineOptions::Form::kZigzagVarint,
                    ZstdBaselineOptions::Form::kBest}) {
    ZstdBaselineOptions options;
    options.step = 0.5;
    options.translation_units_per_degree = 2;
    options.form = form;
    absl::StatusOr<BaselineEncoding> encoding =
        EncodeZstdBaseline(clip, options);
    ASSERT_TRUE(encoding.ok()) << encoding.status();
    ASSERT_EQ(encoding->payloads.size(), 1u);
    absl::StatusOr<std::vector<int32_t>> values =
        DecodeZstdBaselineIntegers(encoding->payloads[0]);
    ASSERT_TRUE(values.ok()) << values.status();
    EXPECT_THAT(*values, ElementsAre(1, 2, -1, -3, 2, 0));
    EXPECT_THAT(Column(encoding->reconstruction, 0),
                ElementsAre(0.5, -0.5, 1.0));
    EXPECT_THAT(Column(encoding->reconstruction, 1),
                ElementsAre(2.0, -3.0, 0.0));
    absl::StatusOr<motion::FrameMatrix> decoded =
        DecodeZstdBaseline(clip.skeleton, options, 3, encoding->payloads);
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    EXPECT_TRUE((decoded->array() == encoding->reconstruction.array()).all());
  }
}

TEST(ZstdBaselineTest, DecodesToTheQuantizedValuesOfARealClip) {
  const motion::Clip clip = BundledClip();
  ZstdBaselineOptions options;
  options.step = 0.05;
  options.translation_units_per_degree = 0.3;
  const std::vector<double> steps = ChannelSteps(clip.skeleton, 0.05, 0.3);
  std::vector<int32_t> expected;
  for (int f = 0; f < clip.num_frames(); ++f) {
    for (int c = 0; c < clip.num_channels(); ++c) {
      expected.push_back(
          static_cast<int32_t>(std::round(clip.frames(f, c) / steps[c])));
    }
  }
  int64_t best_bytes = std::numeric_limits<int64_t>::max();
  for (auto form : {ZstdBaselineOptions::Form::kInt32,
                    ZstdBaselineOptions::Form::kZigzagVarint}) {
    options.form = form;
    absl::StatusOr<BaselineEncoding> encoding =
        EncodeZstdBaseline(clip, options);
    ASSERT_TRUE(encoding.ok()) << encoding.status();
    EXPECT_EQ(encoding->payloads[0][0], static_cast<uint8_t>(form));
    absl::StatusOr<std::vector<int32_t>> values =
        DecodeZstdBaselineIntegers(encoding->payloads[0]);
    ASSERT_TRUE(values.ok()) << values.status();
    EXPECT_EQ(*values, expected);
    best_bytes = std::min(best_bytes, encoding->bytes());
  }
  options.form = ZstdBaselineOptions::Form::kBest;
  absl::StatusOr<BaselineEncoding> best = EncodeZstdBaseline(clip, options);
  ASSERT_TRUE(best.ok()) << best.status();
  EXPECT_EQ(best->bytes(), best_bytes);
  absl::StatusOr<motion::FrameMatrix> decoded = DecodeZstdBaseline(
      clip.skeleton, options, clip.num_frames(), best->payloads);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_TRUE((decoded->array() == best->reconstruction.array()).all());
  // Compression: far below 4 bytes per value.
  EXPECT_LT(best->bytes(), static_cast<int64_t>(expected.size()));
}

TEST(ZstdBaselineTest, CorruptPayloadsAreDataLoss) {
  const motion::Clip clip =
      SmallClip({motion::ChannelType::kXRotation}, {{1}, {2}, {3}});
  ZstdBaselineOptions options;
  absl::StatusOr<BaselineEncoding> encoding = EncodeZstdBaseline(clip, options);
  ASSERT_TRUE(encoding.ok()) << encoding.status();
  std::vector<uint8_t> payload = encoding->payloads[0];
  EXPECT_EQ(DecodeZstdBaselineIntegers({}).status().code(),
            absl::StatusCode::kDataLoss);
  std::vector<uint8_t> bad_form = payload;
  bad_form[0] = 7;
  EXPECT_EQ(DecodeZstdBaselineIntegers(bad_form).status().code(),
            absl::StatusCode::kDataLoss);
  std::vector<uint8_t> truncated(payload.begin(), payload.end() - 2);
  EXPECT_EQ(DecodeZstdBaselineIntegers(truncated).status().code(),
            absl::StatusCode::kDataLoss);
  std::vector<uint8_t> garbage = {0, 1, 2, 3, 4, 5, 6, 7};
  EXPECT_EQ(DecodeZstdBaselineIntegers(garbage).status().code(),
            absl::StatusCode::kDataLoss);
  // The right payload for a different frame count.
  EXPECT_EQ(DecodeZstdBaseline(clip.skeleton, options, 4, encoding->payloads)
                .status()
                .code(),
            absl::StatusCode::kDataLoss);
  EXPECT_EQ(DecodeZstdBaseline(clip.skeleton, options, 3, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ZstdBaselineTest, BadOptions) {
  const motion::Clip clip = SmallClip({motion::ChannelType::kXRotation}, {{1}});
  ZstdBaselineOptions options;
  options.translation_units_per_degree = 0;
  EXPECT_EQ(EncodeZstdBaseline(clip, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = ZstdBaselineOptions();
  options.form = static_cast<ZstdBaselineOptions::Form>(9);
  EXPECT_EQ(EncodeZstdBaseline(clip, options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace mocast::bench
