// The skeleton of the seed's chapter 5: the joints and DOFs of Tables 5-2
// (body) and 5-3 (fingers), grouped as Table 5-1, with the tables' per-DOF
// statistics for the conversational and dance sequences.
//
// Joints: Root (3 rotations, then 3 positions in metres: theta_0,1..6), Torso
// (3), Neck (2), Head (3), Left/Right Shoulder (3), Elbow (2), Wrist (2), 14
// finger joints per hand with one flexion DOF each (Thumb1-2, Index1-3,
// Middle1-3, Ring1-3, Little1-3: the 14 measurable DOFs per hand of Table
// 5-4; the tables' always-zero finger abduction DOFs are left out), Left/Right
// Hip (3), Knee (1), Ankle (2). Channel order within each joint is the
// tables' DOF order.
#ifndef MOCAST_MOTION_THESIS_SKELETON_H_
#define MOCAST_MOTION_THESIS_SKELETON_H_

#include <vector>

#include "motion/skeleton.h"

namespace mocast::motion {

enum class MotionType { kConversational, kDance };

// Per-DOF statistics as printed in the tables (degrees, metres).
struct DofStatistics {
  double min = 0;
  double max = 0;
  double mean = 0;
  double stddev = 0;
};

const Skeleton& ThesisSkeleton();

// One entry per channel of ThesisSkeleton(). Fingers use Table 5-3 (the
// gesture sequence) for both types.
std::vector<DofStatistics> ThesisStatistics(MotionType type);

// The alpha of eq. 5-8 read as phi(m) = lambda exp(-alpha m^2): 2.5e-4 for
// conversation, 0.015 for dance.
double ThesisAlpha(MotionType type);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_THESIS_SKELETON_H_
