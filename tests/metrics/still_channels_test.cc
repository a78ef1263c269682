// Tests of the still-channel rule (motion/still.h) in the offline clip
// measures (clip_quality.h, error_measures.h, statistics.h) and the live
// QualityMeter: a channel of range 1e-9 and a group made of such channels
// are still (no PSNR or VPSNR, left out of pooling, errors still reported),
// the stream's figures equal those of the clip with the channels exactly
// constant, and a range of 2e-4 is not still.
#include <cmath>
#include <optional>
#include <vector>

#include "gtest/gtest.h"
#include "metrics/clip_quality.h"
#include "metrics/quality_meter.h"
#include "metrics/statistics.h"
#include "motion/still.h"
#include "tests/metrics/still_clips.h"

namespace mocast::metrics {
namespace {

using motion::JointGroup;
using testing::Approximation;
using testing::HeldChannels;
using testing::Hold;
using testing::StillClip;

TEST(IsStillTest, ThresholdFromBothSides) {
  EXPECT_EQ(motion::kStillRange, 1e-4);
  EXPECT_TRUE(motion::IsStill(0.0));
  EXPECT_TRUE(motion::IsStill(1e-12));
  EXPECT_TRUE(motion::IsStill(1e-9));
  EXPECT_TRUE(motion::IsStill(0.99e-4));
  EXPECT_TRUE(motion::IsStill(std::nan("")));
  EXPECT_FALSE(motion::IsStill(1e-4));
  EXPECT_FALSE(motion::IsStill(2e-4));
  EXPECT_FALSE(motion::IsStill(350.0));
}

TEST(StillDofTest, PeakMeasuresAreNotDefinedButErrorsAre) {
  const std::vector<double> original = {0, 1e-9, 0.5e-9, 0};
  const std::vector<double> approx = {0.01, 0.01, 0.01, 0.01};
  auto e = MeasureDof(original, approx, DofKind::kRotation, 30.0);
  ASSERT_TRUE(e.ok()) << e.status();
  EXPECT_DOUBLE_EQ(e->range, 1e-9);  // reported as measured
  EXPECT_EQ(e->pmse, std::nullopt);
  EXPECT_EQ(e->psnr_db, std::nullopt);
  EXPECT_EQ(e->vpmse, std::nullopt);
  EXPECT_EQ(e->vpsnr_db, std::nullopt);
  EXPECT_NEAR(e->mse, 1e-4, 1e-9);
  EXPECT_NEAR(e->max_abs_error, 0.01, 1e-8);
  EXPECT_GT(e->vmse, 0.0);
  // 2e-4 is motion: every measure is defined.
  const std::vector<double> moving = {0, 2e-4, 1e-4, 0};
  e = MeasureDof(moving, approx, DofKind::kRotation, 30.0);
  ASSERT_TRUE(e.ok()) << e.status();
  ASSERT_TRUE(e->psnr_db.has_value());
  EXPECT_NEAR(*e->psnr_db, -10 * std::log10(e->mse / 4e-8), 1e-9);
  EXPECT_TRUE(e->vpsnr_db.has_value());
  EXPECT_EQ(PeakMse(1.0, 0.99e-4), std::nullopt);
  EXPECT_TRUE(PeakMse(1.0, 1e-4).has_value());
}

TEST(StillDofTest, ResolutionBitsOfAStillRangeAreZero) {
  EXPECT_EQ(ResolutionBits(1e-9, 0.0, 16), 0.0);
  EXPECT_EQ(ResolutionBits(1e-9, 1e-12, 16), 0.0);
  EXPECT_EQ(ResolutionBits(2e-4, 0.0, 16), 16.0);
}

TEST(StillPoolTest, AllStillPoolsNothingAndKeepsItsError) {
  std::vector<DofErrors> dofs(3);
  dofs[0].range = 1e-9;
  dofs[0].mse = 1e-4;
  dofs[0].vmse = 2e-4;
  dofs[1].range = 0;
  dofs[1].mse = 3e-4;
  dofs[2].range = 2e-4;
  dofs[2].mse = 1e-10;
  dofs[2].vmse = 1e-10;
  const std::vector<int> still = {0, 1};
  PooledErrors p = PoolDofErrors(dofs, still);
  EXPECT_TRUE(p.still);
  EXPECT_EQ(p.dofs, 0);
  EXPECT_EQ(p.psnr_db, std::nullopt);
  EXPECT_EQ(p.vpsnr_db, std::nullopt);
  EXPECT_DOUBLE_EQ(p.mse, 4e-4);
  EXPECT_DOUBLE_EQ(p.vmse, 2e-4);
  const std::vector<int> all = {0, 1, 2};
  p = PoolDofErrors(dofs, all);
  EXPECT_FALSE(p.still);
  EXPECT_EQ(p.dofs, 1);
  EXPECT_DOUBLE_EQ(p.mse, 1e-10);  // the still DOFs are left out
  EXPECT_DOUBLE_EQ(p.sum_sq_range, 4e-8);
  ASSERT_TRUE(p.psnr_db.has_value());
  EXPECT_NEAR(*p.psnr_db, -10 * std::log10(1e-10 / 4e-8), 1e-9);
  // Nothing offered is not still.
  EXPECT_FALSE(PoolDofErrors(dofs, std::vector<int>{}).still);
}

void ExpectSamePool(const PooledErrors& a, const PooledErrors& b) {
  EXPECT_EQ(a.dofs, b.dofs);
  EXPECT_EQ(a.still, b.still);
  EXPECT_EQ(a.mse, b.mse);
  EXPECT_EQ(a.vmse, b.vmse);
  EXPECT_EQ(a.sum_sq_range, b.sum_sq_range);
  EXPECT_EQ(a.psnr_db, b.psnr_db);
  EXPECT_EQ(a.vpsnr_db, b.vpsnr_db);
}

TEST(StillClipQualityTest, NoisyGroupIsStillAndStreamEqualsConstantClip) {
  const motion::Clip noisy = StillClip(Hold::kNoise);
  const motion::Clip constant = StillClip(Hold::kConstant);
  auto qn = MeasureClipQuality(noisy, Approximation(noisy));
  auto qc = MeasureClipQuality(constant, Approximation(constant));
  ASSERT_TRUE(qn.ok()) << qn.status();
  ASSERT_TRUE(qc.ok()) << qc.status();
  const std::vector<int> held = HeldChannels(noisy.skeleton);
  for (int c : held) {
    EXPECT_GT(qn->dofs[c].range, 0.5e-9) << c;
    EXPECT_LE(qn->dofs[c].range, 1.01e-9) << c;
    EXPECT_EQ(qn->dofs[c].psnr_db, std::nullopt) << c;
    EXPECT_EQ(qn->dofs[c].vpsnr_db, std::nullopt) << c;
  }
  // The still channel the "codec" moved keeps its error.
  EXPECT_NEAR(qn->dofs[held.front()].mse, 1e-4, 1e-9);
  EXPECT_NEAR(qn->dofs[held.front()].max_abs_error, 0.01, 1e-8);

  for (const ClipQuality* q : {&*qn, &*qc}) {
    const GroupQuality& hand = q->group(JointGroup::kLeftHand);
    EXPECT_TRUE(hand.still);
    EXPECT_TRUE(hand.rotation.still);
    EXPECT_EQ(hand.rotation.dofs, 0);
    EXPECT_EQ(hand.rotation.psnr_db, std::nullopt);
    EXPECT_EQ(hand.rotation.vpsnr_db, std::nullopt);
    EXPECT_NEAR(hand.rotation.mse, 1e-4, 1e-9);  // reported, not pooled
    EXPECT_GT(hand.rotation.vmse, 0.0);
    EXPECT_EQ(hand.w, std::nullopt);  // no DOF with a normaliser
    // The arm holds one still channel and is not still.
    const GroupQuality& arm = q->group(JointGroup::kLeftArm);
    EXPECT_FALSE(arm.still);
    int arm_moving = 0;
    for (int c : noisy.skeleton.group_channels(JointGroup::kLeftArm)) {
      arm_moving += q->dofs[c].range >= 1e-4 ? 1 : 0;
    }
    EXPECT_EQ(arm.rotation.dofs, arm_moving);
    EXPECT_LT(arm_moving,
              static_cast<int>(
                  noisy.skeleton.group_channels(JointGroup::kLeftArm).size()));
    EXPECT_TRUE(arm.rotation.psnr_db.has_value());
    EXPECT_FALSE(q->group(JointGroup::kRightHand).still);
    EXPECT_FALSE(q->stream.still);
  }
  // The same figures as with the channels exactly constant.
  for (JointGroup g : motion::kAllJointGroups) {
    SCOPED_TRACE(motion::JointGroupName(g));
    if (g == JointGroup::kLeftHand) continue;  // MSE differs by ~1e-11
    ExpectSamePool(qn->group(g).rotation, qc->group(g).rotation);
    ExpectSamePool(qn->group(g).translation, qc->group(g).translation);
    EXPECT_EQ(qn->group(g).w, qc->group(g).w);
    EXPECT_EQ(qn->group(g).max_m, qc->group(g).max_m);
  }
  ExpectSamePool(qn->stream.rotation, qc->stream.rotation);
  ExpectSamePool(qn->stream.translation, qc->stream.translation);
  EXPECT_EQ(qn->stream.w, qc->stream.w);
  EXPECT_EQ(qn->stream.max_m, qc->stream.max_m);
  EXPECT_NEAR(*qn->stream.mean_position_error, *qc->stream.mean_position_error,
              1e-9);
  // (0.01 - noise)^2 against 0.01^2: 2 * 0.01 * 1e-9 apart at most.
  EXPECT_NEAR(qn->group(JointGroup::kLeftHand).rotation.mse,
              qc->group(JointGroup::kLeftHand).rotation.mse, 3e-11);
}

TEST(StillClipQualityTest, RangeOfTwoTenThousandthsIsMotion) {
  motion::Clip clip = StillClip(Hold::kNoise);
  const int c = HeldChannels(clip.skeleton)[1];
  testing::SetRange(&clip, c, 2e-4);
  auto q = MeasureClipQuality(clip, Approximation(clip));
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_NEAR(q->dofs[c].range, 2e-4, 1e-12);
  EXPECT_TRUE(q->dofs[c].psnr_db.has_value());
  const GroupQuality& hand = q->group(JointGroup::kLeftHand);
  EXPECT_FALSE(hand.still);
  EXPECT_FALSE(hand.rotation.still);
  EXPECT_EQ(hand.rotation.dofs, 1);
  ASSERT_TRUE(hand.rotation.psnr_db.has_value());
  EXPECT_NEAR(hand.rotation.mse, q->dofs[c].mse, 1e-18);
  EXPECT_TRUE(hand.rotation.vpsnr_db.has_value());
}

QualityReport Meter(const motion::Clip& original) {
  const motion::Clip approx = Approximation(original);
  QualityMeterOptions options;
  options.window_s = 1.0;
  auto meter =
      QualityMeter::Create(original.skeleton, original.sample_rate_hz, options);
  EXPECT_TRUE(meter.ok()) << meter.status();
  for (int n = 0; n < original.num_frames(); ++n) {
    EXPECT_TRUE(
        meter
            ->AddFrame(absl::MakeConstSpan(original.frames.row(n).data(),
                                           original.num_channels()),
                       absl::MakeConstSpan(approx.frames.row(n).data(),
                                           approx.num_channels()))
            .ok());
  }
  return meter->Report();
}

void ExpectSameQuality(const Quality& a, const Quality& b) {
  EXPECT_EQ(a.mse, b.mse);
  EXPECT_EQ(a.vmse, b.vmse);
  EXPECT_EQ(a.psnr_db, b.psnr_db);
  EXPECT_EQ(a.vpsnr_db, b.vpsnr_db);
}

TEST(StillQualityMeterTest, NoisyGroupIsStillAndStreamEqualsConstantClip) {
  const motion::Clip noisy = StillClip(Hold::kNoise);
  const QualityReport rn = Meter(noisy);
  const QualityReport rc = Meter(StillClip(Hold::kConstant));
  const std::vector<int> held = HeldChannels(noisy.skeleton);
  for (int c : held) {
    EXPECT_TRUE(rn.dofs[c].still) << c;
    EXPECT_EQ(rn.dofs[c].window.psnr_db, std::nullopt) << c;
    EXPECT_EQ(rn.dofs[c].total.vpsnr_db, std::nullopt) << c;
  }
  EXPECT_NEAR(rn.dofs[held.front()].total.mse, 1e-4, 1e-9);
  for (const QualityReport* r : {&rn, &rc}) {
    const WindowedQuality& hand = r->group(JointGroup::kLeftHand);
    EXPECT_TRUE(hand.still);
    for (const Quality* q : {&hand.window, &hand.total}) {
      EXPECT_EQ(q->psnr_db, std::nullopt);
      EXPECT_EQ(q->vpsnr_db, std::nullopt);
      EXPECT_NEAR(q->mse, 1e-4, 1e-9);  // the moved still channel's error
    }
    EXPECT_FALSE(r->group(JointGroup::kLeftArm).still);
    EXPECT_TRUE(r->group(JointGroup::kLeftArm).window.psnr_db.has_value());
    EXPECT_FALSE(r->group(JointGroup::kRightHand).still);
    EXPECT_FALSE(r->stream.still);
  }
  for (JointGroup g : motion::kAllJointGroups) {
    if (g == JointGroup::kLeftHand) continue;
    SCOPED_TRACE(motion::JointGroupName(g));
    ExpectSameQuality(rn.group(g).window, rc.group(g).window);
    ExpectSameQuality(rn.group(g).total, rc.group(g).total);
  }
  ExpectSameQuality(rn.stream.window, rc.stream.window);
  ExpectSameQuality(rn.stream.total, rc.stream.total);
  ExpectSameQuality(rn.translation.total, rc.translation.total);
}

TEST(StillQualityMeterTest, RangeOfTwoTenThousandthsIsMotion) {
  motion::Clip clip = StillClip(Hold::kNoise);
  const int c = HeldChannels(clip.skeleton)[1];
  testing::SetRange(&clip, c, 2e-4);
  const QualityReport r = Meter(clip);
  EXPECT_FALSE(r.dofs[c].still);
  EXPECT_TRUE(r.dofs[c].total.psnr_db.has_value());
  const WindowedQuality& hand = r.group(JointGroup::kLeftHand);
  EXPECT_FALSE(hand.still);
  EXPECT_TRUE(hand.window.psnr_db.has_value());
  EXPECT_TRUE(hand.total.vpsnr_db.has_value());
  EXPECT_NEAR(hand.total.mse, r.dofs[c].total.mse, 1e-18);
}

TEST(StillQualityMeterTest, NothingIsStillBeforeTheFirstFrame) {
  const motion::Clip clip = StillClip(Hold::kConstant);
  auto meter = QualityMeter::Create(clip.skeleton, clip.sample_rate_hz);
  ASSERT_TRUE(meter.ok()) << meter.status();
  const QualityReport r = meter->Report();
  EXPECT_FALSE(r.group(JointGroup::kLeftHand).still);
  EXPECT_FALSE(r.stream.still);
}

}  // namespace
}  // namespace mocast::metrics
