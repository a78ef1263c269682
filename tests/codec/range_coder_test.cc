#include <cstdint>
#include <random>
#include <vector>

#include "codec/adaptive_bit.h"
#include "codec/group_coder_shared.h"
#include "codec/range_decoder.h"
#include "codec/range_encoder.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace mocast::codec {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;

TEST(AdaptiveBitTest, StartsAtOneHalfAndMovesByHand) {
  AdaptiveBit bit;
  EXPECT_EQ(bit.p0(), 16385u);  // (32768 + 32768) / 4, odd
  AdaptiveBit one = bit;
  one.Update(1);  // both estimates halve: 16384
  EXPECT_EQ(one.p0(), 8193u);
  AdaptiveBit zero = bit;
  zero.Update(0);  // both move half way to 65536: 49152
  EXPECT_EQ(zero.p0(), 24577u);
  EXPECT_EQ(zero.updates(), 1);
  // Second update: rate bit_width(2) = 2 -> 49152 + 16384/4 = 53248.
  zero.Update(0);
  EXPECT_EQ(zero.p0(), 26625u);
}

TEST(AdaptiveBitTest, PriorSetsTheStartAndTheWarmUpByHand) {
  const AdaptiveBit prior = AdaptiveBit::WithPrior(192, 3);
  EXPECT_EQ(prior.p0(), 24577u);  // (49152 + 49152) / 4, odd
  EXPECT_EQ(prior.updates(), 3);
  // Rate bit_width(3 + 1) = 3: 49152 - 49152/8 = 43008 for both estimates.
  AdaptiveBit one = prior;
  one.Update(1);
  EXPECT_EQ(one.p0(), 21505u);
  EXPECT_EQ(one.updates(), 4);
  // Out-of-range arguments are clamped: p to 1..255, updates to 0..63.
  EXPECT_EQ(AdaptiveBit::WithPrior(0, -1), AdaptiveBit::WithPrior(1, 0));
  EXPECT_EQ(AdaptiveBit::WithPrior(300, 99).updates(), 63);
  EXPECT_EQ(AdaptiveBit::WithPrior(300, 99).p0(),
            AdaptiveBit::WithPrior(255, 63).p0());
}

TEST(GroupModelsTest, ResetStartsFromThePriors) {
  GroupModels models;
  models.Reset();
  // The most likely zero decision of low-delay rotation residuals after a
  // zero neighbourhood: a prior, not 1/2; signs and mantissas stay at 1/2.
  EXPECT_GT(models.rotation.selectors[0].zero.p0(), 16385u + 4096u);
  EXPECT_EQ(models.rotation.selectors[0].zero.updates(), 3);
  EXPECT_EQ(models.rotation.selectors[0].sign, AdaptiveBit());
  EXPECT_EQ(models.rotation.mantissa_hi[3], AdaptiveBit());
  EXPECT_EQ(models.lossless.selectors[0].zero, AdaptiveBit());
  // Reset undoes learning.
  GroupModels learned = models;
  for (int i = 0; i < 50; ++i) learned.rotation.selectors[0].zero.Update(1);
  learned.Reset();
  EXPECT_EQ(learned.rotation.selectors[0].zero,
            models.rotation.selectors[0].zero);
}

TEST(AdaptiveBitTest, StaysInsideTheOpenInterval) {
  AdaptiveBit zeros, ones;
  for (int i = 0; i < 100000; ++i) {
    zeros.Update(0);
    ones.Update(1);
  }
  EXPECT_LE(zeros.p0(), 32767u);
  EXPECT_GT(zeros.p0(), 32700u);
  EXPECT_GE(ones.p0(), 1u);
  EXPECT_LT(ones.p0(), 64u);
  EXPECT_EQ(zeros.updates(), 63);
}

TEST(AdaptiveBitTest, LearnsAStationaryProbability) {
  std::mt19937 rng(1);
  std::bernoulli_distribution one(0.2);
  AdaptiveBit bit;
  double sum = 0;
  for (int i = 0; i < 20000; ++i) {
    bit.Update(one(rng));
    if (i >= 10000) sum += bit.p0() / 32768.0;
  }
  EXPECT_NEAR(sum / 10000, 0.8, 0.01);
}

TEST(RangeCoderTest, EmptyStreamIsZeroBytesAndDecodesAsZeros) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  EXPECT_EQ(enc.Finish(), 0u);
  EXPECT_THAT(out, IsEmpty());
  RangeDecoder dec(out);
  EXPECT_TRUE(dec.ok());
  EXPECT_EQ(dec.overread(), 4u);
  // A single 0 bit also codes to nothing, and decodes from nothing.
  RangeEncoder enc2(&out);
  enc2.EncodeBypass(0, 1);
  EXPECT_EQ(enc2.Finish(), 0u);
  RangeDecoder dec2(out);
  EXPECT_EQ(dec2.DecodeBypass(1), 0u);
  EXPECT_TRUE(dec2.ok());
  // Reading on past the (empty) stream is noticed.
  EXPECT_EQ(dec2.DecodeBypass(8), 0u);
  EXPECT_FALSE(dec2.ok());
}

// A group payload must not be empty (a packet takes that for "not sent"):
// a stream that flushes to nothing (under 8 bits, all at the bottom of the
// interval: six zeros of a fresh model) is one zero byte, read the same.
TEST(RangeCoderTest, AtLeastOneByteMakesAZeroOfAnEmptyStream) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  AdaptiveBit model;
  for (int i = 0; i < 6; ++i) enc.EncodeBit(model, 0);
  EXPECT_EQ(enc.FinishAtLeastOneByte(), 1u);
  EXPECT_THAT(out, ElementsAre(0x00));
  // Finish alone writes nothing for the same symbols.
  std::vector<uint8_t> plain;
  RangeEncoder enc2(&plain);
  AdaptiveBit model2;
  for (int i = 0; i < 6; ++i) enc2.EncodeBit(model2, 0);
  EXPECT_EQ(enc2.Finish(), 0u);
  RangeDecoder dec(out);
  AdaptiveBit decoded;
  for (int i = 0; i < 6; ++i) EXPECT_EQ(dec.DecodeBit(decoded), 0);
  EXPECT_TRUE(dec.ok());
  // A next stream starts after the byte; one that has bytes keeps them.
  enc.EncodeBypass(0xA5, 8);
  EXPECT_EQ(enc.FinishAtLeastOneByte(), 1u);
  EXPECT_THAT(out, ElementsAre(0x00, 0xA5));
}

TEST(RangeCoderTest, BypassBitsByHand) {
  // One bit 1: range 2^32-1 -> 2^31-1, low = 2^31-1; the shortest value in
  // [low, low + range) is 0x80000000: one byte 0x80 after trimming zeros.
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  enc.EncodeBypass(1, 1);
  EXPECT_EQ(enc.Finish(), 1u);
  EXPECT_THAT(out, ElementsAre(0x80));
  // One bit 0 leaves low = 0: nothing to write.
  out.clear();
  enc.Reset(&out);
  enc.EncodeBypass(0, 1);
  EXPECT_EQ(enc.Finish(), 0u);
  // Eight bits 0xA5 = 10100101: each bit halves the range, a 1 adds it to
  // low: low = 0x7FFFFFFF + 0x1FFFFFFF + 0x03FFFFFF + 0x00FFFFFF =
  // 0xA4FFFFFC, range 0xFFFFFF; one shift holds back 0xA4, and rounding up
  // carries into it: the stream is the byte 0xA5 itself.
  out.clear();
  enc.Reset(&out);
  enc.EncodeBypass(0xA5, 8);
  EXPECT_EQ(enc.Finish(), 1u);
  EXPECT_THAT(out, ElementsAre(0xA5));
  RangeDecoder dec(out);
  EXPECT_EQ(dec.DecodeBypass(8), 0xA5u);
  EXPECT_TRUE(dec.ok());
}

// A uniform value is the format's symbol of 2^k values of frequency 1, in
// chunks of 16 bits from the top (codec/FORMAT.md): the same bytes as those
// symbols, and back.
TEST(RangeCoderTest, UniformValuesAreSymbolsOfSixteenBitsFromTheTop) {
  std::vector<uint8_t> a, b;
  RangeEncoder uniform(&a), symbols(&b);
  AdaptiveBit m1, m2;
  uniform.EncodeBit(m1, 1);
  symbols.EncodeBit(m2, 1);
  uniform.EncodeUniform(0x2B, 7);
  symbols.EncodeSymbol(0x2B, 1, 7);
  uniform.EncodeUniform(0xBEEF5, 20);  // 16 bits, then 4
  symbols.EncodeSymbol(0xBEEF, 1, 16);
  symbols.EncodeSymbol(0x5, 1, 4);
  uniform.EncodeUniform(0xDEADBEEF, 32);
  symbols.EncodeSymbol(0xDEAD, 1, 16);
  symbols.EncodeSymbol(0xBEEF, 1, 16);
  uniform.EncodeUniform(0, 0);  // nothing
  uniform.Finish();
  symbols.Finish();
  EXPECT_EQ(a, b);
  RangeDecoder dec(a);
  AdaptiveBit m3;
  EXPECT_EQ(dec.DecodeBit(m3), 1);
  EXPECT_EQ(dec.DecodeUniform(7), 0x2Bu);
  EXPECT_EQ(dec.DecodeUniform(20), 0xBEEF5u);
  EXPECT_EQ(dec.DecodeUniform(32), 0xDEADBEEFu);
  EXPECT_EQ(dec.DecodeUniform(0), 0u);
  EXPECT_TRUE(dec.ok());
}

// Bytes that no encoder wrote: every value stays within its width and the
// decoder says the stream is corrupt rather than misbehave.
TEST(RangeCoderTest, UniformValuesOfGarbageStayInRange) {
  const std::vector<uint8_t> bytes(64, 0xFF);
  RangeDecoder dec(bytes);
  for (int i = 0; i < 200; ++i) {
    const int k = 1 + i % 32;
    const uint32_t v = dec.DecodeUniform(k);
    if (k < 32) {
      EXPECT_EQ(v >> k, 0u) << k;
    }
  }
  EXPECT_FALSE(dec.ok());
}

TEST(RangeCoderTest, BypassBitsMayBeSplitDifferently) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  enc.EncodeBypass(0x1ABC, 13);
  enc.EncodeBypass(0xDEADBEEF, 32);
  enc.EncodeBypass(1, 1);
  enc.Finish();
  RangeDecoder dec(out);
  EXPECT_EQ(dec.DecodeBypass(5), 0x1ABCu >> 8);
  EXPECT_EQ(dec.DecodeBypass(8), 0xBCu);
  EXPECT_EQ(dec.DecodeBypass(16), 0xDEADu);
  EXPECT_EQ(dec.DecodeBypass(17), (0xBEEFu << 1) | 1);
  EXPECT_TRUE(dec.ok());
}

TEST(RangeCoderTest, AdaptiveBitByHand) {
  // Fresh model p0 = 16385: bound = (0xFFFFFFFF >> 15) * 16385 = 0x80003FFF.
  // Bit 1: low = 0x80003FFF, range = 0x7FFFC000, shortest value 0x81000000.
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  AdaptiveBit model;
  enc.EncodeBit(model, 1);
  EXPECT_EQ(model.p0(), 8193u);
  enc.Finish();
  EXPECT_THAT(out, ElementsAre(0x81));
  // Bit 0: low stays 0.
  out.clear();
  enc.Reset(&out);
  AdaptiveBit model0;
  enc.EncodeBit(model0, 0);
  enc.Finish();
  EXPECT_THAT(out, IsEmpty());
}

TEST(RangeCoderTest, AppendsAfterExistingBytesAndChainsStreams) {
  std::vector<uint8_t> out = {0xEE, 0xEE};
  RangeEncoder enc(&out);
  enc.EncodeBypass(0xA5, 8);
  const size_t first = enc.Finish();
  enc.EncodeBypass(0x5A, 8);
  enc.EncodeBypass(0x1234, 16);
  const size_t second = enc.Finish();
  ASSERT_EQ(out.size(), 2 + first + second);
  EXPECT_EQ(out[0], 0xEE);
  EXPECT_EQ(out[1], 0xEE);
  RangeDecoder dec1(absl::MakeConstSpan(out).subspan(2, first));
  EXPECT_EQ(dec1.DecodeBypass(8), 0xA5u);
  EXPECT_TRUE(dec1.ok());
  RangeDecoder dec2(absl::MakeConstSpan(out).subspan(2 + first, second));
  EXPECT_EQ(dec2.DecodeBypass(8), 0x5Au);
  EXPECT_EQ(dec2.DecodeBypass(16), 0x1234u);
  EXPECT_TRUE(dec2.ok());
}

// Whether two models are in the same state: the same probability now and
// after the same updates (which depend on the count of updates seen).
bool SameModel(AdaptiveBit a, AdaptiveBit b) {
  for (int bit : {0, 1, 1, 0, 0, 0, 1, 0}) {
    if (a.p0() != b.p0()) return false;
    a.Update(bit);
    b.Update(bit);
  }
  return a.p0() == b.p0();
}

// A stream continued from a snapshot codes what it would have coded
// straight on, carries and pending 0xFF bytes included; the models a trial
// changed go back (UndoModels) and forward again (RedoModels) exactly.
TEST(RangeCoderTest, SnapshotsResumeAndJournalsUndoAndRedo) {
  std::mt19937 rng(7);
  int pending_at_cut = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::vector<AdaptiveBit> models(4);
    // Skewed bits (long runs of 0xFF and carries), some bypass bits.
    std::vector<std::pair<int, int>> script(1 + rng() % 300);
    for (auto& [model, bit] : script) {
      model = static_cast<int>(rng() % 5);  // 4: a bypass bit
      bit = model == 4 ? rng() % 2 : rng() % 16 == 0;
    }
    const size_t cut = rng() % script.size();
    auto run = [&](RangeEncoder& enc, size_t from, size_t to) {
      for (size_t k = from; k < to; ++k) {
        const auto [model, bit] = script[k];
        if (model == 4) {
          enc.EncodeBypass(static_cast<uint32_t>(bit), 1);
        } else {
          enc.EncodeBit(models[model], bit);
        }
      }
    };
    std::vector<uint8_t> straight;
    RangeEncoder::Snapshot at_cut;
    std::vector<AdaptiveBit> models_at_cut;
    {
      RangeEncoder enc(&straight);
      run(enc, 0, cut);
      at_cut = enc.snapshot();
      pending_at_cut += at_cut.pending_ff > 0;
      models_at_cut = models;
      run(enc, cut, script.size());
      enc.Finish();
    }
    const std::vector<AdaptiveBit> models_at_end = models;
    // Back to the cut along a journal of the rest, then on from there.
    ModelJournal journal, redo;
    {
      models = models_at_cut;
      std::vector<uint8_t> scratch(straight.begin(),
                                   straight.begin() + at_cut.written);
      RangeEncoder enc(&scratch, at_cut);
      enc.set_journal(&journal);
      run(enc, cut, script.size());
      enc.Finish();
      ASSERT_EQ(scratch, straight) << trial;
    }
    UndoModels(journal, 0, &redo);
    EXPECT_TRUE(journal.empty());
    for (int m = 0; m < 4; ++m) {
      EXPECT_TRUE(SameModel(models[m], models_at_cut[m])) << trial;
    }
    RedoModels(redo, redo.size(), journal);
    EXPECT_TRUE(redo.empty());
    for (int m = 0; m < 4; ++m) {
      EXPECT_TRUE(SameModel(models[m], models_at_end[m])) << trial;
    }
    // And back again along what the redo recorded.
    UndoModels(journal);
    for (int m = 0; m < 4; ++m) {
      EXPECT_TRUE(SameModel(models[m], models_at_cut[m])) << trial;
    }
  }
  EXPECT_GT(pending_at_cut, 0);  // some cut fell in a run of 0xFF bytes
}

// A random script of coder operations, replayed by encoder and decoder.
struct Op {
  enum Kind { kBit, kFixedBit, kBypass, kSymbol, kUniform } kind;
  int model = 0;  // kBit
  // p0 (kFixedBit), bits (kBypass, kUniform), total bits (kSymbol)
  uint32_t param = 0;
  uint32_t value = 0;  // bit, bypass or uniform value, or symbol index
};

// A small alphabet per total 2^total_bits: n = min(total_bits + 1, 6)
// symbols, symbol s < n - 1 of frequency s + 1, the last one the rest.
uint32_t SymbolCount(int total_bits) {
  return std::min<uint32_t>(total_bits + 1, 6);
}

void SymbolRange(uint32_t symbol, int total_bits, uint32_t* cum,
                 uint32_t* freq) {
  const uint32_t n = SymbolCount(total_bits);
  *cum = symbol * (symbol + 1) / 2;
  *freq = symbol + 1 < n ? symbol + 1 : (1u << total_bits) - *cum;
}

std::vector<Op> RandomScript(uint32_t seed, int n) {
  std::mt19937 rng(seed);
  std::vector<Op> ops;
  for (int i = 0; i < n; ++i) {
    Op op;
    op.kind = static_cast<Op::Kind>(rng() % 5);
    switch (op.kind) {
      case Op::kBit:
        op.model = rng() % 4;
        // Skewed bits so the models have something to learn.
        op.value = (rng() % 100) < static_cast<uint32_t>(10 + 25 * op.model);
        break;
      case Op::kFixedBit:
        op.param = 1 + rng() % 32767;
        op.value = rng() % 2;
        break;
      case Op::kBypass:
      case Op::kUniform:
        op.param = rng() % 33;
        op.value = op.param == 32 ? rng() : rng() & ((1u << op.param) - 1u);
        break;
      case Op::kSymbol:
        op.param = 1 + rng() % 16;
        op.value = rng() % SymbolCount(op.param);
        break;
    }
    ops.push_back(op);
  }
  return ops;
}

std::vector<uint8_t> EncodeScript(const std::vector<Op>& ops) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  AdaptiveBit models[4];
  for (const Op& op : ops) {
    switch (op.kind) {
      case Op::kBit:
        enc.EncodeBit(models[op.model], op.value);
        break;
      case Op::kFixedBit:
        enc.EncodeBitWithProbability(op.param, op.value);
        break;
      case Op::kBypass:
        enc.EncodeBypass(op.value, op.param);
        break;
      case Op::kUniform:
        enc.EncodeUniform(op.value, op.param);
        break;
      case Op::kSymbol: {
        uint32_t cum, freq;
        SymbolRange(op.value, op.param, &cum, &freq);
        enc.EncodeSymbol(cum, freq, op.param);
        break;
      }
    }
  }
  enc.Finish();
  return out;
}

// Decodes the script's operations; returns how many matched.
size_t DecodeScript(const std::vector<Op>& ops, RangeDecoder* dec) {
  AdaptiveBit models[4];
  size_t matched = 0;
  for (const Op& op : ops) {
    uint32_t got = 0;
    switch (op.kind) {
      case Op::kBit:
        got = dec->DecodeBit(models[op.model]);
        break;
      case Op::kFixedBit:
        got = dec->DecodeBitWithProbability(op.param);
        break;
      case Op::kBypass:
        got = dec->DecodeBypass(op.param);
        break;
      case Op::kUniform:
        got = dec->DecodeUniform(op.param);
        break;
      case Op::kSymbol: {
        const uint32_t target = dec->DecodeSymbolTarget(op.param);
        uint32_t s = 0, cum = 0, freq = 0;
        for (;; ++s) {
          SymbolRange(s, op.param, &cum, &freq);
          if (target < cum + freq || s + 1 == SymbolCount(op.param)) break;
        }
        dec->ConsumeSymbol(cum, freq);
        got = s;
        break;
      }
    }
    if (got == op.value) ++matched;
  }
  return matched;
}

TEST(RangeCoderTest, RandomScriptsRoundTrip) {
  for (uint32_t seed = 0; seed < 200; ++seed) {
    const std::vector<Op> ops = RandomScript(seed, 1 + seed * 5);
    const std::vector<uint8_t> bytes = EncodeScript(ops);
    RangeDecoder dec(bytes);
    EXPECT_EQ(DecodeScript(ops, &dec), ops.size()) << "seed " << seed;
    EXPECT_TRUE(dec.ok()) << dec.status();
    EXPECT_LE(dec.overread(), RangeDecoder::kMaxValidOverread);
    EXPECT_EQ(dec.position(), bytes.size());
  }
}

TEST(RangeCoderTest, EncodingIsDeterministic) {
  const std::vector<Op> ops = RandomScript(42, 5000);
  EXPECT_EQ(EncodeScript(ops), EncodeScript(ops));
}

// A fixed stream, checked in: a change of the bitstream shows up here.
TEST(RangeCoderTest, GoldenStream) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  AdaptiveBit model;
  for (int i = 0; i < 40; ++i) enc.EncodeBit(model, i % 5 == 0);
  enc.EncodeSymbol(3, 5, 4);
  enc.EncodeBypass(0xBEEF, 16);
  enc.EncodeBitWithProbability(30000, 1);
  enc.Finish();
  EXPECT_THAT(out, ElementsAre(0x83, 0xAE, 0x77, 0x16, 0x45, 0x29, 0x03));
  RangeDecoder dec(out);
  AdaptiveBit model2;
  for (int i = 0; i < 40; ++i) EXPECT_EQ(dec.DecodeBit(model2), i % 5 == 0);
  const uint32_t target = dec.DecodeSymbolTarget(4);
  EXPECT_GE(target, 3u);
  EXPECT_LT(target, 8u);
  dec.ConsumeSymbol(3, 5);
  EXPECT_EQ(dec.DecodeBypass(16), 0xBEEFu);
  EXPECT_EQ(dec.DecodeBitWithProbability(30000), 1);
  EXPECT_TRUE(dec.ok()) << dec.status();
}

TEST(RangeCoderTest, SkewedBitsCostLittle) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  AdaptiveBit model;
  for (int i = 0; i < 100000; ++i) enc.EncodeBit(model, 0);
  enc.Finish();
  // The probability saturates near 1 - 2^-10: about 0.0016 bit per bit.
  EXPECT_LT(out.size(), 40u);
  RangeDecoder dec(out);
  AdaptiveBit model2;
  int ones = 0;
  for (int i = 0; i < 100000; ++i) ones += dec.DecodeBit(model2);
  EXPECT_EQ(ones, 0);
  EXPECT_TRUE(dec.ok());
}

TEST(RangeCoderTest, BitsSoFarTracksTheSize) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  std::mt19937 rng(3);
  for (int i = 0; i < 10000; ++i) enc.EncodeBypass(rng(), 7);
  EXPECT_NEAR(static_cast<double>(enc.BitsSoFar()), 70000.0, 2.0);
  const size_t size = enc.Finish();
  EXPECT_NEAR(8.0 * size, 70000.0, 16.0);
}

TEST(RangeCoderTest, AllSymbolTotalsAndExtremeFrequencies) {
  // For each total 2^1..2^16: a symbol of frequency 1 at the top, and a
  // symbol of frequency total - 1 at the bottom.
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  for (int bits = 1; bits <= 16; ++bits) {
    const uint32_t total = 1u << bits;
    enc.EncodeSymbol(total - 1, 1, bits);
    enc.EncodeSymbol(0, total - 1, bits);
  }
  enc.Finish();
  RangeDecoder dec(out);
  for (int bits = 1; bits <= 16; ++bits) {
    const uint32_t total = 1u << bits;
    EXPECT_EQ(dec.DecodeSymbolTarget(bits), total - 1);
    dec.ConsumeSymbol(total - 1, 1);
    EXPECT_LT(dec.DecodeSymbolTarget(bits), total - 1);
    dec.ConsumeSymbol(0, total - 1);
  }
  EXPECT_TRUE(dec.ok()) << dec.status();
}

TEST(RangeCoderTest, TruncationIsDetected) {
  const std::vector<Op> ops = RandomScript(7, 4000);
  const std::vector<uint8_t> bytes = EncodeScript(ops);
  ASSERT_GT(bytes.size(), 100u);
  const std::vector<uint8_t> half(bytes.begin(),
                                  bytes.begin() + bytes.size() / 2);
  RangeDecoder dec(half);
  DecodeScript(ops, &dec);
  EXPECT_FALSE(dec.ok());
  EXPECT_EQ(dec.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_GT(dec.overread(), RangeDecoder::kMaxValidOverread);
  EXPECT_EQ(dec.position(), half.size());
}

TEST(RangeCoderTest, GarbageNeverCrashesAndStaysInBounds) {
  std::mt19937 rng(11);
  const std::vector<Op> ops = RandomScript(99, 3000);
  int flagged = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<uint8_t> garbage(rng() % 64);
    for (uint8_t& b : garbage) b = static_cast<uint8_t>(rng());
    RangeDecoder dec(garbage);
    DecodeScript(ops, &dec);
    EXPECT_LE(dec.position(), garbage.size());
    flagged += !dec.ok();
  }
  // 3000 operations need far more than 64 bytes.
  EXPECT_EQ(flagged, 200);
}

TEST(RangeCoderTest, FixedProbabilitiesAreClampedAlikeOnBothSides) {
  std::vector<uint8_t> out;
  RangeEncoder enc(&out);
  enc.EncodeBitWithProbability(0, 0);  // as p0 = 1: a very unlikely 0
  enc.EncodeBitWithProbability(0, 1);
  enc.EncodeBitWithProbability(1u << 20, 1);  // as p0 = 32767
  enc.EncodeBitWithProbability(1u << 20, 0);
  const size_t size = enc.Finish();
  // The unlikely 0 and the unlikely 1 cost ~15 bits each.
  EXPECT_GE(size, 4u);
  EXPECT_LE(size, 5u);
  RangeDecoder dec(out);
  EXPECT_EQ(dec.DecodeBitWithProbability(0), 0);
  EXPECT_EQ(dec.DecodeBitWithProbability(0), 1);
  EXPECT_EQ(dec.DecodeBitWithProbability(1u << 20), 1);
  EXPECT_EQ(dec.DecodeBitWithProbability(1u << 20), 0);
  EXPECT_TRUE(dec.ok());
}

TEST(RangeCoderTest, InconsistentSymbolCallsAreFlaggedNotFatal) {
  const std::vector<uint8_t> bytes = {0x12, 0x34, 0x56, 0x78, 0x9A};
  {
    RangeDecoder dec(bytes);
    dec.DecodeSymbolTarget(8);
    dec.ConsumeSymbol(0, 0);  // zero frequency
    EXPECT_FALSE(dec.ok());
    dec.DecodeBypass(8);  // still well defined
  }
  {
    RangeDecoder dec(bytes);
    dec.ConsumeSymbol(0, 1);  // no target first
    EXPECT_FALSE(dec.ok());
  }
  {
    RangeDecoder dec(bytes);
    const uint32_t target = dec.DecodeSymbolTarget(8);
    dec.ConsumeSymbol(target + 1, 1);  // symbol does not hold the target
    EXPECT_FALSE(dec.ok());
  }
  {
    RangeDecoder dec(bytes);
    dec.DecodeSymbolTarget(4);
    dec.ConsumeSymbol(10, 0xFFFFFFFFu);  // beyond the total
    EXPECT_FALSE(dec.ok());
  }
  {
    // A first code word above any valid one.
    const std::vector<uint8_t> ff = {0xFF, 0xFF, 0xFF, 0xFF};
    RangeDecoder dec(ff);
    EXPECT_FALSE(dec.ok());
    AdaptiveBit model;
    for (int i = 0; i < 1000; ++i) dec.DecodeBit(model);
    EXPECT_FALSE(dec.ok());
  }
}

}  // namespace
}  // namespace mocast::codec
