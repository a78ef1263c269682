// Forward kinematics with the BVH convention: a joint's local transform is a
// translation by its offset plus its position channels, followed by its
// rotation channels applied in channel order as intrinsic rotations
// (R = R_c1 * R_c2 * R_c3). Global = parent global * local.
//
// Pure functions; the caller owns every buffer.
#ifndef MOCAST_MOTION_KINEMATICS_H_
#define MOCAST_MOTION_KINEMATICS_H_

#include <vector>

#include "Eigen/Core"
#include "Eigen/Geometry"
#include "motion/skeleton.h"

namespace mocast::motion {

struct Pose {
  std::vector<Eigen::Vector3d> positions;  // global joint positions
  std::vector<Eigen::Matrix3d> rotations;  // global joint orientations
};

// Computes the pose of one frame. `frame` points at skeleton.num_channels()
// values. `pose` is resized as needed (reuse it across frames to avoid
// allocation).
void ForwardKinematics(const Skeleton& skeleton, const double* frame,
                       Pose* pose);

// Convenience: global joint positions of one frame.
std::vector<Eigen::Vector3d> JointPositions(const Skeleton& skeleton,
                                            const double* frame);

// Global position of joint `joint`'s end site; the joint must have one.
Eigen::Vector3d EndSitePosition(const Skeleton& skeleton, const Pose& pose,
                                int joint);

}  // namespace mocast::motion

#endif  // MOCAST_MOTION_KINEMATICS_H_
