// The orthonormal DCT-II of length n, and its inverse (the DCT-III), for the
// D16 baseline (bench/baseline_d16.h):
//   X[k] = s_k sum_{i<n} x[i] cos(pi (2i + 1) k / (2n)),
//   s_0 = sqrt(1/n), s_k = sqrt(2/n) for k > 0.
// The basis is orthonormal, so the inverse is its transpose and the
// transform preserves the sum of squares.
//
// Thread-safety: a DctBasis is immutable after construction; share it freely.
#ifndef MOCAST_BENCH_DCT_H_
#define MOCAST_BENCH_DCT_H_

#include <vector>

namespace mocast::bench {

class DctBasis {
 public:
  // n >= 1.
  explicit DctBasis(int n);

  int size() const { return n_; }
  // Row k, column i: s_k cos(pi (2i + 1) k / (2n)).
  double at(int k, int i) const { return basis_[k * n_ + i]; }

  // out[k] = sum_i at(k, i) in[i]; `in` and `out` hold n values and do not
  // overlap.
  void Forward(const double* in, double* out) const;
  // out[i] = sum_k at(k, i) in[k].
  void Inverse(const double* in, double* out) const;

 private:
  int n_;
  std::vector<double> basis_;  // row-major n x n
};

}  // namespace mocast::bench

#endif  // MOCAST_BENCH_DCT_H_
