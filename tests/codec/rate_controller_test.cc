// The rate controller's pieces: the search for the index nearest an anchor
// whose size lands in a window, and the leaky bucket and its loop.
#include "codec/rate_controller.h"

#include <cmath>

#include "codec/group_coder_shared.h"
#include "gtest/gtest.h"

namespace mocast::codec {
namespace {

// A rate curve like the coder's: the bits halve every 8 index units.
double Bits(int index) { return 1e6 * std::exp2(-index / 8.0); }

TEST(NearestIndexWithinTest, KeepsTheAnchorWhenItFits) {
  int calls = 0;
  const int index = NearestIndexWithin(100, {150, 200}, [&](int i) {
    ++calls;
    return Bits(i);  // 172.6 at 100
  });
  EXPECT_EQ(index, 100);
  EXPECT_EQ(calls, 1);
}

TEST(NearestIndexWithinTest, MovesOnlyAsFarAsTheWindowNeeds) {
  // [100, 120] holds indices 105 (111.9) and 106 (102.6); 104 spends 122.1
  // and 107 94.1.
  int calls = 0;
  auto counted = [&](int i) {
    ++calls;
    return Bits(i);
  };
  EXPECT_EQ(NearestIndexWithin(100, {100, 120}, counted), 105);  // coarser
  EXPECT_LE(calls, 8);
  calls = 0;
  EXPECT_EQ(NearestIndexWithin(120, {100, 120}, counted), 106);  // finer
  EXPECT_LE(calls, 8);
  // From far away: doubling steps, then bisection.
  calls = 0;
  EXPECT_EQ(NearestIndexWithin(0, {100, 120}, counted), 105);
  EXPECT_LE(calls, 16);
}

TEST(NearestIndexWithinTest, NoIndexInsideGivesTheNearestSize) {
  // Between 105 (111.9) and 106 (102.6): 106 misses by 2.4, 105 by 5.9.
  EXPECT_EQ(NearestIndexWithin(100, {105, 106}, Bits), 106);
  EXPECT_EQ(NearestIndexWithin(120, {105, 106}, Bits), 106);
  // Beyond the range: the end of it.
  EXPECT_EQ(NearestIndexWithin(100, {0.001, 0.002}, Bits), kMaxStepIndex);
  EXPECT_EQ(NearestIndexWithin(100, {1e7, 2e7}, Bits), 0);
  // An anchor outside the range is clamped first: from 228, the coarsest of
  // 99..101 (188.3, 172.6, 158.3 bits).
  EXPECT_EQ(NearestIndexWithin(500, {150, 200}, Bits), 101);
}

// 3000 bit/s at 30 Hz, S = 2 s: the bucket holds 6000 bits.
RateController LowDelayController(int64_t end_frame) {
  RateController rate(3000, 30, 30, 10, 2.0, RateControllerTiming::LowDelay());
  rate.SetEndFrame(end_frame);
  return rate;
}

TEST(RateBucketTest, TheCapIsTheBufferLessTheFullness) {
  RateController rate = LowDelayController(0);
  EXPECT_NEAR(rate.CapBits(1), 6100, 1e-6);
  EXPECT_NEAR(rate.CapBits(15), 7500, 1e-6);
  // 1000 bits in a frame: 900 over its 100, the bucket holds 900.
  rate.Update(1000, 1, /*intra=*/true);
  EXPECT_NEAR(rate.fullness_bits(), 900, 1e-6);
  EXPECT_NEAR(rate.CapBits(1), 5200, 1e-6);
  // Packets under their share drain it, down to empty, never below.
  for (int i = 0; i < 20; ++i) rate.Update(0, 1, false);
  EXPECT_NEAR(rate.fullness_bits(), 0, 1e-6);
  EXPECT_NEAR(rate.CapBits(1), 6100, 1e-6);
}

TEST(RateBucketTest, TheLoopMovesCoarserWhenTheBucketFills) {
  RateController rate = LowDelayController(0);
  // A second at the target settles the index.
  for (int i = 0; i < 30; ++i) rate.Update(100, 1, i == 0);
  const int settled = rate.step_index();
  // Then packets of twice the target at every index: the bucket fills, and
  // the loop moves coarser.
  for (int i = 0; i < 15; ++i) rate.Update(200, 1, false);
  EXPECT_GT(rate.fullness_bits(), 1000);
  EXPECT_GT(rate.step_index(), settled);
  EXPECT_LT(rate.wanted_bits_per_frame(), 100);
}

TEST(RateBucketTest, StillPacketsMoveNeitherTheModelNorTheIndex) {
  RateController rate = LowDelayController(0);
  for (int i = 0; i < 30; ++i) rate.Update(100, 1, i == 0);
  const int index = rate.step_index();
  for (int i = 0; i < 60; ++i) rate.Update(0, 1, false, /*still=*/true);
  EXPECT_EQ(rate.step_index(), index);
}

TEST(RateBucketTest, AKnownLengthLandsTheMeanAfterTheBuffer) {
  // From 2 s on, the wanted rate pays back the bits over the target since
  // then, over what is left (at most S).
  RateController file = LowDelayController(150);
  for (int i = 0; i < 60; ++i) file.Update(100, 1, i == 0);
  for (int i = 0; i < 30; ++i) file.Update(150, 1, false);  // 1500 over
  EXPECT_NEAR(file.wanted_bits_per_frame(), 100 * (1 - 1500.0 / 6000), 1e-6);
}

TEST(RateBucketTest, AnOverflowOutOfReachIsReported) {
  // At the coarsest index the packets still spend twice the target.
  RateController rate = LowDelayController(0);
  for (int i = 0; i < 120; ++i) {
    rate.CodeNextAt(kMaxStepIndex);
    rate.Update(400, 1, i == 0);
  }
  rate.EndOfStream();
  EXPECT_EQ(rate.reach(), RateController::Reach::kBelowCoarsest);
}

}  // namespace
}  // namespace mocast::codec
