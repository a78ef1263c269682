#include "codec/laplace_model.h"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <vector>

#include "codec/range_decoder.h"
#include "codec/range_encoder.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::codec {
namespace {

std::vector<int32_t> LaplaceSamples(double b, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int32_t> out(n);
  for (int32_t& v : out) {
    const double u =
        (static_cast<double>(rng() >> 11) + 0.5) / 9007199254740992.0;
    const double x = -b * std::log(u);
    v = static_cast<int32_t>(std::lround((rng() & 1) ? x : -x));
  }
  return out;
}

double EmpiricalEntropy(const std::vector<int32_t>& v) {
  std::map<int32_t, int> counts;
  for (int32_t x : v) ++counts[x];
  double h = 0;
  for (const auto& [value, count] : counts) {
    const double p = static_cast<double>(count) / v.size();
    h -= p * std::log2(p);
  }
  return h;
}

std::vector<uint8_t> EncodeAll(const std::vector<int32_t>& values,
                               LaplaceModel::Options options = {}) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  LaplaceModel model(options);
  for (int32_t v : values) model.Encode(enc, v);
  enc.Finish();
  return out;
}

std::vector<int32_t> DecodeAll(absl::Span<const uint8_t> bytes, size_t n,
                               absl::Status* status,
                               LaplaceModel::Options options = {}) {
  RangeDecoder dec(bytes);
  LaplaceModel model(options);
  std::vector<int32_t> values(n);
  for (int32_t& v : values) v = model.Decode(dec);
  *status = dec.status();
  return values;
}

TEST(LaplaceTableTest, ScalesAreExactPowersOfTheSixthRootOfTwo) {
  EXPECT_EQ(GetLaplaceTable(0).scale, 1.0 / 32);
  EXPECT_EQ(GetLaplaceTable(30).scale, 1.0);
  EXPECT_EQ(GetLaplaceTable(36).scale, 2.0);
  EXPECT_EQ(GetLaplaceTable(33).scale, std::sqrt(2.0));
  EXPECT_NEAR(GetLaplaceTable(kLaplaceScaleCount - 1).scale,
              std::pow(2.0, 65.0 / 6), 1e-9);
  // Out-of-range indices clamp.
  EXPECT_EQ(GetLaplaceTable(-4).scale, GetLaplaceTable(0).scale);
  EXPECT_EQ(GetLaplaceTable(1000).scale,
            GetLaplaceTable(kLaplaceScaleCount - 1).scale);
}

TEST(LaplaceTableTest, EveryTableIsAValidSymmetricDistribution) {
  for (int j = 0; j < kLaplaceScaleCount; ++j) {
    const LaplaceTable& t = GetLaplaceTable(j);
    SCOPED_TRACE(j);
    ASSERT_GE(t.max_direct, 1);
    ASSERT_LE(t.max_direct, kLaplaceMaxDirect);
    ASSERT_EQ(t.cum.size(), static_cast<size_t>(2 * t.max_direct + 4));
    EXPECT_EQ(t.cum.front(), 0u);
    EXPECT_EQ(t.cum.back(), 1u << kLaplaceTotalBits);
    const size_t n = t.cum.size() - 1;
    for (size_t s = 0; s < n; ++s) {
      ASSERT_GT(t.cum[s + 1], t.cum[s]) << "symbol " << s;  // freq >= 1
      const uint32_t freq = t.cum[s + 1] - t.cum[s];
      const uint32_t mirror = t.cum[n - s] - t.cum[n - 1 - s];
      EXPECT_EQ(freq, mirror) << "symbol " << s;
    }
    // Frequencies do not increase away from zero (the escapes aside).
    for (int k = 1; k <= t.max_direct; ++k) {
      const size_t s = t.max_direct + 1 + k;
      EXPECT_LE(t.cum[s + 1] - t.cum[s], t.cum[s] - t.cum[s - 1]) << k;
    }
    if (j > 0) {
      // Strictly increasing once the means are resolved by the Q16 units.
      EXPECT_GE(t.mean_q16, GetLaplaceTable(j - 1).mean_q16);
      if (GetLaplaceTable(j - 1).mean_q16 > 0) {
        EXPECT_GT(t.mean_q16, GetLaplaceTable(j - 1).mean_q16);
      }
      EXPECT_GE(t.max_direct, GetLaplaceTable(j - 1).max_direct);
    }
  }
}

TEST(LaplaceTableTest, UnitScaleByHand) {
  // b = 1: P(0) = 1 - e^-0.5 = 0.393469, P(1) = e^-0.5 (1 - e^-1) / 2 =
  // 0.191700; times 2^16: 25786.6 and 12563.3.
  const LaplaceTable& t = GetLaplaceTable(30);
  const size_t zero = t.max_direct + 1;
  EXPECT_NEAR(t.cum[zero + 1] - t.cum[zero], 25786.6, 1.0);
  EXPECT_NEAR(t.cum[zero + 2] - t.cum[zero + 1], 12563.3, 1.0);
  // Expected |k| = e^-0.5 / (1 - e^-1) = 0.959517.
  EXPECT_NEAR(t.mean_q16 / 65536.0, 0.959517, 1e-5);
  // The ideal frequency of k drops below 1 past k = ln(12563.3) + 1 = 10.4.
  EXPECT_EQ(t.max_direct, 10);
  EXPECT_EQ(t.escape_order, 0);
  EXPECT_EQ(GetLaplaceTable(36).escape_order, 1);
  EXPECT_EQ(GetLaplaceTable(95).escape_order, 10);
}

// A fingerprint of all tables, checked in: a platform (or compiler flag)
// that builds different tables would decode garbage; this test catches it.
TEST(LaplaceTableTest, TablesAreBitExact) {
  uint64_t hash = 1469598103934665603ull;  // FNV-1a over all cum entries
  size_t entries = 0;
  for (int j = 0; j < kLaplaceScaleCount; ++j) {
    const LaplaceTable& t = GetLaplaceTable(j);
    for (uint32_t c : t.cum) {
      hash = (hash ^ c) * 1099511628211ull;
      ++entries;
    }
    hash = (hash ^ t.mean_q16) * 1099511628211ull;
  }
  std::printf("  %zu table entries (%zu KiB)\n", entries, entries * 4 / 1024);
  EXPECT_EQ(hash, 18174835789142977001ull);
}

TEST(LaplaceTableTest, MeanSelectsTheNearestScale) {
  EXPECT_EQ(LaplaceScaleIndexForMean(0), 0);
  EXPECT_EQ(LaplaceScaleIndexForMean(std::numeric_limits<uint64_t>::max()),
            kLaplaceScaleCount - 1);
  for (int j = 0; j < kLaplaceScaleCount; ++j) {
    const uint64_t mean = GetLaplaceTable(j).mean_q16;
    if (j > 0 && mean == GetLaplaceTable(j - 1).mean_q16) continue;
    EXPECT_EQ(LaplaceScaleIndexForMean(mean), j) << j;
  }
  // A mean of 4 (in the continuum limit the mean is the scale) picks b ~ 4.
  const int j4 = LaplaceScaleIndexForMean(4 << 16);
  EXPECT_NEAR(GetLaplaceTable(j4).scale, 4.0, 4.0 * 0.07);
}

TEST(LaplaceModelTest, EdgeValuesRoundTrip) {
  std::vector<int32_t> values = {0, 1, -1, 2, -2, 0, 0, 0};
  for (int shift = 0; shift < 31; ++shift) {
    values.push_back(int32_t{1} << shift);
    values.push_back(-(int32_t{1} << shift));
    values.push_back(0);
  }
  values.push_back(std::numeric_limits<int32_t>::max());
  values.push_back(-std::numeric_limits<int32_t>::max());
  values.push_back(1 << 30);
  values.push_back(-(1 << 30));
  for (int i = 0; i < 500; ++i) values.push_back(0);  // down to the floor
  values.push_back(std::numeric_limits<int32_t>::max());
  values.push_back(3);
  const std::vector<uint8_t> bytes = EncodeAll(values);
  absl::Status status;
  EXPECT_EQ(DecodeAll(bytes, values.size(), &status), values);
  EXPECT_TRUE(status.ok()) << status;
}

TEST(LaplaceModelTest, Int32MinIsClamped) {
  const std::vector<uint8_t> bytes =
      EncodeAll({std::numeric_limits<int32_t>::min(), 7});
  absl::Status status;
  EXPECT_THAT(DecodeAll(bytes, 2, &status),
              ::testing::ElementsAre(-std::numeric_limits<int32_t>::max(), 7));
}

TEST(LaplaceModelTest, RunningMeanByHand) {
  LaplaceModel model;  // prior mean 1.0 as one observation
  EXPECT_EQ(model.mean_q16(), 65536u);
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  model.Encode(enc, -5);  // rate 1/2: (1 + 5) / 2 = 3
  EXPECT_EQ(model.mean_q16(), 3u << 16);
  model.Encode(enc, 0);  // rate 1/2 (2 observations): 1.5
  EXPECT_EQ(model.mean_q16(), 98304u);
  model.Encode(enc, 7);  // rate 1/4: 1.5 + 5.5 / 4 = 2.875
  EXPECT_EQ(model.mean_q16(), 188416u);
  model.Reset();
  EXPECT_EQ(model.mean_q16(), 65536u);
  LaplaceModel::Options options;
  options.initial_mean = 10.0;
  EXPECT_EQ(LaplaceModel(options).mean_q16(), 10u << 16);
  options.initial_mean = -3.0;  // nonsense clamps to the floor
  EXPECT_EQ(LaplaceModel(options).mean_q16(), 0u);
}

TEST(LaplaceModelTest, ScaleTracksTheData) {
  LaplaceModel model;
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  for (int32_t v : LaplaceSamples(40.0, 3000, 5)) model.Encode(enc, v);
  EXPECT_GT(model.scale(), 25.0);
  EXPECT_LT(model.scale(), 60.0);
  for (int i = 0; i < 2000; ++i) model.Encode(enc, 0);
  EXPECT_EQ(model.scale_index(), 0);  // the floor
}

class LaplaceEntropyTest : public ::testing::TestWithParam<double> {};

TEST_P(LaplaceEntropyTest, CloseToTheEntropy) {
  const double b = GetParam();
  const int n = 100000;
  const std::vector<int32_t> values = LaplaceSamples(b, n, 4321);
  // The stationary case: a slowly forgetting mean.
  LaplaceModel::Options options;
  options.adaptation_shift = 10;
  const std::vector<uint8_t> bytes = EncodeAll(values, options);
  const std::vector<uint8_t> fast = EncodeAll(values);  // default shift 4
  const double bits = 8.0 * bytes.size() / n;
  const double fast_bits = 8.0 * fast.size() / n;
  const double entropy = EmpiricalEntropy(values);
  std::printf(
      "  scale %6.1f: %.4f bits/sample (shift 10), %.4f (shift 4), "
      "entropy %.4f (+%.2f%%, +%.2f%%)\n",
      b, bits, fast_bits, entropy, 100.0 * (bits / entropy - 1.0),
      100.0 * (fast_bits / entropy - 1.0));
  EXPECT_LT(bits, std::max(entropy * 1.03, entropy + 0.02));
  EXPECT_LT(fast_bits, std::max(entropy * 1.08, entropy + 0.05));
  absl::Status status;
  EXPECT_EQ(DecodeAll(bytes, n, &status, options), values);
  EXPECT_TRUE(status.ok()) << status;
}

INSTANTIATE_TEST_SUITE_P(Scales, LaplaceEntropyTest,
                         ::testing::Values(0.3, 1.0, 4.0, 30.0, 300.0));

TEST(LaplaceModelTest, EstimateMatchesTheCodedSize) {
  const std::vector<int32_t> values = LaplaceSamples(6.0, 20000, 8);
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  LaplaceModel model;
  double estimate = 0;
  for (int32_t v : values) {
    estimate += model.EstimateBits(v);
    model.Encode(enc, v);
  }
  const double actual = 8.0 * enc.Finish();
  EXPECT_NEAR(estimate, actual, actual * 0.005);
}

TEST(LaplaceModelTest, EncodingIsDeterministic) {
  const std::vector<int32_t> values = LaplaceSamples(12.0, 5000, 2);
  EXPECT_EQ(EncodeAll(values), EncodeAll(values));
}

TEST(LaplaceModelTest, CorruptInputNeverCrashes) {
  const std::vector<int32_t> values = LaplaceSamples(50.0, 3000, 3);
  const std::vector<uint8_t> bytes = EncodeAll(values);
  std::mt19937 rng(4);
  int truncations_flagged = 0;
  for (int trial = 0; trial < 100; ++trial) {
    absl::Status status;
    DecodeAll(absl::MakeConstSpan(bytes).first(rng() % bytes.size()),
              values.size(), &status);
    truncations_flagged += !status.ok();
    std::vector<uint8_t> garbage(rng() % 512);
    for (uint8_t& b : garbage) b = static_cast<uint8_t>(rng());
    for (int32_t v : DecodeAll(garbage, 5000, &status)) {
      EXPECT_GE(v, -std::numeric_limits<int32_t>::max());
    }
  }
  EXPECT_EQ(truncations_flagged, 100);
}

}  // namespace
}  // namespace mocast::codec
