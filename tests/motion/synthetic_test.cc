#include "motion/synthetic.h"

#include <cmath>

#include "gtest/gtest.h"

namespace mocast::motion {
namespace {

TEST(SyntheticTest, DeterministicForASeed) {
  SyntheticSource a(MotionType::kDance, 42), b(MotionType::kDance, 42),
      c(MotionType::kDance, 43);
  const Clip ca = a.Generate(50), cb = b.Generate(50), cc = c.Generate(50);
  EXPECT_EQ(ca.frames, cb.frames);
  EXPECT_NE(ca.frames, cc.frames);
  EXPECT_EQ(ca.sample_rate_hz, 30.0);
  EXPECT_EQ(ca.num_channels(), ThesisSkeleton().num_channels());
}

// A long sequence has the table's mean and standard deviation within 5 % of
// the range, stays within [min, max], and its normalised autocovariance
// follows exp(-alpha m^2) for m < 10.
void CheckStatistics(MotionType type, int frames) {
  SyntheticSource source(type, 7);
  const Clip clip = source.Generate(frames);
  const std::vector<DofStatistics> table = ThesisStatistics(type);
  const double alpha = ThesisAlpha(type);
  ASSERT_EQ(table.size(), static_cast<size_t>(clip.num_channels()));
  for (int c = 0; c < clip.num_channels(); ++c) {
    const auto x = clip.frames.col(c);
    const DofStatistics& t = table[c];
    const double range = t.max - t.min;
    const double mean = x.mean();
    const double stddev = std::sqrt((x.array() - mean).square().sum() / frames);
    const std::string label = clip.skeleton.ChannelLabel(c);
    EXPECT_GE(x.minCoeff(), t.min) << label;
    EXPECT_LE(x.maxCoeff(), t.max) << label;
    if (range == 0) {
      EXPECT_EQ(stddev, 0) << label;
      continue;
    }
    EXPECT_NEAR(mean, t.mean, 0.05 * range) << label;
    EXPECT_NEAR(stddev, t.stddev, 0.05 * range) << label;
    for (int m = 1; m < 10; ++m) {
      double acc = 0;
      for (int n = 0; n + m < frames; ++n) {
        acc += (x[n] - mean) * (x[n + m] - mean);
      }
      const double rho = acc / (frames - m) / (stddev * stddev);
      // Clipping to [min, max] (heavy for the fingers, whose mean is about one
      // deviation above the minimum) lowers the correlation a little.
      EXPECT_NEAR(rho, std::exp(-alpha * m * m), 0.05) << label << " lag " << m;
    }
  }
}

TEST(SyntheticTest, ConversationalFollowsTableAndModel) {
  CheckStatistics(MotionType::kConversational, 200000);
}

TEST(SyntheticTest, DanceFollowsTableAndModel) {
  CheckStatistics(MotionType::kDance, 100000);
}

}  // namespace
}  // namespace mocast::motion
