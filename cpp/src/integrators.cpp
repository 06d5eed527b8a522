#include "flexspace/integrators/integrators.hpp"

namespace flexspace {

IntegratorWorkspace::IntegratorWorkspace(const Model& model) {
  const int nd = model.n_dof();
  q_stage = VectorX::Zero(nd);
  qd_stage = VectorX::Zero(nd);
  for (int i = 0; i < 4; ++i) {
    k_q[i] = VectorX::Zero(nd);
    k_qd[i] = VectorX::Zero(nd);
  }
}

Status integrator_step(const Model& model, Data& data, IntegratorWorkspace& ws, Integrator method,
                       VectorRef q, VectorRef qd, const ConstVectorRef& tau, double dt) noexcept {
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
  const double c[3] = {0.5 * dt, 0.5 * dt, dt};
  Status s = forward_dynamics(model, data, q, qd, tau);
  if (s != Status::kOk) return s;
  ws.k_q[0] = qd;
  ws.k_qd[0] = data.acceleration;
  for (int i = 1; i < 4; ++i) {
    ws.q_stage = q + c[i - 1] * ws.k_q[i - 1];
    ws.qd_stage = qd + c[i - 1] * ws.k_qd[i - 1];
    s = forward_dynamics(model, data, ws.q_stage, ws.qd_stage, tau);
    if (s != Status::kOk) return s;
    ws.k_q[i] = ws.qd_stage;
    ws.k_qd[i] = data.acceleration;
  }
  ws.q_stage = q + (dt / 6.0) * (ws.k_q[0] + 2.0 * ws.k_q[1] + 2.0 * ws.k_q[2] + ws.k_q[3]);
  ws.qd_stage = qd + (dt / 6.0) * (ws.k_qd[0] + 2.0 * ws.k_qd[1] + 2.0 * ws.k_qd[2] + ws.k_qd[3]);
  if (!ws.q_stage.allFinite() || !ws.qd_stage.allFinite()) return Status::kNonFiniteState;
  q = ws.q_stage;
  qd = ws.qd_stage;
  return Status::kOk;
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
