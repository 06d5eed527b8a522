// The output-feedback flight step of output_feedback.hpp: per sample from a Measurement.
// Everything here runs in the control step (noexcept, no allocation) except setup_output_feedback,
// which runs once at construction.
#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "flexspace/control/controller.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"

namespace flexspace {

namespace {
// The time from the sample to the middle of the interval its torque is held over (one period in
// flight, then held for one): where the feed-forward is evaluated.
constexpr double kFeedForwardLead = 1.5;

template <class Matrix>
void fill_row_major(Matrix& M, const std::vector<double>& v, int rows, int cols) {
  M.resize(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) M(i, j) = v[static_cast<std::size_t>(i) * cols + j];
}
}  // namespace

void Controller::setup_output_feedback() {
  const OutputFeedbackConfig& o = config_.output_feedback;
  const int n = n_modes_, nd = kNumRigid + n, ns = 2 * nd, G = static_cast<int>(o.gauges.size());
  fill_row_major(of_Ad_, o.Ad, ns, ns);
  fill_row_major(of_Bd_, o.Bd, ns, kNumRigid);
  fill_row_major(of_Bf_, o.Bf, ns, n);
  fill_row_major(of_L_, o.L, ns + kNumRigid, 2 * kNumRigid + G);
  fill_row_major(of_K_, o.K, kNumRigid, ns + 2 * kNumRigid);
  const PlantParams& p = config_.nominal.params;
  of_curvature_.resize(G, n);
  for (int j = 0; j < G; ++j)
    for (int i = 0; i < n; ++i) of_curvature_(j, i) = shape_function(p.shapes, i + 1, p.l2, o.gauges[j], 2);
  of_compliance_ = nominal_.model().stiffness().inverse();
  of_q_ = VectorX::Zero(nd);
  of_qd_ = VectorX::Zero(nd);
  of_qdd_ = VectorX::Zero(nd);
}

Status Controller::step(const Measurement& m, const TrajectorySample& reference, double dt,
                        ControllerOutput& out) noexcept {
  out.tau.setZero();
  if (config_.structure != ControlStructure::kOutputFeedback) return Status::kBadSize;
  return (this->*output_feedback_kernel_)(m, &reference, dt, out);
}

template <int N>
Status Controller::step_output_feedback_fixed(const Measurement& m, const TrajectorySample* given, double dt,
                                              ControllerOutput& out) noexcept {
  constexpr int ND = kNumRigid + N, NS = 2 * ND, NX = NS + kNumRigid;
  const OutputFeedbackConfig& cfg = config_.output_feedback;
  out.tau.setZero();
  const int G = static_cast<int>(of_curvature_.rows());
  if (m.curvature.size() != G) return Status::kBadSize;
  if (!std::isfinite(m.t) || !std::isfinite(dt) || !m.angle.allFinite() || !m.rate.allFinite() ||
      !m.curvature.allFinite()) {
    return Status::kNonFiniteInput;
  }
  if (given && (!given->position.allFinite() || !given->velocity.allFinite() || !given->acceleration.allFinite())) {
    return Status::kNonFiniteInput;
  }
  if (std::abs(dt - cfg.period) > 1e-9 * cfg.period) return Status::kBadPeriod;
  const double T = cfg.period, t = m.t, lead = kFeedForwardLead * T;
  ControllerState& s = state_;

  // The reference now and where the torque will act: the caller's sample extrapolated, or the
  // file's trajectory evaluated there; plus the smooth start from the first sample.
  TrajectorySample now, ahead;
  if (given) {
    now = *given;
    ahead.acceleration = now.acceleration;
    ahead.velocity = now.velocity + lead * now.acceleration;
    ahead.position = now.position + lead * now.velocity + (0.5 * lead * lead) * now.acceleration;
  } else {
    now = desired_at(t);
    config_.trajectory.evaluate(t + lead, ahead);
  }
  out.desired = now;
  out.e = m.angle - now.position;
  out.ed = m.rate - now.velocity;
  Vector3 blend_e0 = s.blend_e0, blend_ed0 = s.blend_ed0;
  if (s.samples == 0) {
    blend_e0 = config_.start_blend.time > 0.0 ? out.e : Vector3::Zero();
    blend_ed0 = config_.start_blend.time > 0.0 ? out.ed : Vector3::Zero();
  }
  if (config_.start_blend.time > 0.0) {
    Vector3 d, dd, ddd;
    start_blend_offset(t, config_.start_blend.time, blend_e0, blend_ed0, d, dd, ddd);
    now.position += d;
    now.velocity += dd;
    now.acceleration += ddd;
    start_blend_offset(t + lead, config_.start_blend.time, blend_e0, blend_ed0, d, dd, ddd);
    ahead.position += d;
    ahead.velocity += dd;
    ahead.acceleration += ddd;
  }
  out.reference = now;
  out.er = m.angle - now.position;
  out.erd = m.rate - now.velocity;

  // Feed-forward: the model's inverse dynamics along the reference (eta = 0) where the torque acts.
  of_q_.setZero();
  of_qd_.setZero();
  of_qdd_.setZero();
  of_q_.template head<kNumRigid>() = ahead.position;
  of_qd_.template head<kNumRigid>() = ahead.velocity;
  of_qdd_.template head<kNumRigid>() = ahead.acceleration;
  const VectorX& h = inverse_dynamics(nominal_.model(), of_data_, of_q_, of_qd_, of_qdd_);
  const Vector3 tau_ff = h.template head<kNumRigid>();
  const Eigen::Matrix<double, N, 1> g_next = -h.template tail<N>();

  // Filter update on the innovation of (th - r, th' - r', u''(x_j)).
  const Eigen::Map<const Eigen::Matrix<double, NX, 1>> x_pred(s.x_pred.data());
  Eigen::Matrix<double, NX, 1> x = x_pred;
  {
    Eigen::Matrix<double, 2 * kNumRigid + kMaxStrainGauges, 1> nu;
    nu.template head<kNumRigid>() = out.er - x_pred.template head<kNumRigid>();
    nu.template segment<kNumRigid>(kNumRigid) = out.erd - x_pred.template segment<kNumRigid>(ND);
    for (int j = 0; j < G; ++j) {
      nu(2 * kNumRigid + j) = m.curvature(j) - of_curvature_.row(j).dot(x_pred.template segment<N>(kNumRigid));
    }
    const int ny = 2 * kNumRigid + G;
    x.noalias() += of_L_.topLeftCorner(NX, ny) * nu.head(ny);
  }

  // Integral LQR on torque with the delay in its model; the disturbance estimate cancelled. The
  // modal error is taken from the beam's quasi-static bending under the reference (K^-1 g, and its
  // rate over the period): fighting the bending the manoeuvre needs would cost joint 2 its tracking.
  const Eigen::Map<const Eigen::Matrix<double, N, 1>> g_now(s.g_flight.data());
  const Eigen::Map<const Eigen::Matrix<double, N, N>> compliance(of_compliance_.data());
  Eigen::Matrix<double, NS, 1> z_lqr = x.template head<NS>();
  z_lqr.template segment<N>(kNumRigid).noalias() -= compliance * g_now;
  if (s.samples > 0) {  // before the first sample there is no forcing in flight to differentiate
    z_lqr.template segment<N>(ND + kNumRigid).noalias() -= compliance * ((g_next - g_now) / T);
  }
  const Eigen::Map<const Eigen::Matrix<double, kNumRigid, NS + 2 * kNumRigid>> K(of_K_.data());
  Vector3 u = -x.template tail<kNumRigid>();
  u.noalias() -= K.template leftCols<kNumRigid>() * s.xi;
  u.noalias() -= K.template middleCols<NS>(kNumRigid) * z_lqr;
  u.noalias() -= K.template rightCols<kNumRigid>() * s.p_flight;

  // The actuator limits the design was made for; what the filter is told is what was commanded.
  Vector3 tau = tau_ff + u;
  Eigen::Matrix<bool, kNumRigid, 1> clipped;
  for (int i = 0; i < kNumRigid; ++i) {
    double lo = -cfg.torque_limit(i), hi = cfg.torque_limit(i);
    if (s.samples > 0 && std::isfinite(cfg.torque_rate_limit(i))) {
      lo = std::max(lo, s.tau_prev(i) - cfg.torque_rate_limit(i) * T);
      hi = std::min(hi, s.tau_prev(i) + cfg.torque_rate_limit(i) * T);
    }
    const double c = std::min(std::max(tau(i), lo), hi);
    clipped(i) = c != tau(i);
    tau(i) = c;
  }
  if (!tau.allFinite() || !x.allFinite()) return Status::kNonFiniteState;

  // Commit: the prediction for the next sample under the torque in flight now.
  Eigen::Map<Eigen::Matrix<double, NX, 1>> x_next(s.x_pred.data());
  const Eigen::Map<const Eigen::Matrix<double, NS, NS>> Ad(of_Ad_.data());
  const Eigen::Map<const Eigen::Matrix<double, NS, kNumRigid>> Bd(of_Bd_.data());
  const Eigen::Map<const Eigen::Matrix<double, NS, N>> Bf(of_Bf_.data());
  const auto& g_flight = g_now;
  Eigen::Matrix<double, NS, 1> z_next;
  z_next.noalias() = Ad * x.template head<NS>();
  z_next.noalias() += Bd * (s.p_flight + x.template tail<kNumRigid>());
  z_next.noalias() += Bf * g_flight;
  x_next.template head<NS>() = z_next;
  x_next.template tail<kNumRigid>() = x.template tail<kNumRigid>();
  for (int i = 0; i < kNumRigid; ++i) {
    if (!clipped(i)) s.xi(i) += T * out.er(i);  // anti-windup: no integration into a limit
  }
  s.p_flight = tau - tau_ff;
  s.g_flight = g_next;
  s.tau_prev = tau;
  s.blend_e0 = blend_e0;
  s.blend_ed0 = blend_ed0;
  ++s.samples;
  out.tau = tau;
  out.f_hat = x.template tail<kNumRigid>();  // the disturbance estimate [N m]
  out.F.setZero();
  out.weight_norm = 0.0;
  return Status::kOk;
}

namespace {
constexpr Controller::OutputFeedbackKernel kOutputFeedback[kMaxOutputFeedbackModes] = {
    &Controller::step_output_feedback_fixed<1>, &Controller::step_output_feedback_fixed<2>,
    &Controller::step_output_feedback_fixed<3>, &Controller::step_output_feedback_fixed<4>,
    &Controller::step_output_feedback_fixed<5>, &Controller::step_output_feedback_fixed<6>};
}  // namespace

Controller::OutputFeedbackKernel Controller::output_feedback_kernel_for(int n_modes) noexcept {
  return n_modes >= 1 && n_modes <= kMaxOutputFeedbackModes ? kOutputFeedback[n_modes - 1] : nullptr;
}

}  // namespace flexspace
