// Tests of the per-DOF error measures (metrics/error_measures.h), the DFT
// wrapper (metrics/spectrum.h) and the natural-movement check
// (metrics/natural_movement.h).
#include "metrics/error_measures.h"

#include <cmath>
#include <complex>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "metrics/natural_movement.h"
#include "metrics/spectrum.h"

namespace mocast::metrics {
namespace {

using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<double> Cosine(int n, double hz, double rate_hz,
                           double amplitude = 1.0) {
  std::vector<double> out(n);
  for (int i = 0; i < n; ++i) {
    out[i] = amplitude * std::cos(2 * std::numbers::pi * hz * i / rate_hz);
  }
  return out;
}

std::vector<double> RandomSignal(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 3.0);
  std::vector<double> out(n);
  for (double& v : out) v = normal(rng);
  return out;
}

// --- DofDifference, ErrorSignal, ValidateSignalPair ---

TEST(DofDifferenceTest, RotationsWrapTranslationsDoNot) {
  EXPECT_DOUBLE_EQ(DofDifference(359, 1, DofKind::kRotation), -2);
  EXPECT_DOUBLE_EQ(DofDifference(1, 359, DofKind::kRotation), 2);
  EXPECT_DOUBLE_EQ(DofDifference(-179, 179, DofKind::kRotation), 2);
  EXPECT_DOUBLE_EQ(DofDifference(359, 1, DofKind::kTranslation), 358);
  EXPECT_EQ(KindOf(motion::ChannelType::kZRotation), DofKind::kRotation);
  EXPECT_EQ(KindOf(motion::ChannelType::kXPosition), DofKind::kTranslation);
}

TEST(ErrorSignalTest, IsOriginalMinusApproximation) {
  auto e = ErrorSignal(std::vector<double>{1, 2, 350},
                       std::vector<double>{0.5, 3, -5}, DofKind::kRotation);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_THAT(*e, ::testing::ElementsAre(0.5, -1, -5));
}

TEST(ValidateSignalPairTest, RejectsEmptyMismatchedAndNonFinite) {
  const std::vector<double> three = {1, 2, 3};
  EXPECT_TRUE(ValidateSignalPair(three, three).ok());
  absl::Status empty = ValidateSignalPair({}, {});
  EXPECT_EQ(empty.code(), absl::StatusCode::kInvalidArgument);
  absl::Status mismatch = ValidateSignalPair(three, std::vector<double>{1, 2});
  EXPECT_EQ(mismatch.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(mismatch.message(), HasSubstr("3 samples"));
  absl::Status nan_original =
      ValidateSignalPair(std::vector<double>{1, kNaN, 3}, three);
  EXPECT_EQ(nan_original.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(nan_original.message(), HasSubstr("original sample 1"));
  absl::Status inf_approx =
      ValidateSignalPair(three, std::vector<double>{1, 2, kInf});
  EXPECT_EQ(inf_approx.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(inf_approx.message(), HasSubstr("approximation sample 2"));
}

// --- The scalar building blocks ---

TEST(ScalarMeasuresTest, RangeSumsAndMeans) {
  EXPECT_DOUBLE_EQ(Range(std::vector<double>{3, -1, 7, 2}), 8);
  EXPECT_DOUBLE_EQ(Range({}), 0);
  EXPECT_DOUBLE_EQ(Range(std::vector<double>{350, 10}), 340);  // no unwrap
  EXPECT_DOUBLE_EQ(SumOfSquares(std::vector<double>{1, -2, 3}), 14);
  EXPECT_DOUBLE_EQ(MeanSquare(std::vector<double>{1, -2, 3}), 14.0 / 3);
  EXPECT_DOUBLE_EQ(MeanSquare({}), 0);
}

TEST(ScalarMeasuresTest, RatiosAndDecibels) {
  EXPECT_EQ(NormalizedMse(1, 0), std::nullopt);
  EXPECT_DOUBLE_EQ(*NormalizedMse(1, 4), 0.25);
  EXPECT_EQ(PeakMse(1, 0), std::nullopt);
  EXPECT_EQ(PeakMse(1, -1), std::nullopt);
  EXPECT_DOUBLE_EQ(*PeakMse(2, 4), 0.125);
  EXPECT_DOUBLE_EQ(SnrDb(0.01), 20);
  EXPECT_DOUBLE_EQ(SnrDb(10.0), -10);
  EXPECT_EQ(SnrDb(0.0), kInf);
  EXPECT_EQ(SnrDb(std::optional<double>()), std::nullopt);
  EXPECT_DOUBLE_EQ(*SnrDb(std::optional<double>(0.1)), 10);
}

// --- MeasureDof: hand-computed cases ---

TEST(MeasureDofTest, HandComputedTranslation) {
  // e = {0, 0, 0, -1}; R = 3; sum theta^2 = 30.
  auto d =
      MeasureDof(std::vector<double>{1, 2, 3, 4},
                 std::vector<double>{1, 2, 3, 5}, DofKind::kTranslation, 30.0);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->frames, 4);
  EXPECT_DOUBLE_EQ(d->range, 3);
  EXPECT_DOUBLE_EQ(d->sum_sq_original, 30);
  EXPECT_DOUBLE_EQ(d->mse, 0.25);
  EXPECT_DOUBLE_EQ(d->rmse, 0.5);
  EXPECT_DOUBLE_EQ(*d->nmse, 1.0 / 30);
  EXPECT_NEAR(*d->nsnr_db, 10 * std::log10(30.0), 1e-12);
  EXPECT_DOUBLE_EQ(*d->pmse, 0.25 / 9);
  EXPECT_NEAR(*d->psnr_db, 10 * std::log10(36.0), 1e-12);
  EXPECT_DOUBLE_EQ(d->max_abs_error, 1);
  // VMSE: fs = 30, N = 4, bins at 0 and 7.5 Hz (and mirrored 15 Hz, 7.5 Hz).
  // e = -1/4 (DC) + the rest; DC weight 0.25, all other bins 2.25.
  // e - mean = {1/4, 1/4, 1/4, -3/4}: weighted y = -1/16 + 2.25 * that.
  const double dc = -0.25 * 0.25;
  const std::vector<double> y = {dc + 2.25 * 0.25, dc + 2.25 * 0.25,
                                 dc + 2.25 * 0.25, dc - 2.25 * 0.75};
  EXPECT_NEAR(d->vmse, MeanSquare(y), 1e-14);
  EXPECT_NEAR(*d->vpmse, d->vmse / 9, 1e-15);
  EXPECT_NEAR(*d->vpsnr_db, -10 * std::log10(d->vmse / 9), 1e-12);
}

TEST(MeasureDofTest, RotationErrorsWrapAndRangeIsAsStored) {
  // 179 vs -179 is an error of -2 degrees, not 358; the range of
  // {179, -179} is 358 (no unwrapping).
  auto d = MeasureDof(std::vector<double>{179, -179},
                      std::vector<double>{-179, 179}, DofKind::kRotation, 30);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_DOUBLE_EQ(d->mse, 4);
  EXPECT_DOUBLE_EQ(d->max_abs_error, 2);
  EXPECT_DOUBLE_EQ(d->range, 358);
  EXPECT_NEAR(*d->psnr_db, 10 * std::log10(358.0 * 358.0 / 4), 1e-12);
}

TEST(MeasureDofTest, IdenticalSequencesHaveInfinitePsnr) {
  const std::vector<double> x = {10, -20, 35, 359, 0};
  auto d = MeasureDof(x, x, DofKind::kRotation, 120);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->mse, 0);
  EXPECT_EQ(d->vmse, 0);
  EXPECT_EQ(*d->pmse, 0);
  EXPECT_EQ(*d->psnr_db, kInf);
  EXPECT_EQ(*d->vpsnr_db, kInf);
  EXPECT_EQ(*d->nsnr_db, kInf);
  EXPECT_EQ(d->max_abs_error, 0);
}

TEST(MeasureDofTest, WrappedEqualAnglesAreIdentical) {
  auto d =
      MeasureDof(std::vector<double>{359, 0, 90},
                 std::vector<double>{-1, 360, -270}, DofKind::kRotation, 30);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->mse, 0);
  EXPECT_EQ(*d->psnr_db, kInf);
}

TEST(MeasureDofTest, ConstantOriginalHasUndefinedPeakMeasures) {
  auto d = MeasureDof(std::vector<double>{5, 5, 5},
                      std::vector<double>{5, 6, 4}, DofKind::kTranslation, 30);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->range, 0);
  EXPECT_DOUBLE_EQ(d->mse, 2.0 / 3);
  EXPECT_EQ(d->pmse, std::nullopt);
  EXPECT_EQ(d->psnr_db, std::nullopt);
  EXPECT_EQ(d->vpmse, std::nullopt);
  EXPECT_EQ(d->vpsnr_db, std::nullopt);
  // NMSE is still defined: sum theta^2 = 75.
  EXPECT_DOUBLE_EQ(*d->nmse, 2.0 / 75);
}

TEST(MeasureDofTest, ZeroOriginalHasUndefinedNmse) {
  auto d = MeasureDof(std::vector<double>{0, 0}, std::vector<double>{1, 0},
                      DofKind::kTranslation, 30);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->nmse, std::nullopt);
  EXPECT_EQ(d->nsnr_db, std::nullopt);
}

TEST(MeasureDofTest, SingleSample) {
  // N = 1: MSE = 4; R = 0 so PSNR is undefined; the one DFT bin is DC, so
  // VMSE = 0.25^2 * 4.
  auto d = MeasureDof(std::vector<double>{5}, std::vector<double>{3},
                      DofKind::kTranslation, 30);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->frames, 1);
  EXPECT_DOUBLE_EQ(d->mse, 4);
  EXPECT_DOUBLE_EQ(d->vmse, 0.25);
  EXPECT_EQ(d->psnr_db, std::nullopt);
  EXPECT_EQ(d->vpsnr_db, std::nullopt);
}

TEST(MeasureDofTest, RejectsBadInput) {
  const std::vector<double> x = {1, 2, 3};
  EXPECT_EQ(MeasureDof(x, std::vector<double>{1, 2}, DofKind::kRotation, 30)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      MeasureDof(x, std::vector<double>{1, kNaN, 2}, DofKind::kRotation, 30)
          .status()
          .code(),
      absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MeasureDof({}, {}, DofKind::kRotation, 30).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MeasureDof(x, x, DofKind::kRotation, 0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MeasureDof(x, x, DofKind::kRotation, kNaN).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// --- VMSE ---

TEST(VmseTest, AllUnitWeightsGiveTheMse) {
  VmseBands unit;
  unit.weights = {1, 1, 1, 1};
  // Lengths: a power of two, a smooth composite, a prime below and above the
  // Bluestein threshold, and long primes.
  for (int n : {1, 2, 3, 64, 100, 61, 97, 994, 997, 2999}) {
    const std::vector<double> e = RandomSignal(n, 7 + n);
    auto vmse = Vmse(e, 120, unit);
    ASSERT_TRUE(vmse.ok()) << vmse.status();
    EXPECT_NEAR(*vmse, MeanSquare(e), 1e-12 * MeanSquare(e)) << "N = " << n;
  }
}

TEST(VmseTest, EqualsTheMeanSquareOfTheBandWeightedSignal) {
  // Vmse goes through Parseval; BandWeightedError through the inverse DFT.
  for (int n : {1, 7, 60, 97, 994}) {
    const std::vector<double> e = RandomSignal(n, 11 + n);
    auto weighted = BandWeightedError(e, 120);
    ASSERT_TRUE(weighted.ok()) << weighted.status();
    auto vmse = Vmse(e, 120);
    ASSERT_TRUE(vmse.ok()) << vmse.status();
    EXPECT_NEAR(*vmse, MeanSquare(*weighted), 1e-12 * *vmse) << "N = " << n;
  }
}

TEST(VmseTest, ConstantErrorIsWeightedByTheFirstBand) {
  const std::vector<double> e(50, 2.0);
  auto vmse = Vmse(e, 30);
  ASSERT_TRUE(vmse.ok()) << vmse.status();
  EXPECT_NEAR(*vmse, 0.25 * 0.25 * 4, 1e-14);
}

TEST(VmseTest, SinusoidAtABinFrequencyIsWeightedByItsBand) {
  // fs = 30 Hz, N = 60: bins are 0.5 Hz apart. Edge frequencies (1, 3, 7 Hz)
  // belong to the band above; 15 Hz is Nyquist (the last band).
  struct Case {
    double hz;
    double alpha;
  };
  for (const Case& c :
       {Case{0.5, 0.25}, Case{1.0, 0.5}, Case{2.0, 0.5}, Case{2.5, 0.5},
        Case{3.0, 1.0}, Case{5.0, 1.0}, Case{6.5, 1.0}, Case{7.0, 2.25},
        Case{10.0, 2.25}, Case{15.0, 2.25}}) {
    const std::vector<double> e = Cosine(60, c.hz, 30, 3.0);
    auto vmse = Vmse(e, 30);
    ASSERT_TRUE(vmse.ok()) << vmse.status();
    EXPECT_NEAR(*vmse, c.alpha * c.alpha * MeanSquare(e), 1e-12)
        << c.hz << " Hz";
  }
}

TEST(VmseTest, LastBandRunsToNyquistAtOtherRates) {
  // fs = 120 Hz, N = 120: 1 Hz bins; 30 Hz and 59 Hz are in the 7 Hz to
  // Nyquist band; 6 Hz is in the third band.
  for (double hz : {30.0, 59.0}) {
    const std::vector<double> e = Cosine(120, hz, 120);
    EXPECT_NEAR(*Vmse(e, 120), 2.25 * 2.25 * MeanSquare(e), 1e-12);
  }
  const std::vector<double> e = Cosine(120, 6, 120);
  EXPECT_NEAR(*Vmse(e, 120), MeanSquare(e), 1e-12);
}

TEST(VmseTest, BandsAddUp) {
  // e = 1 (DC) + cos(5 Hz): the weighted signal is 0.25 + cos(...), whose
  // mean square is 0.0625 + 0.5.
  std::vector<double> e = Cosine(60, 5, 30);
  for (double& v : e) v += 1.0;
  auto weighted = BandWeightedError(e, 30);
  ASSERT_TRUE(weighted.ok()) << weighted.status();
  const std::vector<double> expected_cos = Cosine(60, 5, 30);
  for (int n = 0; n < 60; ++n) {
    EXPECT_NEAR((*weighted)[n], 0.25 + expected_cos[n], 1e-12) << n;
  }
  EXPECT_NEAR(*Vmse(e, 30), 0.5625, 1e-12);
}

TEST(VmseTest, WeightsAndEdgesAreParameters) {
  VmseBands high_pass;
  high_pass.edges_hz = {2.0};
  high_pass.weights = {0.0, 1.0};
  std::vector<double> e = Cosine(60, 5, 30);
  for (double& v : e) v += 1.0;
  EXPECT_NEAR(*Vmse(e, 30, high_pass), 0.5, 1e-12);
}

TEST(VmseTest, RejectsBadBandsRateAndInput) {
  const std::vector<double> e = {1, 2, 3};
  VmseBands too_few;
  too_few.weights = {1, 1};
  EXPECT_EQ(Vmse(e, 30, too_few).status().code(),
            absl::StatusCode::kInvalidArgument);
  VmseBands descending;
  descending.edges_hz = {3, 1, 7};
  EXPECT_EQ(Vmse(e, 30, descending).status().code(),
            absl::StatusCode::kInvalidArgument);
  VmseBands nan_weight;
  nan_weight.weights = {1, kNaN, 1, 1};
  EXPECT_EQ(Vmse(e, 30, nan_weight).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Vmse(e, -30).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Vmse({}, 30).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Vmse(std::vector<double>{1, kInf}, 30).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(ValidateVmseBands(VmseBands()).ok());
}

// --- Spectrum ---

std::vector<std::complex<double>> NaiveDft(
    const std::vector<std::complex<double>>& x) {
  const int n = static_cast<int>(x.size());
  std::vector<std::complex<double>> out(n);
  for (int k = 0; k < n; ++k) {
    for (int t = 0; t < n; ++t) {
      const double angle = -2 * std::numbers::pi *
                           static_cast<double>((static_cast<long>(k) * t) % n) /
                           n;
      out[k] += x[t] * std::complex<double>(std::cos(angle), std::sin(angle));
    }
  }
  return out;
}

TEST(SpectrumTest, LargestPrimeFactor) {
  EXPECT_EQ(LargestPrimeFactor(1), 1);
  EXPECT_EQ(LargestPrimeFactor(2), 2);
  EXPECT_EQ(LargestPrimeFactor(3000), 5);
  EXPECT_EQ(LargestPrimeFactor(994), 71);
  EXPECT_EQ(LargestPrimeFactor(2999), 2999);
  EXPECT_EQ(LargestPrimeFactor(49), 7);
}

TEST(SpectrumTest, MatchesNaiveDftAndInvertsForAnyLength) {
  for (int n : {1, 2, 5, 12, 61, 67, 97, 128, 142, 331}) {
    const std::vector<double> real = RandomSignal(n, n);
    std::vector<std::complex<double>> x(n);
    for (int i = 0; i < n; ++i) x[i] = {real[i], 0.5 * real[(i + 1) % n]};
    const auto expected = NaiveDft(x);
    const auto actual = Dft(x, DftDirection::kForward);
    ASSERT_EQ(actual.size(), x.size());
    for (int k = 0; k < n; ++k) {
      EXPECT_NEAR(std::abs(actual[k] - expected[k]), 0, 1e-9) << n << " " << k;
    }
    const auto back = Dft(actual, DftDirection::kInverse);
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(std::abs(back[i] - x[i]), 0, 1e-11) << n << " " << i;
    }
  }
  EXPECT_TRUE(Dft({}, DftDirection::kForward).empty());
}

TEST(SpectrumTest, RealDftHasConjugateMirroredBins) {
  const std::vector<double> x = RandomSignal(101, 3);
  const auto spectrum = RealDft(x);
  ASSERT_EQ(spectrum.size(), 101u);
  for (int k = 1; k < 101; ++k) {
    EXPECT_NEAR(std::abs(spectrum[k] - std::conj(spectrum[101 - k])), 0, 1e-10);
  }
}

// --- Natural movement ---

std::vector<int> Flagged(const std::vector<bool>& flags) {
  std::vector<int> out;
  for (size_t n = 0; n < flags.size(); ++n) {
    if (flags[n]) out.push_back(static_cast<int>(n));
  }
  return out;
}

TEST(NaturalMovementTest, MaxDifferences) {
  // d1 = {1, -1, 1}, d2 = {-2, 2}.
  DifferenceBounds b =
      MaxDifferences(std::vector<double>{0, 1, 0, 1}, DofKind::kTranslation);
  EXPECT_DOUBLE_EQ(b.max_first, 1);
  EXPECT_DOUBLE_EQ(b.max_second, 2);
  // Wrapped: 179 -> -179 is a step of 2.
  b = MaxDifferences(std::vector<double>{177, 179, -179}, DofKind::kRotation);
  EXPECT_DOUBLE_EQ(b.max_first, 2);
  EXPECT_DOUBLE_EQ(b.max_second, 0);
  b = MaxDifferences(std::vector<double>{4}, DofKind::kRotation);
  EXPECT_EQ(b.max_first, 0);
  EXPECT_EQ(b.max_second, 0);
}

TEST(NaturalMovementTest, FirstDifferenceTooLarge) {
  // Original: max |d1| = 1, max |d2| = 2. Approx: d1 = 1.8 > 1.5 at frames 1,
  // 2, 3; d2 = 3.6 > 3 at frames 2, 3.
  const std::vector<double> original = {0, 1, 0, 1};
  const std::vector<double> approx = {0, 1.8, 0, 1.8};
  auto flags = UnnaturalFrames(original, approx, DofKind::kTranslation);
  ASSERT_TRUE(flags.ok()) << flags.status();
  EXPECT_THAT(Flagged(*flags), ::testing::ElementsAre(1, 2, 3));
  // With a factor of 2 nothing exceeds.
  flags =
      UnnaturalFrames(original, approx, DofKind::kTranslation, {.factor = 2.0});
  ASSERT_TRUE(flags.ok());
  EXPECT_THAT(Flagged(*flags), ::testing::IsEmpty());
}

TEST(NaturalMovementTest, SecondDifferenceTooLarge) {
  // Original {0, 2, 2, 4}: max |d1| = 2, max |d2| = 2. Approx d1 = 2.9
  // (<= 3) but d2 = 5.8 (> 3) at frames 2 and 3.
  auto flags = UnnaturalFrames(std::vector<double>{0, 2, 2, 4},
                               std::vector<double>{0, 2.9, 0, 2.9},
                               DofKind::kTranslation);
  ASSERT_TRUE(flags.ok()) << flags.status();
  EXPECT_THAT(Flagged(*flags), ::testing::ElementsAre(2, 3));
}

TEST(NaturalMovementTest, IdenticalAndWrappedAreNatural) {
  const std::vector<double> x = {170, 175, 179, -178, -170};
  auto flags = UnnaturalFrames(x, x, DofKind::kRotation);
  ASSERT_TRUE(flags.ok());
  EXPECT_THAT(Flagged(*flags), ::testing::IsEmpty());
  // The same motion stored 360 degrees apart is not a jump.
  auto shifted = UnnaturalFrames(
      x, std::vector<double>{170, 175, 179, 182, 190}, DofKind::kRotation);
  ASSERT_TRUE(shifted.ok());
  EXPECT_THAT(Flagged(*shifted), ::testing::IsEmpty());
  // Taken as translations, 179 -> 182 is no jump but 179 -> -178 is.
  auto translation = UnnaturalFrames(
      std::vector<double>{170, 175, 179, 182, 190}, x, DofKind::kTranslation);
  ASSERT_TRUE(translation.ok());
  EXPECT_THAT(Flagged(*translation), ::testing::ElementsAre(3, 4));
}

TEST(NaturalMovementTest, ConstantOriginalToleratesRoundingOnly) {
  const std::vector<double> constant = {3, 3, 3, 3};
  auto noise =
      UnnaturalFrames(constant, std::vector<double>{3, 3 + 1e-12, 3, 3 - 1e-12},
                      DofKind::kRotation);
  ASSERT_TRUE(noise.ok());
  EXPECT_THAT(Flagged(*noise), ::testing::IsEmpty());
  auto step = UnnaturalFrames(constant, std::vector<double>{3, 3, 3.1, 3.1},
                              DofKind::kRotation);
  ASSERT_TRUE(step.ok());
  EXPECT_THAT(Flagged(*step), ::testing::ElementsAre(2, 3));
}

TEST(NaturalMovementTest, ShortSequencesAndBadInput) {
  auto one = UnnaturalFrames(std::vector<double>{1}, std::vector<double>{9},
                             DofKind::kRotation);
  ASSERT_TRUE(one.ok());
  EXPECT_THAT(*one, ::testing::ElementsAre(false));
  auto two = UnnaturalFrames(std::vector<double>{0, 1},
                             std::vector<double>{0, 2}, DofKind::kRotation);
  ASSERT_TRUE(two.ok());
  EXPECT_THAT(Flagged(*two), ::testing::ElementsAre(1));
  EXPECT_EQ(UnnaturalFrames(std::vector<double>{0, 1}, std::vector<double>{0},
                            DofKind::kRotation)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(UnnaturalFrames(std::vector<double>{0, 1},
                            std::vector<double>{0, kNaN}, DofKind::kRotation)
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(
      UnnaturalFrames(std::vector<double>{0, 1}, std::vector<double>{0, 1},
                      DofKind::kRotation, {.factor = -1})
          .status()
          .code(),
      absl::StatusCode::kInvalidArgument);
}

TEST(NaturalMovementTest, MergeAndCount) {
  std::vector<bool> any;
  MergeUnnaturalFrames({false, true, false}, &any);
  MergeUnnaturalFrames({false, true, true}, &any);
  EXPECT_THAT(any, ::testing::ElementsAre(false, true, true));
  EXPECT_EQ(CountFrames(any), 2);
  EXPECT_EQ(CountFrames({}), 0);
}

}  // namespace
}  // namespace mocast::metrics
