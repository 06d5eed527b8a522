#include "flexspace/dynamics/model.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "flexspace/dynamics/mode_shapes.hpp"
#include "dynamics_kernels.hpp"
#include "small_cholesky.hpp"

namespace flexspace {

namespace {

// Gauss-Legendre nodes and weights on [-1, 1] (Newton on P_m), used composite over panels.
void gauss_legendre(int m, std::vector<double>& nodes, std::vector<double>& weights) {
  const double pi = 3.14159265358979323846;
  nodes.resize(static_cast<std::size_t>(m));
  weights.resize(static_cast<std::size_t>(m));
  for (int i = 0; i < m; ++i) {
    double z = std::cos(pi * (i + 0.75) / (m + 0.5));
    double dp = 0.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = z;
      for (int k = 2; k <= m; ++k) {
        const double pk = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = pk;
      }
      dp = m * (z * p1 - p0) / (z * z - 1.0);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    nodes[static_cast<std::size_t>(i)] = z;
    weights[static_cast<std::size_t>(i)] = 2.0 / ((1.0 - z * z) * dp * dp);
  }
}

}  // namespace

Model::Model(const PlantParams& params) : params_(params) {
  if (const std::string err = validation_error(params); !err.empty()) {
    throw std::invalid_argument(err);
  }
  const int n = params.n_modes;
  const double l2 = params.l2, rho = params.rho;
  total_mass_ = params.m0 + params.m1 + rho * l2;

  wavenumbers_ = ModalVector::Constant(n, std::numeric_limits<double>::quiet_NaN());
  ModalVector roots = ModalVector::Zero(n);  // b_i l2, solved once for the whole quadrature
  if (params.shapes == ShapeFamily::kCantilever) {
    for (int i = 0; i < n; ++i) {
      roots(i) = cantilever_root(i + 1);
      wavenumbers_(i) = roots(i) / l2;
    }
  }

  // Composite Gauss-Legendre: 16 panels x 20 points integrates the shape products (entire
  // functions of bounded wavenumber, or polynomials) to machine precision for n <= kMaxModes.
  std::vector<double> gx, gw;
  gauss_legendre(20, gx, gw);
  const int panels = 16;
  const double h = l2 / panels;

  shape_gram_ = ModalMatrix::Zero(n, n);
  stiffness_ = ModalMatrix::Zero(n, n);
  shape_integral_ = ModalVector::Zero(n);
  shape_first_moment_ = ModalVector::Zero(n);
  ModalVector phi(n), phi_dd(n);
  // The cantilever shapes' constants per mode (cantilever_shape's, computed once here rather than
  // at each of the 640 evaluations: a model is built per run of a sweep).
  ModalVector b = ModalVector::Zero(n), s = ModalVector::Zero(n), half_one_minus_s = ModalVector::Zero(n),
              half_one_plus_s = ModalVector::Zero(n);
  for (int i = 0; i < n && params.shapes == ShapeFamily::kCantilever; ++i) {
    const double bl = roots(i), denom = std::sinh(bl) + std::sin(bl);
    b(i) = bl / l2;
    s(i) = (std::cosh(bl) + std::cos(bl)) / denom;
    half_one_minus_s(i) = 0.5 * (std::sin(bl) - std::cos(bl) - std::exp(-bl)) / denom;
    half_one_plus_s(i) = 0.5 * (1.0 + s(i));
  }
  for (int p = 0; p < panels; ++p) {
    for (std::size_t g = 0; g < gx.size(); ++g) {
      const double x = (p + 0.5 * (gx[g] + 1.0)) * h;
      const double w = 0.5 * h * gw[g];
      for (int i = 0; i < n; ++i) {
        if (params.shapes == ShapeFamily::kCantilever) {
          // phi and phi'' of cantilever_shape from one exp and one sin/cos pair.
          const double bx = b(i) * x, e = std::exp(bx);
          const double hyp = half_one_minus_s(i) * e + half_one_plus_s(i) / e;
          const double c = std::cos(bx), sn = std::sin(bx);
          phi(i) = hyp - c + s(i) * sn;
          phi_dd(i) = b(i) * b(i) * (hyp + c - s(i) * sn);
        } else {
          phi(i) = shape_function(params.shapes, i + 1, l2, x, 0);
          phi_dd(i) = shape_function(params.shapes, i + 1, l2, x, 2);
        }
      }
      shape_gram_.noalias() += w * phi * phi.transpose();
      stiffness_.noalias() += w * phi_dd * phi_dd.transpose();
      shape_integral_ += w * phi;
      shape_first_moment_ += w * x * phi;
    }
  }
  stiffness_ *= params.EI;
  if (params.shapes == ShapeFamily::kCantilever) {
    // The eigenfunctions are orthogonal: keep the exact diagonal structure rather than
    // quadrature round-off in the off-diagonal terms.
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        if (i != j) {
          shape_gram_(i, j) = 0.0;
          stiffness_(i, j) = 0.0;
        }
      }
    }
  }
  stiffness_is_diagonal_ = true;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) stiffness_is_diagonal_ = stiffness_is_diagonal_ && (i == j || stiffness_(i, j) == 0.0);
  }
  damping_ = ModalMatrix::Zero(n, n);
  for (int i = 0; i < n; ++i) {
    damping_(i, i) = 2.0 * params.damping_ratio[static_cast<std::size_t>(i)] *
                     std::sqrt(stiffness_(i, i) * rho * shape_gram_(i, i));
  }

  // Beam basis (1, x, phi_1..phi_n): the beam's velocity is linear in these (docs/model.md).
  const int nb = n + 2;
  beam_gram_ = BasisMatrix::Zero(nb, nb);
  beam_gram_(0, 0) = l2;
  beam_gram_(0, 1) = beam_gram_(1, 0) = 0.5 * l2 * l2;
  beam_gram_(1, 1) = l2 * l2 * l2 / 3.0;
  for (int i = 0; i < n; ++i) {
    beam_gram_(0, 2 + i) = beam_gram_(2 + i, 0) = shape_integral_(i);
    beam_gram_(1, 2 + i) = beam_gram_(2 + i, 1) = shape_first_moment_(i);
  }
  beam_gram_.bottomRightCorner(n, n) = shape_gram_;
  beam_gram_ *= rho;
  beam_moment_ = beam_gram_.col(0);  // rho * int beta_k * 1 dx

  Eigen::LLT<BasisMatrix> llt(beam_gram_);
  if (llt.info() != Eigen::Success) {
    std::ostringstream os;
    os.precision(17);
    os << "PlantParams.l2 = " << l2 << ", rho = " << rho << ", n_modes = " << n
       << ": the beam's mass Gram of (1, x, phi_1..phi_n) is numerically singular (link too small or shape"
          " functions dependent)";
    throw std::invalid_argument(os.str());
  }
  effective_gram_ = ExtendedBasisMatrix::Zero(nb + 1, nb + 1);
  effective_gram_.topLeftCorner(nb, nb) = beam_gram_;
  effective_gram_(nb, nb) = params.m1;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxBasis + 1, 1> first_moment(nb + 1);
  first_moment.head(nb) = beam_moment_;
  first_moment(nb) = params.m1;
  effective_gram_.noalias() -= (1.0 / total_mass_) * first_moment * first_moment.transpose();
  kernels_ = &dynamics_kernels(n);
  flexible_gram_structured_ = true;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) flexible_gram_structured_ = flexible_gram_structured_ && (i == j || beam_gram_(2 + i, 2 + j) == 0.0);
  }
  flexible_gram_diagonal_ = beam_gram_.diagonal().segment(2, n);
  flexible_gram_moment_ = beam_moment_.segment(2, n) / std::sqrt(total_mass_);
  flexible_mass_factor_ = effective_gram_.block(2, 2, n, n);
  if (!detail::cholesky_in_place(flexible_mass_factor_, n)) {
    throw std::invalid_argument("the flexible block of the mass matrix is not positive definite (degenerate shapes)");
  }
  flexible_mass_factor_inverse_ = ModalMatrix::Identity(n, n);
  for (int j = 0; j < n; ++j) detail::forward_substitute(flexible_mass_factor_, n, flexible_mass_factor_inverse_.col(j));
  flexible_mass_factor_inverse_.triangularView<Eigen::StrictlyUpper>().setZero();

  // D_fr = U C(q): the columns u0 = G_0f + G_cf, u1 = l1 G_0f + a1 G_cf, u2 = G_1f (f: the modal
  // rows) times a 3x3 matrix of the joint angles' cosines (dynamics.cpp, torque_response_kernel).
  coupling_basis_ = RigidToModal::Zero(n, kNumRigid);
  for (int i = 0; i < n; ++i) {
    const double g0 = effective_gram_(0, 2 + i), gc = effective_gram_(nb, 2 + i);
    coupling_basis_(i, 0) = g0 + gc;
    coupling_basis_(i, 1) = params.l1 * g0 + params.a1 * gc;
    coupling_basis_(i, 2) = effective_gram_(1, 2 + i);
  }
  // Rotor i spins at r_i . q' (r_1 = (1, N_1, 0), r_2 = (1, 1, N_2)): a constant quadratic form in q'.
  const double J1r = params.rotor_inertia[0], J2r = params.rotor_inertia[1];
  const Vector3 r1(1.0, params.gear_ratio[0], 0.0), r2(1.0, 1.0, params.gear_ratio[1]);
  rotor_block_ = J1r * r1 * r1.transpose() + J2r * r2 * r2.transpose();
  has_rotors_ = J1r != 0.0 || J2r != 0.0;

  const RigidToModal Y = flexible_mass_factor_inverse_ * coupling_basis_;  // L_f^-1 U
  coupling_gram_ = Y.transpose() * Y;                                     // U^T D_ff^-1 U
  coupling_solve_ = flexible_mass_factor_inverse_.transpose() * Y;        // D_ff^-1 U
}

}  // namespace flexspace
