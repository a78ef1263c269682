#include "metrics/spectrum.h"

#include <cstdint>
#include <numbers>

#include "unsupported/Eigen/FFT"

namespace mocast::metrics {

namespace {

using Complex = std::complex<double>;

// Above this prime factor Bluestein (three power-of-two FFTs of at least
// 2N - 1 points) is cheaper than kissfft's generic butterfly.
constexpr int kMaxDirectPrimeFactor = 64;

// Eigen's FFT, forward unscaled, inverse scaled by 1/N.
std::vector<Complex> EigenDft(const std::vector<Complex>& x,
                              DftDirection direction) {
  Eigen::FFT<double> fft;
  std::vector<Complex> out;
  if (direction == DftDirection::kForward) {
    fft.fwd(out, x);
  } else {
    fft.inv(out, x);
  }
  return out;
}

// Forward DFT by Bluestein: with c(n) = exp(-i pi n^2 / N),
// X(k) = c(k) sum_n (x(n) c(n)) conj(c(k - n)), a circular convolution of
// length M >= 2N - 1 done with power-of-two FFTs.
std::vector<Complex> BluesteinForward(std::span<const Complex> x) {
  const int64_t n = static_cast<int64_t>(x.size());
  std::vector<Complex> chirp(n);
  for (int64_t k = 0; k < n; ++k) {
    // n^2 mod 2N keeps the angle argument small, so it stays exact for long
    // sequences.
    const int64_t phase = (k * k) % (2 * n);
    const double angle =
        -std::numbers::pi * static_cast<double>(phase) / static_cast<double>(n);
    chirp[k] = Complex(std::cos(angle), std::sin(angle));
  }
  int64_t m = 1;
  while (m < 2 * n - 1) m *= 2;
  std::vector<Complex> a(m, Complex(0.0, 0.0));
  std::vector<Complex> b(m, Complex(0.0, 0.0));
  for (int64_t k = 0; k < n; ++k) a[k] = x[k] * chirp[k];
  b[0] = std::conj(chirp[0]);
  for (int64_t k = 1; k < n; ++k) {
    b[k] = std::conj(chirp[k]);
    b[m - k] = std::conj(chirp[k]);
  }
  Eigen::FFT<double> fft;
  std::vector<Complex> fa;
  std::vector<Complex> fb;
  fft.fwd(fa, a);
  fft.fwd(fb, b);
  for (int64_t k = 0; k < m; ++k) fa[k] *= fb[k];
  std::vector<Complex> conv;
  fft.inv(conv, fa);
  std::vector<Complex> out(n);
  for (int64_t k = 0; k < n; ++k) out[k] = conv[k] * chirp[k];
  return out;
}

}  // namespace

int LargestPrimeFactor(int n) {
  int largest = 1;
  for (int p = 2; static_cast<int64_t>(p) * p <= n; ++p) {
    while (n % p == 0) {
      largest = p;
      n /= p;
    }
  }
  if (n > 1) largest = n;
  return largest;
}

std::vector<Complex> Dft(std::span<const Complex> x, DftDirection direction) {
  const int n = static_cast<int>(x.size());
  if (n == 0) return {};
  // The DFT of one sample is that sample (and Eigen's kissfft crashes on a
  // length of 1).
  if (n == 1) return {x[0]};
  if (LargestPrimeFactor(n) <= kMaxDirectPrimeFactor) {
    return EigenDft(std::vector<Complex>(x.begin(), x.end()), direction);
  }
  if (direction == DftDirection::kForward) return BluesteinForward(x);
  // The inverse through the forward transform: x = conj(F(conj(X))) / N.
  std::vector<Complex> conjugated(x.begin(), x.end());
  for (Complex& value : conjugated) value = std::conj(value);
  std::vector<Complex> out = BluesteinForward(conjugated);
  for (Complex& value : out) value = std::conj(value) / static_cast<double>(n);
  return out;
}

std::vector<Complex> RealDft(std::span<const double> x) {
  std::vector<Complex> complex_x(x.begin(), x.end());
  return Dft(complex_x, DftDirection::kForward);
}

}  // namespace mocast::metrics
