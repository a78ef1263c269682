#include "bench/dct.h"

#include <cmath>
#include <numbers>

namespace mocast::bench {

DctBasis::DctBasis(int n) : n_(n), basis_(static_cast<size_t>(n) * n) {
  for (int k = 0; k < n; ++k) {
    const double s = std::sqrt((k == 0 ? 1.0 : 2.0) / n);
    for (int i = 0; i < n; ++i) {
      basis_[k * n + i] =
          s * std::cos(std::numbers::pi * (2 * i + 1) * k / (2.0 * n));
    }
  }
}

void DctBasis::Forward(const double* in, double* out) const {
  for (int k = 0; k < n_; ++k) {
    double sum = 0;
    for (int i = 0; i < n_; ++i) sum += basis_[k * n_ + i] * in[i];
    out[k] = sum;
  }
}

void DctBasis::Inverse(const double* in, double* out) const {
  for (int i = 0; i < n_; ++i) {
    double sum = 0;
    for (int k = 0; k < n_; ++k) sum += basis_[k * n_ + i] * in[k];
    out[i] = sum;
  }
}

}  // namespace mocast::bench
