#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <vector>

#include "codec/integer_coder_shared.h"
#include "codec/integer_decoder.h"
#include "codec/integer_encoder.h"
#include "codec/range_decoder.h"
#include "codec/range_encoder.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::codec {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

// n samples of round(Laplace(0, b)), from a fixed seed.
std::vector<int32_t> LaplaceSamples(double b, int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int32_t> out(n);
  for (int32_t& v : out) {
    // 53 random bits -> u in (0, 1).
    const double u =
        (static_cast<double>(rng() >> 11) + 0.5) / 9007199254740992.0;
    const double x = -b * std::log(u);
    v = static_cast<int32_t>(std::lround((rng() & 1) ? x : -x));
  }
  return out;
}

// Empirical entropy of the samples, in bits per sample.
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
                               const std::vector<int>& selectors = {}) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  IntegerContext ctx;
  for (size_t i = 0; i < values.size(); ++i) {
    EncodeInteger(enc, ctx, selectors.empty() ? 0 : selectors[i], values[i]);
  }
  enc.Finish();
  return out;
}

std::vector<int32_t> DecodeAll(absl::Span<const uint8_t> bytes, size_t n,
                               const std::vector<int>& selectors,
                               absl::Status* status) {
  RangeDecoder dec(bytes);
  IntegerContext ctx;
  std::vector<int32_t> values(n);
  for (size_t i = 0; i < n; ++i) {
    values[i] = DecodeInteger(dec, ctx, selectors.empty() ? 0 : selectors[i]);
  }
  *status = dec.status();
  return values;
}

void ExpectRoundTrip(const std::vector<int32_t>& values,
                     const std::vector<int>& selectors = {}) {
  const std::vector<uint8_t> bytes = EncodeAll(values, selectors);
  absl::Status status;
  EXPECT_EQ(DecodeAll(bytes, values.size(), selectors, &status), values);
  EXPECT_TRUE(status.ok()) << status;
}

TEST(IntegerCoderTest, FirstValuesByHand) {
  // A zero with fresh models is one bit 0 at p0 ~ 1/2: nothing to write.
  EXPECT_THAT(EncodeAll({0}), IsEmpty());
  // 1: zero flag 1 (low 0x80003FFF, range 0x7FFFC000), sign 0 (range
  // 0x40003FFF), class 0 (range 0x20004000): shortest value 0x81000000.
  EXPECT_THAT(EncodeAll({1}), ElementsAre(0x81));
}

TEST(IntegerCoderTest, EdgeValuesRoundTrip) {
  const int32_t big = 1 << 30;
  std::vector<int32_t> values = {0,
                                 1,
                                 -1,
                                 2,
                                 -2,
                                 3,
                                 -3,
                                 4,
                                 -4,
                                 7,
                                 8,
                                 big,
                                 -big,
                                 big - 1,
                                 1 - big,
                                 big + 1,
                                 -big - 1,
                                 std::numeric_limits<int32_t>::max(),
                                 -std::numeric_limits<int32_t>::max(),
                                 0};
  for (int shift = 0; shift < 31; ++shift) {
    values.push_back(int32_t{1} << shift);
    values.push_back(-(int32_t{1} << shift));
    values.push_back((int32_t{1} << shift) + 1);
  }
  ExpectRoundTrip(values);
  // The same under every selector.
  for (int s = 0; s < kIntegerSelectors; ++s) {
    ExpectRoundTrip(values, std::vector<int>(values.size(), s));
  }
}

TEST(IntegerCoderTest, Int32MinIsClampedToTheRange) {
  const std::vector<uint8_t> bytes =
      EncodeAll({std::numeric_limits<int32_t>::min(), 5});
  absl::Status status;
  EXPECT_THAT(DecodeAll(bytes, 2, {}, &status),
              ElementsAre(-std::numeric_limits<int32_t>::max(), 5));
  EXPECT_TRUE(status.ok());
}

TEST(IntegerCoderTest, OutOfRangeSelectorsAreClamped) {
  const std::vector<int32_t> values = {3, -4, 0, 9};
  const std::vector<uint8_t> wild = EncodeAll(values, {-5, 100, 7, 0});
  const std::vector<uint8_t> tame = EncodeAll(values, {0, 7, 7, 0});
  EXPECT_EQ(wild, tame);
  absl::Status status;
  EXPECT_EQ(DecodeAll(wild, 4, {-1, 8, 1000, 0}, &status), values);
}

TEST(IntegerCoderTest, RandomValuesAndSelectorsRoundTrip) {
  std::mt19937 rng(5);
  std::vector<int32_t> values;
  std::vector<int> selectors;
  for (int i = 0; i < 20000; ++i) {
    const int bits = rng() % 32;
    const int32_t magnitude =
        static_cast<int32_t>(rng() & ((uint64_t{1} << bits) - 1) & 0x7FFFFFFF);
    values.push_back((rng() & 1) ? magnitude : -magnitude);
    selectors.push_back(rng() % kIntegerSelectors);
  }
  ExpectRoundTrip(values, selectors);
}

TEST(IntegerCoderTest, LongRunsOfZerosAreAlmostFree) {
  std::vector<int32_t> values(100000, 0);
  const std::vector<uint8_t> bytes = EncodeAll(values);
  EXPECT_LT(bytes.size(), 40u);
  absl::Status status;
  EXPECT_EQ(DecodeAll(bytes, values.size(), {}, &status), values);
  EXPECT_TRUE(status.ok());
  // A run broken by a single large value.
  values[50000] = -123456;
  ExpectRoundTrip(values);
}

TEST(IntegerCoderTest, EncodingIsDeterministic) {
  const std::vector<int32_t> values = LaplaceSamples(3.0, 10000, 8);
  EXPECT_EQ(EncodeAll(values), EncodeAll(values));
}

TEST(IntegerCoderTest, GoldenStream) {
  const std::vector<uint8_t> bytes =
      EncodeAll({0, 1, -1, 2, 0, 0, -7, 300, 1 << 30, 0, 3});
  EXPECT_THAT(bytes, ElementsAre(0x67, 0x95, 0xA9, 0xAD, 0x93, 0x80, 0x75, 0xDF,
                                 0x61, 0xC5, 0x29, 0xED, 0x19));
}

// Coding cost against the empirical entropy of i.i.d. discretised Laplacian
// samples; within 3% or, for tiny entropies, within 0.02 bit/sample.
class IntegerCoderEntropyTest : public ::testing::TestWithParam<double> {};

TEST_P(IntegerCoderEntropyTest, CloseToTheEntropy) {
  const double b = GetParam();
  const int n = 100000;
  const std::vector<int32_t> values = LaplaceSamples(b, n, 1234);
  const std::vector<uint8_t> bytes = EncodeAll(values);
  const double bits = 8.0 * bytes.size() / n;
  const double entropy = EmpiricalEntropy(values);
  std::printf("  scale %6.1f: %.4f bits/sample, entropy %.4f (+%.2f%%)\n", b,
              bits, entropy, 100.0 * (bits / entropy - 1.0));
  EXPECT_LT(bits, std::max(entropy * 1.03, entropy + 0.02));
  absl::Status status;
  EXPECT_EQ(DecodeAll(bytes, n, {}, &status), values);
  EXPECT_TRUE(status.ok());
}

INSTANTIATE_TEST_SUITE_P(Scales, IntegerCoderEntropyTest,
                         ::testing::Values(0.3, 1.0, 4.0, 30.0, 300.0));

TEST(IntegerCoderTest, SelectorsSeparateStatistics) {
  // Two interleaved sources, scale 0.3 and 30: with the source as selector
  // the cost approaches the mean of the two entropies.
  const int n = 50000;
  const std::vector<int32_t> small = LaplaceSamples(0.3, n, 1);
  const std::vector<int32_t> large = LaplaceSamples(30.0, n, 2);
  std::vector<int32_t> values;
  std::vector<int> selectors;
  for (int i = 0; i < n; ++i) {
    values.push_back(small[i]);
    selectors.push_back(0);
    values.push_back(large[i]);
    selectors.push_back(5);
  }
  const double with = 8.0 * EncodeAll(values, selectors).size() / (2 * n);
  const double without = 8.0 * EncodeAll(values).size() / (2 * n);
  const double conditional =
      (EmpiricalEntropy(small) + EmpiricalEntropy(large)) / 2;
  std::printf(
      "  mixed: %.4f bits with selectors, %.4f without, "
      "conditional entropy %.4f\n",
      with, without, conditional);
  EXPECT_LT(with, conditional * 1.03);
  EXPECT_GT(without, with + 0.1);
  ExpectRoundTrip(values, selectors);
}

TEST(IntegerCoderTest, EstimateMatchesTheCodedSize) {
  const std::vector<int32_t> values = LaplaceSamples(4.0, 20000, 77);
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  IntegerContext ctx;
  double estimate = 0;
  for (int32_t v : values) {
    const IntegerContext before = ctx;
    estimate += EstimateIntegerBits(ctx, 0, v);
    EXPECT_EQ(ctx, before);  // estimating changes nothing
    EncodeInteger(enc, ctx, 0, v);
  }
  const double actual = 8.0 * enc.Finish();
  EXPECT_NEAR(estimate, actual, actual * 0.005);
  // Single values: a zero in a context that saw only zeros is nearly free,
  // a huge value costs at least its bits.
  IntegerContext zeros;
  for (int i = 0; i < 1000; ++i) zeros.selectors[0].zero.Update(0);
  EXPECT_LT(EstimateIntegerBits(zeros, 0, 0), 0.01);
  EXPECT_GT(EstimateIntegerBits(zeros, 0, 1 << 30), 30.0);
}

TEST(IntegerCoderTest, ResetRestoresTheInitialState) {
  IntegerContext ctx;
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  for (int32_t v : LaplaceSamples(2.0, 100, 3)) EncodeInteger(enc, ctx, 2, v);
  EXPECT_NE(ctx, IntegerContext());
  ctx.Reset();
  EXPECT_EQ(ctx, IntegerContext());
}

TEST(IntegerCoderTest, MagnitudeBucket) {
  EXPECT_EQ(IntegerMagnitudeBucket(0), 0);
  EXPECT_EQ(IntegerMagnitudeBucket(1), 1);
  EXPECT_EQ(IntegerMagnitudeBucket(2), 2);
  EXPECT_EQ(IntegerMagnitudeBucket(3), 2);
  EXPECT_EQ(IntegerMagnitudeBucket(4), 3);
  EXPECT_EQ(IntegerMagnitudeBucket(63), 6);
  EXPECT_EQ(IntegerMagnitudeBucket(64), 7);
  EXPECT_EQ(IntegerMagnitudeBucket(0xFFFFFFFFu), 7);
  EXPECT_EQ(IntegerMagnitude(-5), 5u);
  EXPECT_EQ(IntegerMagnitude(std::numeric_limits<int32_t>::min()), 0x7FFFFFFFu);
}

TEST(IntegerCoderTest, TruncatedAndCorruptInputNeverCrashes) {
  const std::vector<int32_t> values = LaplaceSamples(20.0, 5000, 4);
  const std::vector<uint8_t> bytes = EncodeAll(values);
  std::mt19937 rng(9);
  int flagged_truncations = 0;
  for (int trial = 0; trial < 100; ++trial) {
    // Truncated.
    const size_t keep = rng() % bytes.size();
    absl::Status status;
    const std::vector<int32_t> got = DecodeAll(
        absl::MakeConstSpan(bytes).first(keep), values.size(), {}, &status);
    flagged_truncations += !status.ok();
    for (int32_t v : got) {
      EXPECT_GE(v, -std::numeric_limits<int32_t>::max());
    }
    // One flipped byte.
    std::vector<uint8_t> flipped = bytes;
    flipped[rng() % flipped.size()] ^= static_cast<uint8_t>(1 + rng() % 255);
    DecodeAll(flipped, values.size(), {}, &status);
    // Random bytes: any values may come out (zeros past the end decode as
    // a cheap run of zeros, so this is not always flagged), but in range.
    std::vector<uint8_t> garbage(rng() % 256);
    for (uint8_t& b : garbage) b = static_cast<uint8_t>(rng());
    std::vector<int> selectors(10000);
    for (int& s : selectors) s = rng() % 12 - 2;
    for (int32_t v : DecodeAll(garbage, 10000, selectors, &status)) {
      EXPECT_GE(v, -std::numeric_limits<int32_t>::max());
    }
  }
  EXPECT_EQ(flagged_truncations, 100);
}

std::vector<uint8_t> EncodeAllWide(const std::vector<int32_t>& values) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  WideIntegerContext ctx;
  for (size_t i = 0; i < values.size(); ++i) {
    EncodeWideInteger(enc, ctx, static_cast<int>(i % 11) - 1, values[i]);
  }
  enc.Finish();
  return out;
}

std::vector<int32_t> DecodeAllWide(absl::Span<const uint8_t> bytes, size_t n,
                                   absl::Status* status) {
  RangeDecoder dec(bytes);
  WideIntegerContext ctx;
  std::vector<int32_t> values(n);
  for (size_t i = 0; i < n; ++i) {
    values[i] = DecodeWideInteger(dec, ctx, static_cast<int>(i % 11) - 1);
  }
  *status = dec.status();
  return values;
}

TEST(WideIntegerCoderTest, EdgeAndLaplaceValuesRoundTrip) {
  std::vector<int32_t> values = {0,
                                 1,
                                 -1,
                                 2,
                                 -3,
                                 4,
                                 -7,
                                 8,
                                 std::numeric_limits<int32_t>::max(),
                                 -std::numeric_limits<int32_t>::max(),
                                 0};
  for (int shift = 0; shift < 31; ++shift) {
    values.push_back(int32_t{1} << shift);
    values.push_back(-((int32_t{1} << shift) + 1));
  }
  for (double b : {0.3, 40.0, 3e5}) {
    const std::vector<int32_t> l = LaplaceSamples(b, 3000, 7);
    values.insert(values.end(), l.begin(), l.end());
  }
  const std::vector<uint8_t> bytes = EncodeAllWide(values);
  absl::Status status;
  EXPECT_EQ(DecodeAllWide(bytes, values.size(), &status), values);
  EXPECT_TRUE(status.ok()) << status;
}

// Large magnitudes (the lossless mode's float differences) cost no more than
// with the unary classes, and wide integers decode with fewer decisions.
TEST(WideIntegerCoderTest, AsGoodAsUnaryClassesOnLargeValues) {
  const std::vector<int32_t> values = LaplaceSamples(2e4, 20000, 3);
  const size_t wide = EncodeAllWide(values).size();
  std::vector<int> selectors(values.size());
  for (size_t i = 0; i < selectors.size(); ++i) {
    selectors[i] = static_cast<int>(i % 11) - 1;
  }
  const size_t unary = EncodeAll(values, selectors).size();
  EXPECT_LE(wide, unary * 1.005) << wide << " vs " << unary;
}

TEST(WideIntegerCoderTest, TruncatedAndCorruptInputNeverCrashes) {
  const std::vector<int32_t> values = LaplaceSamples(5e3, 3000, 5);
  const std::vector<uint8_t> bytes = EncodeAllWide(values);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    absl::Status status;
    const size_t keep = rng() % bytes.size();
    DecodeAllWide(absl::MakeConstSpan(bytes).first(keep), values.size(),
                  &status);
    EXPECT_FALSE(status.ok());
    std::vector<uint8_t> garbage(rng() % 256);
    for (uint8_t& b : garbage) b = static_cast<uint8_t>(rng());
    for (int32_t v : DecodeAllWide(garbage, 5000, &status)) {
      EXPECT_GE(v, -std::numeric_limits<int32_t>::max());
    }
  }
}

// Thread CPU time in seconds (not wall time: the machine may be shared).
double CpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

TEST(IntegerCoderTest, DecodeThroughput) {
  // No timing assertion: prints the speed (best of 3, CPU time) for the
  // report. Selector: magnitude bucket of the previous value.
  for (double b : {0.5, 1.0, 4.0}) {
    const int n = 1000000;
    const std::vector<int32_t> values = LaplaceSamples(b, n, 6);
    std::vector<uint8_t> out;
    std::vector<int32_t> decoded(n);
    double best_enc = 1e9, best_dec = 1e9;
    for (int rep = 0; rep < 3; ++rep) {
      out.clear();
      const double t0 = CpuSeconds();
      {
        RangeEncoder enc(&out);
        IntegerContext ctx;
        int selector = 0;
        for (int i = 0; i < n; ++i) {
          EncodeInteger(enc, ctx, selector, values[i]);
          selector = IntegerMagnitudeBucket(IntegerMagnitude(values[i]));
        }
        enc.Finish();
      }
      const double t1 = CpuSeconds();
      {
        RangeDecoder dec(out);
        IntegerContext ctx;
        int selector = 0;
        for (int i = 0; i < n; ++i) {
          decoded[i] = DecodeInteger(dec, ctx, selector);
          selector = IntegerMagnitudeBucket(IntegerMagnitude(decoded[i]));
        }
        EXPECT_TRUE(dec.ok());
      }
      const double t2 = CpuSeconds();
      best_enc = std::min(best_enc, t1 - t0);
      best_dec = std::min(best_dec, t2 - t1);
    }
    EXPECT_EQ(decoded, values);
    std::printf(
        "  scale %.1f, %d values, %.3f bits/value: encode %.1f M/s, "
        "decode %.1f M/s\n",
        b, n, 8.0 * out.size() / n, n / best_enc / 1e6, n / best_dec / 1e6);
  }
}

}  // namespace
}  // namespace mocast::codec
