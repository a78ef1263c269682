// The chapter-6 error measures of a whole clip against its approximation:
// every DOF's measures (error_measures.h), and per joint group (Table 5-1)
// and for the whole stream the pooled PSNR and VPSNR, the vector errors
// (vector_errors.h) and the natural-movement count (natural_movement.h).
//
// Pooling ("the VMSE of the total figure is given by the sum of the VMS
// errors of the DOFs", seed 6.2.2), over the rotation DOFs j of the group
// (or of the skeleton) that are not still (R_j >= motion::kStillRange,
// motion/still.h):
//   MSE_S  = sum_j MSE_j          VMSE_S  = sum_j VMSE_j
//   PMSE_S = MSE_S / sum_j R_j^2  VPMSE_S = VMSE_S / sum_j R_j^2
//   PSNR_S = -10 log10 PMSE_S     VPSNR_S = -10 log10 VPMSE_S
// Translation DOFs that are not still are pooled the same way on their own.
// A group (or stream) whose DOFs are all still pools none: it has no PSNR or
// VPSNR, and GroupQuality::still says why; its MSE and VMSE are still
// reported (the sums over its still DOFs, and per DOF with max |e|), so that
// a codec that moved a still channel is seen.
//
// Vector errors per group i (all DOFs of the group, rotations and
// translations, whose normaliser b_j is positive; defaults a_j = 1,
// b_j = R_j, 0 for a still DOF): W_i (6-11) is the mean over frames of w_i(n)
// (6-9), max_m the largest m_i(n) (6-10). The joint position error p_i(n)
// (6-12) is over the joints of group i with global positions from forward
// kinematics in skeleton units (defaults a = b = 1); the stream's is over all
// joints. The configuration error eps_i(n) (6-14) is for the two arm groups:
// the positions of the group's joints after its first one (the shoulder),
// relative to the shoulder and in the frame of the shoulder's parent (so the
// shoulder sits at the origin, as the seed assumes, and torso errors do not
// count), then the group's rotation DOFs with b_j > 0 (b_j = R_j, 0 for a
// still DOF, by default).
//
// Pure functions; thread-safe.
#ifndef MOCAST_METRICS_CLIP_QUALITY_H_
#define MOCAST_METRICS_CLIP_QUALITY_H_

#include <array>
#include <optional>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "metrics/error_measures.h"
#include "metrics/natural_movement.h"
#include "metrics/vmse_bands.h"
#include "motion/clip.h"
#include "motion/joint_group.h"

namespace mocast::metrics {

struct ClipQualityOptions {
  VmseBands bands;
  NaturalMovementOptions natural_movement;
  // a_j of eqs. 6-9, 6-10 and 6-14 (angles), one per channel; empty: all 1.
  std::vector<double> dof_weights;
  // b_j of eqs. 6-9 and 6-10, one per channel; empty: each DOF's range. A
  // DOF whose b_j is not positive is left out of w and m.
  std::vector<double> dof_normalizers;
  // a_j of eqs. 6-12 and 6-14 (positions), one per joint; empty: all 1.
  std::vector<double> joint_weights;
  // b_j of eq. 6-12, one per joint; empty: all 1 (skeleton units).
  std::vector<double> joint_normalizers;
  // b of the position components of eq. 6-14, one per joint (applied to its
  // x, y and z); empty: all 1.
  std::vector<double> configuration_position_normalizers;
};

// The PSNR-type pooling of a set of DOFs (see the file comment).
struct PooledErrors {
  int dofs = 0;             // DOFs pooled (those not still)
  double mse = 0;           // sum of MSE_j
  double vmse = 0;          // sum of VMSE_j
  double sum_sq_range = 0;  // sum of R_j^2
  std::optional<double> pmse;
  std::optional<double> psnr_db;
  std::optional<double> vpmse;
  std::optional<double> vpsnr_db;
  // Some DOFs were offered and every one was still: nothing pooled, the
  // PSNR-type values are nullopt because there is no motion to measure, and
  // mse and vmse sum the still DOFs' (a codec that moved them is seen).
  bool still = false;
};

// Pools dofs[i] for each i in `indices` that is not still
// (motion::IsStill of its range).
PooledErrors PoolDofErrors(std::span<const DofErrors> dofs,
                           std::span<const int> indices);

// The measures of one group, or of the whole stream.
struct GroupQuality {
  PooledErrors rotation;        // the rotation DOFs
  PooledErrors translation;     // the translation DOFs, pooled on their own
  std::optional<double> w;      // W_i (6-11); none if no DOF
  std::optional<double> max_m;  // max_n m_i(n) (6-10)
  std::optional<double> mean_position_error;  // mean_n p_i(n) (6-12)
  // mean_n eps_i(n) (6-14): the arm groups only.
  std::optional<double> mean_configuration_error;
  int unnatural_frames = 0;  // frames where any DOF of the group is flagged
  // The group has channels and every one (rotation and translation) is
  // still: no PSNR or VPSNR, by the rule rather than for want of channels.
  bool still = false;
};

struct ClipQuality {
  int frames = 0;
  double sample_rate_hz = 0;
  GroupQuality stream;
  std::array<GroupQuality, motion::kNumJointGroups> groups;  // by JointGroup
  std::vector<DofErrors> dofs;  // one per channel, skeleton order

  const GroupQuality& group(motion::JointGroup g) const {
    return groups[static_cast<int>(g)];
  }
};

// OK when the two clips can be compared frame by frame: both valid
// (motion::ValidateClip), the same skeleton layout (Skeleton::SameLayout),
// the same number of frames (at least one) and sample rates within 0.1 % of
// each other. Otherwise InvalidArgument saying what differs.
absl::Status ValidateClipPair(const motion::Clip& original,
                              const motion::Clip& approx);

// Measures `approx` against `original` (rates from the original).
// InvalidArgument as ValidateClipPair, for bad bands or options (a weight
// vector whose size is neither 0 nor the channel or joint count).
absl::StatusOr<ClipQuality> MeasureClipQuality(
    const motion::Clip& original, const motion::Clip& approx,
    const ClipQualityOptions& options = {});

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_CLIP_QUALITY_H_
