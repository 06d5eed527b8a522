#include "flexspace/integrators/integrators.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "format.hpp"
#include "dynamics_kernels.hpp"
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

constexpr Rk4Kernel kRk4[kMaxModes] = {&rk4_step<1>, &rk4_step<2>,  &rk4_step<3>,  &rk4_step<4>,
                                      &rk4_step<5>, &rk4_step<6>,  &rk4_step<7>,  &rk4_step<8>,
                                      &rk4_step<9>, &rk4_step<10>, &rk4_step<11>, &rk4_step<12>};

GaKernel generalized_alpha_kernel_for(int n_modes) noexcept;

}  // namespace

IntegratorWorkspace::IntegratorWorkspace(const Model& model)
    : rk4(kRk4[model.n_modes() - 1]), ga(generalized_alpha_kernel_for(model.n_modes())) {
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
  ga_iteration_inverse_ = MatrixX::Zero(nd, nd);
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
// Iteration matrix (modified Newton): the full dr/dx = D + gamma' dt dh/dq' + beta' dt^2 d(D x + h)/dq
// by forward differences, kept as its inverse from step to step and formed again when a pass
// contracts poorly (generalized_alpha_kernel). The full matrix is not optional: th2's reduced
// inertia (D_req[2,2] = 1.5e-3 kg m^2 for the paper's arm) amplifies any neglected coupling into
// the joint rows; with D + beta' dt^2 blockdiag(0, K) (and the velocity Jacobian) the iteration
// contracted only by about 0.1 per pass (docs/model.md, section 9).
//
// The step is instantiated per n (like rk4_step): every vector and the iteration matrix are viewed
// at their fixed size ND = 3 + n, so the residual, the correction and the updates are unrolled.
namespace {

template <int ND>
using GaVector = Eigen::Matrix<double, ND, 1>;
template <int ND>
using GaMatrix = Eigen::Matrix<double, ND, ND>;

// Every entry finite: sum v_i * 0 is 0 when they all are and NaN otherwise (inf * 0 and NaN * 0
// are NaN in IEEE arithmetic), a multiply and an add per entry in vector registers, where an
// isfinite per entry costs a masked compare (Eigen's allFinite() is a call per check at these sizes).
template <int ND>
bool finite(const double* v) noexcept {
  double sum = 0.0;
  for (int i = 0; i < ND; ++i) sum += v[i] * 0.0;
  return sum == sum;
}

// y = b + A x (b = nullptr: y = A x; b may be y) for a column-major ND x ND A, as plain loops of
// fixed length that the compiler unrolls (Eigen sends a product of this size to its general
// matrix-vector kernel).
template <int ND>
void multiply_add(const double* A, const double* x, const double* b, double* y) noexcept {
  double acc[ND];
  for (int i = 0; i < ND; ++i) acc[i] = b != nullptr ? b[i] : 0.0;
  for (int j = 0; j < ND; ++j) {
    for (int i = 0; i < ND; ++i) acc[i] += A[j * ND + i] * x[j];
  }
  for (int i = 0; i < ND; ++i) y[i] = acc[i];
}

// r(x) = D(q) x + h(q, q') - [tau; 0] at the end-of-step state (q, q') that x gives: inverse
// dynamics, which never forms D (Newton needs only the residual; D enters through the kept
// iteration matrix).
// `trig` holds the sines and cosines of q's angles (see trig_near).
template <int ND>
void residual(const Model& model, const BaseFrameTrig& trig, const double* q, const double* qd, const double* x,
              const Vector3& tau, double* r) noexcept {
  model.kernels().inverse_dynamics_with_trig(model, trig, q, qd, x, r);
  for (int i = 0; i < kNumRigid; ++i) r[i] -= tau(i);
}

// The sines and cosines of q's angles from those of nearby angles: a Newton pass or a difference
// column moves the angles by beta' dt^2 |dx|, a step by about dt th', so the addition theorems
// replace libm's sin and cos (within a few ulp of them).
inline BaseFrameTrig trig_near(const BaseFrameTrig& ref, const double* q) noexcept {
  return base_frame_trig_near(ref, q[1], q[1] + q[2]);
}

// Steps whose first trigonometry comes from the last step's end (a chain of addition theorems)
// before one takes libm's again: bounds the rounding the chain accumulates (a few ulp per link).
constexpr int kTrigChainSteps = 64;

// The Newton iteration matrix dr/dx at ws.ga_x_ (r in ws.ga_residual_), by forward differences
// along each x_j (one residual each), kept as its inverse in ws.ga_iteration_inverse_: a pass then
// costs one unrolled matrix-vector product instead of two triangular solves. Modified Newton only
// needs the matrix approximately (its error slows the contraction, it does not move the
// solution), so the explicit inverse's rounding, cond(S) eps, is harmless.
template <int ND>
bool iteration_matrix(const Model& model, IntegratorWorkspace& ws, const BaseFrameTrig& ref, const Vector3& tau,
                      double bp, double gp) noexcept {
  using VMap = Eigen::Map<GaVector<ND>>;
  GaMatrix<ND> S;
  VMap x(ws.ga_x_.data()), r(ws.ga_residual_.data()), qs(ws.q_stage2_.data()), qds(ws.qd_stage2_.data()),
      rp(ws.ga_bias_plus_.data());
  const Eigen::Map<const GaVector<ND>> qhat(ws.ga_qhat_.data()), vhat(ws.ga_vhat_.data());
  for (int j = 0; j < ND; ++j) {
    const double xj = x(j), step = 1e-5 * std::max(1.0, std::abs(xj));
    x(j) = xj + step;
    qs = qhat + bp * x;
    qds = vhat + gp * x;
    residual<ND>(model, trig_near(ref, qs.data()), qs.data(), qds.data(), x.data(), tau, rp.data());
    S.col(j) = (rp - r) / step;
    x(j) = xj;
  }
  int pivots[ND];
  if (!detail::lu_in_place(S, ND, pivots)) return false;
  Eigen::Map<GaMatrix<ND>> inverse(ws.ga_iteration_inverse_.data());
  for (int j = 0; j < ND; ++j) {
    GaVector<ND> e = GaVector<ND>::Unit(j);
    detail::lu_solve(S, ND, pivots, e);
    inverse.col(j) = e;
  }
  return finite<ND * ND>(inverse.data());
}

// A kept iteration matrix is formed again when a pass contracts the correction by less than this.
// Measured on the n = 6 flight scenario at 1 ms: 0.1 (the matrix kept as long as it converges at
// all) needed 2.8 passes and 0.01 matrices per step, 0.01 needed 2.1 passes and 0.03 matrices
// (9 residuals each): 2.9 against 2.3 residuals per step.
constexpr double kRefreshContraction = 0.01;

template <int N>
Status generalized_alpha_kernel(const Model& model, Data& data, IntegratorWorkspace& ws, VectorRef q_ref,
                                VectorRef qd_ref, const ConstVectorRef& tau, double dt,
                                const GeneralizedAlphaStepInputs& in) noexcept {
  constexpr int ND = kNumRigid + N;
  using V = GaVector<ND>;
  using VMap = Eigen::Map<V>;
  if (q_ref.size() != ND || qd_ref.size() != ND || tau.size() != kNumRigid) return Status::kBadSize;
  VMap q(q_ref.data()), qd(qd_ref.data());
  const Vector3 tau_start(tau);
  const Vector3 tau_end = in.end_torque != nullptr ? *in.end_torque : tau_start;
  if (!finite<ND>(q.data()) || !finite<ND>(qd.data()) || !finite<kNumRigid>(tau_start.data()) ||
      !finite<kNumRigid>(tau_end.data()) || !std::isfinite(dt)) {
    return Status::kNonFiniteInput;
  }
  VMap qdd0(ws.ga_start_acceleration.data()), a_end(ws.ga_algorithmic.data()), x_end(ws.ga_end_acceleration.data());
  VMap qhat(ws.ga_qhat_.data()), vhat(ws.ga_vhat_.data()), x(ws.ga_x_.data()), r(ws.ga_residual_.data());
  VMap ac(ws.q_stage.data()), q1(ws.k_q[0].data()), qd1(ws.qd_stage.data());
  const GeneralizedAlphaOptions& opt = ws.ga_options_;
  const AlphaCoefficients c(opt.rho_inf);
  const double ratio = (1.0 - c.af) / (1.0 - c.am);
  const double bp = c.beta * ratio * dt * dt, gp = c.gamma * ratio * dt;

  // Start of the step: q''_n (with this step's torque) and a_n, from the last step when it ended here.
  const bool continues = ws.ga_history_ && (q.array() == VMap(ws.ga_q_end_.data()).array()).all() &&
                         (qd.array() == VMap(ws.ga_qd_end_.data()).array()).all();
  // Any other state restarts, the kept iteration matrix too: a step from a given state then gives
  // the same bits whatever ran before it (the matrix steers where Newton stops within its tolerance).
  if (!continues) ws.ga_jacobian_valid_ = false;
  if (in.start_acceleration != nullptr) {
    qdd0 = Eigen::Map<const V>(in.start_acceleration->data());
  } else if (continues && (tau_start.array() == ws.ga_tau_end_.array()).all()) {
    qdd0 = x_end;
  } else if (continues) {
    // The torque changed at t_n (a new sample): q''_n = x_n + D(q_n)^-1 [tau - tau_end; 0], the
    // block solve of forward dynamics without the bias (no assembly of h, D never stored).
    const Vector3 change = tau_start - ws.ga_tau_end_;
    const Status s = model.kernels().torque_response(model, q.data(), change.data(), data.acceleration.data());
    if (s != Status::kOk) return s;
    qdd0 = x_end + Eigen::Map<const V>(data.acceleration.data());
  } else {
    const Status s = forward_dynamics(model, data, q_ref, qd_ref, tau);
    if (s != Status::kOk) return s;
    qdd0 = Eigen::Map<const V>(data.acceleration.data());
  }
  // a_n: the last step's algorithmic acceleration when it ended here, else q''_n (a restart).
  const V a0 = continues ? V(a_end) : V(qdd0);
  // a_{n+1} = a_c + ratio x with a_c = (af q''_n - am a_n) / (1 - am).
  ac = (c.af * qdd0 - c.am * a0) / (1.0 - c.am);
  qhat = q + dt * qd + (dt * dt * (0.5 - c.beta)) * a0 + (dt * dt * c.beta) * ac;
  vhat = qd + (dt * (1.0 - c.gamma)) * a0 + (dt * c.gamma) * ac;
  // Predictor: the acceleration held, corrected (with the kept iteration matrix) for what the
  // constant part of the residual, the elastic and modal damping forces [0; K eta + C_d eta'],
  // gains over the step; that part carries the stiff modes, whose acceleration a held value
  // misses most (the rest of r changes with the configuration, slowly).
  x = qdd0;
  const bool kept = ws.ga_jacobian_valid_ && ws.ga_jacobian_dt_ == dt;
  if (kept) {
    // Plain loops on local arrays: an Eigen product over the caller's q would take a vectorized
    // path that depends on where q lies in memory, and Plant.step would no longer equal rollout
    // bit for bit.
    double deta[N], deta_rate[N];
    for (int i = 0; i < N; ++i) {
      deta[i] = qhat(kNumRigid + i) + bp * x(kNumRigid + i) - q(kNumRigid + i);
      deta_rate[i] = vhat(kNumRigid + i) + gp * x(kNumRigid + i) - qd(kNumRigid + i);
    }
    double gain[N] = {};
    add_elastic_forces<N>(model, deta, deta_rate, gain);
    // x -= S^-1 [0; gain]: the modal columns of S^-1 only, summed in a local array (stores into
    // x itself could alias the matrix and would be reloaded each column).
    double dx[ND] = {};
    for (int j = 0; j < N; ++j) {
      const double* column = ws.ga_iteration_inverse_.data() + (kNumRigid + j) * ND;
      for (int i = 0; i < ND; ++i) dx[i] += column[i] * gain[j];
    }
    for (int i = 0; i < ND; ++i) x(i) -= dx[i];
  }
  const V predictor = x;
  // The iteration matrix is kept from step to step (it changes slowly with the state). It is
  // formed again when there is none for this dt, or when an iteration contracts the correction by
  // less than kRefreshContraction: at the current iterate (plain Newton), except when a matrix
  // from an earlier step made the correction grow, where the iteration starts again from the
  // predictor with a matrix formed there (a stale matrix can throw the iterate far off).
  // The trigonometry of the last residual's angles; at the first pass, from the last step's end
  // when this step continues it (then the whole chain of steps since libm's last values is counted).
  const BaseFrameTrig end_trig{ws.ga_trig_end_[0], ws.ga_trig_end_[1], ws.ga_trig_end_[2],
                               ws.ga_trig_end_[3], ws.ga_trig_end_[4], ws.ga_trig_end_[5]};
  BaseFrameTrig trig;
  int chain = 0;
  bool refresh = !kept;
  bool fresh = false;  // the matrix was formed in this step
  bool converged = false;
  int it = 0;
  double previous = std::numeric_limits<double>::infinity();
  ws.ga_jacobians = 0;
  while (it < opt.max_iterations && !converged) {
    ++it;
    qd1 = vhat + gp * x;
    q1 = qhat + bp * x;  // q_{n+1}
    if (!finite<ND>(q1.data()) || !finite<ND>(qd1.data())) return Status::kNonFiniteState;
    if (it > 1) {
      trig = trig_near(trig, q1.data());
    } else if (continues && ws.ga_trig_chain_ < kTrigChainSteps) {
      trig = trig_near(end_trig, q1.data());
      chain = ws.ga_trig_chain_ + 1;
    } else {
      trig = base_frame_trig_of(q1(1), q1(1) + q1(2));
      chain = 0;
    }
    residual<ND>(model, trig, q1.data(), qd1.data(), x.data(), tau_end, r.data());
    const bool formed = refresh;
    if (refresh) {
      if (!iteration_matrix<ND>(model, ws, trig, tau_end, bp, gp)) {
        ws.ga_jacobian_valid_ = false;
        return Status::kSingularMassMatrix;
      }
      ws.ga_jacobian_valid_ = true;
      ws.ga_jacobian_dt_ = dt;
      ++ws.ga_jacobians;
      fresh = true;
      refresh = false;
    }
    V dx;  // S^-1 r, then x -= dx
    multiply_add<ND>(ws.ga_iteration_inverse_.data(), r.data(), nullptr, dx.data());
    if (!finite<ND>(dx.data())) return Status::kNonFiniteState;
    x -= dx;
    const double norm = dx.cwiseAbs().maxCoeff();
    // The error left after this correction: about theta / (1 - theta) |dx| for an iteration that
    // contracts by theta = |dx_k| / |dx_{k-1}| per pass (modified Newton converges linearly);
    // the first pass, with no rate yet, counts |dx| itself. Written without divisions: with
    // theta = norm / previous < 1 the estimate is norm^2 / (previous - norm).
    const double allowed = opt.tolerance * std::max(1.0, x.cwiseAbs().maxCoeff());
    const bool contracts = it > 1 && norm < previous;
    converged = contracts ? norm * norm <= allowed * (previous - norm) : norm <= allowed;
    if (!converged && it > 1 && norm > kRefreshContraction * previous) {
      if (!fresh && norm >= previous) {  // a matrix from an earlier step threw the iterate off
        x = predictor;
        previous = std::numeric_limits<double>::infinity();
        refresh = true;
        continue;
      }
      refresh = !formed;  // re-formed at the current iterate (plain Newton)
    }
    previous = norm;
  }
  ws.ga_iterations = it;
  if (!converged) return Status::kNotConverged;
  q1 = qhat + bp * x;
  qd1 = vhat + gp * x;
  if (!finite<ND>(q1.data()) || !finite<ND>(qd1.data())) return Status::kNonFiniteState;
  q = q1;
  qd = qd1;
  if (!in.update_history) return Status::kOk;
  a_end = ac + ratio * x;
  x_end = x;
  const BaseFrameTrig t = trig_near(trig, q.data());
  const double kept_trig[6] = {t.phi1, t.phi2, t.s1, t.c1, t.s2, t.c2};
  std::copy(kept_trig, kept_trig + 6, ws.ga_trig_end_);
  ws.ga_trig_chain_ = chain;
  VMap(ws.ga_q_end_.data()) = q;
  VMap(ws.ga_qd_end_.data()) = qd;
  ws.ga_tau_end_ = tau_end;
  ws.ga_history_ = true;
  return Status::kOk;
}

constexpr GaKernel kGa[kMaxModes] = {&generalized_alpha_kernel<1>,  &generalized_alpha_kernel<2>,
                                     &generalized_alpha_kernel<3>,  &generalized_alpha_kernel<4>,
                                     &generalized_alpha_kernel<5>,  &generalized_alpha_kernel<6>,
                                     &generalized_alpha_kernel<7>,  &generalized_alpha_kernel<8>,
                                     &generalized_alpha_kernel<9>,  &generalized_alpha_kernel<10>,
                                     &generalized_alpha_kernel<11>, &generalized_alpha_kernel<12>};

GaKernel generalized_alpha_kernel_for(int n_modes) noexcept { return kGa[n_modes - 1]; }

}  // namespace

Status generalized_alpha_step(const Model& model, Data& data, IntegratorWorkspace& ws, VectorRef q, VectorRef qd,
                              const ConstVectorRef& tau, double dt, const GeneralizedAlphaStepInputs& in) noexcept {
  return ws.ga(model, data, ws, q, qd, tau, dt, in);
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
