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

// Sylvester's criterion for a symmetric 3x3 matrix (its lower triangle is read): leading minors
// a00, a00 a11 - a10^2 and det all > 0 (NaN fails too).
template <typename In>
inline bool positive_definite3(const In& A) noexcept {
  const double a00 = A(0, 0), a10 = A(1, 0), a20 = A(2, 0), a11 = A(1, 1), a21 = A(2, 1), a22 = A(2, 2);
  const double c22 = a00 * a11 - a10 * a10;
  const double det = a00 * (a11 * a22 - a21 * a21) + a10 * (a20 * a21 - a10 * a22) + a20 * (a10 * a21 - a20 * a11);
  return a00 > 0.0 && c22 > 0.0 && det > 0.0 && std::isfinite(det);
}

// x = A^-1 b for a symmetric positive definite 3x3 A (lower triangle read) by cofactors: one
// division, every entry read and formed as a scalar (no square roots or divisions in a chain,
// which is what bounds a 3x3 Cholesky's cost, and no vector reloads of scalar stores).
template <typename In>
inline void solve_symmetric3(const In& A, double b0, double b1, double b2, double* x) noexcept {
  const double a00 = A(0, 0), a10 = A(1, 0), a20 = A(2, 0), a11 = A(1, 1), a21 = A(2, 1), a22 = A(2, 2);
  const double c00 = a11 * a22 - a21 * a21, c01 = a20 * a21 - a10 * a22, c02 = a10 * a21 - a20 * a11;
  const double c11 = a00 * a22 - a20 * a20, c12 = a10 * a20 - a00 * a21, c22 = a00 * a11 - a10 * a10;
  const double r = 1.0 / (a00 * c00 + a10 * c01 + a20 * c02);
  x[0] = (c00 * b0 + c01 * b1 + c02 * b2) * r;
  x[1] = (c01 * b0 + c11 * b1 + c12 * b2) * r;
  x[2] = (c02 * b0 + c12 * b1 + c22 * b2) * r;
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
