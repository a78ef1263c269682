#include "codec/group_coder_shared.h"

#include <array>
#include <bit>
#include <cmath>
#include <numbers>

#include "motion/angle.h"
#include "motion/kinematics.h"

namespace mocast::codec {

double StepForIndex(int index) {
  // A table: the coders ask for a step per channel and frame, and exp2 took
  // 8 % of their time. The values are the same exp2 results.
  static const std::array<double, kMaxStepIndex + 1> kSteps = [] {
    std::array<double, kMaxStepIndex + 1> steps;
    for (int i = 0; i <= kMaxStepIndex; ++i) {
      steps[i] = kCoarsestStepDegrees * std::exp2((i - kMaxStepIndex) / 8.0);
    }
    return steps;
  }();
  return kSteps[std::clamp(index, 0, kMaxStepIndex)];
}

int IndexForStep(double degrees) {
  if (!(degrees > 0) || !std::isfinite(degrees)) return -1;
  const double index =
      kMaxStepIndex + 8.0 * std::log2(degrees / kCoarsestStepDegrees);
  return static_cast<int>(
      std::lround(std::clamp(index, 0.0, static_cast<double>(kMaxStepIndex))));
}

double TranslationUnitsPerDegree(const motion::Skeleton& skeleton) {
  std::vector<double> zeros(skeleton.num_channels(), 0.0);
  const std::vector<Eigen::Vector3d> rest =
      motion::JointPositions(skeleton, zeros.data());
  double extent = 0;
  for (const Eigen::Vector3d& p : rest) {
    extent = std::max(extent, (p - rest[0]).norm());
  }
  return std::max(extent / 2 * std::numbers::pi / 180.0, 1e-6);
}

double ChannelHistory::Predict(bool rotation) const {
  if (frames == 0) return 0;
  if (frames == 1) return r1;
  // Ties go to the largest beta: right after an intra frame (all costs
  // zero) the velocity predictor is the better guess (codec_rd --quick,
  // low-delay / P at 45 dB, 30 Hz / native: 1.364 / 1.397 with ties to
  // beta 0, 1.339 / 1.354 to beta 1).
  size_t best = kBetas.size() - 1;
  for (size_t b = best; b-- > 0;) {
    if (cost[b] < cost[best]) best = b;
  }
  const double velocity =
      rotation ? motion::WrappedDifference(r1, r2) : r1 - r2;
  const double p = r1 + kBetas[best] * velocity;
  return rotation ? motion::WrapAngle(p) : p;
}

void ChannelHistory::Commit(double recon, bool rotation) {
  if (frames >= 2) {
    const double velocity =
        rotation ? motion::WrappedDifference(r1, r2) : r1 - r2;
    const double actual =
        rotation ? motion::WrappedDifference(recon, r1) : recon - r1;
    for (size_t b = 0; b < kBetas.size(); ++b) {
      cost[b] = 0.875 * cost[b] + std::abs(actual - kBetas[b] * velocity);
    }
  }
  r2 = r1;
  r1 = recon;
  if (frames < 2) ++frames;
}

const double* DstBasis::For(int m) {
  for (int i = 0; i < 2; ++i) {
    if (m_[i] == m) return matrix_[i].data();
  }
  const int i = next_;
  next_ = 1 - next_;
  m_[i] = m;
  std::vector<double>& basis = matrix_[i];
  basis.resize(static_cast<size_t>(m) * m);
  const double scale = std::sqrt(2.0 / (m + 1));
  for (int k = 0; k < m; ++k) {
    for (int n = 0; n < m; ++n) {
      basis[static_cast<size_t>(k) * m + n] =
          scale * std::sin(std::numbers::pi * (k + 1) * (n + 1) / (m + 1));
    }
  }
  return basis.data();
}

void DstI(const double* in, double* out, int m, DstBasis* basis) {
  const double* matrix = basis->For(m);
  // Trailing zero inputs add nothing: skip them (the decoder's coefficients
  // are mostly zero past the last significant one). Adding exact zeros would
  // not change a sum, so the result is the same bit for bit.
  int used = m;
  while (used > 0 && in[used - 1] == 0.0) --used;
  for (int k = 0; k < m; ++k) {
    const double* row = matrix + static_cast<size_t>(k) * m;
    double acc = 0;
    for (int n = 0; n < used; ++n) acc += row[n] * in[n];
    out[k] = acc;
  }
}

double CoefficientWeight(int k, int m, double sample_rate_hz) {
  const double hz = (k + 1) * sample_rate_hz / (2.0 * (m + 1));
  if (hz < 1.0) return 0.25;
  if (hz < 3.0) return 0.5;
  if (hz < 7.0) return 1.0;
  return 2.25;
}

int CoefficientContext(int k) {
  static constexpr int kBuckets[] = {0, 1, 2, 3, 4, 4, 5, 5, 5};
  if (k < 9) return kBuckets[k];
  return k < 16 ? 6 : 7;
}

uint32_t FloatToOrdered(float v) {
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  return (bits & 0x80000000u) ? ~bits : bits | 0x80000000u;
}

float OrderedToFloat(uint32_t o) {
  const uint32_t bits = (o & 0x80000000u) ? o & 0x7FFFFFFFu : ~o;
  return std::bit_cast<float>(bits);
}

}  // namespace mocast::codec

namespace mocast::codec {

GroupLayout::GroupLayout(const motion::Skeleton& skeleton, motion::JointGroup g,
                         double translation_units_per_degree)
    : group(g), units_per_degree(translation_units_per_degree) {
  channels = skeleton.group_channels(g);
  for (int c : channels) {
    rotation.push_back(motion::IsRotation(skeleton.channel(c).type));
    if (rotation.back()) ++rotations;
  }
}

void ReconstructBlockChannel(double anchor, double key, bool intra, int frames,
                             const double* coefficients, int m, bool rotation,
                             DstBasis* basis, std::vector<double>* scratch,
                             double* out, int stride) {
  // Positions relative to the block: the anchor sits at -1 (inter) or 0
  // (intra), the key at frames - 1; the m = key - anchor - 1 frames between
  // them are the line plus the inverse DST.
  const int anchor_pos = intra ? 0 : -1;
  const int span = BlockSpan(frames, intra);
  scratch->assign(std::max(m, 0), 0.0);
  if (m > 0) DstI(coefficients, scratch->data(), m, basis);
  for (int n = 0; n < frames; ++n) {
    double v;
    if (n == anchor_pos) {
      v = anchor;
    } else if (n == frames - 1) {
      v = key;
    } else {
      const int i = n - anchor_pos;  // 1..span-1
      v = anchor + (key - anchor) * i / span + (*scratch)[i - 1];
    }
    out[static_cast<size_t>(n) * stride] = rotation ? motion::WrapAngle(v) : v;
  }
}

}  // namespace mocast::codec
