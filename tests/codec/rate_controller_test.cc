// The block-mode pieces of the rate controller that keep the index steady
// within a second: the window of the last block of a second and the search
// for the index nearest the block before's that lands in it.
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

// 3000 bit/s at 30 Hz: 100 bits a frame, 3000 a second, blocks of 15.
RateController BlockController() {
  return RateController(3000, 30, 30, 10, RateControllerTiming::Block());
}

TEST(LastBlockWindowTest, PaysTheBucketBackWithinTheGuard) {
  RateController rate = BlockController();
  // The first second: its over- or underspend is not paid back.
  rate.Update(9000, 15, /*intra=*/true);
  rate.Update(4000, 15, false);
  // Second 1, its first block 500 over its share: the second ends with the
  // bucket empty at 3000 bits, so its last block may spend 1000 +- 300.
  rate.Update(2000, 15, true);
  BitsWindow w = rate.LastBlockWindow(45, 15);
  EXPECT_NEAR(w.lo, 700, 1e-9);
  EXPECT_NEAR(w.hi, 1300, 1e-9);
  // Second 1 ends 600 over (3600 bits). Second 2's first block spends its
  // share: emptying the bucket would end the second at 2400, under the
  // guard's 2460, so the window is [2460, 2700] for the second.
  rate.Update(1600, 15, false);
  rate.Update(1500, 15, true);
  w = rate.LastBlockWindow(75, 15);
  EXPECT_NEAR(w.lo, 960, 1e-9);
  EXPECT_NEAR(w.hi, 1200, 1e-9);
  // A first block that spent the whole second's budget and more: emptying
  // the bucket would need the last block to spend 1500 - 1700 < 0 bits, so
  // it may send nothing, or up to 100 bits (the second then ends at 3400
  // bits, 10 % over its bucket-emptying 3100).
  rate.Update(800, 15, false);  // second 2: 2300 bits, bucket 100 under
  rate.Update(3300, 15, true);  // bucket 1700 over
  w = rate.LastBlockWindow(105, 15);
  EXPECT_NEAR(w.lo, 0, 1e-9);
  EXPECT_NEAR(w.hi, 100, 1e-9);
}

// 3000 bit/s at 30 Hz, one packet per frame, an intra packet every 30.
RateController LowDelayController(int64_t end_frame) {
  RateController rate(3000, 30, 30, 10, RateControllerTiming::LowDelay());
  rate.SetEndFrame(end_frame);
  return rate;
}

// The first second at the target: an intra packet and 29 predicted ones.
void FirstSecondOnTarget(RateController& rate) {
  rate.Update(1100, 1, /*intra=*/true);
  for (int f = 1; f < 30; ++f) rate.Update(69, 1, false);
}

TEST(KnownEndTest, TheLastSecondIsBudgetedForItsFrames) {
  RateController live = LowDelayController(0);
  RateController file = LowDelayController(40);  // second 1 has 10 frames
  FirstSecondOnTarget(live);
  FirstSecondOnTarget(file);
  EXPECT_EQ(live.EndOfSecond(1), 60);
  EXPECT_EQ(file.EndOfSecond(1), 40);
  // The cap is 23 % over a whole second's budget of 3000 bits. The file's
  // second 1 is its last and has 10 frames: there the rest of the stream
  // may take the mean after the first second (10 frames, 1000 bits at the
  // target) up to kEndCapBand over the target.
  const double end_cap = RateController::kEndCapBand * 1000;
  EXPECT_NEAR(live.CapBits(30), 1.23 * 3000, 1e-9);
  EXPECT_NEAR(file.CapBits(30), 1000 + end_cap, 1e-9);
  live.Update(600, 1, true);
  file.Update(600, 1, true);
  EXPECT_NEAR(live.CapBits(31), 1.23 * 3000 - 600, 1e-9);
  EXPECT_NEAR(file.CapBits(31), 900 - (600 - 100) + end_cap, 1e-9);
  // A stream that runs past its stated end: from there its seconds are whole
  // again, and its packets are not starved by a budget of the frames it
  // said it had.
  for (int f = 31; f < 45; ++f) file.Update(69, 1, false);
  EXPECT_EQ(file.EndOfSecond(1), 60);
  EXPECT_NEAR(file.CapBits(45), 1.23 * 3000 - (600 + 14 * 69), 1e-9);
}

// The last 10 frames have 1000 bits, and the intra packet due at their start
// spent 1100 in the first second: at the index the live stream keeps, the
// rest would spend about 1700, the mean after the first second 70 % over.
// Knowing the end, the controller goes coarser before the intra packet and
// keeps going while the rest is over.
TEST(KnownEndTest, TheRestIsGuardedSoThatTheMeanLands) {
  RateController live = LowDelayController(0);
  RateController file = LowDelayController(40);
  FirstSecondOnTarget(live);
  FirstSecondOnTarget(file);
  EXPECT_GE(file.step_index(), live.step_index() + 4);  // the speed limit
  const int before = file.step_index();
  live.Update(600, 1, true);
  file.Update(600, 1, true);
  EXPECT_GT(file.step_index(), before);
  for (int f = 31; f < 35; ++f) {
    live.Update(69, 1, false);
    file.Update(69, 1, false);
  }
  EXPECT_GT(file.step_index(), live.step_index());
}

// A second that goes quiet at a low rate: a coder whose predicted frames
// spend 20 bits at index 200 (doubling every 8 units finer), sent in packets
// of at least 24 bits so that most packets are empty (as at a few hundred
// bit/s), needs 20 units finer in second 7 for the same bits. The guard's
// estimate of the rest of a second follows what the second's predicted
// packets spent against the model, so the index goes finer within the
// second: it spends 603 bits of 750. From the model alone (an average that
// is slow over sparse packets) it spent 531, 29 % under; the bundled clip at
// 24 Hz and 750 bit/s ended such a second 25.3 % under.
TEST(StillSecondTest, TheGuardFollowsWhatTheSecondSpends) {
  RateController rate(750, 24, 24, 96, RateControllerTiming::LowDelay());
  double pending = 0;
  auto packet = [&](double bits) {
    pending += bits;
    if (pending < 24) return 0.0;
    const double sent = 8 * std::ceil(pending / 8);
    pending = 0;
    return sent;
  };
  auto inter = [](int index, int centre) {
    return 20 * std::exp2((centre - index) / 8.0);
  };
  double spent = 0;
  for (int f = 0; f < 8 * 24; ++f) {
    const int i = rate.step_index();
    const bool intra = f % 24 == 0;
    const double bits = intra ? 300 * std::exp2((200.0 - i) / 12)
                              : packet(inter(i, f < 7 * 24 ? 200 : 180));
    if (f >= 7 * 24) spent += bits;
    rate.Update(static_cast<int64_t>(bits), 1, intra);
  }
  EXPECT_GE(spent, 0.75 * 750);
}

// The guard bends the index for its own second: a burst late in a second
// sends the rest of it coarser, and the next second goes back towards the
// rate loop's index at 16 units instead of 3 (which coded its intra packet
// at the bent index), but no further: a longer jump rescales the bit model
// beyond where its gain was measured.
TEST(SecondBoundaryTest, ANewSecondGoesBackTowardsTheLoopsIndex) {
  RateController rate = LowDelayController(0);
  FirstSecondOnTarget(rate);
  rate.Update(1100, 1, /*intra=*/true);
  for (int f = 31; f < 50; ++f) rate.Update(69, 1, false);
  const int steady = rate.step_index();
  // Predicted frames spend 69 bits at the steady index, doubling every 8
  // units finer.
  auto bits = [&] {
    return static_cast<int64_t>(69 *
                                std::exp2((steady - rate.step_index()) / 8.0));
  };
  rate.Update(1400, 1, false);  // frame 50: a burst
  for (int f = 51; f < 59; ++f) rate.Update(bits(), 1, false);
  const int bent = rate.step_index();
  rate.Update(bits(), 1, false);  // frame 59, the last of second 1
  EXPECT_GE(bent, steady + 12);
  EXPECT_LE(rate.step_index(), bent - 8);
  EXPECT_GE(rate.step_index(), bent - 16);  // the loop's index is 204
}

// A held pose (a paused or frozen source): the predicted packets of input
// equal to the frame before spend nothing at the index they are coded at,
// which the loop took for a rate curve that spends nothing and ran its
// index to the finest quantizer; at the first moving frame a predicted
// packet of 3080 bits went out there (cmu_01_01 with its first frame held 3
// s, at 1500 bit/s). Marked still, they move neither the models nor the
// index; a still intra packet moves it coarser if it spends more than its
// share, never finer.
TEST(StillInputTest, AHeldPoseHoldsTheIndex) {
  auto settle = [](RateController& rate) {
    FirstSecondOnTarget(rate);
    rate.Update(1100, 1, /*intra=*/true);
    for (int f = 31; f < 60; ++f) rate.Update(69, 1, false);
  };
  // Three seconds of a held pose whose intra packets cost `intra_bits`.
  auto hold = [](RateController& rate, int64_t intra_bits, bool still) {
    for (int f = 60; f < 150; ++f) {
      const bool intra = f % 30 == 0;
      rate.Update(intra ? intra_bits : 0, 1, intra, still);
    }
  };
  RateController marked = LowDelayController(0);
  RateController unmarked = LowDelayController(0);
  settle(marked);
  settle(unmarked);
  const int steady = marked.step_index();
  ASSERT_EQ(unmarked.step_index(), steady);
  hold(marked, 200, true);
  hold(unmarked, 200, false);
  EXPECT_EQ(marked.step_index(), steady);
  EXPECT_LT(unmarked.step_index(), steady - 40);  // towards the finest
  // The bits still count: after the first second, 3101 bits in second 1
  // and 200 in each held one.
  EXPECT_NEAR(marked.measured_bps(), (1100 + 69 * 29 + 3 * 200) / 4.0, 1e-9);

  // Intra packets of the held pose at three times a second's budget: the
  // stretch's whole rate is theirs, and the index moves coarser.
  RateController costly = LowDelayController(0);
  settle(costly);
  hold(costly, 9000, true);
  EXPECT_GT(costly.step_index(), steady + 20);
}

// A stream that ends in a long held pose spends under its target at every
// quantizer: the mean's miss is reported as the held pose's.
TEST(StillInputTest, AMeanMissedOnAHeldPoseIsReported) {
  RateController rate = LowDelayController(150);
  FirstSecondOnTarget(rate);
  rate.Update(1100, 1, /*intra=*/true);
  for (int f = 31; f < 60; ++f) rate.Update(69, 1, false);
  for (int f = 60; f < 150; ++f) {
    const bool intra = f % 30 == 0;
    rate.Update(intra ? 300 : 0, 1, intra, /*still=*/true);
  }
  rate.EndOfStream();
  EXPECT_EQ(rate.reach(), RateController::Reach::kHeldStill);
  EXPECT_NEAR(rate.still_seconds(), 3.0, 1e-9);

  // A frame repeated here and there (a capture's dropped frames) does not
  // explain a mean 20 % under: no report of a held pose.
  RateController sparse = LowDelayController(150);
  FirstSecondOnTarget(sparse);
  for (int f = 30; f < 150; ++f) {
    const bool intra = f % 30 == 0;
    const bool repeat = f % 30 == 15;
    sparse.Update(intra ? 1100 : repeat ? 0 : 52, 1, intra, repeat);
  }
  sparse.EndOfStream();
  EXPECT_EQ(sparse.reach(), RateController::Reach::kWithin);

  // Without the held pose the same spend is the finest quantizer's or
  // nothing said; here the windows never saw the index at an edge.
  RateController moving = LowDelayController(150);
  FirstSecondOnTarget(moving);
  for (int f = 30; f < 150; ++f)
    moving.Update(f % 30 == 0 ? 1100 : 69, 1, f % 30 == 0);
  moving.EndOfStream();
  EXPECT_EQ(moving.reach(), RateController::Reach::kWithin);
}

// When the index moves, the bit models move along the rate curve: moves
// there and back return them where they were, whatever the packets coded
// between (at what the model expects: nothing learned). Scaled by the gain
// at the start of each move instead, a model that went finer at a small
// gain came back at the larger gain it had grown to, larger each time;
// where packets sent nothing, the guard's moves finer and back grew it
// without end and the index stuck at the coarsest (the Bandai Namco dance
// with its first frame held 3 s, at 500 bit/s: 313 bit/s after the first
// second).
TEST(RescaleTest, MovesThereAndBackLeaveTheModelsAlone) {
  // 3 bits per channel-sample: the gain follows the bits.
  RateController rate(9000, 30, 30, 100, RateControllerTiming::LowDelay());
  rate.Update(1200, 1, /*intra=*/true);
  for (int f = 1; f < 30; ++f) rate.Update(300, 1, false);
  rate.SetIndex(114);  // room both ways
  const double inter_bits = rate.inter_bits();
  const double intra_bits = rate.intra_bits();
  ASSERT_GT(inter_bits, 0);
  for (const int away : {-60, -24, 9, 40}) {
    rate.CodeNextAt(114 + away);
    for (int k = 0; k < 3; ++k) {
      rate.Update(std::llround(rate.inter_bits()), 1, false);
    }
    rate.CodeNextAt(114);
    EXPECT_NEAR(rate.inter_bits(), inter_bits, 1e-3 * inter_bits) << away;
    EXPECT_NEAR(rate.intra_bits(), intra_bits, 1e-3 * intra_bits) << away;
  }
  // Finer means more bits, coarser fewer.
  rate.CodeNextAt(94);
  EXPECT_GT(rate.inter_bits(), 1.2 * inter_bits);
  rate.CodeNextAt(134);
  EXPECT_LT(rate.inter_bits(), inter_bits / 1.2);
}

}  // namespace
}  // namespace mocast::codec
