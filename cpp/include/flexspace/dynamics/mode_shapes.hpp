// Assumed-mode shape functions of the flexible link and their integrals.
#pragma once

#include "flexspace/dynamics/params.hpp"

namespace flexspace {

//! i-th root (i = 1, 2, ...) of 1 + cos(z) cosh(z) = 0, solved to machine precision.
double cantilever_root(int i) noexcept;

//! Shape function phi_i(x) (i = 1..n) and its derivatives, for 0 <= x <= l2.
//! `derivative` = 0, 1 or 2. The cantilever form is evaluated in a cancellation-free way.
double shape_function(ShapeFamily family, int i, double l2, double x, int derivative = 0) noexcept;

//! The cantilever eigenfunction for a root bl = b l2 already solved (cantilever_root): what
//! shape_function evaluates, without solving the root again at every x.
double cantilever_shape(double bl, double l2, double x, int derivative) noexcept;

}  // namespace flexspace
