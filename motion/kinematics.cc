#include "motion/kinematics.h"

#include <numbers>

namespace mocast::motion {

void ForwardKinematics(const Skeleton& skeleton, const double* frame,
                       Pose* pose) {
  const int n = skeleton.num_joints();
  pose->positions.resize(n);
  pose->rotations.resize(n);
  constexpr double kDegToRad = std::numbers::pi / 180.0;
  for (int j = 0; j < n; ++j) {
    const Joint& joint = skeleton.joint(j);
    Eigen::Vector3d translation = joint.offset;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    const double* values = frame + skeleton.first_channel(j);
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const ChannelType type = joint.channels[c];
      const int axis = ChannelAxis(type);
      if (IsRotation(type)) {
        rotation = rotation * Eigen::AngleAxisd(values[c] * kDegToRad,
                                                Eigen::Vector3d::Unit(axis))
                                  .toRotationMatrix();
      } else {
        translation[axis] += values[c];
      }
    }
    if (joint.parent < 0) {
      pose->positions[j] = translation;
      pose->rotations[j] = rotation;
    } else {
      const Eigen::Matrix3d& parent_rotation = pose->rotations[joint.parent];
      pose->positions[j] =
          pose->positions[joint.parent] + parent_rotation * translation;
      pose->rotations[j] = parent_rotation * rotation;
    }
  }
}

std::vector<Eigen::Vector3d> JointPositions(const Skeleton& skeleton,
                                            const double* frame) {
  Pose pose;
  ForwardKinematics(skeleton, frame, &pose);
  return std::move(pose.positions);
}

Eigen::Vector3d EndSitePosition(const Skeleton& skeleton, const Pose& pose,
                                int joint) {
  return pose.positions[joint] +
         pose.rotations[joint] * skeleton.joint(joint).end_site.value();
}

}  // namespace mocast::motion
