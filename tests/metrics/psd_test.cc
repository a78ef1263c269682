#include "metrics/psd.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "metrics/correlation.h"

namespace mocast::metrics {
namespace {

using ::testing::HasSubstr;

class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) : engine_(seed) {}
  double operator()() {
    const double u1 = ((engine_() >> 11) + 1) * 0x1.0p-53;
    const double u2 = (engine_() >> 11) * 0x1.0p-53;
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * M_PI * u2);
  }

 private:
  std::mt19937_64 engine_;
};

// x(n) = a1 x(n-1) + a2 x(n-2) + e(n), unit-variance e, after a burn-in.
std::vector<double> Ar2Process(double a1, double a2, int n, uint64_t seed) {
  Gaussian g(seed);
  std::vector<double> x(n + 1000, 0.0);
  for (size_t i = 2; i < x.size(); ++i)
    x[i] = a1 * x[i - 1] + a2 * x[i - 2] + g();
  return std::vector<double>(x.begin() + 1000, x.end());
}

// White noise through the kernel h(k) ~ exp(-2 alpha k^2): rho(m) =
// exp(-alpha m^2), whose spectrum is the Gaussian exp(-w^2 / (4 alpha)).
std::vector<double> GaussianCorrelated(double alpha, int n, uint64_t seed) {
  const int half = static_cast<int>(std::ceil(6 / std::sqrt(4 * alpha)));
  std::vector<double> kernel;
  for (int k = -half; k <= half; ++k)
    kernel.push_back(std::exp(-2 * alpha * k * k));
  Gaussian g(seed);
  std::vector<double> noise(n + kernel.size());
  for (double& v : noise) v = g();
  std::vector<double> out(n, 0.0);
  for (int i = 0; i < n; ++i) {
    for (size_t k = 0; k < kernel.size(); ++k)
      out[i] += kernel[k] * noise[i + k];
  }
  return out;
}

double PeakFrequency(const Psd& psd) {
  return psd.frequency_hz[psd.PeakIndex()];
}

TEST(LagWindowTest, Weights) {
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kBartlett, 0, 3), 1);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kBartlett, 1, 3), 0.75);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kBartlett, -3, 3), 0.25);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kBartlett, 4, 3), 0);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kHann, 0, 1), 1);
  EXPECT_NEAR(LagWindowWeight(LagWindow::kHann, 1, 1), 0.5, 1e-15);
  EXPECT_NEAR(LagWindowWeight(LagWindow::kHann, 2, 3),
              0.5 * (1 + std::cos(M_PI / 2)), 1e-15);
  // Parzen with L = 4: 1 - 6/16 + 6/64; the two pieces meet at m = L/2.
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kParzen, 1, 3), 0.71875);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kParzen, 2, 3), 0.25);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kParzen, 3, 3),
                   2 * 0.25 * 0.25 * 0.25);
  EXPECT_DOUBLE_EQ(LagWindowWeight(LagWindow::kParzen, 0, 0), 1);
  EXPECT_EQ(LagWindowName(LagWindow::kParzen), "parzen");
}

TEST(BlackmanTukeyTest, HandSizedAutocovariance) {
  // c = {1, 0.5}, M = 1, Bartlett w(1) = 1/2:
  // P(f) = (1 + 2 (0.5)(0.5) cos(2 pi f / fs)) / fs.
  const std::vector<double> c = {1, 0.5};
  BlackmanTukeyOptions options;
  options.max_lag = 1;
  options.window = LagWindow::kBartlett;
  options.fft_size = 8;
  auto psd = BlackmanTukeyFromAutocovariance(c, 10, options);
  ASSERT_TRUE(psd.ok()) << psd.status();
  ASSERT_EQ(psd->bins(), 5);
  EXPECT_DOUBLE_EQ(psd->frequency_hz[1], 1.25);
  EXPECT_DOUBLE_EQ(psd->frequency_hz[4], 5);
  for (int k = 0; k < 5; ++k) {
    const double expected = (1 + 0.5 * std::cos(2 * M_PI * k / 8)) / 10;
    EXPECT_NEAR(psd->power[k], expected, 1e-15) << "bin " << k;
  }
}

TEST(BlackmanTukeyTest, WhiteAutocovarianceIsFlat) {
  const std::vector<double> c = {2, 0, 0, 0};
  BlackmanTukeyOptions options;
  options.max_lag = 3;
  auto psd = BlackmanTukeyFromAutocovariance(c, 30, options);
  ASSERT_TRUE(psd.ok());
  EXPECT_EQ(psd->bins(), 257);  // default FFT size 512
  for (double p : psd->power) EXPECT_NEAR(p, 2.0 / 30, 1e-15);
}

TEST(BlackmanTukeyTest, IntegratesToTheVariance) {
  Gaussian g(2);
  std::vector<double> x(2000);
  for (double& v : x) v = 3 * g() + 10;
  BlackmanTukeyOptions options;
  options.max_lag = 50;
  auto psd = BlackmanTukeyPsd(x, 120, options);
  ASSERT_TRUE(psd.ok());
  // The two-sided integral over [-fs/2, fs/2] is w(0) c(0) = c(0).
  const int k_last = psd->bins() - 1;
  double sum = psd->power[0] + psd->power[k_last];
  for (int k = 1; k < k_last; ++k) sum += 2 * psd->power[k];
  const double df = psd->frequency_hz[1];
  const double c0 = Autocovariance(x, 0, LagNormalization::kBiased)[0];
  EXPECT_NEAR(sum * df, c0, 1e-9 * c0);
}

TEST(BlackmanTukeyTest, SinusoidInNoisePeaksAtItsFrequency) {
  Gaussian g(3);
  const double fs = 30, f0 = 4.2;
  std::vector<double> x(3000);
  for (size_t n = 0; n < x.size(); ++n) {
    x[n] = std::sin(2 * M_PI * f0 * n / fs + 0.3) + 0.5 * g();
  }
  for (LagWindow w :
       {LagWindow::kBartlett, LagWindow::kHann, LagWindow::kParzen}) {
    BlackmanTukeyOptions options;
    options.max_lag = 200;
    options.window = w;
    auto psd = BlackmanTukeyPsd(x, fs, options);
    ASSERT_TRUE(psd.ok());
    EXPECT_NEAR(PeakFrequency(*psd), f0, fs / 1024) << LagWindowName(w);
    // Far from the line the noise floor is at least 20 dB down.
    const std::vector<double> db = DecibelsBelowPeak(*psd);
    EXPECT_LT(db[static_cast<int>(10.0 / fs * 1024)], -20) << LagWindowName(w);
  }
}

TEST(BlackmanTukeyTest, ParzenAndBartlettAreNonNegative) {
  Gaussian g(4);
  std::vector<double> x(500);
  double s = 0;
  for (double& v : x) v = (s = 0.95 * s + g());
  for (LagWindow w : {LagWindow::kBartlett, LagWindow::kParzen}) {
    BlackmanTukeyOptions options;
    options.max_lag = 120;
    options.window = w;
    auto psd = BlackmanTukeyPsd(x, 30, options);
    ASSERT_TRUE(psd.ok());
    const double peak = psd->power[psd->PeakIndex()];
    for (double p : psd->power) EXPECT_GE(p, -1e-12 * peak) << LagWindowName(w);
  }
}

TEST(BlackmanTukeyTest, ConstantAndSingleSampleGiveZeroPower) {
  const std::vector<double> constant(300, 0.1);
  auto psd = BlackmanTukeyPsd(constant, 30, {});
  ASSERT_TRUE(psd.ok());
  for (double p : psd->power) EXPECT_EQ(p, 0.0);
  EXPECT_FALSE(CutoffFrequency(*psd, 40).has_value());
  for (double db : DecibelsBelowPeak(*psd, -90)) EXPECT_EQ(db, -90);
  const std::vector<double> one = {5};
  auto single = BlackmanTukeyPsd(one, 30, {});
  ASSERT_TRUE(single.ok());
  for (double p : single->power) EXPECT_EQ(p, 0.0);
}

TEST(BlackmanTukeyTest, BadInput) {
  const std::vector<double> x = {1, 2, 3};
  BlackmanTukeyOptions options;
  EXPECT_THAT(BlackmanTukeyPsd(x, 0, options).status().message(),
              HasSubstr("sample rate"));
  EXPECT_FALSE(BlackmanTukeyPsd(x, std::nan(""), options).ok());
  EXPECT_FALSE(BlackmanTukeyPsd({}, 30, options).ok());
  options.max_lag = -1;
  EXPECT_FALSE(BlackmanTukeyPsd(x, 30, options).ok());
  options.max_lag = 4;
  options.fft_size = 12;
  EXPECT_THAT(BlackmanTukeyPsd(x, 30, options).status().message(),
              HasSubstr("power of two"));
  options.fft_size = 8;  // not larger than 2 M
  EXPECT_FALSE(BlackmanTukeyFromAutocovariance(x, 30, options).ok());
  EXPECT_FALSE(BlackmanTukeyFromAutocovariance({}, 30, {}).ok());
}

TEST(ResolvedFftSizeTest, Default) {
  BlackmanTukeyOptions options;
  options.max_lag = 10;
  EXPECT_EQ(ResolvedFftSize(options), 512);
  options.max_lag = 480;
  EXPECT_EQ(ResolvedFftSize(options), 2048);
  options.fft_size = 64;
  EXPECT_EQ(ResolvedFftSize(options), 64);
}

TEST(LevinsonDurbinTest, ExactAr1) {
  // r(m) = 0.8^m: a1 = 0.8, a2 = 0, E = 1 - 0.64.
  const std::vector<double> r = {1, 0.8, 0.64};
  auto model = LevinsonDurbin(r, 2);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_NEAR(model->coefficients[0], 0.8, 1e-15);
  EXPECT_NEAR(model->coefficients[1], 0.0, 1e-15);
  EXPECT_NEAR(model->reflection[0], 0.8, 1e-15);
  EXPECT_NEAR(model->reflection[1], 0.0, 1e-15);
  EXPECT_NEAR(model->error_power, 0.36, 1e-15);
}

TEST(LevinsonDurbinTest, ExactAr2) {
  // Yule-Walker for a1 = 1.5, a2 = -0.75: rho1 = a1 / (1 - a2),
  // rho2 = a1 rho1 + a2.
  const double a1 = 1.5, a2 = -0.75;
  const double rho1 = a1 / (1 - a2), rho2 = a1 * rho1 + a2;
  const double rho3 = a1 * rho2 + a2 * rho1;
  const std::vector<double> r = {4, 4 * rho1, 4 * rho2, 4 * rho3};
  auto model = LevinsonDurbin(r, 3);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_NEAR(model->coefficients[0], a1, 1e-12);
  EXPECT_NEAR(model->coefficients[1], a2, 1e-12);
  EXPECT_NEAR(model->coefficients[2], 0, 1e-12);
  EXPECT_NEAR(model->reflection[1], a2, 1e-12);  // k_p = a_p
  EXPECT_NEAR(model->error_power, 4 * (1 - a1 * rho1 - a2 * rho2), 1e-12);
}

TEST(LevinsonDurbinTest, EstimatesAr2FromSamples) {
  const std::vector<double> x = Ar2Process(1.5, -0.75, 50000, 5);
  auto model = FitAr(x, 2);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_NEAR(model->coefficients[0], 1.5, 0.01);
  EXPECT_NEAR(model->coefficients[1], -0.75, 0.01);
  EXPECT_NEAR(model->error_power, 1.0, 0.03);
  // A higher order adds coefficients near 0.
  auto higher = FitAr(x, 6);
  ASSERT_TRUE(higher.ok());
  for (int k = 2; k < 6; ++k) EXPECT_NEAR(higher->coefficients[k], 0, 0.02);
}

TEST(LevinsonDurbinTest, PerfectlyPredictableStopsEarly) {
  // A sinusoid's autocorrelation cos(w m): x(n) = 2 cos(w) x(n-1) - x(n-2).
  const double w = 0.7;
  std::vector<double> r;
  for (int m = 0; m <= 5; ++m) r.push_back(std::cos(w * m));
  auto model = LevinsonDurbin(r, 5);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_NEAR(model->coefficients[0], 2 * std::cos(w), 1e-6);
  EXPECT_NEAR(model->coefficients[1], -1, 1e-6);
  EXPECT_NEAR(model->error_power, 0, 1e-12);
  for (double a : model->coefficients) EXPECT_TRUE(std::isfinite(a));
  auto psd = ArPsd(*model, 30);
  ASSERT_TRUE(psd.ok());
  for (double p : psd->power) EXPECT_TRUE(std::isfinite(p));
}

TEST(LevinsonDurbinTest, OrderZero) {
  const std::vector<double> r = {2.5};
  auto model = LevinsonDurbin(r, 0);
  ASSERT_TRUE(model.ok());
  EXPECT_TRUE(model->coefficients.empty());
  EXPECT_EQ(model->error_power, 2.5);
  auto psd = ArPsd(*model, 10, 16);
  ASSERT_TRUE(psd.ok());
  for (double p : psd->power) EXPECT_DOUBLE_EQ(p, 0.25);
}

TEST(LevinsonDurbinTest, BadInput) {
  const std::vector<double> r = {1, 0.5};
  EXPECT_EQ(LevinsonDurbin(r, -1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(LevinsonDurbin(r, 2).status().message(), HasSubstr("needs 3"));
  const std::vector<double> zero = {0, 0, 0};
  EXPECT_EQ(LevinsonDurbin(zero, 2).status().code(),
            absl::StatusCode::kFailedPrecondition);
  const std::vector<double> not_pd = {1, 2};
  EXPECT_THAT(LevinsonDurbin(not_pd, 1).status().message(),
              HasSubstr("not positive definite"));
  const std::vector<double> nan = {1, std::nan("")};
  EXPECT_FALSE(LevinsonDurbin(nan, 1).ok());
  const std::vector<double> constant(100, 3.0);
  EXPECT_EQ(FitAr(constant, 4).status().code(),
            absl::StatusCode::kFailedPrecondition);
  const std::vector<double> short_signal = {1, 2};
  EXPECT_FALSE(FitAr(short_signal, 2).ok());
  ArModel model;
  model.error_power = 1;
  EXPECT_FALSE(ArPsd(model, 0).ok());
  EXPECT_FALSE(ArPsd(model, 30, 100).ok());
  model.error_power = -1;
  EXPECT_FALSE(ArPsd(model, 30).ok());
}

TEST(ArPsdTest, Ar1HandFormula) {
  ArModel model;
  model.coefficients = {0.5};
  model.error_power = 2;
  auto psd = ArPsd(model, 4, 8);
  ASSERT_TRUE(psd.ok());
  // P = (E / fs) / (1 - 2 a cos w + a^2).
  for (int k = 0; k < psd->bins(); ++k) {
    const double w = 2 * M_PI * k / 8;
    EXPECT_NEAR(psd->power[k], 0.5 / (1.25 - std::cos(w)), 1e-14);
  }
}

TEST(ArPsdTest, AgreesWithBlackmanTukeyOnAr2) {
  const std::vector<double> x = Ar2Process(1.5, -0.75, 20000, 6);
  ArModel exact;
  exact.coefficients = {1.5, -0.75};
  exact.error_power = 1;
  auto truth = ArPsd(exact, 30, 1024);
  auto fitted = FitAr(x, 2);
  ASSERT_TRUE(fitted.ok());
  auto ar = ArPsd(*fitted, 30, 1024);
  BlackmanTukeyOptions options;
  options.max_lag = 100;
  options.fft_size = 1024;
  auto bt = BlackmanTukeyPsd(x, 30, options);
  ASSERT_TRUE(truth.ok() && ar.ok() && bt.ok());
  const double f_peak = PeakFrequency(*truth);
  EXPECT_GT(f_peak, 1.0);  // a resonance, not a low-pass
  EXPECT_NEAR(PeakFrequency(*ar), f_peak, 0.1);
  EXPECT_NEAR(PeakFrequency(*bt), f_peak, 0.2);
  // Levels agree within 1.5 dB at the peak.
  const int k = truth->PeakIndex();
  EXPECT_NEAR(10 * std::log10(bt->power[k] / truth->power[k]), 0, 1.5);
  EXPECT_NEAR(10 * std::log10(ar->power[k] / truth->power[k]), 0, 1.5);
}

Psd HandPsd(std::vector<double> power) {
  Psd psd;
  psd.sample_rate_hz = 2.0 * (power.size() - 1);
  for (size_t k = 0; k < power.size(); ++k) psd.frequency_hz.push_back(k);
  psd.power = std::move(power);
  return psd;
}

TEST(CutoffTest, InterpolatesInDecibels) {
  const Psd psd = HandPsd({1, 1e-1, 1e-3, 1e-5, 1e-6, 1e-7});
  // -40 dB lies halfway between bin 2 (-30 dB) and bin 3 (-50 dB).
  EXPECT_NEAR(*CutoffFrequency(psd, 40), 2.5, 1e-12);
  // Bin 3 is exactly -50 dB, which is not below: the crossing is at bin 3.
  EXPECT_NEAR(*CutoffFrequency(psd, 50), 3.0, 1e-9);
  EXPECT_NEAR(*CutoffFrequency(psd, 10), 1.0, 1e-12);
}

TEST(CutoffTest, PeakAwayFromZero) {
  const Psd psd = HandPsd({0.01, 1, 0.5, 1e-6, 1e-6});
  EXPECT_NEAR(*CutoffFrequency(psd, 40), 2 + (-3.0103 + 40) / (60 - 3.0103),
              1e-4);
}

TEST(CutoffTest, ContentThatComesBackCounts) {
  // Below -40 dB at bins 2 and 3, back above it at bin 4.
  const Psd psd = HandPsd({1, 1e-2, 1e-6, 1e-6, 1e-3, 1e-7});
  EXPECT_NEAR(*CutoffFrequency(psd, 40), 4.25, 1e-12);
}

TEST(CutoffTest, NotDefinedWhenContentReachesNyquist) {
  EXPECT_FALSE(CutoffFrequency(HandPsd({1, 0.5, 0.1}), 40).has_value());
  EXPECT_FALSE(CutoffFrequency(HandPsd({0, 0, 0}), 40).has_value());
  EXPECT_FALSE(CutoffFrequency(Psd{}, 40).has_value());
}

TEST(CutoffTest, ZeroPowerNextBin) {
  EXPECT_EQ(*CutoffFrequency(HandPsd({1, 1e-2, 0, 0}), 40), 2.0);
}

TEST(AveragePsdTest, MeanOfGrid) {
  auto mean = AveragePsd({HandPsd({1, 2, 3}), HandPsd({3, 4, 5})});
  ASSERT_TRUE(mean.ok());
  EXPECT_EQ(mean->power, (std::vector<double>{2, 3, 4}));
  EXPECT_EQ(mean->frequency_hz, (std::vector<double>{0, 1, 2}));
  EXPECT_FALSE(AveragePsd({}).ok());
  EXPECT_THAT(
      AveragePsd({HandPsd({1, 2, 3}), HandPsd({1, 2})}).status().message(),
      HasSubstr("PSD 1 has 2 bins"));
}

TEST(CutoffTest, GaussianSpectrumOfTheDanceModel) {
  // rho(m) = exp(-alpha m^2) with the seed's dance alpha = 0.015 at 30 Hz:
  // the spectrum falls X dB at w = sqrt(4 alpha X ln(10) / 10), i.e. 3.55 Hz
  // for 40 dB and 3.97 Hz for 50 dB.
  const double alpha = 0.015, fs = 30;
  // With 8 s of lags the Parzen window's leakage is below -55 dB from 4 Hz
  // on (with 4 s the 50 dB point of the exact autocovariance moves to
  // 4.26 Hz). The record must be long too: the leakage of the data's own
  // rectangular window falls as 1 / N (30000 samples give 4.44 Hz).
  const std::vector<double> x = GaussianCorrelated(alpha, 100000, 21);
  BlackmanTukeyOptions options;
  options.max_lag = 240;
  auto psd = BlackmanTukeyPsd(x, fs, options);
  ASSERT_TRUE(psd.ok());
  for (double db : {40.0, 50.0}) {
    const double expected =
        std::sqrt(4 * alpha * db * std::log(10.0) / 10) / (2 * M_PI) * fs;
    auto cutoff = CutoffFrequency(*psd, db);
    ASSERT_TRUE(cutoff.has_value()) << db;
    EXPECT_NEAR(*cutoff, expected, 0.15) << db << " dB";
  }
}

TEST(ShortTermPsdTest, FollowsAChangingFrequency) {
  const double fs = 30;
  std::vector<double> x(600);
  for (int n = 0; n < 600; ++n) {
    const double f = n < 300 ? 2.0 : 6.0;
    x[n] = std::sin(2 * M_PI * f * n / fs);
  }
  BlackmanTukeyOptions options;
  options.max_lag = 200;  // limited to 59 per 60-frame segment
  auto st = ShortTermPsd(x, fs, 60, options);
  ASSERT_TRUE(st.ok()) << st.status();
  ASSERT_EQ(st->segments.size(), 10u);
  EXPECT_DOUBLE_EQ(st->segment_duration_s, 2.0);
  EXPECT_DOUBLE_EQ(st->segment_start_s[3], 6.0);
  EXPECT_NEAR(PeakFrequency(st->segments[1]), 2.0, 0.1);
  EXPECT_NEAR(PeakFrequency(st->segments[8]), 6.0, 0.1);
  for (const Psd& p : st->segments) EXPECT_EQ(p.bins(), 513);
}

TEST(ShortTermPsdTest, BadInput) {
  const std::vector<double> x(100, 1.0);
  EXPECT_FALSE(ShortTermPsd(x, 30, 1, {}).ok());
  EXPECT_THAT(ShortTermPsd(x, 30, 101, {}).status().message(),
              HasSubstr("101 frames"));
  EXPECT_FALSE(ShortTermPsd(x, -1, 10, {}).ok());
  auto partial = ShortTermPsd(x, 30, 30, {});
  ASSERT_TRUE(partial.ok());
  EXPECT_EQ(partial->segments.size(), 3u);  // the last 10 frames are dropped
}

}  // namespace
}  // namespace mocast::metrics
