#include "metrics/causal_vmse.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>
#include <utility>

#include "Eigen/LU"
#include "absl/strings/str_cat.h"
#include "metrics/error_measures.h"
#include "motion/status_macros.h"

namespace mocast::metrics {

namespace {

// c A^n and A^n are taken as zero once below this fraction of their peak.
constexpr double kDecayTolerance = 1e-9;
// Bounds the decay search (a filter this slow needs a rate far above any
// motion capture's).
constexpr int64_t kMaxDecayFrames = int64_t{1} << 22;

}  // namespace

absl::StatusOr<CausalVmseFilter> CausalVmseFilter::Create(
    const VmseBands& bands, double sample_rate_hz, int num_channels) {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0.0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sample rate ", sample_rate_hz, " Hz is not finite and positive"));
  }
  if (num_channels < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("channel count ", num_channels, " is below 1"));
  }
  RETURN_IF_ERROR(ValidateVmseBands(bands));
  CausalVmseFilter filter = Build(bands, sample_rate_hz, num_channels);
  filter.BuildStateSpace();
  return filter;
}

CausalVmseFilter CausalVmseFilter::Build(const VmseBands& bands,
                                         double sample_rate_hz,
                                         int num_channels) {
  CausalVmseFilter filter;
  filter.num_channels_ = num_channels;
  filter.sample_rate_hz_ = sample_rate_hz;
  filter.weights_.push_back(bands.weights[0]);
  for (size_t i = 0; i < bands.edges_hz.size(); ++i) {
    // Frequencies of a sampled signal stop at Nyquist: the bands above an
    // edge there are empty, so the weights above it never apply.
    if (bands.edges_hz[i] >= sample_rate_hz / 2.0) break;
    filter.edges_hz_.push_back(bands.edges_hz[i]);
    filter.weights_.push_back(bands.weights[i + 1]);
  }
  for (double edge : filter.edges_hz_) {
    const double k = std::tan(std::numbers::pi * edge / sample_rate_hz);
    Crossover crossover;
    for (int i = 0; i < kSections; ++i) {
      const double damping = kSectionDamping[i];
      const double norm = 1.0 / (1.0 + damping * k + k * k);
      const double a1 = 2.0 * (k * k - 1.0) * norm;
      const double a2 = (1.0 - damping * k + k * k) * norm;
      crossover.low_pass[i] = {k * k * norm, 2.0 * k * k * norm, k * k * norm,
                               a1, a2};
      crossover.all_pass[i] = {a2, a1, 1.0, a1, a2};
    }
    filter.crossovers_.push_back(crossover);
  }
  const int edges = static_cast<int>(filter.crossovers_.size());
  // Per edge: the low-pass twice and the all-pass on the rest; above the
  // first edge also the all-pass on the lower bands.
  filter.num_stages_ =
      edges == 0 ? 0 : 3 * kSections + 4 * kSections * (edges - 1);
  filter.state_size_ = 2 * filter.num_stages_;

  const size_t n = num_channels;
  filter.num_groups_ = (num_channels + kLanes - 1) / kLanes;
  const size_t padded = static_cast<size_t>(filter.num_groups_) * kLanes;
  filter.state_.assign(padded * filter.state_size_, 0.0);
  filter.padded_in_.assign(padded, 0.0);
  filter.padded_out_.assign(padded, 0.0);
  filter.first_input_.assign(n, 0.0);
  filter.basis_.assign(filter.state_size_, 0.0);
  filter.next_basis_.assign(filter.state_size_, 0.0);
  filter.cross_.assign(filter.state_size_ * n, 0.0);
  filter.gram_ = Eigen::MatrixXd::Zero(filter.state_size_, filter.state_size_);
  return filter;
}

void CausalVmseFilter::BuildStateSpace() {
  const int m = state_size_;
  // A one-channel copy run from chosen states: column j of A is the next
  // state from unit state j with input 0, c_j its output; b and d come from
  // the zero state with input 1.
  CausalVmseFilter one =
      Build(VmseBands{edges_hz_, weights_}, sample_rate_hz_, 1);
  auto step = [&one, m](const Eigen::VectorXd& state, double x,
                        Eigen::VectorXd* next) {
    for (int i = 0; i < m; ++i) one.state_[one.StateIndex(0, i)] = state[i];
    double y = 0.0;
    one.RunStages(&x, &y);
    for (int i = 0; i < m; ++i) (*next)[i] = one.state_[one.StateIndex(0, i)];
    return y;
  };
  a_.resize(m, m);
  b_.resize(m);
  c_.resize(m);
  Eigen::VectorXd next(m);
  for (int j = 0; j < m; ++j) {
    c_[j] = step(Eigen::VectorXd::Unit(m, j), 0.0, &next);
    a_.col(j) = next;
  }
  d_ = step(Eigen::VectorXd::Zero(m), 1.0, &b_);
  // The fixed point s = A s + b: every pole is inside the unit circle.
  unit_state_ = m == 0 ? Eigen::VectorXd()
                       : Eigen::VectorXd((Eigen::MatrixXd::Identity(m, m) - a_)
                                             .partialPivLu()
                                             .solve(b_));

  decay_frames_ = 0;
  if (m > 0) {
    Eigen::RowVectorXd r = c_;
    double peak = r.norm();
    while (decay_frames_ < kMaxDecayFrames &&
           r.norm() > kDecayTolerance * peak) {
      r = r * a_;
      peak = std::max(peak, r.norm());
      ++decay_frames_;
    }
    Eigen::MatrixXd power = a_;
    matrix_decay_frames_ = 1;
    const double norm = a_.norm();
    while (matrix_decay_frames_ < kMaxDecayFrames &&
           power.norm() > kDecayTolerance * norm) {
      power = power * power;
      matrix_decay_frames_ *= 2;
    }
  }
  Reset();
}

void CausalVmseFilter::Reset() {
  frames_ = 0;
  for (int i = 0; i < state_size_; ++i) basis_[i] = c_[i];
  std::fill(cross_.begin(), cross_.end(), 0.0);
  gram_.setZero();
}

void CausalVmseFilter::RunStages(const double* error, double* weighted) {
  const int n = num_channels_;
  if (crossovers_.empty()) {
    for (int c = 0; c < n; ++c) weighted[c] = weights_[0] * error[c];
    return;
  }
  using Lanes = Eigen::Array<double, kLanes, 1>;
  using LaneMap = Eigen::Map<Lanes>;
  std::copy(error, error + n, padded_in_.begin());
  const double top = weights_.back();
  for (int g = 0; g < num_groups_; ++g) {
    double* state =
        state_.data() + static_cast<size_t>(g) * state_size_ * kLanes;
    // Inlined: it runs 22 times per lane group and frame.
    auto stage = [&state](const Biquad& q, const Lanes& in)
        __attribute__((always_inline)) {
      LaneMap s1(state);
      LaneMap s2(state + kLanes);
      const Lanes y = q.b0 * in + s1;
      s1 = q.b1 * in - q.a1 * y + s2;
      s2 = q.b2 * in - q.a2 * y;
      state += 2 * kLanes;
      return y;
    };
    Lanes rest = LaneMap(padded_in_.data() + g * kLanes);
    Lanes acc = Lanes::Zero();
    for (size_t k = 0; k < crossovers_.size(); ++k) {
      const Crossover& x = crossovers_[k];
      if (k > 0) {
        for (const Biquad& q : x.all_pass) acc = stage(q, acc);
      }
      Lanes low = rest;
      for (int pass = 0; pass < 2; ++pass) {
        for (const Biquad& q : x.low_pass) low = stage(q, low);
      }
      Lanes all = rest;
      for (const Biquad& q : x.all_pass) all = stage(q, all);
      acc += weights_[k] * low;
      // Linkwitz-Riley: low + high = all-pass, so the high band is the
      // difference.
      rest = all - low;
    }
    LaneMap(padded_out_.data() + g * kLanes) = acc + top * rest;
  }
  std::copy(padded_out_.begin(), padded_out_.begin() + n, weighted);
}

void CausalVmseFilter::Process(const double* error, double* weighted) {
  const int n = num_channels_;
  const int m = state_size_;
  if (frames_ == 0) {
    // Start in the steady state for a constant input of error[c].
    for (int c = 0; c < n; ++c) {
      for (int i = 0; i < m; ++i)
        state_[StateIndex(c, i)] = unit_state_[i] * error[c];
    }
    std::copy(error, error + n, first_input_.begin());
  }
  RunStages(error, weighted);
  if (frames_ < decay_frames_) {
    const double* r = basis_.data();
    for (int c = 0; c < n; ++c) {
      const double y = weighted[c];
      double* x = cross_.data() + static_cast<size_t>(c) * m;
      for (int i = 0; i < m; ++i) x[i] += y * r[i];
    }
    for (int j = 0; j < m; ++j) {
      for (int i = 0; i < m; ++i) gram_(i, j) += r[i] * r[j];
    }
    for (int j = 0; j < m; ++j) {
      double sum = 0.0;
      for (int i = 0; i < m; ++i) sum += r[i] * a_(i, j);
      next_basis_[j] = sum;
    }
    basis_.swap(next_basis_);
  }
  ++frames_;
}

void CausalVmseFilter::PeriodicCorrection(double* out) const {
  const int n = num_channels_;
  const int m = state_size_;
  if (frames_ == 0 || m == 0) {
    std::fill(out, out + n, 0.0);
    return;
  }
  // With S the state now and s0 = e(0) u the start state, the periodic
  // steady state at frame 0 is sp = (I - A^N)^-1 (S - A^N s0), and the
  // periodic output differs from the causal one by c A^n (sp - s0).
  Eigen::MatrixXd state(m, n);
  for (int c = 0; c < n; ++c) {
    for (int i = 0; i < m; ++i) state(i, c) = state_[StateIndex(c, i)];
  }
  const Eigen::Map<const Eigen::RowVectorXd> first(first_input_.data(), n);
  const Eigen::MatrixXd start = unit_state_ * first;
  Eigen::MatrixXd periodic;
  if (frames_ >= matrix_decay_frames_) {
    periodic = state;
  } else {
    Eigen::MatrixXd power = Eigen::MatrixXd::Identity(m, m);
    Eigen::MatrixXd square = a_;
    for (int64_t e = frames_; e > 0; e >>= 1) {
      if (e & 1) power = power * square;
      if (e > 1) square = square * square;
    }
    periodic = (Eigen::MatrixXd::Identity(m, m) - power)
                   .partialPivLu()
                   .solve(state - power * start);
  }
  const Eigen::MatrixXd delta = periodic - start;
  const Eigen::MatrixXd gram_delta = gram_ * delta;
  const Eigen::Map<const Eigen::MatrixXd> cross(cross_.data(), m, n);
  for (int c = 0; c < n; ++c) {
    out[c] = 2.0 * cross.col(c).dot(delta.col(c)) +
             delta.col(c).dot(gram_delta.col(c));
  }
}

double CausalVmseFilter::Magnitude(double hz) const {
  // The stages of RunStages, on the frequency response of each biquad.
  using Complex = std::complex<double>;
  const double omega = 2.0 * std::numbers::pi * hz / sample_rate_hz_;
  const Complex z1 = std::polar(1.0, -omega);  // z^-1
  const Complex z2 = z1 * z1;
  auto response = [&](const Biquad& q) {
    return (q.b0 + q.b1 * z1 + q.b2 * z2) / (1.0 + q.a1 * z1 + q.a2 * z2);
  };
  Complex acc = 0.0;
  Complex rest = 1.0;
  for (size_t k = 0; k < crossovers_.size(); ++k) {
    Complex low_pass = 1.0;
    Complex all_pass = 1.0;
    for (int i = 0; i < kSections; ++i) {
      low_pass *= response(crossovers_[k].low_pass[i]);
      all_pass *= response(crossovers_[k].all_pass[i]);
    }
    if (k > 0) acc *= all_pass;
    const Complex low = low_pass * low_pass * rest;
    acc += weights_[k] * low;
    rest = all_pass * rest - low;
  }
  return std::abs(acc + weights_.back() * rest);
}

}  // namespace mocast::metrics
