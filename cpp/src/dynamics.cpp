#include "flexspace/dynamics/dynamics.hpp"

#include <cmath>
#include <limits>

#include "flexspace/dynamics/mode_shapes.hpp"
#include "dynamics_kernels.hpp"
#include "small_cholesky.hpp"

namespace flexspace {

namespace {

inline Vector2 unit(double a) { return {std::cos(a), std::sin(a)}; }
inline Vector2 normal(double a) { return {-std::sin(a), std::cos(a)}; }
inline double cross(const Vector2& a, const Vector2& b) { return a.x() * b.y() - a.y() * b.x(); }

// The sines and cosines of phi1 = th1 and phi2 = th1 + th2 (the base frame, phi0 = 0), kept for
// the last angles this thread saw: the closed loop evaluates the controller's nominal model and
// then the plant at the same state, and the second evaluation reuses the first one's
// trigonometry (a pure function of the angles, so nothing else changes).
inline const BaseFrameTrig& base_frame_trig(double phi1, double phi2) noexcept {
  static thread_local BaseFrameTrig last;
  if (!(phi1 == last.phi1 && phi2 == last.phi2)) {
    last.phi1 = phi1;
    last.phi2 = phi2;
    last.s1 = std::sin(phi1);
    last.c1 = std::cos(phi1);
    last.s2 = std::sin(phi2);
    last.c2 = std::cos(phi2);
  }
  return last;
}

// The rigid block of D in absolute rates but its (2, 2) entry: a00, a01, a11 are constant, a02 and
// a12 depend on the joint angles and on v0 = (G_0f + G_cf) eta, v1 = (l1 G_0f + a1 G_cf) eta.
// One writing for assemble, inverse dynamics and the torque response (the same bits in each).
struct RigidInertia {
  double a00, a01, a11, a02, a12;
};
template <int N>
inline RigidInertia rigid_inertia(const Model& model, double c1, double c02, double s02, double c12, double s12,
                                  double v0, double v1) noexcept {
  constexpr int c = N + 2;
  const PlantParams& p = model.params();
  const Eigen::Map<const Eigen::Matrix<double, N + 3, N + 3>> G(model.effective_gram().data());
  const double l0 = p.l0, l1 = p.l1, a1 = p.a1;
  return {l0 * l0 * (G(0, 0) + 2.0 * G(0, c) + G(c, c)) + p.J0,
          l0 * c1 * (l1 * (G(0, 0) + G(0, c)) + a1 * (G(0, c) + G(c, c))),  // c1 = cos(phi1 - phi0)
          l1 * l1 * G(0, 0) + 2.0 * l1 * a1 * G(0, c) + a1 * a1 * G(c, c) + p.J1,
          l0 * ((G(0, 1) + G(c, 1)) * c02 - v0 * s02), (l1 * G(0, 1) + a1 * G(c, 1)) * c12 - v1 * s12};
}

// The relative-angle rigid block D_rr = T^T D_abs T (suffix sums), symmetric: d00, d01, d02, d11, d12, d22.
struct RigidBlock {
  double d00, d01, d02, d11, d12, d22;
};
inline RigidBlock relative_rigid_block(const RigidInertia& a, double a22) noexcept {
  const double d22 = a22, d12 = a.a12 + a22, d11 = a.a11 + 2.0 * a.a12 + a22;
  return {a.a00 + 2.0 * (a.a01 + a.a02) + d11, a.a01 + a.a02 + d11, a.a02 + d12, d11, d12, d22};
}

// The joint rotors' constant inertia added to D_rr (skipped without rotors, which keeps the bits).
inline RigidBlock with_rotors(const Model& model, RigidBlock b) noexcept {
  if (!model.has_rotors()) return b;
  const Matrix3& R = model.rotor_block();
  b.d00 += R(0, 0);
  b.d01 += R(0, 1);
  b.d02 += R(0, 2);
  b.d11 += R(1, 1);
  b.d12 += R(1, 2);
  b.d22 += R(2, 2);
  return b;
}

// The payload's rotary inertia, T = 1/2 J_t psi'^2 with psi = phi2 + atan(s), s = u'(l2) = p . eta:
// psi' = g . q' with g = (1, 1, 1, p / (1 + s^2)), so Lagrange's equations give J_t psi'' g, i.e.
// D += J_t g g^T and h += J_t (g' . q') g with g' . q' = -2 s (p . eta')^2 / (1 + s^2)^2
// (docs/model.md). `slope_rate` = p . eta'.
struct TipRotation {
  double weight;  //!< 1 / (1 + s^2): g's modal part is weight * p
  double bias;    //!< g' . q'
};
inline TipRotation tip_rotation(double slope, double slope_rate) noexcept {
  const double weight = 1.0 / (1.0 + slope * slope);
  return {weight, -2.0 * slope * slope_rate * slope_rate * weight * weight};
}

// The mass matrix and the bias forces in closed form (docs/model.md, "closed-form assembly").
//
// In absolute-rate coordinates psi' = (w0, w1, w2, eta') with w0 = th0', w1 = th0' + th1',
// w2 = w1 + th2', the velocity of every moving point is a sum over the extended basis
// (beam: 1, x, phi_i; the link-1 centroid c) of beta_k(x) M_k psi', where the M_k are sparse:
//   M_1 = [l0 n0, l1 n1, 0, 0],  M_c = [l0 n0, a1 n1, 0, 0],  M_x = [0, 0, n2, 0],
//   M_phi_i = [0, 0, -eta_i e2, n2 in column eta_i].
// With Gt the effective Gram of the Model (the fixed centre of mass folded in),
//   D_abs = sum_kl Gt_kl M_k^T M_l + diag(J0, J1, 0..),   h_abs = sum_k M_k^T Bt_k,
//   Bt_k = sum_l Gt_kl b_l,  b_l = (d/dt M_l) psi' (the velocity-product accelerations),
// and the relative-angle quantities are D = T^T D_abs T, h = T^T h_abs with the constant
// T = d psi / d q (lower-triangular ones on the rigid block): suffix sums over rigid rows/columns.
// Writing the sparse sums out keeps one evaluation at a few hundred flops (n = 2).
//
// Instantiated for each n (dynamics_kernels.hpp): N, the loops' bounds and the blocks' sizes are
// compile-time constants, and the dynamic-size storage of Model and Data is viewed through
// fixed-size maps (each is sized n_dof x n_dof, column-major, so the layout is the same).
template <int N>
inline void assemble(const Model& model, Data& d, const double* q_data, const double* qd_data, bool with_mass,
              bool with_bias) noexcept {
  constexpr int ND = kNumRigid + N, c = N + 2;  // c: index of the link-1 centroid in Gt
  const PlantParams& p = model.params();
  const Eigen::Map<const Eigen::Matrix<double, N + 3, N + 3>> G(model.effective_gram().data());
  const Eigen::Map<const Eigen::Matrix<double, ND, 1>> q(q_data);
  const double l0 = p.l0, l1 = p.l1, a1 = p.a1;
  // D and h are invariant under a rotation of the whole arm (they depend on th1, th2 and eta,
  // not on th0): every term below is a dot or cross product of the e_k, n_k. So the geometry is
  // written in the base frame (phi0 = 0), which saves one sin/cos pair per evaluation.
  const double phi1 = q(1), phi2 = phi1 + q(2);
  const BaseFrameTrig& last = base_frame_trig(phi1, phi2);
  const double s0 = 0.0, c0 = 1.0, s1 = last.s1, c1 = last.c1, s2 = last.s2, c2 = last.c2;
  const Vector2 e0(c0, s0), e1(c1, s1), e2(c2, s2), n0(-s0, c0), n1(-s1, c1), n2(-s2, c2);
  const double c01 = c0 * c1 + s0 * s1;  // cos(phi1 - phi0) = n0.n1
  const double c02 = c0 * c2 + s0 * s2;  // n0.n2
  const double c12 = c1 * c2 + s1 * s2;  // n1.n2
  const double s02 = s2 * c0 - c2 * s0;  // sin(phi2 - phi0) = n0.e2
  const double s12 = s2 * c1 - c2 * s1;  // n1.e2
  const auto eta = q.template tail<N>();

  if (with_mass) {
    // The absolute-rate entries a_ij (rigid) and f_im (rigid-modal) are kept in registers and the
    // relative-angle D = T^T D_abs T is written once, entry by entry: D(i, j) = sum_{k>=i, l>=j} a_kl
    // over the rigid block, D(i, 3+m) = sum_{k>=i} f_km. (Summing rows and columns of the stored
    // matrix instead reloads, as pairs, values just stored one by one: a store-forwarding stall
    // per pair, which was most of this function's time.)
    Eigen::Map<Eigen::Matrix<double, ND, ND>> D(d.mass_matrix.data());
    double v0 = 0.0, v1 = 0.0, a22 = G(1, 1);
    for (int i = 0; i < N; ++i) {
      const int ki = 2 + i;
      const double g0 = G(0, ki) + G(c, ki), g1 = l1 * G(0, ki) + a1 * G(c, ki);
      v0 += g0 * eta(i);
      v1 += g1 * eta(i);
      const double f0 = l0 * g0 * c02, f1 = g1 * c12, f2 = G(1, ki);
      const double r2 = f2, r1 = f1 + r2, r0 = f0 + r1;
      D(0, 3 + i) = D(3 + i, 0) = r0;
      D(1, 3 + i) = D(3 + i, 1) = r1;
      D(2, 3 + i) = D(3 + i, 2) = r2;
      for (int j = 0; j < N; ++j) {
        D(3 + i, 3 + j) = G(ki, 2 + j);
        a22 += G(ki, 2 + j) * eta(i) * eta(j);
      }
    }
    const RigidBlock r =
        with_rotors(model, relative_rigid_block(rigid_inertia<N>(model, c01, c02, s02, c12, s12, v0, v1), a22));
    D(0, 0) = r.d00;
    D(1, 0) = D(0, 1) = r.d01;
    D(2, 0) = D(0, 2) = r.d02;
    D(1, 1) = r.d11;
    D(2, 1) = D(1, 2) = r.d12;
    D(2, 2) = r.d22;
    if (model.has_tip_inertia()) {
      const double Jt = p.tip_inertia;
      const Eigen::Map<const Eigen::Matrix<double, N, 1>> slope(model.tip_slope().data());
      const double wgt = tip_rotation(slope.dot(eta), 0.0).weight;
      D.template topLeftCorner<kNumRigid, kNumRigid>().array() += Jt;
      for (int i = 0; i < N; ++i) {
        const double gi = Jt * wgt * slope(i);
        for (int k = 0; k < kNumRigid; ++k) {
          D(k, 3 + i) += gi;
          D(3 + i, k) += gi;
        }
        for (int j = 0; j < N; ++j) D(3 + i, 3 + j) += gi * wgt * slope(j);
      }
    }
  }

  if (with_bias) {
    const Eigen::Map<const Eigen::Matrix<double, ND, 1>> qd(qd_data);
    const double w0 = qd(0), w1 = w0 + qd(1), w2 = w1 + qd(2);
    const auto etad = qd.template tail<N>();
    Vector2 b[N + 3];
    b[0] = -l0 * w0 * w0 * e0 - l1 * w1 * w1 * e1;
    b[1] = -w2 * w2 * e2;
    for (int i = 0; i < N; ++i) b[2 + i] = -2.0 * etad(i) * w2 * e2 - eta(i) * w2 * w2 * n2;
    b[c] = -l0 * w0 * w0 * e0 - a1 * w1 * w1 * e1;
    Vector2 B[N + 3];
    for (int k = 0; k <= c; ++k) {
      Vector2 acc = Vector2::Zero();
      for (int l = 0; l <= c; ++l) acc += G(k, l) * b[l];
      B[k] = acc;
    }
    // As for D: formed in registers, stored once (relative angles: suffix sums of the rigid rows).
    Eigen::Map<Eigen::Matrix<double, ND, 1>> h(d.bias_forces.data());
    Vector2 rot = Vector2::Zero();
    for (int i = 0; i < N; ++i) rot += eta(i) * B[2 + i];
    const double h2 = n2.dot(B[1]) - e2.dot(rot);
    const double h1 = n1.dot(l1 * B[0] + a1 * B[c]) + h2;
    h(0) = l0 * n0.dot(B[0] + B[c]) + h1;
    h(1) = h1;
    h(2) = h2;
    Eigen::Matrix<double, N, 1> hf;
    for (int j = 0; j < N; ++j) hf(j) = n2.dot(B[2 + j]);
    add_elastic_forces<N>(model, eta.data(), etad.data(), hf.data());
    h.template tail<N>() = hf;
    if (model.has_tip_inertia()) {
      const Eigen::Map<const Eigen::Matrix<double, N, 1>> slope(model.tip_slope().data());
      const TipRotation t = tip_rotation(slope.dot(eta), slope.dot(etad));
      const double f = p.tip_inertia * t.bias;
      for (int k = 0; k < kNumRigid; ++k) h(k) += f;
      h.template tail<N>() += (f * t.weight) * slope;
    }
  }
}


// Inverse dynamics, D(q) qdd + h(q, qd), from the same closed form as assemble but without forming
// D: the products with qdd are taken inside the sums. The implicit integrator's residual is this
// minus [tau; 0], evaluated two or more times per step, and D itself is not needed there.
//
// In absolute rates (psi' = T q', alpha = T qdd) the force is g = D_abs alpha + h_abs and the
// result T^T g (suffix sums over the rigid rows). The modal terms of the bias, b_{2+i} =
// alpha_i e2 + beta_i n2 with alpha_i = -2 w2 eta'_i, beta_i = -w2^2 eta_i, enter every B_k only
// through the projections G_kf eta and G_kf eta', so the (n + 3)^2 vector sum of assemble becomes
// a few dot products with the modal rows of the Gram and one product G_ff eta.
template <int N>
inline void inverse_dynamics_with_trig(const Model& model, const BaseFrameTrig& t, const double* q_data,
                                       const double* qd_data, const double* qdd_data, double* out_data) noexcept {
  constexpr int c = N + 2;  // index of the link-1 centroid in Gt
  using VN = Eigen::Matrix<double, N, 1>;
  const PlantParams& p = model.params();
  const Eigen::Map<const Eigen::Matrix<double, N + 3, N + 3>> G(model.effective_gram().data());
  const double l0 = p.l0, l1 = p.l1, a1 = p.a1;
  const double s1 = t.s1, c1 = t.c1, s2 = t.s2, c2 = t.c2;
  // Base frame: e0 = (1, 0), n0 = (0, 1).
  const double c02 = c2, c12 = c1 * c2 + s1 * s2, s02 = s2, s12 = s2 * c1 - c2 * s1;
  const Eigen::Map<const VN> eta(q_data + kNumRigid), etad(qd_data + kNumRigid), xf(qdd_data + kNumRigid);
  const double w0 = qd_data[0], w1 = w0 + qd_data[1], w2 = w1 + qd_data[2];
  const double x0 = qdd_data[0], x1 = x0 + qdd_data[1], x2 = x1 + qdd_data[2];  // alpha = T qdd

  // Projections of eta, eta' and the modal accelerations on the Gram rows 0 ("1"), 1 ("x"), c.
  double p0 = 0.0, p1 = 0.0, pc = 0.0, r0 = 0.0, r1 = 0.0, rc = 0.0, u0 = 0.0, u1 = 0.0, uc = 0.0;
  for (int i = 0; i < N; ++i) {
    const double g0 = G(0, 2 + i), g1 = G(1, 2 + i), gc = G(c, 2 + i);
    p0 += g0 * eta(i);
    p1 += g1 * eta(i);
    pc += gc * eta(i);
    r0 += g0 * etad(i);
    r1 += g1 * etad(i);
    rc += gc * etad(i);
    u0 += g0 * xf(i);
    u1 += g1 * xf(i);
    uc += gc * xf(i);
  }
  VN w, gf;
  flexible_gram_times<N>(model, eta.data(), w.data());
  flexible_gram_times<N>(model, xf.data(), gf.data());
  const double eta_G_eta = eta.dot(w), etad_G_eta = etad.dot(w);

  // D_abs alpha (the entries of assemble, multiplied out).
  const RigidInertia ri = rigid_inertia<N>(model, c1, c02, s02, c12, s12, p0 + pc, l1 * p0 + a1 * pc);
  const double a00 = ri.a00, a01 = ri.a01, a11 = ri.a11, a02 = ri.a02, a12 = ri.a12;
  const double a22 = G(1, 1) + eta_G_eta;
  const double fx0 = l0 * c02 * (u0 + uc), fx1 = c12 * (l1 * u0 + a1 * uc), fx2 = u1;  // f_k . qdd_f
  double g0 = a00 * x0 + a01 * x1 + a02 * x2 + fx0;
  double g1 = a01 * x0 + a11 * x1 + a12 * x2 + fx1;
  double g2 = a02 * x0 + a12 * x1 + a22 * x2 + fx2;

  // h_abs from B_k = G_k0 b0 + G_k1 b1 + G_kc bc + e2 (G_kf alpha_m) + n2 (G_kf beta_m), k = 0, 1, c.
  const Vector2 e1(c1, s1), e2(c2, s2), n1(-s1, c1), n2(-s2, c2);
  const Vector2 b0 = Vector2(-l0 * w0 * w0, 0.0) - (l1 * w1 * w1) * e1;
  const Vector2 b1 = (-w2 * w2) * e2;
  const Vector2 bc = Vector2(-l0 * w0 * w0, 0.0) - (a1 * w1 * w1) * e1;
  const double w22 = w2 * w2;
  const auto B = [&](int k, double pk, double rk) {
    return Vector2(G(k, 0) * b0 + G(k, 1) * b1 + G(k, c) * bc + (-2.0 * w2 * rk) * e2 + (-w22 * pk) * n2);
  };
  const Vector2 B0 = B(0, p0, r0), B1 = B(1, p1, r1), Bc = B(c, pc, rc);
  // e2 . (sum_i eta_i B_{2+i}): the modal rows' b0, b1, bc parts and eta . G_ff alpha (n2 . e2 = 0).
  const double e2_rot = p0 * e2.dot(b0) + p1 * e2.dot(b1) + pc * e2.dot(bc) - 2.0 * w2 * etad_G_eta;
  g0 += l0 * (B0.y() + Bc.y());  // l0 n0 . (B0 + Bc)
  g1 += n1.dot(l1 * B0 + a1 * Bc);
  g2 += n2.dot(B1) - e2_rot;

  // Modal rows: f_m alpha + G_ff qdd_f + n2 . B_{2+m} + K eta + C_d eta', where
  // n2 . B_{2+m} = G_m0 n2.b0 + G_mc n2.bc - w2^2 (G_ff eta)_m.
  const double k0 = l0 * c02 * x0 + l1 * c12 * x1 + n2.dot(b0);
  const double kc = l0 * c02 * x0 + a1 * c12 * x1 + n2.dot(bc);
  gf -= w22 * w;
  add_elastic_forces<N>(model, eta.data(), etad.data(), gf.data());
  Eigen::Map<Eigen::Matrix<double, kNumRigid + N, 1>> out(out_data);
  for (int m = 0; m < N; ++m) out(kNumRigid + m) = gf(m) + G(2 + m, 0) * k0 + G(2 + m, c) * kc + G(2 + m, 1) * x2;
  out(2) = g2;
  out(1) = g1 + g2;
  out(0) = g0 + g1 + g2;
  if (model.has_rotors()) {
    const Matrix3& R = model.rotor_block();
    for (int i = 0; i < kNumRigid; ++i) out(i) += R(i, 0) * qdd_data[0] + R(i, 1) * qdd_data[1] + R(i, 2) * qdd_data[2];
  }
  if (model.has_tip_inertia()) {  // J_t psi'' g, psi'' = g . q'' + g' . q'
    const Eigen::Map<const VN> slope(model.tip_slope().data());
    const TipRotation tr = tip_rotation(slope.dot(eta), slope.dot(etad));
    const double f = p.tip_inertia * (x2 + tr.weight * slope.dot(xf) + tr.bias);
    for (int i = 0; i < kNumRigid; ++i) out(i) += f;
    for (int m = 0; m < N; ++m) out(kNumRigid + m) += f * tr.weight * slope(m);
  }
}

template <int N>
void inverse_dynamics_kernel(const Model& model, const double* q, const double* qd, const double* qdd,
                             double* out) noexcept {
  inverse_dynamics_with_trig<N>(model, base_frame_trig(q[1], q[1] + q[2]), q, qd, qdd, out);
}

// D(q)^-1 [tau; 0]: forward dynamics without the bias, for the change of acceleration that a change
// of torque makes (the implicit integrator's start acceleration after a new sample). D_fr depends
// on q only through C(q) in D_fr = U C(q) (Model::coupling_basis; the columns of D_fr are
// r0 = l0 c02 u0 + c12 u1 + u2, r1 = c12 u1 + u2, r2 = u2), so the block elimination
//   D_req = D_rr - D_fr^T D_ff^-1 D_fr = D_rr - C^T (U^T D_ff^-1 U) C,  D_req a_r = tau,
//   a_f = -D_ff^-1 D_fr a_r = -(D_ff^-1 U) C a_r
// takes the Model's constants and a few scalars per call, no modal products.
template <int N>
Status torque_response_kernel(const Model& model, const double* q, const double* tau, double* acc) noexcept {
  const PlantParams& p = model.params();
  const Eigen::Map<const Eigen::Matrix<double, N + 3, N + 3>> G(model.effective_gram().data());
  const Eigen::Map<const Eigen::Matrix<double, N, kNumRigid>> U(model.coupling_basis().data());
  const Eigen::Map<const Eigen::Matrix<double, N, kNumRigid>> P(model.coupling_solve().data());
  const Matrix3& Q = model.coupling_gram();
  const BaseFrameTrig& t = base_frame_trig(q[1], q[1] + q[2]);
  const double c02 = t.c2, c12 = t.c1 * t.c2 + t.s1 * t.s2, s02 = t.s2, s12 = t.s2 * t.c1 - t.c2 * t.s1;
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> eta(q + kNumRigid);
  // D_rr as in assemble (a22 = G_11 + eta^T G_ff eta).
  double w[N];
  flexible_gram_times<N>(model, eta.data(), w);
  double v0 = 0.0, v1 = 0.0, a22 = G(1, 1);
  for (int i = 0; i < N; ++i) {
    v0 += U(i, 0) * eta(i);
    v1 += U(i, 1) * eta(i);
    a22 += eta(i) * w[i];
  }
  const RigidBlock r =
      with_rotors(model, relative_rigid_block(rigid_inertia<N>(model, t.c1, c02, s02, c12, s12, v0, v1), a22));
  Matrix3 C;
  C << p.l0 * c02, 0.0, 0.0, c12, c12, 0.0, 1.0, 1.0, 1.0;
  Matrix3 Dreq;
  Dreq << r.d00, r.d01, r.d02, r.d01, r.d11, r.d12, r.d02, r.d12, r.d22;
  Dreq.noalias() -= C.transpose() * Q * C;
  Eigen::Map<Eigen::Matrix<double, kNumRigid + N, 1>> a(acc);
  Vector3 ar;
  if (!model.has_tip_inertia()) {
    if (!detail::positive_definite3(Dreq)) return Status::kSingularMassMatrix;
    detail::solve_symmetric3(Dreq, tau[0], tau[1], tau[2], ar.data());
    const Vector3 car = C * ar;
    a.template head<kNumRigid>() = ar;
    a.template tail<N>().noalias() = -(P * car);
    return a.allFinite() ? Status::kOk : Status::kNonFiniteState;
  }
  // The payload's rotary inertia adds J_t g g^T: D_rr += J_t 1 1^T, D_fr += c1 p 1^T and
  // D_ff = G_ff + c2 p p^T (c1 = J_t wt, c2 = J_t wt^2, wt = 1 / (1 + s^2)). With X = G_ff^-1 D_fr =
  // P C + c1 (G_ff^-1 p) 1^T and rt = X^T p, Sherman-Morrison gives D_fr^T D_ff^-1 D_fr =
  // D_fr^T X - k rt rt^T and D_ff^-1 D_fr = X - k (G_ff^-1 p) rt^T, k = c2 / (1 + c2 p^T G_ff^-1 p).
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> slope(model.tip_slope().data());
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> slope_solve(model.tip_slope_full_solve().data());
  const double Jt = p.tip_inertia, wt = tip_rotation(slope.dot(eta), 0.0).weight;
  const double c1 = Jt * wt, c2 = Jt * wt * wt, zz = model.tip_slope_gram(), k = c2 / (1.0 + c2 * zz);
  const Vector3 ones = Vector3::Ones(), uc = C.transpose() * model.tip_coupling();  // D_fr^T-free parts
  const Vector3 rt = uc + (c1 * zz) * ones;
  Dreq.array() += Jt;
  Dreq.noalias() -= c1 * (uc * ones.transpose() + ones * uc.transpose()) + (c1 * c1 * zz) * ones * ones.transpose();
  Dreq.noalias() += k * rt * rt.transpose();
  if (!detail::positive_definite3(Dreq)) return Status::kSingularMassMatrix;
  detail::solve_symmetric3(Dreq, tau[0], tau[1], tau[2], ar.data());
  const Vector3 car = C * ar;
  a.template head<kNumRigid>() = ar;
  a.template tail<N>().noalias() = -(P * car + (c1 * ar.sum() - k * rt.dot(ar)) * slope_solve);
  return a.allFinite() ? Status::kOk : Status::kNonFiniteState;
}

}  // namespace

const MatrixX& mass_matrix(const Model& model, Data& data, const ConstVectorRef& q) noexcept {
  model.kernels().assemble(model, data, q.data(), q.data(), true, false);
  return data.mass_matrix;
}

const VectorX& bias_forces(const Model& model, Data& data, const ConstVectorRef& q,
                           const ConstVectorRef& qd) noexcept {
  model.kernels().assemble(model, data, q.data(), qd.data(), false, true);
  return data.bias_forces;
}

void mass_matrix_and_bias(const Model& model, Data& data, const ConstVectorRef& q,
                          const ConstVectorRef& qd) noexcept {
  model.kernels().assemble(model, data, q.data(), qd.data(), true, true);
}

const VectorX& inverse_dynamics(const Model& model, Data& data, const ConstVectorRef& q, const ConstVectorRef& qd,
                                const ConstVectorRef& qdd) noexcept {
  const int nd = model.n_dof();
  if (q.size() != nd || qd.size() != nd || qdd.size() != nd) {
    data.generalized_force.setConstant(std::numeric_limits<double>::quiet_NaN());
    return data.generalized_force;
  }
  model.kernels().inverse_dynamics(model, q.data(), qd.data(), qdd.data(), data.generalized_force.data());
  return data.generalized_force;
}

namespace {

// Block elimination with the flexible coordinates first. D_ff is constant (docs/conventions.md, C3:
// it is the modal block of the effective Gram), so its Cholesky factor L_f is the Model's; per call
// only Y = L_f^-1 D_fr and the 3x3 Schur complement D_req = D_rr - Y^T Y are formed (and checked
// positive definite); the acceleration solves with D_req by cofactors. Also y = L_f^-1 h_f and
// C_req = h_r - Y^T y. Fills data.flexible_solve (Y), data.reduced_mass (D_req),
// data.flexible_rhs (y) and data.reduced_bias (C_req).
template <int N, typename Block>
inline bool flexible_factor_of(const Block& Dff, Data& data) noexcept {
  Eigen::Matrix<double, N, N> L = Dff;
  if (!detail::cholesky_in_place(L, N)) return false;
  Eigen::Map<Eigen::Matrix<double, N, N>> Linv(data.flexible_factor_inverse.data());
  Linv.setIdentity();
  for (int j = 0; j < N; ++j) detail::forward_substitute(L, N, Linv.col(j));
  Linv.template triangularView<Eigen::StrictlyUpper>().setZero();
  return true;
}

template <int N>
inline bool reduce(const Model& model, Data& data) noexcept {
  constexpr int ND = kNumRigid + N;
  // Products with the constant L_f^-1 rather than substitutions: a substitution stores each entry
  // and reads it back for the next, which stalls on the reload; the products stay in registers.
  const Eigen::Map<const Eigen::Matrix<double, ND, ND>> D(data.mass_matrix.data());
  // A payload with rotary inertia makes D_ff depend on q: then its factor is formed here (fixed
  // size, in place) and kept in data for accelerate.
  if (model.has_tip_inertia() && !flexible_factor_of<N>(D.template bottomRightCorner<N, N>(), data)) return false;
  const Eigen::Map<const Eigen::Matrix<double, N, N>> Linv(
      model.has_tip_inertia() ? data.flexible_factor_inverse.data() : model.flexible_mass_factor_inverse().data());
  const Eigen::Matrix<double, N, kNumRigid> Y = Linv * D.template bottomLeftCorner<N, kNumRigid>();
  Matrix3 Dreq = D.template topLeftCorner<kNumRigid, kNumRigid>();
  Dreq.noalias() -= Y.transpose() * Y;
  Eigen::Map<Eigen::Matrix<double, N, kNumRigid>>(data.flexible_solve.data()) = Y;
  Eigen::Map<Matrix3>(data.reduced_mass.data()) = Dreq;
  const Eigen::Map<const Eigen::Matrix<double, ND, 1>> h(data.bias_forces.data());
  const Eigen::Matrix<double, N, 1> y = Linv * h.template tail<N>();
  Vector3 Creq = h.template head<kNumRigid>();
  Creq.noalias() -= Y.transpose() * y;
  Eigen::Map<Eigen::Matrix<double, N, 1>>(data.flexible_rhs.data()) = y;
  Eigen::Map<Vector3>(data.reduced_bias.data()) = Creq;
  return detail::positive_definite3(Dreq);
}

// D, h and their reduction: one call through the kernel table instead of two.
template <int N>
bool assemble_and_reduce(const Model& model, Data& data, const double* q, const double* qd) noexcept {
  assemble<N>(model, data, q, qd, true, true);
  return reduce<N>(model, data);
}

// q'' from the reduced quantities of `reduced` (after reduce with the bias):
//   D_req a_r = tau - C_req,  a_f = L_f^-T (-y - Y a_r)  (from D_ff a_f = -h_f - D_fr a_r).
template <int N>
Status accelerate(const Model& model, const Data& reduced, const double* tau_data, double* acc_data) noexcept {
  constexpr int ND = kNumRigid + N;
  const Eigen::Map<const Eigen::Matrix<double, N, N>> Linv(
      model.has_tip_inertia() ? reduced.flexible_factor_inverse.data() : model.flexible_mass_factor_inverse().data());
  const Eigen::Map<const Eigen::Matrix<double, N, kNumRigid>> Y(reduced.flexible_solve.data());
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> y(reduced.flexible_rhs.data());
  const Eigen::Map<const Vector3> tau(tau_data), Creq(reduced.reduced_bias.data());
  Eigen::Map<Eigen::Matrix<double, ND, 1>> a(acc_data);
  Vector3 ar;
  detail::solve_symmetric3(reduced.reduced_mass, tau(0) - Creq(0), tau(1) - Creq(1), tau(2) - Creq(2), ar.data());
  Eigen::Matrix<double, N, 1> w = -y;
  w.noalias() -= Y * ar;
  Eigen::Matrix<double, N, 1> af;
  af.noalias() = Linv.transpose() * w;
  a.template head<kNumRigid>() = ar;
  a.template tail<N>() = af;
  return a.allFinite() ? Status::kOk : Status::kNonFiniteState;
}

template <int N>
constexpr DynamicsKernels kernels_for() noexcept {
  return {&assemble<N>, &reduce<N>, &assemble_and_reduce<N>, &accelerate<N>, &inverse_dynamics_kernel<N>,
          &inverse_dynamics_with_trig<N>, &torque_response_kernel<N>};
}

constexpr DynamicsKernels kKernels[kMaxModes] = {
    kernels_for<1>(), kernels_for<2>(), kernels_for<3>(),  kernels_for<4>(),  kernels_for<5>(),  kernels_for<6>(),
    kernels_for<7>(), kernels_for<8>(), kernels_for<9>(), kernels_for<10>(), kernels_for<11>(), kernels_for<12>()};
static_assert(kMaxModes == 12, "instantiate the kernels for every supported n");

}  // namespace

const DynamicsKernels& dynamics_kernels(int n_modes) noexcept { return kKernels[n_modes - 1]; }

BaseFrameTrig base_frame_trig_of(double phi1, double phi2) noexcept { return base_frame_trig(phi1, phi2); }

Status forward_dynamics(const Model& model, Data& data, const ConstVectorRef& q,
                        const ConstVectorRef& qd, const ConstVectorRef& tau) noexcept {
  const int nd = model.n_dof();
  if (q.size() != nd || qd.size() != nd || tau.size() != kNumRigid) return Status::kBadSize;
  const DynamicsKernels& k = model.kernels();
  const Status st = k.assemble_and_reduce(model, data, q.data(), qd.data())
                        ? k.accelerate(model, data, tau.data(), data.acceleration.data())
                        : Status::kSingularMassMatrix;
  // A NaN or inf in the input propagates into D_req or q'', so it is looked for only when the
  // solve failed: the common path pays no check.
  // th0 alone does not enter D and h (rotation invariance), so it is checked by itself.
  if ((st != Status::kOk && !(q.allFinite() && qd.allFinite() && tau.allFinite())) || !std::isfinite(q(0))) {
    return Status::kNonFiniteInput;
  }
  return st;
}

Status forward_dynamics_from(const Model& model, Data& data, const MatrixX& mass_matrix, const VectorX& bias_forces,
                             const ConstVectorRef& tau) noexcept {
  const int nd = model.n_dof();
  if (mass_matrix.rows() != nd || mass_matrix.cols() != nd || bias_forces.size() != nd || tau.size() != kNumRigid) {
    return Status::kBadSize;
  }
  if (!tau.allFinite()) return Status::kNonFiniteInput;
  data.mass_matrix = mass_matrix;
  data.bias_forces = bias_forces;
  const DynamicsKernels& k = model.kernels();
  if (!k.reduce(model, data)) return Status::kSingularMassMatrix;
  return k.accelerate(model, data, tau.data(), data.acceleration.data());
}

Status forward_dynamics_reduced(const Model& model, const Data& reduced, Data& data, const Vector3& tau) noexcept {
  if (reduced.n_dof != model.n_dof() || data.n_dof != model.n_dof()) return Status::kBadSize;
  if (!tau.allFinite()) return Status::kNonFiniteInput;
  if (!detail::positive_definite3(reduced.reduced_mass)) return Status::kSingularMassMatrix;
  return model.kernels().accelerate(model, reduced, tau.data(), data.acceleration.data());
}

void reduced_dynamics(const Model& model, Data& data, const ConstVectorRef& q,
                      const ConstVectorRef& qd) noexcept {
  if (!model.kernels().assemble_and_reduce(model, data, q.data(), qd.data())) {
    data.reduced_bias.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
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
  // Each rotor adds J_rotor (r . q') about its own axis (its mass is part of the body carrying it).
  const double rotors = p.rotor_inertia[0] * (w0 + p.gear_ratio[0] * qd(1)) +
                        p.rotor_inertia[1] * (w1 + p.gear_ratio[1] * qd(2));
  L += p.J0 * w0 + p.J1 * w1 + rotors;
  if (!model.has_tip_inertia()) return L;
  // The payload turns at psi' = w2 + s' / (1 + s^2), s = u'(l2).
  const int n = model.n_modes();
  const double s = q.tail(n).dot(model.tip_slope()), s_rate = qd.tail(n).dot(model.tip_slope());
  return L + p.tip_inertia * (w1 + qd(2) + s_rate / (1.0 + s * s));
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
