// Fixed-step integrators over the plant state (q, q') with the torque held over the step.
#pragma once

#include "flexspace/dynamics/dynamics.hpp"

namespace flexspace {

enum class Integrator : int {
  kRK4 = 0,                //!< classical 4th-order Runge-Kutta (default)
  kSemiImplicitEuler = 1,  //!< symplectic Euler: qd += dt qdd(q, qd); q += dt qd. One evaluation.
};

//! Stage buffers for the integrators (one per thread, sized once).
struct IntegratorWorkspace {
  explicit IntegratorWorkspace(const Model& model);
  VectorX q_stage, qd_stage;
  VectorX k_q[4], k_qd[4];
};

//! Advances (q, qd) in place by dt with tau held constant. On failure (q, qd) are left unchanged.
Status integrator_step(const Model& model, Data& data, IntegratorWorkspace& ws, Integrator method,
                       VectorRef q, VectorRef qd, const ConstVectorRef& tau, double dt) noexcept;

//! N steps from (q0, qd0). tau is either 3 values (held for the whole run) or 3*N values
//! (row-major, one row per step). Writes N+1 rows of q and qd (row-major, n_dof columns).
//! Returns the status and the number of completed steps; on failure the rows after
//! `steps_completed` are left untouched.
struct RolloutResult {
  Status status = Status::kOk;
  int steps_completed = 0;
};
RolloutResult rollout(const Model& model, Data& data, IntegratorWorkspace& ws, Integrator method,
                      const ConstVectorRef& q0, const ConstVectorRef& qd0, const double* tau,
                      bool tau_per_step, int steps, double dt, double* q_out, double* qd_out) noexcept;

}  // namespace flexspace
