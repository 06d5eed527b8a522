#include "flexspace/dynamics/dynamics.hpp"

#include <cmath>

#include "flexspace/dynamics/mode_shapes.hpp"

namespace flexspace {

namespace {

inline Vector2 unit(double a) { return {std::cos(a), std::sin(a)}; }
inline Vector2 normal(double a) { return {-std::sin(a), std::cos(a)}; }
inline double cross(const Vector2& a, const Vector2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Fills the velocity coefficients of every body (docs/model.md section 2, "kinematics pass"):
//   beam point x:  v(x) = sum_k beta_k(x) M_k q',  beta = (1, x, phi_1..phi_n)
//   link centroid: v_C1 = J_C1 q'
// and, when `with_bias`, their velocity-product accelerations b_k = (d/dt M_k) q', a_C1.
// Each M_k is the Jacobian dP_k/dq of the position coefficient P_k (r(x) = sum_k beta_k P_k with
// P = (O2, e2, eta_i n2)), which is what makes h = sum A^T (dA/dt) q' the Lagrangian bias
// (docs/model.md section 5).
void kinematics(const Model& model, Data& d, const ConstVectorRef& q, const ConstVectorRef& qd,
                bool with_bias) {
  const PlantParams& p = model.params();
  const int n = model.n_modes(), nb = model.n_basis();
  const double phi0 = q(0), phi1 = phi0 + q(1), phi2 = phi1 + q(2);
  const Vector2 e0 = unit(phi0), e1 = unit(phi1), e2 = unit(phi2);
  const Vector2 n0 = normal(phi0), n1 = normal(phi1), n2 = normal(phi2);

  auto& M = d.basis_jacobian;  // columns: th0, th1, th2, eta_1..eta_n (relative angles)
  M.setZero();
  // basis 1: rigid translation of the link root O2
  M.block<2, 1>(0, 0) = p.l0 * n0 + p.l1 * n1;
  M.block<2, 1>(0, 1) = p.l1 * n1;
  // basis x: rotation of the undeformed link about O2
  M.block<2, 1>(2, 0) = n2;
  M.block<2, 1>(2, 1) = n2;
  M.block<2, 1>(2, 2) = n2;
  // basis phi_i: deflection rate along n2 and rotation of the deflection
  for (int i = 0; i < n; ++i) {
    const int r = 2 * (2 + i);
    const Vector2 rot = -q(3 + i) * e2;
    M.block<2, 1>(r, 0) = rot;
    M.block<2, 1>(r, 1) = rot;
    M.block<2, 1>(r, 2) = rot;
    M.block<2, 1>(r, 3 + i) = n2;
  }
  auto& J1 = d.link1_jacobian;
  J1.setZero();
  J1.col(0) = p.l0 * n0 + p.a1 * n1;
  J1.col(1) = p.a1 * n1;

  const auto& U = model.beam_gram_factor();
  const auto& g = model.beam_moment();
  // Factored Jacobian: sum_j N_j^T N_j = sum_kl G_kl M_k^T M_l with N_j = sum_k U_jk M_k.
  for (int j = 0; j < nb; ++j) {
    auto Nj = d.factored_jacobian.middleRows<2>(2 * j);
    Nj.setZero();
    for (int k = j; k < nb; ++k) Nj.noalias() += U(j, k) * M.middleRows<2>(2 * k);
  }
  d.momentum_jacobian = p.m1 * J1;
  for (int k = 0; k < nb; ++k) d.momentum_jacobian.noalias() += g(k) * M.middleRows<2>(2 * k);

  if (!with_bias) return;
  const double w0 = qd(0), w1 = w0 + qd(1), w2 = w1 + qd(2);
  auto& b = d.basis_bias;
  b.segment<2>(0) = -p.l0 * w0 * w0 * e0 - p.l1 * w1 * w1 * e1;
  b.segment<2>(2) = -w2 * w2 * e2;
  for (int i = 0; i < n; ++i) {
    b.segment<2>(2 * (2 + i)) = -2.0 * qd(3 + i) * w2 * e2 - q(3 + i) * w2 * w2 * n2;
  }
  d.link1_bias = -p.l0 * w0 * w0 * e0 - p.a1 * w1 * w1 * e1;
  for (int j = 0; j < nb; ++j) {
    Vector2 bj = Vector2::Zero();
    for (int k = j; k < nb; ++k) bj += U(j, k) * b.segment<2>(2 * k);
    d.factored_bias.segment<2>(2 * j) = bj;
  }
  d.momentum_bias = p.m1 * d.link1_bias;
  for (int k = 0; k < nb; ++k) d.momentum_bias += g(k) * b.segment<2>(2 * k);
}

// D = sum_kl G_kl M_k^T M_l + m1 J_C1^T J_C1 - (1/M) P^T P + rotational terms (docs/model.md 5).
void assemble_mass_matrix(const Model& model, Data& d) {
  const PlantParams& p = model.params();
  auto& D = d.mass_matrix;
  D.noalias() = d.factored_jacobian.transpose() * d.factored_jacobian;
  D.noalias() += p.m1 * d.link1_jacobian.transpose() * d.link1_jacobian;
  // The base translation is eliminated by the fixed centre of mass: subtract M |v_c|^2.
  D.noalias() -= (1.0 / model.total_mass()) * d.momentum_jacobian.transpose() * d.momentum_jacobian;
  D(0, 0) += p.J0 + p.J1;  // phi0' = th0',  phi1' = th0' + th1'
  D(0, 1) += p.J1;
  D(1, 0) += p.J1;
  D(1, 1) += p.J1;
}

// h = the same quadratic forms with one factor replaced by the velocity-product accelerations,
// plus [0; K eta + C_d eta'] (docs/model.md 5).
void assemble_bias(const Model& model, Data& d, const ConstVectorRef& q, const ConstVectorRef& qd) {
  const PlantParams& p = model.params();
  const int n = model.n_modes();
  auto& h = d.bias_forces;
  h.noalias() = d.factored_jacobian.transpose() * d.factored_bias;
  h.noalias() += p.m1 * d.link1_jacobian.transpose() * d.link1_bias;
  h.noalias() -= (1.0 / model.total_mass()) * d.momentum_jacobian.transpose() * d.momentum_bias;
  h.tail(n).noalias() += model.stiffness() * q.tail(n) + model.damping() * qd.tail(n);
}

bool all_finite(const ConstVectorRef& v) { return v.allFinite(); }

}  // namespace

const MatrixX& mass_matrix(const Model& model, Data& data, const ConstVectorRef& q) noexcept {
  kinematics(model, data, q, q, false);
  assemble_mass_matrix(model, data);
  return data.mass_matrix;
}

const VectorX& bias_forces(const Model& model, Data& data, const ConstVectorRef& q,
                           const ConstVectorRef& qd) noexcept {
  kinematics(model, data, q, qd, true);
  assemble_bias(model, data, q, qd);
  return data.bias_forces;
}

void mass_matrix_and_bias(const Model& model, Data& data, const ConstVectorRef& q,
                          const ConstVectorRef& qd) noexcept {
  kinematics(model, data, q, qd, true);
  assemble_mass_matrix(model, data);
  assemble_bias(model, data, q, qd);
}

Status forward_dynamics(const Model& model, Data& data, const ConstVectorRef& q,
                        const ConstVectorRef& qd, const ConstVectorRef& tau) noexcept {
  const int nd = model.n_dof();
  if (q.size() != nd || qd.size() != nd || tau.size() != kNumRigid) return Status::kBadSize;
  if (!all_finite(q) || !all_finite(qd) || !all_finite(tau)) return Status::kNonFiniteInput;
  mass_matrix_and_bias(model, data, q, qd);
  data.mass_cholesky.compute(data.mass_matrix);
  if (data.mass_cholesky.info() != Eigen::Success) return Status::kSingularMassMatrix;
  data.tmp_rhs = -data.bias_forces;
  data.tmp_rhs.head<kNumRigid>() += tau;
  data.acceleration = data.tmp_rhs;
  data.mass_cholesky.solveInPlace(data.acceleration);
  return data.acceleration.allFinite() ? Status::kOk : Status::kNonFiniteState;
}

void reduced_dynamics(const Model& model, Data& data, const ConstVectorRef& q,
                      const ConstVectorRef& qd) noexcept {
  const int n = model.n_modes();
  mass_matrix_and_bias(model, data, q, qd);
  const auto& D = data.mass_matrix;
  data.flexible_block = D.bottomRightCorner(n, n);
  data.flexible_ldlt.compute(data.flexible_block);
  data.flexible_solve = D.bottomLeftCorner(n, kNumRigid);
  data.flexible_ldlt.solveInPlace(data.flexible_solve);  // X = Dff^-1 Dfr
  data.reduced_mass = D.topLeftCorner<kNumRigid, kNumRigid>();
  data.reduced_mass.noalias() -= D.topRightCorner(kNumRigid, n) * data.flexible_solve;
  data.reduced_bias = data.bias_forces.head<kNumRigid>();
  data.reduced_bias.noalias() -= data.flexible_solve.transpose() * data.bias_forces.tail(n);
}

double kinetic_energy(const Model& model, Data& data, const ConstVectorRef& q,
                      const ConstVectorRef& qd) noexcept {
  mass_matrix(model, data, q);
  return 0.5 * qd.dot(data.mass_matrix * qd);
}

double potential_energy(const Model& model, const ConstVectorRef& q) noexcept {
  const int n = model.n_modes();
  return 0.5 * q.tail(n).dot(model.stiffness() * q.tail(n));
}

double total_energy(const Model& model, Data& data, const ConstVectorRef& q,
                    const ConstVectorRef& qd) noexcept {
  return kinetic_energy(model, data, q, qd) + potential_energy(model, q);
}

namespace {
// Position coefficients P_k of the beam, p(x) = sum_k beta_k(x) P_k (relative to O0), and the
// velocity coefficients V_k = M_k q', written out from the geometry (not from Data).
struct BeamCoefficients {
  Vector2 P[kMaxBasis];
  Vector2 V[kMaxBasis];
  Vector2 c1, v1;
};
BeamCoefficients beam_coefficients(const Model& model, const ConstVectorRef& q, const ConstVectorRef& qd) {
  const PlantParams& p = model.params();
  const double phi0 = q(0), phi1 = phi0 + q(1), phi2 = phi1 + q(2);
  const double w0 = qd(0), w1 = w0 + qd(1), w2 = w1 + qd(2);
  BeamCoefficients c;
  c.P[0] = p.l0 * unit(phi0) + p.l1 * unit(phi1);
  c.V[0] = p.l0 * w0 * normal(phi0) + p.l1 * w1 * normal(phi1);
  c.P[1] = unit(phi2);
  c.V[1] = w2 * normal(phi2);
  for (int i = 0; i < model.n_modes(); ++i) {
    c.P[2 + i] = q(3 + i) * normal(phi2);
    c.V[2 + i] = qd(3 + i) * normal(phi2) - q(3 + i) * w2 * unit(phi2);
  }
  c.c1 = p.l0 * unit(phi0) + p.a1 * unit(phi1);
  c.v1 = p.l0 * w0 * normal(phi0) + p.a1 * w1 * normal(phi1);
  return c;
}
}  // namespace

double angular_momentum(const Model& model, const ConstVectorRef& q, const ConstVectorRef& qd) noexcept {
  const PlantParams& p = model.params();
  const BeamCoefficients c = beam_coefficients(model, q, qd);
  const auto& G = model.beam_gram();
  const auto& g = model.beam_moment();
  const int nb = model.n_basis();
  double L = p.m1 * cross(c.c1, c.v1);
  Vector2 mp = p.m1 * c.c1, mv = p.m1 * c.v1;  // first moments of mass and momentum about O0
  for (int k = 0; k < nb; ++k) {
    for (int l = 0; l < nb; ++l) L += G(k, l) * cross(c.P[k], c.V[l]);
    mp += g(k) * c.P[k];
    mv += g(k) * c.V[k];
  }
  L -= cross(mp, mv) / model.total_mass();  // transfer from O0 to the centre of mass
  const double w0 = qd(0), w1 = w0 + qd(1);
  return L + p.J0 * w0 + p.J1 * w1;
}

Vector2 center_of_mass_offset(const Model& model, const ConstVectorRef& q) noexcept {
  const PlantParams& p = model.params();
  const double phi0 = q(0), phi1 = phi0 + q(1), phi2 = phi1 + q(2);
  Vector2 mp = p.m1 * (p.l0 * unit(phi0) + p.a1 * unit(phi1));
  const Vector2 root = p.l0 * unit(phi0) + p.l1 * unit(phi1);
  const auto& g = model.beam_moment();
  mp += g(0) * root + g(1) * unit(phi2);
  for (int i = 0; i < model.n_modes(); ++i) mp += g(2 + i) * q(3 + i) * normal(phi2);
  return mp / model.total_mass();
}

Vector2 flexible_link_point(const Model& model, const ConstVectorRef& q, double x) noexcept {
  const PlantParams& p = model.params();
  const double phi0 = q(0), phi1 = phi0 + q(1), phi2 = phi1 + q(2);
  double u = 0.0;
  for (int i = 0; i < model.n_modes(); ++i) u += q(3 + i) * shape_function(p.shapes, i + 1, p.l2, x, 0);
  const Vector2 rel = p.l0 * unit(phi0) + p.l1 * unit(phi1) + x * unit(phi2) + u * normal(phi2);
  return rel - center_of_mass_offset(model, q);
}

BodyPositions body_positions(const Model& model, const ConstVectorRef& q) noexcept {
  const PlantParams& p = model.params();
  const double phi0 = q(0), phi1 = phi0 + q(1);
  const Vector2 c = center_of_mass_offset(model, q);
  BodyPositions b;
  b.base = -c;
  b.joint1 = p.l0 * unit(phi0) - c;
  b.link1_centroid = b.joint1 + p.a1 * unit(phi1);
  b.joint2 = b.joint1 + p.l1 * unit(phi1);
  b.tip = flexible_link_point(model, q, p.l2);
  return b;
}

}  // namespace flexspace
