#include "flexspace/dynamics/mode_shapes.hpp"

#include <cmath>
#include <limits>

namespace flexspace {

double cantilever_root(int i) noexcept {
  if (i < 1) return std::numeric_limits<double>::quiet_NaN();
  // 1 + cos z cosh z = 0  <=>  g(z) = cos z + 1/cosh z = 0, which is well scaled for large z.
  // The i-th root lies within 0.6 of (i - 1/2) pi, where cos changes sign.
  const double pi = 3.14159265358979323846;
  const double centre = (i - 0.5) * pi;
  double lo = centre - 0.6, hi = centre + 0.6;
  auto g = [](double z) { return std::cos(z) + 1.0 / std::cosh(z); };
  double glo = g(lo);
  for (int it = 0; it < 200 && hi - lo > 4.0 * std::numeric_limits<double>::epsilon() * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    const double gm = g(mid);
    if ((gm > 0.0) == (glo > 0.0)) {
      lo = mid;
      glo = gm;
    } else {
      hi = mid;
    }
  }
  double z = 0.5 * (lo + hi);
  // One Newton step polishes the last bit.
  const double dg = -std::sin(z) - std::tanh(z) / std::cosh(z);
  if (dg != 0.0) z -= g(z) / dg;
  return z;
}

double shape_function(ShapeFamily family, int i, double l2, double x, int derivative) noexcept {
  if (family == ShapeFamily::kPolynomial) {
    // phi_i = (x / l2)^(i + 1)
    const int p = i + 1;
    if (derivative == 0) return std::pow(x / l2, p);
    if (derivative == 1) return p * std::pow(x / l2, p - 1) / l2;
    return p * (p - 1) * std::pow(x / l2, p - 2) / (l2 * l2);
  }
  return cantilever_shape(cantilever_root(i), l2, x, derivative);
}

double cantilever_shape(double bl, double l2, double x, int derivative) noexcept {
  const double b = bl / l2;
  // phi = cosh bx - cos bx - s (sinh bx - sin bx), rewritten with exponentials so that the
  // near-cancellation of cosh and s sinh for large b x is done analytically:
  //   cosh bx - s sinh bx = (1 - s)/2 e^{bx} + (1 + s)/2 e^{-bx},
  //   1 - s = (sin bl - cos bl - e^{-bl}) / (sinh bl + sin bl).
  const double denom = std::sinh(bl) + std::sin(bl);
  const double s = (std::cosh(bl) + std::cos(bl)) / denom;
  const double one_minus_s = (std::sin(bl) - std::cos(bl) - std::exp(-bl)) / denom;
  const double bx = b * x;
  const double ep = 0.5 * one_minus_s * std::exp(bx);
  const double em = 0.5 * (1.0 + s) * std::exp(-bx);
  const double c = std::cos(bx), sn = std::sin(bx);
  switch (derivative) {
    case 0: return ep + em - c + s * sn;
    case 1: return b * (ep - em + sn + s * c);
    default: return b * b * (ep + em + c - s * sn);
  }
}

}  // namespace flexspace
