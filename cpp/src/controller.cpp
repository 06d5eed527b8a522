#include "flexspace/control/controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "format.hpp"

namespace flexspace {

namespace {


void check_positive(const Vector3& v, const char* field) {
  for (int i = 0; i < 3; ++i) {
    if (!(v(i) > 0.0) || !std::isfinite(v(i))) {
      throw std::invalid_argument(std::string(field) + "[" + std::to_string(i) + "] = " + detail::format_number(v(i)) +
                                  " must be positive and finite");
    }
  }
}

const ControllerConfig& validated(const ControllerConfig& c, int n_modes) {
  if (n_modes < 1 || n_modes > kMaxModes) {
    throw std::invalid_argument("Controller: n_modes = " + std::to_string(n_modes) + " must be in 1.." +
                                std::to_string(kMaxModes));
  }
  check_positive(c.kp, "ControllerConfig.kp");
  check_positive(c.kv, "ControllerConfig.kv");
  if (c.nominal.params.n_modes != n_modes) {
    throw std::invalid_argument("ControllerConfig.nominal.params.n_modes = " + std::to_string(c.nominal.params.n_modes) +
                                " must equal the plant's (measured) n_modes = " + std::to_string(n_modes));
  }
  if (c.hybrid.enabled) {
    check_positive(c.hybrid.a, "HybridConfig.a");
    check_positive(c.hybrid.b, "HybridConfig.b");
    const std::size_t m = 2 * static_cast<std::size_t>(n_modes) + 2 * kNumRigid;
    const auto& ax1 = c.hybrid.schedule_theta1;
    const auto& ax2 = c.hybrid.schedule_theta2;
    if (ax1.empty() != ax2.empty()) {
      throw std::invalid_argument("HybridConfig.schedule_theta1 and schedule_theta2 must both be given or both be empty");
    }
    const struct {
      const char* name;
      const std::vector<double>& axis;
    } axes[] = {{"schedule_theta1", ax1}, {"schedule_theta2", ax2}};
    for (const auto& a : axes) {
      for (std::size_t i = 0; i < a.axis.size(); ++i) {
        if (!std::isfinite(a.axis[i]) || (i > 0 && !(a.axis[i] > a.axis[i - 1]))) {
          throw std::invalid_argument(std::string("HybridConfig.") + a.name + "[" + std::to_string(i) +
                                      "] = " + detail::format_number(a.axis[i]) + " must be finite and increasing");
        }
      }
    }
    const std::size_t nodes = ax1.empty() ? 1 : ax1.size() * ax2.size();
    if (c.hybrid.K_F.size() != nodes * kNumRigid * m) {
      const std::string expected = nodes == 1 ? "3*(2n+6)" : std::to_string(nodes) + " grid nodes x 3*(2n+6)";
      throw std::invalid_argument("HybridConfig.K_F has " + std::to_string(c.hybrid.K_F.size()) + " entries, expected " +
                                  expected + " = " + std::to_string(nodes * kNumRigid * m) +
                                  " (n = " + std::to_string(n_modes) + ")");
    }
    for (std::size_t i = 0; i < c.hybrid.K_F.size(); ++i) {
      if (!std::isfinite(c.hybrid.K_F[i])) {
        throw std::invalid_argument("HybridConfig.K_F[" + std::to_string(i / m) + "][" + std::to_string(i % m) +
                                    "] = " + detail::format_number(c.hybrid.K_F[i]) + " is not finite");
      }
    }
  }
  return c;
}

NominalModel make_nominal(const NominalModelConfig& c) {
  try {
    return NominalModel(c);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("ControllerConfig.nominal: ") + e.what());
  }
}

RbfNetwork make_rbf(const ControllerConfig& c, int n_modes) {
  if (!c.use_rbf) return RbfNetwork();
  try {
    return RbfNetwork(c.rbf, n_modes);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("ControllerConfig.rbf: ") + e.what());
  }
}

}  // namespace

Controller::Controller(const ControllerConfig& config, int n_modes)
    : config_(validated(config, n_modes)),
      n_modes_(n_modes),
      nominal_(make_nominal(config_.nominal)),
      rbf_(make_rbf(config_, n_modes)) {
  const int m = 2 * n_modes_ + 2 * kNumRigid;
  K_F_ = LqrGain::Zero(kNumRigid, m);
  if (config_.hybrid.enabled) {
    const std::size_t nodes =
        config_.hybrid.schedule_theta1.empty()
            ? 1
            : config_.hybrid.schedule_theta1.size() * config_.hybrid.schedule_theta2.size();
    for (std::size_t k = 0; k < nodes; ++k) {
      LqrGain K = LqrGain::Zero(kNumRigid, m);
      for (int i = 0; i < kNumRigid; ++i)
        for (int j = 0; j < m; ++j) K(i, j) = config_.hybrid.K_F[(k * kNumRigid + i) * m + j];
      if (nodes == 1) K_F_ = K;
      else schedule_gains_.push_back(K);
    }
  }
  z_ = LqrState::Zero(m);
  features_ = RbfInput::Zero(3 * kNumRigid + 2 * n_modes_);
  state_ = initial_state();
  scratch_derivative_ = initial_state();
  scratch_derivative_.W.setZero();
}

ControllerState Controller::initial_state() const noexcept {
  ControllerState s;
  if (config_.use_rbf) {
    s.W = rbf_.initial_weights();
  } else {
    s.W.resize(0, kNumRigid);
  }
  s.eh.setZero();
  s.ehd.setZero();
  return s;
}

Status Controller::evaluate(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
                            const Vector3& qdd_rigid_estimate, const ControllerState& s, ControllerOutput& out,
                            ControllerState& ds) noexcept {
  const int n = n_modes_, nd = kNumRigid + n_modes_;
  const auto fail = [&](Status st) {
    out.tau.setZero();
    ds.W.setZero(s.W.rows(), kNumRigid);
    ds.eh.setZero();
    ds.ehd.setZero();
    return st;
  };
  if (q.size() != nd || qd.size() != nd) return fail(Status::kBadSize);
  if (!q.allFinite() || !qd.allFinite() || !qdd_rigid_estimate.allFinite() || !std::isfinite(t)) {
    return fail(Status::kNonFiniteInput);
  }
  const auto th = q.head<kNumRigid>();
  const auto thd = qd.head<kNumRigid>();

  // Desired trajectory and the measured tracking error.
  config_.trajectory.evaluate(t, out.desired);
  out.e = th - out.desired.position;
  out.ed = thd - out.desired.velocity;

  // Hybrid trajectory: th_h = th_d + e_h, e_h'' = -a e_h' - b e_h + F, F = -K_F z.
  if (config_.hybrid.enabled) {
    z_.head(n) = q.tail(n);
    z_.segment<kNumRigid>(n) = out.e;
    z_.segment(n + kNumRigid, n) = qd.tail(n);
    z_.tail<kNumRigid>() = out.ed;
    if (!schedule_gains_.empty()) scheduled_gain(q(1), q(2));
    out.F.noalias() = -K_F_ * z_;
    ds.eh = s.ehd;
    ds.ehd = -config_.hybrid.a.cwiseProduct(s.ehd) - config_.hybrid.b.cwiseProduct(s.eh) + out.F;
    out.reference.position = out.desired.position + s.eh;
    out.reference.velocity = out.desired.velocity + s.ehd;
    out.reference.acceleration = out.desired.acceleration + ds.ehd;
  } else {
    out.F.setZero();
    ds.eh.setZero();
    ds.ehd.setZero();
    out.reference = out.desired;
  }
  out.er = th - out.reference.position;
  out.erd = thd - out.reference.velocity;

  // Nominal model at the measured state.
  nominal_.evaluate(q, qd);

  // RBF compensation and its weight law on x = (e_r, e_r').
  if (config_.use_rbf) {
    features_.segment<kNumRigid>(0) = th;
    features_.segment<kNumRigid>(kNumRigid) = thd;
    features_.segment<kNumRigid>(2 * kNumRigid) = qdd_rigid_estimate;
    features_.segment(3 * kNumRigid, n) = q.tail(n);
    features_.segment(3 * kNumRigid + n, n) = qd.tail(n);
    rbf_.compute_activations(features_);
    out.f_hat = rbf_.output(s.W);
    TrackingState x;
    x.head<kNumRigid>() = out.er;
    x.tail<kNumRigid>() = out.erd;
    rbf_.weight_derivative(x, s.W, ds.W);
    out.weight_norm = s.W.norm();
  } else {
    out.f_hat.setZero();
    ds.W.resize(0, kNumRigid);
    out.weight_norm = 0.0;
  }

  // tau = D0 (th''_ref - kv e_r' - kp e_r - f_hat) + C0.
  const Vector3 v = out.reference.acceleration - config_.kv.cwiseProduct(out.erd) -
                    config_.kp.cwiseProduct(out.er) - out.f_hat;
  out.tau.noalias() = nominal_.D0() * v;
  out.tau += nominal_.C0();
  if (!out.tau.allFinite() || !ds.W.allFinite() || !ds.ehd.allFinite()) return fail(Status::kNonFiniteState);
  return Status::kOk;
}

namespace {
// Cell and weight of x on an increasing axis, clamped: x ~ (1 - w) axis[i] + w axis[i + 1].
void locate(const std::vector<double>& axis, double x, std::size_t& i, double& w) noexcept {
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
}  // namespace

void Controller::scheduled_gain(double th1, double th2) noexcept {
  const auto& ax1 = config_.hybrid.schedule_theta1;
  const auto& ax2 = config_.hybrid.schedule_theta2;
  std::size_t i = 0, j = 0;
  double u = 0.0, v = 0.0;
  locate(ax1, th1, i, u);
  locate(ax2, th2, j, v);
  const std::size_t n2 = ax2.size();
  const std::size_t i1 = std::min(i + 1, ax1.size() - 1), j1 = std::min(j + 1, n2 - 1);
  K_F_ = (1.0 - u) * (1.0 - v) * schedule_gains_[i * n2 + j] + (1.0 - u) * v * schedule_gains_[i * n2 + j1] +
         u * (1.0 - v) * schedule_gains_[i1 * n2 + j] + u * v * schedule_gains_[i1 * n2 + j1];
}

Status Controller::step(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
                        const Vector3& qdd_rigid_estimate, double dt, ControllerOutput& out) noexcept {
  const Status st = evaluate(t, q, qd, qdd_rigid_estimate, state_, out, scratch_derivative_);
  if (st != Status::kOk) return st;
  if (config_.use_rbf) {  // explicit Euler (then back onto the ball with the projection bound)
    state_.W += dt * scratch_derivative_.W;
    rbf_.clamp_to_bound(state_.W);
  }
  if (config_.hybrid.enabled) {  // semi-implicit Euler
    state_.ehd += dt * scratch_derivative_.ehd;
    state_.eh += dt * state_.ehd;
  }
  return Status::kOk;
}

}  // namespace flexspace
