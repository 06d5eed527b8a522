// Small dense Cholesky kernels shared by the dynamics (internal header, not installed).
#pragma once

#include <cmath>
#include <utility>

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

// LU with partial pivoting of the leading n x n block in place (unit lower factor below the
// diagonal, U on and above it, row i swapped with piv[i] at step i), for the small
// non-symmetric iteration matrices of the implicit integrator. Returns false if a pivot is zero or
// not finite.
template <typename Matrix>
inline bool lu_in_place(Matrix& A, int n, int* piv) noexcept {
  for (int j = 0; j < n; ++j) {
    int p = j;
    for (int i = j + 1; i < n; ++i) {
      if (std::abs(A(i, j)) > std::abs(A(p, j))) p = i;
    }
    piv[j] = p;
    if (!(std::abs(A(p, j)) > 0.0) || !std::isfinite(A(p, j))) return false;
    if (p != j) {
      for (int k = 0; k < n; ++k) std::swap(A(j, k), A(p, k));
    }
    const double inv = 1.0 / A(j, j);
    for (int i = j + 1; i < n; ++i) {
      const double l = A(i, j) * inv;
      A(i, j) = l;
      for (int k = j + 1; k < n; ++k) A(i, k) -= l * A(j, k);
    }
  }
  return true;
}

// b <- A^-1 b with the factors of lu_in_place.
template <typename Matrix, typename Vector>
inline void lu_solve(const Matrix& LU, int n, const int* piv, Vector&& b) noexcept {
  for (int i = 0; i < n; ++i) {
    if (piv[i] != i) std::swap(b(i), b(piv[i]));
    double s = b(i);
    for (int k = 0; k < i; ++k) s -= LU(i, k) * b(k);
    b(i) = s;
  }
  for (int i = n - 1; i >= 0; --i) {
    double s = b(i);
    for (int k = i + 1; k < n; ++k) s -= LU(i, k) * b(k);
    b(i) = s / LU(i, i);
  }
}

}  // namespace flexspace::detail
