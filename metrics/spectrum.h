// The discrete Fourier transform of a sequence of any length, exact to
// rounding. Lengths whose prime factors are all small go straight to Eigen's
// FFT (kissfft); a length with a large prime factor (kissfft's generic
// butterfly is O(N * p) for a factor p, so a prime N costs O(N^2)) goes
// through Bluestein's chirp-z algorithm on a power-of-two FFT, so every
// length costs O(N log N).
//
// Pure functions; thread-safe.
#ifndef MOCAST_METRICS_SPECTRUM_H_
#define MOCAST_METRICS_SPECTRUM_H_

#include <complex>
#include <span>
#include <vector>

namespace mocast::metrics {

enum class DftDirection {
  // X(k) = sum_n x(n) exp(-2 pi i k n / N).
  kForward,
  // x(n) = (1/N) sum_k X(k) exp(+2 pi i k n / N): the exact inverse of
  // kForward.
  kInverse,
};

// Returns the transform of `x` (x.size() values; empty in, empty out).
std::vector<std::complex<double>> Dft(std::span<const std::complex<double>> x,
                                      DftDirection direction);

// The forward transform of a real sequence: all N bins (bin N - k is the
// complex conjugate of bin k).
std::vector<std::complex<double>> RealDft(std::span<const double> x);

// The largest prime factor of n (1 for n <= 1). Exposed for tests.
int LargestPrimeFactor(int n);

}  // namespace mocast::metrics

#endif  // MOCAST_METRICS_SPECTRUM_H_
