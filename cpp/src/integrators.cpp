#include "flexspace/integrators/integrators.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "format.hpp"
#include "small_cholesky.hpp"

namespace flexspace {

namespace {

// Classical RK4 with the stage vectors viewed at their fixed size ND (the workspace holds them at
// the model's n_dof), so the stage combinations are unrolled.
template <int N>
Status rk4_step(const Model& model, Data& data, IntegratorWorkspace& ws, VectorRef q_ref, VectorRef qd_ref,
                const ConstVectorRef& tau, double dt) noexcept {
  constexpr int ND = kNumRigid + N;
  using V = Eigen::Matrix<double, ND, 1>;
  using M = Eigen::Map<V>;
  if (q_ref.size() != ND || qd_ref.size() != ND || tau.size() != kNumRigid) return Status::kBadSize;
  M q(q_ref.data()), qd(qd_ref.data()), qs(ws.q_stage.data()), qds(ws.qd_stage.data());
  M kq[4] = {M(ws.k_q[0].data()), M(ws.k_q[1].data()), M(ws.k_q[2].data()), M(ws.k_q[3].data())};
  M kqd[4] = {M(ws.k_qd[0].data()), M(ws.k_qd[1].data()), M(ws.k_qd[2].data()), M(ws.k_qd[3].data())};
  const Eigen::Map<const V> acc(data.acceleration.data());
  const double c[3] = {0.5 * dt, 0.5 * dt, dt};
  Status s = forward_dynamics(model, data, q_ref, qd_ref, tau);
  if (s != Status::kOk) return s;
  kq[0] = qd;
  kqd[0] = acc;
  for (int i = 1; i < 4; ++i) {
    qs = q + c[i - 1] * kq[i - 1];
    qds = qd + c[i - 1] * kqd[i - 1];
    s = forward_dynamics(model, data, ws.q_stage, ws.qd_stage, tau);
    if (s != Status::kOk) return s;
    kq[i] = qds;
    kqd[i] = acc;
  }
  qs = q + (dt / 6.0) * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3]);
  qds = qd + (dt / 6.0) * (kqd[0] + 2.0 * kqd[1] + 2.0 * kqd[2] + kqd[3]);
  if (!qs.allFinite() || !qds.allFinite()) return Status::kNonFiniteState;
  q = qs;
  qd = qds;
  return Status::kOk;
}

constexpr Rk4Kernel kRk4[kMaxModes] = {&rk4_step<1>, &rk4_step<2>, &rk4_step<3>,
                                      &rk4_step<4>, &rk4_step<5>, &rk4_step<6>};

}  // namespace

IntegratorWorkspace::IntegratorWorkspace(const Model& model) : rk4(kRk4[model.n_modes() - 1]) {
  const int nd = model.n_dof(), n = model.n_modes();
  q_stage = VectorX::Zero(nd);
  qd_stage = VectorX::Zero(nd);
  for (int i = 0; i < 4; ++i) {
    k_q[i] = VectorX::Zero(nd);
    k_qd[i] = VectorX::Zero(nd);
  }
  ga_start_acceleration = ga_end_acceleration = ga_algorithmic = VectorX::Zero(nd);
  ga_q_end_ = ga_qd_end_ = ga_qhat_ = ga_vhat_ = ga_x_ = ga_residual_ = VectorX::Zero(nd);
  ga_bias_plus_ = q_stage2_ = qd_stage2_ = VectorX::Zero(nd);
  ga_iteration_lu_ = MatrixX::Zero(nd, nd);
  (void)n;
}

void IntegratorWorkspace::set_generalized_alpha(const GeneralizedAlphaOptions& o) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("GeneralizedAlphaOptions." + what); };
  if (!(o.rho_inf >= 0.0 && o.rho_inf <= 1.0)) fail("rho_inf = " + detail::format_number(o.rho_inf) + " must be in [0, 1]");
  if (!(o.tolerance > 0.0) || !std::isfinite(o.tolerance)) {
    fail("tolerance = " + detail::format_number(o.tolerance) + " must be positive and finite");
  }
  if (o.max_iterations < 1) fail("max_iterations = " + std::to_string(o.max_iterations) + " must be >= 1");
  ga_options_ = o;
  restart();  // the iteration matrix depends on rho_inf
}

namespace {

// Chung-Hulbert parameters for a spectral radius rho at infinite frequency: second order, with
// the high-frequency dissipation maximal for the given low-frequency one.
struct AlphaCoefficients {
  double am, af, gamma, beta;
  explicit AlphaCoefficients(double rho)
      : am((2.0 * rho - 1.0) / (rho + 1.0)),
        af(rho / (rho + 1.0)),
        gamma(0.5 + af - am),
        beta(0.25 * (gamma + 0.5) * (gamma + 0.5)) {}
};

bool same(const ConstVectorRef& a, const VectorX& b) noexcept { return (a.array() == b.array()).all(); }

}  // namespace

// Generalized-alpha in the form of Arnold and Bruels (2007) for D(q) q'' + h(q, q') = [tau; 0]:
// the equation of motion holds exactly at the end of the step, at the true acceleration x = q''_{n+1},
// and the algorithmic acceleration a carries the alpha averaging,
//   (1 - am) a_{n+1} + am a_n = (1 - af) x + af q''_n,
//   q_{n+1}  = q_n + dt q'_n + dt^2 ((1/2 - beta) a_n + beta a_{n+1}),
//   q'_{n+1} = q'_n + dt ((1 - gamma) a_n + gamma a_{n+1}).
// So q_{n+1} = qhat + beta' dt^2 x and q'_{n+1} = vhat + gamma' dt x are linear in the one unknown x,
// with beta' = beta (1 - af) / (1 - am), gamma' = gamma (1 - af) / (1 - am), and Newton solves
// r(x) = D(q_{n+1}) x + h(q_{n+1}, q'_{n+1}) - [tau; 0] = 0.
//
// Iteration matrix (modified Newton: formed and LU-factored once per step, at the predictor):
//   S = D + gamma' dt dh/dq' + beta' dt^2 blockdiag(0, K).
// dh/dq' (Coriolis, centrifugal and damping terms) is exact and cheap to difference: h is a
// quadratic form in q' plus the linear damping, so (h(q' + e_j) - h(q' - e_j)) / 2 is its column j
// with no truncation error. It is not optional: th2's reduced inertia (D_req[2,2] = 1.5e-3 kg m^2
// for the paper's arm) amplifies any neglected coupling of the flexible rates into the joint rows,
// and without it the iteration contracted only by about 0.1 per pass. Neglected: the configuration
// dependence of D and of the velocity terms (dD/dq x, dh/dq), relative size O(dt^2 |x|).
namespace {

// The Newton iteration matrix dr/dx at ws.ga_x_ (r in ws.ga_residual_), by forward differences
// along each x_j (one assembly each), LU-factored into ws.ga_iteration_lu_.
bool iteration_matrix(const Model& model, Data& data, IntegratorWorkspace& ws, const ConstVectorRef& tau, double bp,
                      double gp) noexcept {
  const int nd = model.n_dof();
  auto& S = ws.ga_iteration_lu_;
  auto& x = ws.ga_x_;
  for (int j = 0; j < nd; ++j) {
    const double xj = x(j), step = 1e-5 * std::max(1.0, std::abs(xj));
    x(j) = xj + step;
    ws.q_stage2_ = ws.ga_qhat_ + bp * x;
    ws.qd_stage2_ = ws.ga_vhat_ + gp * x;
    mass_matrix_and_bias(model, data, ws.q_stage2_, ws.qd_stage2_);
    ws.ga_bias_plus_ = data.bias_forces;
    ws.ga_bias_plus_.noalias() += data.mass_matrix * x;
    ws.ga_bias_plus_.head<kNumRigid>() -= tau;
    S.col(j) = (ws.ga_bias_plus_ - ws.ga_residual_) / step;
    x(j) = xj;
  }
  return detail::lu_in_place(S, nd, ws.ga_pivots_);
}

}  // namespace

Status generalized_alpha_step(const Model& model, Data& data, IntegratorWorkspace& ws, VectorRef q, VectorRef qd,
                              const ConstVectorRef& tau, double dt, const GeneralizedAlphaStepInputs& in) noexcept {
  const int nd = model.n_dof();
  if (q.size() != nd || qd.size() != nd || tau.size() != kNumRigid) return Status::kBadSize;
  if (!q.allFinite() || !qd.allFinite() || !tau.allFinite() || !std::isfinite(dt)) return Status::kNonFiniteInput;
  const GeneralizedAlphaOptions& opt = ws.ga_options_;
  const AlphaCoefficients c(opt.rho_inf);
  const double ratio = (1.0 - c.af) / (1.0 - c.am);
  const double bp = c.beta * ratio * dt * dt, gp = c.gamma * ratio * dt;

  // Start of the step: q''_n (with this step's torque) and a_n, from the last step when it ended here.
  const bool continues = ws.ga_history_ && same(q, ws.ga_q_end_) && same(qd, ws.ga_qd_end_);
  if (in.start_acceleration != nullptr) {
    ws.ga_start_acceleration = *in.start_acceleration;
  } else if (continues && (tau.array() == ws.ga_tau_end_.array()).all()) {
    ws.ga_start_acceleration = ws.ga_end_acceleration;
  } else {
    const Status s = forward_dynamics(model, data, q, qd, tau);
    if (s != Status::kOk) return s;
    ws.ga_start_acceleration = data.acceleration;
  }
  const VectorX& qdd0 = ws.ga_start_acceleration;
  const Vector3 tau_end = in.end_torque != nullptr ? *in.end_torque : Vector3(tau);
  if (!tau_end.allFinite()) return Status::kNonFiniteInput;
  const VectorX& a0 = continues ? ws.ga_algorithmic : qdd0;
  // a_{n+1} = a_c + ratio x with a_c = (af q''_n - am a_n) / (1 - am).
  ws.q_stage = (c.af * qdd0 - c.am * a0) / (1.0 - c.am);  // a_c
  ws.ga_qhat_ = q + dt * qd + (dt * dt * (0.5 - c.beta)) * a0 + (dt * dt * c.beta) * ws.q_stage;
  ws.ga_vhat_ = qd + (dt * (1.0 - c.gamma)) * a0 + (dt * c.gamma) * ws.q_stage;
  auto& x = ws.ga_x_;
  x = qdd0;  // predictor: the acceleration held
  auto& r = ws.ga_residual_;
  // The iteration matrix is kept from step to step (it changes slowly with the state). It is
  // formed again when there is none for this dt, or when an iteration contracts the correction by
  // less than 10x: with a matrix from an earlier step the iteration then starts again from the
  // predictor with a matrix formed there (a stale matrix can throw the iterate far off), with one
  // formed in this step it is re-formed at the current iterate (plain Newton).
  bool refresh = !(ws.ga_jacobian_valid_ && ws.ga_jacobian_dt_ == dt);
  bool fresh = false;  // the matrix was formed in this step
  bool converged = false;
  int it = 0;
  double previous = std::numeric_limits<double>::infinity();
  ws.ga_jacobians = 0;
  while (it < opt.max_iterations && !converged) {
    ++it;
    ws.qd_stage = ws.ga_vhat_ + gp * x;
    ws.k_q[0] = ws.ga_qhat_ + bp * x;  // q_{n+1}
    if (!ws.k_q[0].allFinite() || !ws.qd_stage.allFinite()) return Status::kNonFiniteState;
    mass_matrix_and_bias(model, data, ws.k_q[0], ws.qd_stage);
    r = data.bias_forces;
    r.noalias() += data.mass_matrix * x;
    r.head<kNumRigid>() -= tau_end;
    const bool formed = refresh;
    if (refresh) {
      if (!iteration_matrix(model, data, ws, tau_end, bp, gp)) {
        ws.ga_jacobian_valid_ = false;
        return Status::kSingularMassMatrix;
      }
      ws.ga_jacobian_valid_ = true;
      ws.ga_jacobian_dt_ = dt;
      ++ws.ga_jacobians;
      fresh = true;
      refresh = false;
    }
    detail::lu_solve(ws.ga_iteration_lu_, nd, ws.ga_pivots_, r);  // dx = S^-1 r, then x -= dx
    if (!r.allFinite()) return Status::kNonFiniteState;
    x -= r;
    const double norm = r.cwiseAbs().maxCoeff();
    converged = norm <= opt.tolerance * std::max(1.0, x.cwiseAbs().maxCoeff());
    if (!converged && norm > 0.1 * previous) {
      if (!fresh) {
        x = qdd0;
        previous = std::numeric_limits<double>::infinity();
        refresh = true;
        continue;
      }
      refresh = !formed;
    }
    previous = norm;
  }
  ws.ga_iterations = it;
  if (!converged) return Status::kNotConverged;
  ws.k_q[0] = ws.ga_qhat_ + bp * x;
  ws.qd_stage = ws.ga_vhat_ + gp * x;
  if (!ws.k_q[0].allFinite() || !ws.qd_stage.allFinite()) return Status::kNonFiniteState;
  q = ws.k_q[0];
  qd = ws.qd_stage;
  if (!in.update_history) return Status::kOk;
  ws.ga_algorithmic = ws.q_stage + ratio * x;
  ws.ga_end_acceleration = x;
  ws.ga_q_end_ = q;
  ws.ga_qd_end_ = qd;
  ws.ga_tau_end_ = tau_end;
  ws.ga_history_ = true;
  return Status::kOk;
}

Status integrator_step(const Model& model, Data& data, IntegratorWorkspace& ws, Integrator method,
                       VectorRef q, VectorRef qd, const ConstVectorRef& tau, double dt) noexcept {
  if (method == Integrator::kGeneralizedAlpha) return generalized_alpha_step(model, data, ws, q, qd, tau, dt);
  if (method == Integrator::kSemiImplicitEuler) {
    const Status s = forward_dynamics(model, data, q, qd, tau);
    if (s != Status::kOk) return s;
    ws.qd_stage = qd + dt * data.acceleration;
    ws.q_stage = q + dt * ws.qd_stage;
    if (!ws.q_stage.allFinite() || !ws.qd_stage.allFinite()) return Status::kNonFiniteState;
    q = ws.q_stage;
    qd = ws.qd_stage;
    return Status::kOk;
  }
  return ws.rk4(model, data, ws, q, qd, tau, dt);
}

RolloutResult rollout(const Model& model, Data& data, IntegratorWorkspace& ws, Integrator method,
                      const ConstVectorRef& q0, const ConstVectorRef& qd0, const double* tau,
                      bool tau_per_step, int steps, double dt, double* q_out, double* qd_out) noexcept {
  const int nd = model.n_dof();
  RolloutResult result;
  if (q0.size() != nd || qd0.size() != nd) {
    result.status = Status::kBadSize;
    return result;
  }
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Q(q_out, steps + 1, nd);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> QD(qd_out, steps + 1, nd);
  Q.row(0) = q0.transpose();
  QD.row(0) = qd0.transpose();
  VectorX q = q0, qd = qd0;
  for (int k = 0; k < steps; ++k) {
    const Eigen::Map<const Vector3> u(tau + (tau_per_step ? 3 * k : 0));
    const Status s = integrator_step(model, data, ws, method, q, qd, u, dt);
    if (s != Status::kOk) {
      result.status = s;
      return result;
    }
    Q.row(k + 1) = q.transpose();
    QD.row(k + 1) = qd.transpose();
    result.steps_completed = k + 1;
  }
  return result;
}

}  // namespace flexspace
