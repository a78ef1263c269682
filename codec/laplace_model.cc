// The tables must come out identical on every platform: this file uses only
// IEEE-754 double +, -, *, / and sqrt (correctly rounded everywhere) and is
// compiled with -ffp-contract=off (see codec/CMakeLists.txt) so no
// multiply-add is fused; the pragma says the same to clang.
#ifdef __clang__
#pragma STDC FP_CONTRACT OFF
#endif

#include "codec/laplace_model.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <vector>

#include "codec/integer_coder_shared.h"
#include "codec/range_decoder.h"
#include "codec/range_encoder.h"

namespace mocast::codec {
namespace {

constexpr uint32_t kTotal = 1u << kLaplaceTotalBits;
constexpr int kMaxEscapePrefix = 32;

// exp(x) for x <= 0 from basic operations only: halve x until it is tiny
// (exact), sum the Taylor series, square back.
double DeterministicExp(double x) {
  int halvings = 0;
  while (x < -1.0 / 1024) {
    x *= 0.5;
    ++halvings;
  }
  double e =
      1.0 +
      x * (1.0 + x * (1.0 / 2 + x * (1.0 / 6 + x * (1.0 / 24 + x / 120))));
  for (; halvings > 0; --halvings) e *= e;
  return e;
}

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// b_j = 2^((j - 30) / 6), exactly: a power of two times a sixth root.
double ScaleForIndex(int j) {
  static constexpr double kSixthRoots[6] = {
      1.0,
      1.1224620483093729814,  // 2^(1/6)
      1.2599210498948731648,  // 2^(2/6)
      1.4142135623730950488,  // 2^(3/6)
      1.5874010519681994748,  // 2^(4/6)
      1.7817974362806786095,  // 2^(5/6)
  };
  const int e = j - 30;
  const int whole = FloorDiv(e, 6);
  return std::ldexp(kSixthRoots[e - 6 * whole], whole);
}

// Integer frequencies >= 1 for one half of a symmetric alphabet: entry 0 is
// the zero symbol (counted once), entries 1.. the symbols of one side
// (counted twice, once per sign). The counted sum is kTotal. Floors first,
// then the missing units by largest remainder (ties to the lower index; an
// odd unit goes to the zero symbol); an excess from the floors of 1 is taken
// from the largest frequencies.
std::vector<uint32_t> QuantizeHalf(const std::vector<double>& ideal) {
  const size_t n = ideal.size();
  auto weight = [](size_t i) { return i == 0 ? 1 : 2; };
  std::vector<uint32_t> freq(n);
  int64_t sum = 0;
  for (size_t i = 0; i < n; ++i) {
    freq[i] = std::max<uint32_t>(
        1, static_cast<uint32_t>(std::min(ideal[i], double{kTotal})));
    sum += weight(i) * int64_t{freq[i]};
  }
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const double ra = ideal[a] - freq[a];
    const double rb = ideal[b] - freq[b];
    return ra != rb ? ra > rb : a < b;
  });
  for (size_t next = 0; sum < kTotal;) {
    const size_t i = (kTotal - sum) % 2 == 1 ? 0 : order[next++ % n];
    ++freq[i];
    sum += weight(i);
  }
  while (sum > kTotal) {
    size_t i = 0;
    if ((sum - kTotal) % 2 == 0) {
      for (size_t k = 1; k < n; ++k) {
        if (freq[k] > freq[i]) i = k;
      }
    }
    // The zero symbol has the largest ideal frequency (> 17 for every
    // scale), so it never drops to 0 here.
    --freq[i];
    sum -= weight(i);
  }
  return freq;
}

struct Tables {
  std::vector<uint32_t> pool;
  std::array<LaplaceTable, kLaplaceScaleCount> tables;
  std::array<uint64_t, kLaplaceScaleCount - 1> thresholds;  // between j, j+1
};

const Tables& BuildTables() {
  auto* t = new Tables;
  std::array<size_t, kLaplaceScaleCount> offsets{};
  std::array<double, kLaplaceScaleCount> means{};
  for (int j = 0; j < kLaplaceScaleCount; ++j) {
    const double b = ScaleForIndex(j);
    const double q = DeterministicExp(-1.0 / b);
    const double h = DeterministicExp(-0.5 / b);
    // P(0) = 1 - h; P(+-k) = h q^(k-1) (1 - q) / 2; one tail beyond K is
    // h q^K / 2.
    int k_max = 0;
    double f = kTotal * (0.5 * h * (1.0 - q));
    std::vector<double> side;  // ideal frequency of +k, k = 1..K
    while (k_max < kLaplaceMaxDirect && (f >= 1.0 || k_max == 0)) {
      side.push_back(f);
      ++k_max;
      f *= q;
    }
    double tail = 0.5 * h;
    for (int k = 0; k < k_max; ++k) tail *= q;
    // Half alphabet: zero, +1 .. +K, the positive escape.
    std::vector<double> ideal(k_max + 2);
    ideal[0] = kTotal * (1.0 - h);
    for (int k = 1; k <= k_max; ++k) ideal[k] = side[k - 1];
    ideal[k_max + 1] = kTotal * tail;
    const std::vector<uint32_t> half = QuantizeHalf(ideal);
    // Full alphabet: negative escape, -K .. K, positive escape.
    std::vector<uint32_t> freq(2 * k_max + 3);
    for (int k = 0; k <= k_max + 1; ++k) {
      freq[k_max + 1 + k] = freq[k_max + 1 - k] = half[k];
    }

    offsets[j] = t->pool.size();
    t->pool.push_back(0);
    for (uint32_t fr : freq) t->pool.push_back(t->pool.back() + fr);

    LaplaceTable& table = t->tables[j];
    table.scale = b;
    table.max_direct = k_max;
    table.escape_order = std::max(0, FloorDiv(j - 30, 6));
    means[j] = h / (1.0 - q);
    table.mean_q16 = static_cast<uint64_t>(means[j] * 65536.0 + 0.5);
  }
  for (int j = 0; j < kLaplaceScaleCount; ++j) {
    const size_t size = 2 * t->tables[j].max_direct + 4;
    t->tables[j].cum = absl::Span<const uint32_t>(&t->pool[offsets[j]], size);
  }
  for (int j = 0; j + 1 < kLaplaceScaleCount; ++j) {
    t->thresholds[j] =
        static_cast<uint64_t>(std::sqrt(means[j] * means[j + 1]) * 65536.0);
  }
  return *t;
}

const Tables& GetTables() {
  static const Tables& tables = BuildTables();
  return tables;
}

void EncodeExpGolomb(RangeEncoder& encoder, uint64_t value, int order) {
  const uint64_t x = value + (uint64_t{1} << order);
  const int bits = std::bit_width(x) - 1;  // below the leading one
  const int prefix = bits - order;
  // `prefix` ones, then a zero.
  encoder.EncodeBypass(
      static_cast<uint32_t>(((uint64_t{1} << prefix) - 1) << 1), prefix + 1);
  if (bits > 32) {
    encoder.EncodeBypass(static_cast<uint32_t>(x >> 32), bits - 32);
    encoder.EncodeBypass(static_cast<uint32_t>(x), 32);
  } else {
    encoder.EncodeBypass(static_cast<uint32_t>(x), bits);
  }
}

uint64_t DecodeExpGolomb(RangeDecoder& decoder, int order) {
  int prefix = 0;
  while (prefix < kMaxEscapePrefix && decoder.DecodeBypass(1) != 0) ++prefix;
  const int bits = prefix + order;
  uint64_t x = 1;
  if (bits > 32) {
    x = (x << (bits - 32)) | decoder.DecodeBypass(bits - 32);
    x = (x << 32) | decoder.DecodeBypass(32);
  } else {
    x = (x << bits) | decoder.DecodeBypass(bits);
  }
  return x - (uint64_t{1} << order);
}

size_t SymbolForValue(const LaplaceTable& table, int32_t value,
                      uint32_t magnitude) {
  const int k = table.max_direct;
  if (magnitude <= static_cast<uint32_t>(k)) {
    return static_cast<size_t>(static_cast<int64_t>(value) + k + 1);
  }
  return value < 0 ? 0 : 2 * static_cast<size_t>(k) + 2;
}

}  // namespace

const LaplaceTable& GetLaplaceTable(int scale_index) {
  return GetTables().tables[std::clamp(scale_index, 0, kLaplaceScaleCount - 1)];
}

int LaplaceScaleIndexForMean(uint64_t mean_q16) {
  const auto& thresholds = GetTables().thresholds;
  return static_cast<int>(
      std::lower_bound(thresholds.begin(), thresholds.end(), mean_q16) -
      thresholds.begin());
}

LaplaceModel::LaplaceModel(const Options& options)
    : adaptation_shift_(std::clamp(options.adaptation_shift, 0, 16)) {
  const double mean = options.initial_mean >= 0
                          ? std::min(options.initial_mean, double{1 << 24})
                          : 0.0;
  initial_mean_q16_ = static_cast<int64_t>(mean * 65536.0 + 0.5);
  Reset();
}

void LaplaceModel::Reset() {
  mean_q16_ = initial_mean_q16_;
  count_ = 1;
  scale_index_ = LaplaceScaleIndexForMean(static_cast<uint64_t>(mean_q16_));
}

void LaplaceModel::Update(uint32_t magnitude) {
  const int64_t x = int64_t{std::min(magnitude, 1u << 24)} << 16;
  // Rate 2^-floor(log2(n + 1)) after n observations: close to the 1/(n + 1)
  // of a true running mean, until it reaches 2^-adaptation_shift.
  const int shift = std::min(static_cast<int>(std::bit_width(count_ + 1)) - 1,
                             adaptation_shift_);
  mean_q16_ += (x - mean_q16_) >> shift;  // arithmetic shift (C++20)
  if (count_ < (1u << 16)) ++count_;
  scale_index_ = LaplaceScaleIndexForMean(static_cast<uint64_t>(mean_q16_));
}

void LaplaceModel::Encode(RangeEncoder& encoder, int32_t value) {
  const LaplaceTable& table = GetLaplaceTable(scale_index_);
  const uint32_t magnitude = IntegerMagnitude(value);
  const size_t symbol = SymbolForValue(table, value, magnitude);
  encoder.EncodeSymbol(table.cum[symbol],
                       table.cum[symbol + 1] - table.cum[symbol],
                       kLaplaceTotalBits);
  if (magnitude > static_cast<uint32_t>(table.max_direct)) {
    EncodeExpGolomb(encoder, magnitude - table.max_direct - 1,
                    table.escape_order);
  }
  Update(magnitude);
}

int32_t LaplaceModel::Decode(RangeDecoder& decoder) {
  const LaplaceTable& table = GetLaplaceTable(scale_index_);
  const uint32_t target = decoder.DecodeSymbolTarget(kLaplaceTotalBits);
  // The symbol s with cum[s] <= target < cum[s + 1].
  const size_t symbol = static_cast<size_t>(
      std::upper_bound(table.cum.begin() + 1, table.cum.end(), target) -
      (table.cum.begin() + 1));
  const size_t last = table.cum.size() - 2;  // the positive escape
  const size_t s = std::min(symbol, last);
  decoder.ConsumeSymbol(table.cum[s], table.cum[s + 1] - table.cum[s]);
  const int k = table.max_direct;
  int32_t value;
  uint32_t magnitude;
  if (s != 0 && s != last) {
    value = static_cast<int32_t>(static_cast<int64_t>(s) - k - 1);
    magnitude = IntegerMagnitude(value);
  } else {
    const uint64_t m = uint64_t{static_cast<uint32_t>(k)} + 1 +
                       DecodeExpGolomb(decoder, table.escape_order);
    magnitude = static_cast<uint32_t>(
        std::min<uint64_t>(m, static_cast<uint64_t>(kIntegerMaxMagnitude)));
    value = s == 0 ? -static_cast<int32_t>(magnitude)
                   : static_cast<int32_t>(magnitude);
  }
  Update(magnitude);
  return value;
}

double LaplaceModel::EstimateBits(int32_t value) const {
  const LaplaceTable& table = GetLaplaceTable(scale_index_);
  const uint32_t magnitude = IntegerMagnitude(value);
  const size_t symbol = SymbolForValue(table, value, magnitude);
  double bits =
      kLaplaceTotalBits -
      std::log2(static_cast<double>(table.cum[symbol + 1] - table.cum[symbol]));
  if (magnitude > static_cast<uint32_t>(table.max_direct)) {
    const uint64_t x = uint64_t{magnitude} - table.max_direct - 1 +
                       (uint64_t{1} << table.escape_order);
    const int below = std::bit_width(x) - 1;
    bits += 2 * below - table.escape_order + 1;
  }
  return bits;
}

}  // namespace mocast::codec
