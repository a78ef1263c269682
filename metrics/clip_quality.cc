#include "metrics/clip_quality.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "metrics/vector_errors.h"
#include "motion/kinematics.h"
#include "motion/status_macros.h"
#include "motion/still.h"

namespace mocast::metrics {

namespace {

using motion::Clip;
using motion::JointGroup;
using motion::Skeleton;

// Why two skeletons fail SameLayout, for the error message.
std::string LayoutDifference(const Skeleton& a, const Skeleton& b) {
  if (a.num_joints() != b.num_joints()) {
    return absl::StrCat("the original has ", a.num_joints(),
                        " joints, the approximation ", b.num_joints());
  }
  for (int j = 0; j < a.num_joints(); ++j) {
    const motion::Joint& ja = a.joint(j);
    const motion::Joint& jb = b.joint(j);
    if (ja.name != jb.name) {
      return absl::StrCat("joint ", j, " is \"", ja.name,
                          "\" in the original, \"", jb.name,
                          "\" in the approximation");
    }
    if (ja.parent != jb.parent) {
      return absl::StrCat("joint \"", ja.name, "\" has different parents");
    }
    if (ja.channels != jb.channels) {
      return absl::StrCat("joint \"", ja.name, "\" has different channels");
    }
  }
  return "the joint offsets differ";
}

absl::Status CheckSize(const std::vector<double>& values, int expected,
                       absl::string_view what) {
  if (!values.empty() && static_cast<int>(values.size()) != expected) {
    return absl::InvalidArgumentError(absl::StrCat(
        what, " has ", values.size(), " values; expected 0 or ", expected));
  }
  return absl::OkStatus();
}

double ValueOr(const std::vector<double>& values, int index, double fallback) {
  return values.empty() ? fallback : values[index];
}

// One term of a weighted vector error: which channel, a and b.
struct Term {
  int channel;
  double a;
  double b;
};

// Accumulates the per-frame vector errors of one group (or the stream).
struct VectorAccumulator {
  std::vector<Term> dof_terms;      // for w and m
  std::vector<int> joints;          // for p
  std::vector<double> differences;  // scratch
  std::vector<double> a;            // scratch
  std::vector<double> b;            // scratch
  double sum_w = 0;
  double max_m = 0;
  double sum_p = 0;
  std::vector<Eigen::Vector3d> u;         // scratch
  std::vector<Eigen::Vector3d> u_approx;  // scratch
  std::vector<double> joint_a;
  std::vector<double> joint_b;
  // The configuration vector (arm groups): terms for the angles, joints
  // after the first for the positions.
  bool has_configuration = false;
  std::vector<Term> configuration_terms;
  std::vector<double> configuration_a;
  std::vector<double> configuration_b;
  double sum_configuration = 0;
};

void AddFrame(const double* error_row, const motion::Pose& pose,
              const motion::Pose& pose_approx, const Skeleton& skeleton,
              VectorAccumulator* acc) {
  if (!acc->dof_terms.empty()) {
    const size_t k = acc->dof_terms.size();
    acc->differences.resize(k);
    for (size_t j = 0; j < k; ++j) {
      acc->differences[j] = error_row[acc->dof_terms[j].channel];
    }
    acc->sum_w += WeightedVectorError(acc->differences, acc->a, acc->b);
    acc->max_m = std::max(acc->max_m,
                          MaxWeightedError(acc->differences, acc->a, acc->b));
  }
  if (!acc->joints.empty()) {
    const size_t k = acc->joints.size();
    acc->u.resize(k);
    acc->u_approx.resize(k);
    for (size_t j = 0; j < k; ++j) {
      acc->u[j] = pose.positions[acc->joints[j]];
      acc->u_approx[j] = pose_approx.positions[acc->joints[j]];
    }
    acc->sum_p +=
        JointPositionError(acc->u, acc->u_approx, acc->joint_a, acc->joint_b);
  }
  if (acc->has_configuration && !acc->joints.empty()) {
    acc->differences.clear();
    const int shoulder = acc->joints.front();
    const int parent = skeleton.joint(shoulder).parent;
    const Eigen::Matrix3d frame =
        parent < 0 ? Eigen::Matrix3d::Identity() : pose.rotations[parent];
    const Eigen::Matrix3d frame_approx = parent < 0
                                             ? Eigen::Matrix3d::Identity()
                                             : pose_approx.rotations[parent];
    for (size_t j = 1; j < acc->joints.size(); ++j) {
      const int joint = acc->joints[j];
      const Eigen::Vector3d c = frame.transpose() * (pose.positions[joint] -
                                                     pose.positions[shoulder]);
      const Eigen::Vector3d c_approx =
          frame_approx.transpose() *
          (pose_approx.positions[joint] - pose_approx.positions[shoulder]);
      for (int axis = 0; axis < 3; ++axis) {
        acc->differences.push_back(c[axis] - c_approx[axis]);
      }
    }
    for (const Term& term : acc->configuration_terms) {
      acc->differences.push_back(error_row[term.channel]);
    }
    acc->sum_configuration += WeightedVectorError(
        acc->differences, acc->configuration_a, acc->configuration_b);
  }
}

GroupQuality Finish(const VectorAccumulator& acc, int frames) {
  GroupQuality out;
  if (!acc.dof_terms.empty()) {
    out.w = acc.sum_w / frames;
    out.max_m = acc.max_m;
  }
  if (!acc.joints.empty()) out.mean_position_error = acc.sum_p / frames;
  if (acc.has_configuration) {
    out.mean_configuration_error = acc.sum_configuration / frames;
  }
  return out;
}

}  // namespace

PooledErrors PoolDofErrors(std::span<const DofErrors> dofs,
                           std::span<const int> indices) {
  PooledErrors out;
  double still_mse = 0;
  double still_vmse = 0;
  for (int i : indices) {
    const DofErrors& dof = dofs[i];
    if (motion::IsStill(dof.range)) {
      still_mse += dof.mse;
      still_vmse += dof.vmse;
      continue;
    }
    ++out.dofs;
    out.mse += dof.mse;
    out.vmse += dof.vmse;
    out.sum_sq_range += dof.range * dof.range;
  }
  out.still = !indices.empty() && out.dofs == 0;
  if (out.still) {
    out.mse = still_mse;
    out.vmse = still_vmse;
  }
  if (out.dofs > 0) {
    out.pmse = out.mse / out.sum_sq_range;
    out.psnr_db = SnrDb(*out.pmse);
    out.vpmse = out.vmse / out.sum_sq_range;
    out.vpsnr_db = SnrDb(*out.vpmse);
  }
  return out;
}

absl::Status ValidateClipPair(const Clip& original, const Clip& approx) {
  if (absl::Status s = motion::ValidateClip(original); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("original: ", s.message()));
  }
  if (absl::Status s = motion::ValidateClip(approx); !s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("approximation: ", s.message()));
  }
  if (!original.skeleton.SameLayout(approx.skeleton)) {
    return absl::InvalidArgumentError(
        absl::StrCat("the skeletons differ: ",
                     LayoutDifference(original.skeleton, approx.skeleton)));
  }
  if (original.num_frames() != approx.num_frames()) {
    return absl::InvalidArgumentError(
        absl::StrCat("the original has ", original.num_frames(),
                     " frames, the approximation ", approx.num_frames()));
  }
  if (original.num_frames() == 0) {
    return absl::InvalidArgumentError("the clips have no frames");
  }
  if (std::abs(original.sample_rate_hz - approx.sample_rate_hz) >
      1e-3 * original.sample_rate_hz) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the original is sampled at ", original.sample_rate_hz,
        " Hz, the approximation at ", approx.sample_rate_hz, " Hz"));
  }
  return absl::OkStatus();
}

absl::StatusOr<ClipQuality> MeasureClipQuality(
    const Clip& original, const Clip& approx,
    const ClipQualityOptions& options) {
  RETURN_IF_ERROR(ValidateClipPair(original, approx));
  RETURN_IF_ERROR(ValidateVmseBands(options.bands));
  const Skeleton& skeleton = original.skeleton;
  const int frames = original.num_frames();
  const int channels = skeleton.num_channels();
  const int joints = skeleton.num_joints();
  RETURN_IF_ERROR(CheckSize(options.dof_weights, channels, "dof_weights"));
  RETURN_IF_ERROR(
      CheckSize(options.dof_normalizers, channels, "dof_normalizers"));
  RETURN_IF_ERROR(CheckSize(options.joint_weights, joints, "joint_weights"));
  RETURN_IF_ERROR(
      CheckSize(options.joint_normalizers, joints, "joint_normalizers"));
  RETURN_IF_ERROR(CheckSize(options.configuration_position_normalizers, joints,
                            "configuration_position_normalizers"));

  ClipQuality out;
  out.frames = frames;
  out.sample_rate_hz = original.sample_rate_hz;
  out.dofs.resize(channels);

  // Per DOF: the sequence measures, the error matrix and the unnatural frames.
  motion::FrameMatrix error(frames, channels);
  std::vector<double> column(frames);
  std::vector<double> column_approx(frames);
  std::array<std::vector<bool>, motion::kNumJointGroups> group_unnatural;
  std::vector<bool> stream_unnatural;
  for (int c = 0; c < channels; ++c) {
    const DofKind kind = KindOf(skeleton.channel(c).type);
    for (int n = 0; n < frames; ++n) {
      column[n] = original.frames(n, c);
      column_approx[n] = approx.frames(n, c);
      error(n, c) = DofDifference(column[n], column_approx[n], kind);
    }
    ASSIGN_OR_RETURN(out.dofs[c],
                     MeasureDof(column, column_approx, kind,
                                original.sample_rate_hz, options.bands));
    ASSIGN_OR_RETURN(
        std::vector<bool> flags,
        UnnaturalFrames(column, column_approx, kind, options.natural_movement));
    MergeUnnaturalFrames(
        flags, &group_unnatural[static_cast<int>(skeleton.channel(c).group)]);
    MergeUnnaturalFrames(flags, &stream_unnatural);
  }

  // The terms of the vector errors, per group and for the stream.
  std::array<VectorAccumulator, motion::kNumJointGroups> group_acc;
  VectorAccumulator stream_acc;
  for (int c = 0; c < channels; ++c) {
    const double range =
        motion::IsStill(out.dofs[c].range) ? 0.0 : out.dofs[c].range;
    const Term term{c, ValueOr(options.dof_weights, c, 1.0),
                    ValueOr(options.dof_normalizers, c, range)};
    if (!(term.b > 0)) continue;
    VectorAccumulator& acc =
        group_acc[static_cast<int>(skeleton.channel(c).group)];
    for (VectorAccumulator* target : {&acc, &stream_acc}) {
      target->dof_terms.push_back(term);
      target->a.push_back(term.a);
      target->b.push_back(term.b);
    }
    if (motion::IsRotation(skeleton.channel(c).type)) {
      acc.configuration_terms.push_back(term);
    }
  }
  for (int j = 0; j < joints; ++j) {
    VectorAccumulator& acc =
        group_acc[static_cast<int>(skeleton.joint_group(j))];
    const double a = ValueOr(options.joint_weights, j, 1.0);
    const double b = ValueOr(options.joint_normalizers, j, 1.0);
    for (VectorAccumulator* target : {&acc, &stream_acc}) {
      target->joints.push_back(j);
      target->joint_a.push_back(a);
      target->joint_b.push_back(b);
    }
  }
  for (JointGroup arm : {JointGroup::kLeftArm, JointGroup::kRightArm}) {
    VectorAccumulator& acc = group_acc[static_cast<int>(arm)];
    for (size_t j = 1; j < acc.joints.size(); ++j) {
      const int joint = acc.joints[j];
      const double a = ValueOr(options.joint_weights, joint, 1.0);
      const double b =
          ValueOr(options.configuration_position_normalizers, joint, 1.0);
      for (int axis = 0; axis < 3; ++axis) {
        acc.configuration_a.push_back(a);
        acc.configuration_b.push_back(b);
      }
    }
    for (const Term& term : acc.configuration_terms) {
      acc.configuration_a.push_back(term.a);
      acc.configuration_b.push_back(term.b);
    }
    acc.has_configuration = !acc.configuration_a.empty();
  }

  motion::Pose pose;
  motion::Pose pose_approx;
  for (int n = 0; n < frames; ++n) {
    motion::ForwardKinematics(skeleton, &original.frames(n, 0), &pose);
    motion::ForwardKinematics(skeleton, &approx.frames(n, 0), &pose_approx);
    const double* error_row = &error(n, 0);
    for (VectorAccumulator& acc : group_acc) {
      AddFrame(error_row, pose, pose_approx, skeleton, &acc);
    }
    AddFrame(error_row, pose, pose_approx, skeleton, &stream_acc);
  }

  auto pool = [&](GroupQuality* quality, const std::vector<int>& indices) {
    std::vector<int> rotations;
    std::vector<int> translations;
    for (int c : indices) {
      (motion::IsRotation(skeleton.channel(c).type) ? rotations : translations)
          .push_back(c);
    }
    quality->rotation = PoolDofErrors(out.dofs, rotations);
    quality->translation = PoolDofErrors(out.dofs, translations);
    quality->still = !indices.empty() &&
                     std::all_of(indices.begin(), indices.end(), [&](int c) {
                       return motion::IsStill(out.dofs[c].range);
                     });
  };
  for (JointGroup g : motion::kAllJointGroups) {
    const int i = static_cast<int>(g);
    out.groups[i] = Finish(group_acc[i], frames);
    pool(&out.groups[i], skeleton.group_channels(g));
    out.groups[i].unnatural_frames = CountFrames(group_unnatural[i]);
  }
  out.stream = Finish(stream_acc, frames);
  std::vector<int> all(channels);
  for (int c = 0; c < channels; ++c) all[c] = c;
  pool(&out.stream, all);
  out.stream.unnatural_frames = CountFrames(stream_unnatural);
  return out;
}

}  // namespace mocast::metrics
