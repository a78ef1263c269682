#include "codec/group_coder_shared.h"

#include <array>
#include <bit>
#include <cmath>
#include <numbers>
#include <utility>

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
  double velocity = rotation ? motion::WrappedDifference(r1, r2) : r1 - r2;
  if (quiet) velocity *= kZeroLevelVelocityDamping;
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
  for (int i = 0; i < kSlots; ++i) {
    if (m_[i] == m) return matrix_[i].data();
  }
  const int i = next_;
  next_ = (next_ + 1) % kSlots;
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

namespace {

// Four running sums of row[n] x[n], n = 0..count-1, by n mod 4 (the tail
// into the first): the adds of one sum wait for each other, four
// independent ones keep the pipeline full (codec_speed --mode block:
// encode 6.4-7.1 -> 7.3-8.2, decode 36 -> 41-44 M channel-samples/s). The
// order is fixed, so encoder and decoder compute the same bits.
struct RunningSums {
  double a0 = 0, a1 = 0, a2 = 0, a3 = 0;
  double Total() const { return (a0 + a1) + (a2 + a3); }
};

// Always inlined: as a call, block encoding took 4.6 % more instructions
// (callgrind, one pass of codec_speed --mode block) and decoding 8.8 %.
[[gnu::always_inline]] inline RunningSums SumProducts(const double* row,
                                                      const double* x,
                                                      int count) {
  RunningSums s;
  const int quads = count / 4 * 4;
  for (int n = 0; n < quads; n += 4) {
    s.a0 += row[n] * x[n];
    s.a1 += row[n + 1] * x[n + 1];
    s.a2 += row[n + 2] * x[n + 2];
    s.a3 += row[n + 3] * x[n + 3];
  }
  for (int n = quads; n < count; ++n) s.a0 += row[n] * x[n];
  return s;
}

}  // namespace

void DstI(const double* in, double* out, int m, DstBasis* basis) {
  const double* matrix = basis->For(m);
  // Trailing zero inputs add nothing: skip them (the decoder's coefficients
  // are mostly zero past the last significant one). Where the sums split
  // depends on how many are left, but encoder and decoder transform the same
  // inputs, so they compute the same bits.
  int used = m;
  while (used > 0 && in[used - 1] == 0.0) --used;
  for (int k = 0; k < m; ++k) {
    out[k] = SumProducts(matrix + static_cast<size_t>(k) * m, in, used).Total();
  }
}

void ForwardDstI(const double* in, double* out, int m, DstBasis* basis) {
  const double* matrix = basis->For(m);
  const int half = m / 2;
  thread_local std::vector<double> folded;
  folded.resize(2 * static_cast<size_t>(half));
  double* sums = folded.data();
  double* differences = sums + half;
  for (int n = 0; n < half; ++n) {
    sums[n] = in[n] + in[m - 1 - n];
    differences[n] = in[n] - in[m - 1 - n];
  }
  for (int k = 0; k < m; ++k) {
    const double* row = matrix + static_cast<size_t>(k) * m;
    RunningSums s = SumProducts(row, k % 2 == 0 ? sums : differences, half);
    // The middle input of an odd length: its entry is 0 in odd rows.
    if (m % 2 == 1 && k % 2 == 0) s.a1 += row[half] * in[half];
    out[k] = s.Total();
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

namespace {

// Priors of the adaptive models, applied at every reset (every intra frame or
// block): the zero decision and the first four magnitude-class decisions
// ("class > i") of each of the 8 selectors of 12 contexts. They were
// measured as the mean state of each model just before its reset (models
// updated at least 8 times) over `codec_rd --quick` on the development clips
// (every clip at 30 Hz and its own rate, both modes, the swept rates), and
// are kept where at least 100 such states were seen. Without them a model
// restarted at 1/2 every second and relearned; models carried across
// resets (which would break decoding from an intra frame) measured 3.6 %
// (low delay) and 6.6 % (block) smaller at 45 dB, the upper bound of what
// priors can give; these give 2.6 % and 4.2 %. Measured on clips they were
// not made from (priors from the CMU clips, rates on the Bandai Namco ones,
// and the other way round): 0.6 % and 2.2 %, 1.6 % and 3.2 % at 45 dB.
constexpr int kPriorContexts = 12;
constexpr int kPriorBits = 5;
// How many observed bits a prior counts as (AdaptiveBit::WithPrior).
// (codec_rd --quick, low-delay / P and block / min(P, D16) at 45 dB, 30 Hz:
// 1.313 / 1.026 at 1, 1.302 / 1.029 at 3, 1.309 / 1.033 at 7.)
constexpr int kPriorUpdates = 3;

// P(bit == 0) x 256 of the zero decision and the first four magnitude-class
// decisions of each selector, per context; 0: no prior (kept at 1/2).
constexpr uint8_t kModelPriors[kPriorContexts][kIntegerSelectors][kPriorBits] =
    {
        // low-delay rotation residuals
        {
            {210, 205, 205, 198, 0},
            {153, 182, 202, 203, 0},
            {97, 122, 175, 200, 200},
            {65, 70, 115, 171, 196},
            {51, 45, 69, 112, 168},
            {44, 34, 48, 71, 110},
            {40, 28, 35, 49, 72},
            {60, 28, 35, 43, 52},
        },
        // low-delay translation residuals
        {
            {238, 232, 0, 0, 0},
            {224, 204, 215, 0, 0},
            {214, 130, 187, 0, 0},
            {219, 55, 97, 0, 0},
            {222, 0, 0, 0, 0},
            {194, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 0
        {
            {36, 193, 0, 0, 0},
            {46, 100, 149, 0, 0},
            {37, 54, 90, 113, 0},
            {29, 36, 52, 73, 84},
            {24, 24, 29, 40, 42},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {20, 20, 21, 23, 24},
        },
        // block coefficients, class 1
        {
            {0, 0, 0, 0, 0},
            {84, 136, 0, 0, 0},
            {53, 82, 117, 0, 0},
            {35, 45, 67, 101, 0},
            {25, 29, 37, 41, 49},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 2
        {
            {101, 0, 0, 0, 0},
            {55, 100, 153, 0, 0},
            {38, 53, 82, 120, 0},
            {29, 35, 51, 66, 0},
            {27, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 3
        {
            {0, 0, 0, 0, 0},
            {79, 125, 0, 0, 0},
            {46, 68, 107, 0, 0},
            {31, 40, 59, 82, 0},
            {22, 30, 39, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 4
        {
            {139, 169, 0, 0, 0},
            {82, 134, 173, 0, 0},
            {46, 66, 102, 148, 0},
            {33, 40, 57, 74, 91},
            {26, 30, 41, 51, 48},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 5
        {
            {79, 127, 176, 0, 0},
            {49, 104, 160, 167, 0},
            {37, 56, 91, 126, 168},
            {29, 38, 55, 74, 90},
            {25, 28, 38, 54, 66},
            {25, 23, 36, 42, 67},
            {20, 24, 23, 30, 0},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 6
        {
            {84, 143, 187, 0, 0},
            {51, 121, 177, 172, 0},
            {37, 62, 110, 152, 178},
            {29, 41, 64, 88, 110},
            {25, 31, 46, 72, 88},
            {24, 26, 40, 52, 78},
            {21, 20, 22, 32, 52},
            {0, 0, 0, 0, 0},
        },
        // block coefficients, class 7
        {
            {89, 158, 198, 185, 0},
            {66, 144, 201, 202, 199},
            {46, 78, 124, 175, 201},
            {34, 51, 86, 114, 134},
            {25, 35, 58, 92, 120},
            {22, 28, 42, 64, 88},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
        },
        // block keys
        {
            {166, 93, 66, 63, 67},
            {103, 133, 0, 0, 0},
            {49, 58, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {0, 0, 0, 0, 0},
            {20, 20, 21, 22, 22},
        },
        // block significant-coefficient counts
        {
            {211, 125, 60, 0, 0},
            {125, 125, 149, 0, 0},
            {77, 31, 39, 68, 233},
            {55, 28, 24, 30, 50},
            {19, 20, 20, 33, 237},
            {18, 18, 19, 22, 45},
            {18, 18, 18, 17, 22},
            {0, 0, 0, 0, 0},
        },
};

void ApplyPriors(IntegerContext& ctx, int context) {
  for (int s = 0; s < kIntegerSelectors; ++s) {
    IntegerContext::Selector& sel = ctx.selectors[s];
    AdaptiveBit* bits[kPriorBits] = {&sel.zero, &sel.more[0], &sel.more[1],
                                     &sel.more[2], &sel.more[3]};
    for (int b = 0; b < kPriorBits; ++b) {
      const int p = kModelPriors[context][s][b];
      if (p > 0) *bits[b] = AdaptiveBit::WithPrior(p, kPriorUpdates);
    }
  }
}

// The initial state, computed once.
const GroupModels& InitialModels() {
  static const GroupModels initial = [] {
    GroupModels m;
    ApplyPriors(m.rotation, 0);
    for (IntegerContext& c : m.component) ApplyPriors(c, 0);
    ApplyPriors(m.translation, 1);
    for (int k = 0; k < kCoefficientContexts; ++k) {
      ApplyPriors(m.coefficients[k], 2 + k);
    }
    ApplyPriors(m.key, 10);
    ApplyPriors(m.last, 11);
    ApplyPriors(m.position_key, 10);
    ApplyPriors(m.position_last, 11);
    return m;
  }();
  return initial;
}

}  // namespace

void GroupModels::Reset() { *this = InitialModels(); }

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
                         double translation_units_per_degree,
                         const std::vector<double>& reference_pose)
    : group(g), units_per_degree(translation_units_per_degree) {
  channels = skeleton.group_channels(g);
  for (int c : channels) {
    const motion::ChannelInfo& info = skeleton.channel(c);
    rotation.push_back(motion::IsRotation(info.type));
    if (rotation.back()) ++rotations;
    intra_base.push_back(!reference_pose.empty() ? reference_pose[c]
                         : rotation.back()
                             ? 0.0
                             : skeleton.joint(info.joint)
                                   .offset[motion::ChannelAxis(info.type)]);
  }
  joint_of.assign(channels.size(), -1);
  for (int i = 0; i + 2 < size(); ++i) {
    const int joint = skeleton.channel(channels[i]).joint;
    bool whole = true;
    for (int j = i; j < i + 3; ++j) {
      whole =
          whole && rotation[j] && skeleton.channel(channels[j]).joint == joint;
    }
    if (!whole) continue;
    for (int j = i; j < i + 3; ++j)
      joint_of[j] = static_cast<int>(joints.size());
    joints.push_back(i);
    i += 2;
  }
}

void JointBasis::Add(const double* e) {
  Rotate(e);
  Order();
}

void JointBasis::Rotate(const double* e) {
  double y[3];
  for (int c = 0; c < 3; ++c) {
    y[c] = v_[c] * e[0] + v_[3 + c] * e[1] + v_[6 + c] * e[2];
  }
  constexpr double d = kJointCovarianceDecay;
  for (int r = 0; r < 3; ++r) {
    for (int c = r; c < 3; ++c) {
      a_[3 * r + c] = d * a_[3 * r + c] + y[r] * y[c];
      a_[3 * c + r] = a_[3 * r + c];
    }
  }
  if (y[0] == 0 && y[1] == 0 && y[2] == 0) return;
  // One Jacobi rotation (Numerical Recipes'), at the off-diagonal entry of
  // largest magnitude (the first of equals in the order (0, 1), (0, 2),
  // (1, 2)): A' = J^T A J, V' = V J, J the rotation in the (p, q) plane
  // that zeroes A'pq.
  int p = 0, q = 1;
  if (std::abs(a_[2]) > std::abs(a_[3 * p + q])) p = 0, q = 2;
  if (std::abs(a_[5]) > std::abs(a_[3 * p + q])) p = 1, q = 2;
  {
    const double apq = a_[3 * p + q];
    // Components p and q nearly uncorrelated already: the rotation would
    // change little.
    if (!(apq * apq >
          kMinCorrelationSquared * (a_[3 * p + p] * a_[3 * q + q]))) {
      return;
    }
    const double theta = (a_[3 * q + q] - a_[3 * p + p]) / (2 * apq);
    const double magnitude = std::abs(theta);
    double t = magnitude > 1e150
                   ? 1 / (2 * magnitude)
                   : 1 / (magnitude + std::sqrt(magnitude * magnitude + 1));
    if (theta < 0) t = -t;
    const double c = 1 / std::sqrt(t * t + 1);
    const double s = t * c;
    for (int k = 0; k < 3; ++k) {
      const double akp = a_[3 * k + p], akq = a_[3 * k + q];
      a_[3 * k + p] = c * akp - s * akq;
      a_[3 * k + q] = s * akp + c * akq;
    }
    for (int k = 0; k < 3; ++k) {
      const double apk = a_[3 * p + k], aqk = a_[3 * q + k];
      a_[3 * p + k] = c * apk - s * aqk;
      a_[3 * q + k] = s * apk + c * aqk;
    }
    for (int k = 0; k < 3; ++k) {
      const double vkp = v_[3 * k + p], vkq = v_[3 * k + q];
      v_[3 * k + p] = c * vkp - s * vkq;
      v_[3 * k + q] = s * vkp + c * vkq;
    }
  }
}

void JointBasis::Order() {
  // Columns by A's diagonal, largest first; equal ones keep their order.
  std::array<int, 3> order = {0, 1, 2};
  for (int i = 1; i < 3; ++i) {
    for (int j = i; j > 0 && a_[4 * order[j]] > a_[4 * order[j - 1]]; --j) {
      std::swap(order[j], order[j - 1]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    for (int r = 0; r < 3; ++r) basis_[3 * r + k] = v_[3 * r + order[k]];
  }
}

std::array<double, 9> KeyAxisBasis(const double* key_offsets, double step) {
  const double x = key_offsets[0], y = key_offsets[1], z = key_offsets[2];
  const double norm2 = x * x + y * y + z * z;
  const double min_norm = kKeyAxisMinSteps * step;
  if (!(norm2 > min_norm * min_norm)) return {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const double inverse = 1 / std::sqrt(norm2);
  const double a[3] = {x * inverse, y * inverse, z * inverse};
  int smallest = 0;
  for (int r = 1; r < 3; ++r) {
    if (std::abs(a[r]) < std::abs(a[smallest])) smallest = r;
  }
  // b = a x e (e the unit vector of channel `smallest`), normalized.
  double b[3] = {0, 0, 0};
  const int r1 = (smallest + 1) % 3, r2 = (smallest + 2) % 3;
  b[r1] = a[r2];
  b[r2] = -a[r1];
  const double b_inverse = 1 / std::sqrt(b[r1] * b[r1] + b[r2] * b[r2]);
  b[r1] *= b_inverse;
  b[r2] *= b_inverse;
  const double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                       a[0] * b[1] - a[1] * b[0]};
  return {a[0], b[0], c[0], a[1], b[1], c[1], a[2], b[2], c[2]};
}

void ComponentsToChannels(const std::array<double, 9>& v, int m, double* rows) {
  for (int k = 0; k < m; ++k) {
    const double z0 = rows[k], z1 = rows[m + k], z2 = rows[2 * m + k];
    for (int r = 0; r < 3; ++r) {
      rows[size_t{1} * r * m + k] =
          v[3 * r] * z0 + v[3 * r + 1] * z1 + v[3 * r + 2] * z2;
    }
  }
}

void LowDelayResiduals(const GroupLayout& layout,
                       const std::vector<JointBasis>& joints,
                       const int64_t* levels, int step_index, bool intra,
                       double* residuals) {
  for (int i = 0; i < layout.size(); ++i) {
    if (intra || layout.joint_of[i] < 0) {
      residuals[i] = levels[i] * layout.Step(i, step_index);
    }
  }
  if (intra) return;
  const double step = StepForIndex(step_index);
  for (size_t j = 0; j < layout.joints.size(); ++j) {
    const int i = layout.joints[j];
    const double z[3] = {levels[i] * step, levels[i + 1] * step,
                         levels[i + 2] * step};
    FromComponents(joints[j].Basis(), z, &residuals[i]);
  }
}

std::array<double, 9> JointKeyBasis(const GroupLayout& layout, int j,
                                    const int64_t* key_levels, int step_index) {
  const double step = StepForIndex(step_index);
  const int i = layout.joints[j];
  double offsets[3];
  for (int r = 0; r < 3; ++r) {
    offsets[r] = key_levels[i + r] * step * kKeyStepScale;
  }
  return KeyAxisBasis(offsets, step);
}

void JointInteriorsToChannels(const GroupLayout& layout,
                              const int64_t* key_levels, int step_index, int m,
                              double* dequantized) {
  if (m <= 0) return;
  for (size_t j = 0; j < layout.joints.size(); ++j) {
    ComponentsToChannels(
        JointKeyBasis(layout, static_cast<int>(j), key_levels, step_index), m,
        dequantized + size_t{1} * layout.joints[j] * m);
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
