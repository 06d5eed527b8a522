// The sampled-data flight structure of observer_lqr.hpp, the smooth start and the packed
// controller state. Everything here runs in the control step: noexcept, no allocation.
#include <cmath>

#include <Eigen/Cholesky>

#include "flexspace/control/controller.hpp"

namespace flexspace {

void locate_on_axis(const std::vector<double>& axis, double x, std::size_t& i, double& w) noexcept {
  if (axis.size() == 1 || x <= axis.front()) {
    i = 0;
    w = 0.0;
    return;
  }
  if (x >= axis.back()) {
    i = axis.size() - 2;
    w = 1.0;
    return;
  }
  i = 0;
  while (x >= axis[i + 1]) ++i;
  w = (x - axis[i]) / (axis[i + 1] - axis[i]);
}

void start_blend_offset(double t, double tb, const Vector3& e0, const Vector3& ed0, Vector3& delta,
                        Vector3& delta_rate, Vector3& delta_acc) noexcept {
  if (!(tb > 0.0) || t >= tb || t < 0.0) {
    delta.setZero();
    delta_rate.setZero();
    delta_acc.setZero();
    return;
  }
  // Quintic Hermite: h0 carries the initial error, h1 the initial rate; both end with zero
  // value, slope and curvature at s = 1 and start with zero curvature.
  const double s = t / tb, s2 = s * s, s3 = s2 * s, s4 = s3 * s, s5 = s4 * s;
  const double h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
  const double h0d = -30.0 * s2 + 60.0 * s3 - 30.0 * s4;
  const double h0dd = -60.0 * s + 180.0 * s2 - 120.0 * s3;
  const double h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
  const double h1d = 1.0 - 18.0 * s2 + 32.0 * s3 - 15.0 * s4;
  const double h1dd = -36.0 * s + 96.0 * s2 - 60.0 * s3;
  delta = h0 * e0 + (tb * h1) * ed0;
  delta_rate = (h0d / tb) * e0 + h1d * ed0;
  delta_acc = (h0dd / (tb * tb)) * e0 + (h1dd / tb) * ed0;
}

void discretize_command_generator(double a, double b, double T, Eigen::Matrix2d& Ad, Eigen::Vector2d& Bd) noexcept {
  // exp([[A, B], [0, 0]] T) by scaling and squaring of a Taylor series: the top-left block is Ad,
  // the top-right column Bd. Run once per axis at construction; 3x3, so a fixed cost.
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  M(0, 1) = 1.0;
  M(1, 0) = -b;
  M(1, 1) = -a;
  M(1, 2) = 1.0;
  M *= T;
  int squarings = 0;
  double norm = M.cwiseAbs().rowwise().sum().maxCoeff();
  while (norm > 0.5 && squarings < 60) {
    norm *= 0.5;
    ++squarings;
  }
  M /= std::ldexp(1.0, squarings);
  Eigen::Matrix3d E = Eigen::Matrix3d::Identity(), term = Eigen::Matrix3d::Identity();
  for (int k = 1; k <= 18; ++k) {
    term = term * M / static_cast<double>(k);
    E += term;
  }
  for (int k = 0; k < squarings; ++k) E = E * E;
  Ad = E.topLeftCorner<2, 2>();
  Bd = E.block<2, 1>(0, 2);
}

namespace {
// sample += the blend offset of the initial error (e0, ed0) at t.
void add_start_blend(double t, double tb, const Vector3& e0, const Vector3& ed0, TrajectorySample& sample) noexcept {
  Vector3 d, dd, ddd;
  start_blend_offset(t, tb, e0, ed0, d, dd, ddd);
  sample.position += d;
  sample.velocity += dd;
  sample.acceleration += ddd;
}
}  // namespace

void Controller::apply_start_blend(double t, const ControllerState& s, TrajectorySample& sample) const noexcept {
  if (config_.start_blend.time > 0.0 && s.samples > 0) {
    add_start_blend(blend_clock(t, s), config_.start_blend.time, s.blend_e0, s.blend_ed0, sample);
  }
}

Status Controller::step_observer_lqr(double t, const ConstVectorRef& q, const ConstVectorRef& qd, double dt,
                                     ControllerOutput& out) noexcept {
  return (this->*observer_lqr_kernel_)(t, q, qd, dt, out);
}

// The flight law for a fixed number of modes N (the vectors over q, z and the LQR state at their
// compile-time length, like evaluate_fixed).
template <int N>
Status Controller::step_observer_lqr_fixed(double t, const ConstVectorRef& q_in, const ConstVectorRef& qd_in, double dt,
                                           ControllerOutput& out) noexcept {
  constexpr int ND = kNumRigid + N, M = 2 * N + 2 * kNumRigid, MO = 2 * N + 3 * kNumRigid;
  const ObserverLqrConfig& cfg = config_.observer_lqr;
  out.tau.setZero();
  if (q_in.size() != ND || qd_in.size() != ND) return Status::kBadSize;
  const Eigen::Map<const Eigen::Matrix<double, ND, 1>> q(q_in.data()), qd(qd_in.data());
  if (!q.allFinite() || !qd.allFinite() || !std::isfinite(t) || !std::isfinite(dt)) return Status::kNonFiniteInput;
  if (std::abs(dt - cfg.period) > 1e-9 * cfg.period) return Status::kBadPeriod;
  const double T = cfg.period;
  const Vector3 th = q.template head<kNumRigid>(), thd = qd.template head<kNumRigid>();
  ControllerState& s = state_;

  out.desired = desired_at(t);
  out.e = th - out.desired.position;
  out.ed = thd - out.desired.velocity;
  Vector3 blend_e0 = s.blend_e0, blend_ed0 = s.blend_ed0;
  if (s.samples == 0) {  // the smooth start begins at the first measured state
    blend_e0 = config_.start_blend.time > 0.0 ? out.e : Vector3::Zero();
    blend_ed0 = config_.start_blend.time > 0.0 ? out.ed : Vector3::Zero();
  }
  TrajectorySample target = out.desired;
  add_start_blend(blend_clock(t, s), config_.start_blend.time, blend_e0, blend_ed0, target);

  // Hybrid trajectory on top: F = -K_F z on the error to the target, generator held over T.
  Vector3 F = Vector3::Zero();
  out.reference = target;
  if (config_.hybrid.enabled) {
    // F = -K_F z by blocks of z = (eta, e, eta', e') (as in evaluate_fixed).
    if (hybrid_schedule_.scheduled()) hybrid_schedule_.interpolate(q(1), q(2), K_F_);
    const Eigen::Map<const Eigen::Matrix<double, kNumRigid, M>> K(K_F_.data());
    const Vector3 e_target = th - target.position, ed_target = thd - target.velocity;
    F.noalias() = -K.template middleCols<N>(0) * q.template tail<N>();
    F.noalias() -= K.template middleCols<kNumRigid>(N) * e_target;
    F.noalias() -= K.template middleCols<N>(N + kNumRigid) * qd.template tail<N>();
    F.noalias() -= K.template middleCols<kNumRigid>(2 * N + kNumRigid) * ed_target;
    out.reference.position += s.eh;
    out.reference.velocity += s.ehd;
    out.reference.acceleration +=
        F - config_.hybrid.a.cwiseProduct(s.ehd) - config_.hybrid.b.cwiseProduct(s.eh);
  }
  out.F = F;
  out.er = th - out.reference.position;
  out.erd = thd - out.reference.velocity;

  // Discrete integral LQR: u = r'' - K x, x = (xi, e_r, eta, e_r', eta').
  // By blocks of x = (xi, e_r, eta, e_r', eta').
  if (observer_schedule_.scheduled()) observer_schedule_.interpolate(q(1), q(2), K_obs_);
  const Eigen::Map<const Eigen::Matrix<double, kNumRigid, MO>> Ko(K_obs_.data());
  Vector3 u = out.reference.acceleration;
  u.noalias() -= Ko.template middleCols<kNumRigid>(0) * s.xi;
  u.noalias() -= Ko.template middleCols<kNumRigid>(kNumRigid) * out.er;
  u.noalias() -= Ko.template middleCols<N>(2 * kNumRigid) * q.template tail<N>();
  u.noalias() -= Ko.template middleCols<kNumRigid>(2 * kNumRigid + N) * out.erd;
  u.noalias() -= Ko.template middleCols<N>(3 * kNumRigid + N) * qd.template tail<N>();

  // Disturbance observer: the measured mean acceleration over the last period against the
  // acceleration the nominal model predicted for the torque then held.
  Vector3 d_hat = s.d_hat;
  nominal_.evaluate(q_in, qd_in);
  if (s.samples > 0) {
    const Vector3 measured = (thd - s.rate_prev) / T;
    Vector3 predicted = s.acc_prev;
    if (cfg.prediction == ObserverLqrConfig::Prediction::kNominalNow) {
      predicted = nominal_.D0().ldlt().solve(s.tau_prev - nominal_.C0());
    }
    d_hat += cfg.observer_gain * (measured - predicted - d_hat);
  }
  const Vector3 acc = u - d_hat;
  out.tau.noalias() = nominal_.D0() * acc;
  out.tau += nominal_.C0();
  out.f_hat = d_hat;
  out.weight_norm = 0.0;
  if (!out.tau.allFinite() || !acc.allFinite()) {
    out.tau.setZero();
    return Status::kNonFiniteState;
  }
  // The observer is told the torque actually commanded: a clip is not read as a disturbance.
  limit_torque(out);
  Vector3 acc_commanded = acc;
  if (out.clipped != 0) acc_commanded = nominal_.D0().ldlt().solve(out.tau - nominal_.C0());

  // Commit the state only now: a failed step leaves it as it was.
  s.xi += T * out.er;
  s.d_hat = d_hat;
  s.rate_prev = thd;
  s.acc_prev = acc_commanded;
  s.tau_prev = out.tau;
  s.blend_e0 = blend_e0;
  s.blend_ed0 = blend_ed0;
  if (config_.hybrid.enabled) {
    for (int i = 0; i < kNumRigid; ++i) {
      const Eigen::Vector2d x(s.eh(i), s.ehd(i));
      const Eigen::Vector2d next = generator_Ad_[i] * x + generator_Bd_[i] * F(i);
      s.eh(i) = next(0);
      s.ehd(i) = next(1);
    }
  }
  ++s.samples;
  return Status::kOk;
}

namespace {
constexpr Controller::ObserverLqrKernel kObserverLqr[kMaxModes] = {
    &Controller::step_observer_lqr_fixed<1>, &Controller::step_observer_lqr_fixed<2>,
    &Controller::step_observer_lqr_fixed<3>, &Controller::step_observer_lqr_fixed<4>,
    &Controller::step_observer_lqr_fixed<5>, &Controller::step_observer_lqr_fixed<6>,
    &Controller::step_observer_lqr_fixed<7>, &Controller::step_observer_lqr_fixed<8>,
    &Controller::step_observer_lqr_fixed<9>, &Controller::step_observer_lqr_fixed<10>,
    &Controller::step_observer_lqr_fixed<11>, &Controller::step_observer_lqr_fixed<12>};
}  // namespace

Controller::ObserverLqrKernel Controller::observer_lqr_kernel_for(int n_modes) noexcept {
  return kObserverLqr[n_modes - 1];
}

int Controller::packed_state_size() const noexcept {
  const int output_feedback = config_.structure == ControlStructure::kOutputFeedback
                                  ? static_cast<int>(state_.x_pred.size() + state_.g_flight.size()) + kNumRigid
                                  : 0;
  return static_cast<int>(state_.W.size()) + 9 * kNumRigid + 4 + output_feedback;
}

void Controller::pack_state(double* out) const noexcept {
  const ControllerState& s = state_;
  int k = 0;
  for (int i = 0; i < s.W.rows(); ++i)
    for (int j = 0; j < s.W.cols(); ++j) out[k++] = s.W(i, j);
  for (const Vector3* v : {&s.eh, &s.ehd, &s.xi, &s.d_hat, &s.rate_prev, &s.acc_prev, &s.tau_prev, &s.blend_e0, &s.blend_ed0}) {
    for (int i = 0; i < kNumRigid; ++i) out[k++] = (*v)(i);
  }
  out[k++] = static_cast<double>(s.samples);
  out[k++] = s.t_first;
  out[k++] = s.t_next;
  out[k++] = static_cast<double>(static_cast<int>(s.monitor));
  if (config_.structure != ControlStructure::kOutputFeedback) return;
  for (int i = 0; i < s.x_pred.size(); ++i) out[k++] = s.x_pred(i);
  for (int i = 0; i < kNumRigid; ++i) out[k++] = s.p_flight(i);
  for (int i = 0; i < s.g_flight.size(); ++i) out[k++] = s.g_flight(i);
}

void Controller::unpack_state(const double* in) noexcept {
  ControllerState& s = state_;
  int k = 0;
  for (int i = 0; i < s.W.rows(); ++i)
    for (int j = 0; j < s.W.cols(); ++j) s.W(i, j) = in[k++];
  for (Vector3* v : {&s.eh, &s.ehd, &s.xi, &s.d_hat, &s.rate_prev, &s.acc_prev, &s.tau_prev, &s.blend_e0, &s.blend_ed0}) {
    for (int i = 0; i < kNumRigid; ++i) (*v)(i) = in[k++];
  }
  s.samples = static_cast<long>(in[k++]);
  s.t_first = in[k++];
  s.t_next = in[k++];
  // Only the monitor's own verdicts are states; anything else reads as none.
  const double m = in[k++];
  s.monitor = m == static_cast<int>(Status::kTrackingLost) ? Status::kTrackingLost
              : m == static_cast<int>(Status::kDiverged)   ? Status::kDiverged
                                                           : Status::kOk;
  if (config_.structure != ControlStructure::kOutputFeedback) return;
  for (int i = 0; i < s.x_pred.size(); ++i) s.x_pred(i) = in[k++];
  for (int i = 0; i < kNumRigid; ++i) s.p_flight(i) = in[k++];
  for (int i = 0; i < s.g_flight.size(); ++i) s.g_flight(i) = in[k++];
}

}  // namespace flexspace
