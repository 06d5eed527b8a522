// The dynamics instantiated per number of modes (internal header, not installed).
//
// D, h, the Schur complement of D and the acceleration solve are templates on n = 1..kMaxModes,
// so that every loop has a compile-time length and every block a fixed size; Model picks the
// table for its n once, at construction, and the public free functions call through it (one
// indirect call per function, no dispatch on n inside, no virtual call).
#pragma once

#include <cmath>
#include <limits>

#include "flexspace/dynamics/data.hpp"
#include "flexspace/dynamics/model.hpp"

namespace flexspace {

//! sin and cos of phi1 = th1 and phi2 = th1 + th2: the only angles D and h depend on (evaluated
//! in the base frame, phi0 = 0).
struct BaseFrameTrig {
  double phi1 = std::numeric_limits<double>::quiet_NaN(), phi2 = 0.0, s1 = 0.0, c1 = 1.0, s2 = 0.0, c2 = 1.0;
};

//! The trigonometry of (phi1, phi2) (libm, or the thread's kept values of the same angles).
BaseFrameTrig base_frame_trig_of(double phi1, double phi2) noexcept;
//! The trigonometry of (phi1, phi2) from that of nearby angles `ref` by the addition theorems
//! (within a few ulp of libm; libm itself beyond 1e-2 rad). The implicit integrator's Newton
//! passes and difference columns move the angles by beta' dt^2 |dx|, its steps by about dt th'.
// Forced inline (Eigen's portable macro): it sits in every Newton pass, and as a call it cost more than its body.
EIGEN_ALWAYS_INLINE BaseFrameTrig base_frame_trig_near(const BaseFrameTrig& ref, double phi1, double phi2) noexcept {
  // sin and cos of the small differences by their series to d^7 and d^6, whose first neglected
  // terms, d^9 / 9! and d^8 / 8!, are below 3e-21 for |d| <= 1e-2 (far below an ulp of the result).
  constexpr double kNearAngle = 1e-2;
  const double d1 = phi1 - ref.phi1, d2 = phi2 - ref.phi2;
  if (!(std::abs(d1) <= kNearAngle && std::abs(d2) <= kNearAngle)) return base_frame_trig_of(phi1, phi2);
  const auto small_sincos = [](double d, double& s, double& c) {
    const double dd = d * d;
    s = d * (1.0 - dd * (1.0 / 6.0 - dd * (1.0 / 120.0 - dd * (1.0 / 5040.0))));
    c = 1.0 - dd * (0.5 - dd * (1.0 / 24.0 - dd * (1.0 / 720.0)));
  };
  BaseFrameTrig t;
  t.phi1 = phi1;
  t.phi2 = phi2;
  double sd, cd;
  small_sincos(d1, sd, cd);
  t.s1 = ref.s1 * cd + ref.c1 * sd;
  t.c1 = ref.c1 * cd - ref.s1 * sd;
  small_sincos(d2, sd, cd);
  t.s2 = ref.s2 * cd + ref.c2 * sd;
  t.c2 = ref.c2 * cd - ref.s2 * sd;
  return t;
}

struct DynamicsKernels {
  //! D and/or h at (q, qd) into data.mass_matrix / data.bias_forces.
  void (*assemble)(const Model&, Data&, const double* q, const double* qd, bool with_mass, bool with_bias) noexcept;
  //! Y, D_req (checked positive definite), y and C_req from data.mass_matrix / data.bias_forces;
  //! false if D_req is not positive definite.
  bool (*reduce)(const Model&, Data&) noexcept;
  //! assemble (D and h) then reduce (with the bias) in one call.
  bool (*assemble_and_reduce)(const Model&, Data&, const double* q, const double* qd) noexcept;
  //! q'' into acc (n_dof) from the reduced quantities of a Data after reduce.
  Status (*accelerate)(const Model&, const Data& reduced, const double* tau, double* acc) noexcept;
  //! D(q) qdd + h(q, qd) into out (n_dof), without forming D.
  void (*inverse_dynamics)(const Model&, const double* q, const double* qd, const double* qdd, double* out) noexcept;
  //! The same with the trigonometry of q's angles given.
  void (*inverse_dynamics_with_trig)(const Model&, const BaseFrameTrig& trig, const double* q, const double* qd,
                                     const double* qdd, double* out) noexcept;
  //! D(q)^-1 [tau; 0] into acc (n_dof): the acceleration a torque adds at q (no bias).
  Status (*torque_response)(const Model&, const double* q, const double* tau, double* acc) noexcept;
};

//! f += K eta + C_d eta' (n entries): C_d is diagonal (modal damping), and K is multiplied by its
//! diagonal alone when it has no other entry.
template <int N>
inline void add_elastic_forces(const Model& model, const double* eta, const double* etad, double* f) noexcept {
  const double* K = model.stiffness().data();
  const double* C = model.damping().data();
  if (model.stiffness_is_diagonal()) {
    for (int i = 0; i < N; ++i) f[i] += K[i * (N + 1)] * eta[i];
  } else {
    Eigen::Map<Eigen::Matrix<double, N, 1>> out(f);
    out.noalias() += Eigen::Map<const Eigen::Matrix<double, N, N>>(K) * Eigen::Map<const Eigen::Matrix<double, N, 1>>(eta);
  }
  for (int i = 0; i < N; ++i) f[i] += C[i * (N + 1)] * etad[i];
}

//! out = G_ff v, the modal block of the effective Gram (D_ff) times v (n entries).
template <int N>
inline void flexible_gram_times(const Model& model, const double* v, double* out) noexcept {
  if (model.flexible_gram_is_diagonal_plus_rank_one()) {
    const double* d = model.flexible_gram_diagonal().data();
    const double* w = model.flexible_gram_moment().data();
    double wv = 0.0;
    for (int i = 0; i < N; ++i) wv += w[i] * v[i];
    for (int i = 0; i < N; ++i) out[i] = d[i] * v[i] - w[i] * wv;
    return;
  }
  const Eigen::Map<const Eigen::Matrix<double, N + 3, N + 3>> G(model.effective_gram().data());
  Eigen::Map<Eigen::Matrix<double, N, 1>> result(out);
  result.noalias() = G.template block<N, N>(2, 2) * Eigen::Map<const Eigen::Matrix<double, N, 1>>(v);
}

//! The table for n_modes in 1..kMaxModes.
const DynamicsKernels& dynamics_kernels(int n_modes) noexcept;

}  // namespace flexspace
