// What the group encoder and the group decoder share: quantizer steps,
// the backward-adaptive predictor of the low-delay mode, the DST-I and the
// coefficient weighting of the block mode, and the adaptive models of a
// group. Both sides run exactly this code on exactly the same data
// (reconstructions), so their states stay identical bit for bit.
//
// Nothing here is thread-safe; every object belongs to one coder.
#ifndef MOCAST_CODEC_GROUP_CODER_SHARED_H_
#define MOCAST_CODEC_GROUP_CODER_SHARED_H_

#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "codec/adaptive_bit.h"
#include "codec/integer_coder_shared.h"
#include "codec/stream_header.h"
#include "motion/joint_group.h"
#include "motion/skeleton.h"

namespace mocast::codec {

// Quantizer step indices: step(i) = 180 * 2^((i - kMaxStepIndex) / 8)
// degrees, i in [0, kMaxStepIndex]: about 5e-7 to 180 degrees (the finest
// keeps 360 / step below 2^30; the coarsest sends almost nothing).
inline constexpr int kMaxStepIndex = 228;
inline constexpr double kCoarsestStepDegrees = 180.0;
double StepForIndex(int index);
// The index whose step is nearest `degrees` (on the log scale), clamped to
// [0, kMaxStepIndex]; -1 if `degrees` is not a positive finite number.
int IndexForStep(double degrees);

// Levels of magnitude kLevelEscape or more are coded as an escape followed
// by the level in 40 raw bits; quantizers clamp levels to kMaxLevel.
inline constexpr int32_t kLevelEscape = int32_t{1} << 30;
inline constexpr int64_t kMaxLevel = (int64_t{1} << 39) - 1;

// Skeleton units per degree used to scale the step of translation channels:
// a root displacement of one step moves the figure as much as a one-step
// rotation at the hip moves the foot (half the figure's extent, from the
// rest pose, times pi/180). At least 1e-6.
double TranslationUnitsPerDegree(const motion::Skeleton& skeleton);

// Low-delay predictor: p = r1 + beta * (r1 - r2) with beta chosen per channel
// among kBetas by the smallest decayed sum of past |errors| on the
// reconstruction (so the decoder makes the same choice; ties to the largest).
inline constexpr std::array<double, 3> kBetas = {0.0, 0.5, 1.0};
// After a frame whose level was 0 (no news of the channel) the velocity term
// is damped by this factor. Without it a run of zero levels (a coarse step,
// a skipped packet) reconstructs the last velocity again and again, and the
// predictor's costs, measured on those reconstructions, keep choosing it: a
// limb drifts on until its error passes the dead zone (at the coarsest step
// 117 degrees). Measured with codec_rd --quick, low-delay / P at 35 / 45 /
// 55 dB, 30 Hz: 1.322 / 1.291 / 1.232 undamped, 1.266 / 1.270 / 1.221 at
// 0.9, 1.229 / 1.258 / 1.221 at 0.85, 1.189 / 1.251 / 1.221 at 0.75, 1.203
// / 1.268 / 1.237 at 0.65, 1.209 / 1.295 / 1.255 at 0.5 (native 1.386 /
// 1.305 / 1.228 -> 1.139 / 1.244 / 1.223 at 0.75).
inline constexpr double kZeroLevelVelocityDamping = 0.75;

struct ChannelHistory {
  double r1 = 0;   // last reconstruction (rotations wrapped to [-180, 180))
  double r2 = 0;   // the one before
  int frames = 0;  // reconstructions since the last intra frame, up to 2
  std::array<double, kBetas.size()> cost{};
  // |k| of the last coded level (an intra value's or a residual's, in a
  // joint's components: see JointBasis), for the selectors.
  uint32_t last_magnitude = 0;
  // Whether the last reconstruction added nothing to the prediction (an
  // intra level or a reconstructed residual of 0): Predict then damps the
  // velocity.
  bool quiet = true;
  // Block mode: |level| of each coefficient of the previous block, and its
  // count of significant coefficients.
  std::vector<uint32_t> previous_block;
  uint32_t previous_last = 0;

  // |level| of coefficient k in the previous block (0 past its end).
  uint32_t PreviousCoefficient(int k) const {
    return k < static_cast<int>(previous_block.size()) ? previous_block[k] : 0;
  }

  double Predict(bool rotation) const;
  // Records a reconstruction and updates the predictor costs.
  void Commit(double recon, bool rotation);
  // Back to the state of a new history, keeping previous_block's storage
  // (so that decoding allocates nothing at an intra block).
  void Reset() {
    std::vector<uint32_t> block = std::move(previous_block);
    *this = ChannelHistory();
    block.clear();
    previous_block = std::move(block);
  }
};

// Low-delay mode: the three rotation channels of a joint are quantized as
// components along the eigenvectors of the decayed covariance of their
// past reconstructed residuals (a backward-adaptive Karhunen-Loeve
// transform; the decoder keeps the same covariance). A joint's Euler angles
// move together when it turns about an axis that is not one of its channel
// axes, so their residuals are correlated; quantized along the principal
// axes, one or two components carry most of the motion. The basis is
// orthonormal, so the squared error and the step keep their meaning.
// Components are coded in contexts of their own, by rank (GroupModels::
// component). Measured with codec_rd --quick, low-delay / P at 45 dB (30
// Hz / native): 1.219 / 1.215 channel by channel; with the basis and the
// rotation residuals' context, decay 0.8 / 0.9 / 0.95 / 0.98: 1.191 /
// 1.178, 1.192 / 1.179, 1.196 / 1.184, 1.200 / 1.185; at 0.9 with the
// components' own contexts 1.182 / 1.164 (low-delay-cq / P 1.029 / 0.993
// -> 1.005 / 0.953). A dead zone of 0.08 or 0.22 for the components
// instead of the channels' 0.15: 1.183 / 1.155 and 1.206 / 1.184.
inline constexpr double kJointCovarianceDecay = 0.9;

// The covariance of one joint's reconstructed residuals, tracked in a
// basis that follows its eigenvectors: the state is an orthonormal V and
// the covariance in it, A = V^T C V; each residual e updates A by y y^T,
// y = V^T e, and one Jacobi rotation at A's largest off-diagonal entry
// turns V and A towards A's diagonal, unless the two components it
// couples are nearly uncorrelated already (apq^2 <= kMinCorrelationSquared
// app aqq). Computing the eigenvectors anew each frame (8 Jacobi sweeps)
// took the low-delay decoder of the bundled clip at 16 kbit/s from 24.6 to
// 8.6 M channel-samples/s (15.2 with one sweep); tracked, rotating every
// frame, 15.2, and rotating only above a correlation of 0.1, 17.1 (the
// decoder without joints: 21 to 29 on this VM, which varies that much);
// codec_rd --quick low-delay / P at 45 dB, 30 Hz / native: recomputed
// 1.182 / 1.164, tracked 1.185 / 1.165, above a correlation of 0.05 /
// 0.1 / 0.2: 1.183 / 1.161, 1.186 / 1.163, 1.186 / 1.164. Deterministic:
// + - * / and sqrt only (IEEE-exact, compiled without contraction), the
// same on every platform.
class JointBasis {
 public:
  static constexpr double kMinCorrelationSquared = 0.01;

  // Back to no history: V = I, A = 0.
  void Reset() { *this = JointBasis(); }
  // A = kJointCovarianceDecay * A + y y^T for the residual e[0..2] (y = V^T
  // e), then the rotation (none if y is 0).
  void Add(const double* e);
  // The basis for the next frame: V's columns (v[3 * row + k]) ordered by
  // A's diagonal, largest first (ties keep their order).
  const std::array<double, 9>& Basis() const { return basis_; }

 private:
  void Rotate(const double* e);
  void Order();  // basis_ from v_ and a_

  std::array<double, 9> v_ = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // v_[3 * r + c]
  std::array<double, 9> a_{};                              // a_[3 * r + c]
  std::array<double, 9> basis_ = {1, 0, 0, 0, 1, 0, 0, 0, 1};
};

// z = V^T u (channel values to components) and u = V z.
inline void ToComponents(const std::array<double, 9>& v, const double* u,
                         double* z) {
  for (int k = 0; k < 3; ++k) {
    z[k] = v[k] * u[0] + v[3 + k] * u[1] + v[6 + k] * u[2];
  }
}
inline void FromComponents(const std::array<double, 9>& v, const double* z,
                           double* u) {
  for (int r = 0; r < 3; ++r) {
    u[r] = v[3 * r] * z[0] + v[3 * r + 1] * z[1] + v[3 * r + 2] * z[2];
  }
}

// Block mode: a joint's three interiors (the DSTs of the residuals from
// the lines anchor -> key) are coded as components in an orthonormal basis
// whose first axis is the joint's decoded key offsets (its net turn over
// the block: a joint turning about one axis strays from the line along
// that axis too), unless those are within kKeyAxisMinSteps steps of 0
// (then the identity). The other two axes complete it: b = the unit
// vector of a x e, e the channel axis on which |a| is smallest (the first
// of equals), and c = a x b. Measured with codec_rd --quick, block /
// min(P, D16) at 45 dB (30 Hz / native): 0.963 / 0.819 channel by channel,
// 0.928 / 0.785 in this basis (block-cq 0.839 / 0.690 -> 0.806 / 0.665);
// kKeyAxisMinSteps 0.5 / 1 / 2 / 4: 0.928 / 0.785, 0.927 / 0.785, 0.928 /
// 0.785, 0.930 / 0.787; contexts of their own for the second and third
// components' coefficients and counts: 0.926 / 0.785 (not kept).
inline constexpr double kKeyAxisMinSteps = 2.0;
std::array<double, 9> KeyAxisBasis(const double* key_offsets, double step);
// In place: three rows of m components (row j: component j's DST
// coefficients) to the three channels' (v as above: v[3 * channel + j]).
void ComponentsToChannels(const std::array<double, 9>& v, int m, double* rows);

// Block mode: orthonormal DST-I of length m (self-inverse):
// out[k] = sqrt(2 / (m + 1)) sum_n in[n] sin(pi (k + 1) (n + 1) / (m + 1)).
// `basis` caches the m x m matrices.
class DstBasis;
void DstI(const double* in, double* out, int m, DstBasis* basis);
// DstI for the encoder's forward transforms (block interiors before they
// are quantized): row k's entries n and m - 1 - n are equal up to the sign
// (-1)^k, so it sums m / 2 products with the input's mirrored sums (even k)
// or differences (odd k): half the multiplies (DstI of the interiors was a
// fifth of block encoding at 16 kbit/s). Its rounding differs from DstI's
// in the last bits, which only moves the quantizer's input (a decoder never
// computes it); DstI stays the reconstruction's, which encoder and decoder
// share bit for bit.
void ForwardDstI(const double* in, double* out, int m, DstBasis* basis);

// The DST-I matrices of the last four lengths used: a block coder
// alternates between two (intra blocks have one interior frame fewer than
// inter blocks), or four where seconds of frames split into blocks of two
// lengths (29.97 Hz; a stream's last partial second), and computing m^2
// sines per block took 15 % of block coding (with two kept, 4 % of the
// bench clip's block encoding, looped, went to a third length). The group
// coders of one stream share one.
class DstBasis {
 public:
  // The m x m matrix, row k holding sqrt(2 / (m + 1)) sin(pi (k + 1)
  // (n + 1) / (m + 1)), n = 0..m-1.
  const double* For(int m);

 private:
  static constexpr int kSlots = 4;
  std::array<int, kSlots> m_ = {-1, -1, -1, -1};
  std::array<std::vector<double>, kSlots> matrix_;
  int next_ = 0;  // the slot to fill next
};

// VMSE band weight (seed eq. 6-15: 0.25, 0.5, 1, 2.25 for 0-1, 1-3, 3-7,
// 7+ Hz) of DST-I coefficient k of length m at `sample_rate_hz`: the
// coefficient is a sinusoid of (k + 1) * fs / (2 (m + 1)) Hz.
double CoefficientWeight(int k, int m, double sample_rate_hz);

// |level| clamped to the integer coder's escape magnitude, for selectors.
inline uint32_t LevelMagnitude(int64_t level) {
  return static_cast<uint32_t>(
      std::min<int64_t>(level < 0 ? -level : level, kLevelEscape));
}

// Low-delay mode: the selector of a channel's residual, from its own last
// level and the level of the channel coded just before it.
inline int ResidualSelector(uint32_t previous_same_channel,
                            uint32_t previous_channel) {
  return std::min(kIntegerSelectors - 1,
                  std::max(IntegerMagnitudeBucket(previous_same_channel),
                           IntegerMagnitudeBucket(previous_channel)));
}

// Block mode: the selector of a coefficient, from the magnitude of the one
// before it in this block and of the same coefficient in the previous block.
inline int CoefficientSelector(uint32_t previous_in_block,
                               uint32_t same_in_previous_block) {
  return std::min(kIntegerSelectors - 1,
                  (IntegerMagnitudeBucket(previous_in_block) +
                   IntegerMagnitudeBucket(same_in_previous_block) + 1) /
                      2);
}

// Context (IntegerContext index) of block coefficient k.
inline constexpr int kCoefficientContexts = 8;
int CoefficientContext(int k);

// The adaptive models of one group. Reset at every intra frame.
// Block coding reads only step_changed, step_delta, intra, last, key, the
// position_ contexts and coefficients: a context it comes to read must be
// added to GroupEncoder::AssignForBlockTrial too (a trial coded with a stale
// one would not decode: the determinism tests catch it).
struct GroupModels {
  IntegerContext rotation;  // low-delay residuals
  // Low delay: the components of joints (JointBasis), by rank.
  std::array<IntegerContext, 3> component;
  IntegerContext translation;
  IntegerContext intra;         // intra values
  WideIntegerContext lossless;  // lossless differences
  IntegerContext step_delta;    // quantizer index changes
  IntegerContext last;          // block: last significant coefficient + 1
  IntegerContext key;           // block: keyframe residuals
  // Position channels' intra values, block keys and block counts (the
  // three above are the rotations').
  IntegerContext position_intra, position_key, position_last;
  std::array<IntegerContext, kCoefficientContexts> coefficients;
  AdaptiveBit step_changed;

  // Back to the initial state: every model at 1/2, except the zero and
  // first magnitude-class decisions of the residual, coefficient, key and
  // coefficient-count contexts, which start from priors (kModelPriors).
  void Reset();
};

// The contexts of intra values and of block keys and coefficient counts:
// one for rotations and one for position channels, whose values (often
// constant at the joint's offset) would otherwise share the rotations'
// statistics and relearn them after every reset.
inline IntegerContext& IntraContext(GroupModels& m, bool rotation) {
  return rotation ? m.intra : m.position_intra;
}
inline IntegerContext& KeyContext(GroupModels& m, bool rotation) {
  return rotation ? m.key : m.position_key;
}
inline IntegerContext& LastContext(GroupModels& m, bool rotation) {
  return rotation ? m.last : m.position_last;
}

// The context of a low-delay residual: one per group for rotations and one
// for translations (per-channel contexts measured no better: they learn
// again after every intra frame).
inline IntegerContext& ResidualContext(GroupModels& m, bool rotation) {
  return rotation ? m.rotation : m.translation;
}

// Lossless mode: float32 values as order-preserving unsigned integers.
uint32_t FloatToOrdered(float v);
float OrderedToFloat(uint32_t o);

}  // namespace mocast::codec

namespace mocast::codec {

// The channels of one group and how to quantize them.
struct GroupLayout {
  motion::JointGroup group = motion::JointGroup::kRootTorso;
  std::vector<int> channels;      // frame indices, ascending
  std::vector<uint8_t> rotation;  // per channel of `channels`: 1 if a rotation
  int rotations = 0;              // how many of them are rotations
  // What an intra value is coded relative to, per channel: the stream
  // header's reference pose; without one, for a translation its joint's
  // offset along the channel's axis (files that give every joint position
  // channels hold them at the offset), 0 for a rotation. Rotations' intra
  // values are the wrapped difference from it.
  std::vector<double> intra_base;
  double units_per_degree = 1;  // translation step scale
  // The first index (into `channels`) of each joint whose three rotation
  // channels are consecutive here, ascending: coded as components
  // (low delay: JointBasis; block: KeyAxisBasis).
  std::vector<int> joints;
  // Per channel: the index into `joints` of its joint, or -1.
  std::vector<int> joint_of;

  // `reference_pose`: empty or one value per channel of the skeleton.
  GroupLayout(const motion::Skeleton& skeleton, motion::JointGroup g,
              double translation_units_per_degree,
              const std::vector<double>& reference_pose);
  int size() const { return static_cast<int>(channels.size()); }
  // The step of channel i (index into `channels`) at step index `index`.
  double Step(int i, int index) const {
    return rotation[i] ? StepForIndex(index)
                       : StepForIndex(index) * units_per_degree;
  }
};

// The context of low-delay residual i of `layout`: a joint's component's by
// its rank, else ResidualContext.
inline IntegerContext& ResidualContext(GroupModels& m,
                                       const GroupLayout& layout, int i) {
  const int j = layout.joint_of[i];
  if (j < 0) return ResidualContext(m, layout.rotation[i]);
  return m.component[i - layout.joints[j]];
}

// Low delay: the reconstructed residuals of a frame's `levels` at
// `step_index` (intra: the values from the base), a joint's through its
// basis in `joints` (indexed as layout.joints).
void LowDelayResiduals(const GroupLayout& layout,
                       const std::vector<JointBasis>& joints,
                       const int64_t* levels, int step_index, bool intra,
                       double* residuals);

// Block mode: the basis of joint j's interiors from the key levels of the
// group's channels (KeyAxisBasis of their offsets), and, in place, every
// joint's dequantized components (rows of m per channel of `dequantized`,
// n x m) turned into its channels' coefficients.
std::array<double, 9> JointKeyBasis(const GroupLayout& layout, int j,
                                    const int64_t* key_levels, int step_index);
void JointInteriorsToChannels(const GroupLayout& layout,
                              const int64_t* key_levels, int step_index, int m,
                              double* dequantized);

// Block mode: the step of keyframe residuals and of DST coefficient k
// relative to the channel step.
inline constexpr double kKeyStepScale = 1.0;
inline double CoefficientStepScale(int k, int m, double sample_rate_hz) {
  return 1.0 / CoefficientWeight(k, m, sample_rate_hz);
}

// Block mode: the frames from a block's anchor to its key (the last frame):
// the anchor sits at block position -1 for an inter block (the previous
// block's last reconstruction) and 0 for an intra block. The interior, coded
// as a DST, is the span - 1 frames between them.
inline int BlockSpan(int frames, bool intra) {
  return intra ? frames - 1 : frames;
}
inline int BlockInteriorFrames(int frames, bool intra) {
  return std::max(BlockSpan(frames, intra) - 1, 0);
}

// Block mode: rebuilds one channel of a block from the decoded anchor A (at
// block position -1 for an inter block, 0 for an intra block), key K (at the
// last position) and the dequantized interior DST coefficients (m of them;
// missing ones zero). Writes frames 0..frames-1 of the block into
// out[0], out[stride], ... Rotations are wrapped to [-180, 180).
void ReconstructBlockChannel(double anchor, double key, bool intra, int frames,
                             const double* coefficients, int m, bool rotation,
                             DstBasis* basis, std::vector<double>* scratch,
                             double* out, int stride);

}  // namespace mocast::codec

#endif  // MOCAST_CODEC_GROUP_CODER_SHARED_H_
