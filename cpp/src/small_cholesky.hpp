// Small dense Cholesky kernels shared by the dynamics (internal header, not installed).
#pragma once

#include <cmath>

namespace flexspace::detail {

// Cholesky A = L L^T of the leading n x n block in place: L below the diagonal and 1 / L_jj ON
// the diagonal (the diagonal is only ever a divisor, and the divisions are the latency-bound part
// of such a small factorisation). For these small, fixed-maximum-size matrices the plain loop is
// several times faster than Eigen's blocked LLT on dynamic-size storage, and allocates nothing.
// Returns false unless A is positive definite.
template <typename Matrix>
inline bool cholesky_in_place(Matrix& A, int n) noexcept {
  for (int j = 0; j < n; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= A(j, k) * A(j, k);
    if (!(d > 0.0)) return false;  // also catches NaN
    const double inv = 1.0 / std::sqrt(d);
    A(j, j) = inv;
    for (int i = j + 1; i < n; ++i) {
      double s = A(i, j);
      for (int k = 0; k < j; ++k) s -= A(i, k) * A(j, k);
      A(i, j) = s * inv;
    }
  }
  return true;
}

// b <- L^-1 b (forward substitution) with the factor of cholesky_in_place.
template <typename Matrix, typename Vector>
inline void forward_substitute(const Matrix& L, int n, Vector&& b) noexcept {
  for (int i = 0; i < n; ++i) {
    double s = b(i);
    for (int k = 0; k < i; ++k) s -= L(i, k) * b(k);
    b(i) = s * L(i, i);
  }
}

// b <- L^-T b (back substitution) with the factor of cholesky_in_place.
template <typename Matrix, typename Vector>
inline void backward_substitute(const Matrix& L, int n, Vector&& b) noexcept {
  for (int i = n - 1; i >= 0; --i) {
    double s = b(i);
    for (int k = i + 1; k < n; ++k) s -= L(k, i) * b(k);
    b(i) = s * L(i, i);
  }
}

}  // namespace flexspace::detail
