// Clips for the tests of still channels (motion/still.h), shared by the
// metrics, client and server tests: the first 240 frames of the bundled
// cmu-max_131_01.bvh with every left_hand channel, and the fourth left_arm
// channel (LeftShoulder's first; the group moves), held at 0 plus exporter-like
// rounding noise of range 1e-9 (kNoise) or exactly 0 (kConstant). The noise
// sits at 0, where float32 (the wire's type) keeps it.
#ifndef MOCAST_TESTS_METRICS_STILL_CLIPS_H_
#define MOCAST_TESTS_METRICS_STILL_CLIPS_H_

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "motion/bvh.h"
#include "motion/clip.h"
#include "motion/joint_group.h"

namespace mocast::testing {

enum class Hold { kNoise, kConstant };

constexpr double kNoiseRange = 1e-9;

inline motion::Clip BundledMaxClip(int frames = 240) {
  absl::StatusOr<motion::Clip> clip = motion::ReadBvhFile(
      std::string(MOCAST_TEST_DATA_DIR) + "/cmu-max_131_01.bvh");
  EXPECT_TRUE(clip.ok()) << clip.status();
  if (!clip.ok()) return motion::Clip();
  clip->frames.conservativeResize(frames, Eigen::NoChange);
  return *std::move(clip);
}

// The channels held still: every left_hand channel and one left_arm one.
inline std::vector<int> HeldChannels(const motion::Skeleton& skeleton) {
  std::vector<int> held =
      skeleton.group_channels(motion::JointGroup::kLeftHand);
  held.push_back(skeleton.group_channels(motion::JointGroup::kLeftArm)[3]);
  return held;
}

// Channel c of frame n: 0 plus (kConstant) nothing or (kNoise) one of
// 0, 1/4, ..., 1 times kNoiseRange, so the range is kNoiseRange.
inline double HeldValue(Hold hold, int n, int c) {
  if (hold == Hold::kConstant) return 0.0;
  return kNoiseRange * ((7 * n + c) % 5) / 4.0;
}

inline motion::Clip StillClip(Hold hold) {
  motion::Clip clip = BundledMaxClip();
  for (int c : HeldChannels(clip.skeleton)) {
    for (int n = 0; n < clip.num_frames(); ++n) {
      clip.frames(n, c) = HeldValue(hold, n, c);
    }
  }
  return clip;
}

// Sets channel c to a triangle wave from 0 of range `range`.
inline void SetRange(motion::Clip* clip, int c, double range) {
  for (int n = 0; n < clip->num_frames(); ++n) {
    clip->frames(n, c) = range * std::abs((n % 20) - 10) / 10.0;
  }
}

// A lossy copy: each moving channel off by 0.05 sin(0.3 n + c), each held
// channel reproduced as exactly 0 except the first, which the "codec"
// moved to 0.01 (so that its error is there to be reported).
inline motion::Clip Approximation(const motion::Clip& original) {
  motion::Clip approx = original;
  const std::vector<int> held = HeldChannels(original.skeleton);
  for (int c = 0; c < original.num_channels(); ++c) {
    const bool is_held = std::find(held.begin(), held.end(), c) != held.end();
    for (int n = 0; n < original.num_frames(); ++n) {
      approx.frames(n, c) =
          is_held ? (c == held.front() ? 0.01 : 0.0)
                  : original.frames(n, c) + 0.05 * std::sin(0.3 * n + c);
    }
  }
  return approx;
}

}  // namespace mocast::testing

#endif  // MOCAST_TESTS_METRICS_STILL_CLIPS_H_
