// Fixed-step integrators over the plant state (q, q') with the torque held over the step.
#pragma once

#include "flexspace/dynamics/dynamics.hpp"

namespace flexspace {

enum class Integrator : int {
  kRK4 = 0,                //!< classical 4th-order Runge-Kutta (default)
  kSemiImplicitEuler = 1,  //!< symplectic Euler: qd += dt qdd(q, qd); q += dt qd. One evaluation.
  kGeneralizedAlpha = 2,   //!< implicit generalized-alpha (Chung-Hulbert), 2nd order, rho_inf set by the user
};

//! Settings of the generalized-alpha integrator (docs/model.md, section 9).
struct GeneralizedAlphaOptions {
  //! Spectral radius at infinite frequency, in [0, 1]: 1 = no numerical dissipation (the
  //! trapezoidal rule), 0 = the highest modes annihilated in one step.
  double rho_inf = 1.0;
  //! Newton stops when its estimated remaining error in x, the end-of-step acceleration, is
  //! <= tolerance * max(1, |x|_inf): theta / (1 - theta) |dx|_inf with theta the contraction of
  //! the last pass (|dx|_inf itself after the first pass). 1e-6 keeps the angles within 2.3e-7 rad
  //! of runs converged to 1e-12 in a test with sharp torques (n = 1..6; the method's own error
  //! there is 1.4e-5 to 6e-3 rad) and within 2e-10 rad in the n = 6 flight scenario (docs/model.md).
  double tolerance = 1e-6;
  int max_iterations = 20;  //!< more than this: Status::kNotConverged, state unchanged
};

struct IntegratorWorkspace;
//! One RK4 step instantiated for a fixed n (chosen once, when the workspace is built).
using Rk4Kernel = Status (*)(const Model&, Data&, IntegratorWorkspace&, VectorRef, VectorRef, const ConstVectorRef&,
                             double) noexcept;
struct GeneralizedAlphaStepInputs;
//! One generalized-alpha step instantiated for a fixed n (chosen once, when the workspace is built).
using GaKernel = Status (*)(const Model&, Data&, IntegratorWorkspace&, VectorRef, VectorRef, const ConstVectorRef&,
                            double, const GeneralizedAlphaStepInputs&) noexcept;

//! Stage buffers for the integrators (one per thread, sized once).
struct IntegratorWorkspace {
  explicit IntegratorWorkspace(const Model& model);
  Rk4Kernel rk4 = nullptr;  //!< the RK4 step for the model's n (internal)
  GaKernel ga = nullptr;    //!< the generalized-alpha step for the model's n (internal)
  VectorX q_stage, qd_stage;
  VectorX k_q[4], k_qd[4];

  //! Throws std::invalid_argument naming the field for rho_inf outside [0, 1], a tolerance that
  //! is not positive and finite, or max_iterations < 1.
  void set_generalized_alpha(const GeneralizedAlphaOptions& options);
  const GeneralizedAlphaOptions& generalized_alpha() const noexcept { return ga_options_; }
  //! Forget the generalized-alpha history (the algorithmic acceleration and the kept iteration
  //! matrix): the next step restarts from the state it is given. A step from a state other than
  //! the last step's result restarts by itself; this is for runs that begin again at the same state.
  void restart() noexcept {
    ga_history_ = false;
    ga_jacobian_valid_ = false;  // so that a run repeated from the same state repeats bit for bit
  }

  // Generalized-alpha state and scratch (filled by generalized_alpha_step).
  VectorX ga_start_acceleration;  //!< q'' at the start of the last step (with its torque)
  VectorX ga_end_acceleration;    //!< q'' at the end of the last step
  VectorX ga_algorithmic;         //!< the algorithmic acceleration a at the end of the last step
  int ga_iterations = 0;          //!< Newton iterations of the last step
  int ga_jacobians = 0;           //!< iteration matrices formed in the last step

  // Scratch of generalized_alpha_step (not part of the API).
  GeneralizedAlphaOptions ga_options_;
  bool ga_history_ = false;            // ga_algorithmic and ga_end_acceleration belong to (ga_q_end_, ga_qd_end_)
  VectorX ga_q_end_, ga_qd_end_, ga_qhat_, ga_vhat_, ga_x_, ga_residual_;
  Vector3 ga_tau_end_ = Vector3::Zero();
  VectorX ga_bias_plus_, q_stage2_, qd_stage2_;
  MatrixX ga_iteration_inverse_;       // the inverse of the Newton iteration matrix
  bool ga_jacobian_valid_ = false;
  double ga_jacobian_dt_ = 0.0;        // the step ga_iteration_inverse_ was formed for
  // phi1, phi2 = th1 + th2 at (ga_q_end_) and their sin, cos (s1, c1, s2, c2), from the addition
  // theorems over ga_trig_chain_ steps since libm's values.
  double ga_trig_end_[6] = {0.0, 0.0, 0.0, 1.0, 0.0, 1.0};
  int ga_trig_chain_ = 0;
};

//! Advances (q, qd) in place by dt with tau held constant. On failure (q, qd) are left unchanged.
Status integrator_step(const Model& model, Data& data, IntegratorWorkspace& ws, Integrator method,
                       VectorRef q, VectorRef qd, const ConstVectorRef& tau, double dt) noexcept;

//! Optional inputs of generalized_alpha_step, for callers that evaluate the torque themselves.
struct GeneralizedAlphaStepInputs {
  //! q''(q, qd, tau) if the caller already evaluated it (saves one forward dynamics).
  const VectorX* start_acceleration = nullptr;
  //! The torque at the end of the step (default: tau, held). With a different end torque the step
  //! is the trapezoidal (rho_inf = 1) / alpha-weighted rule for a torque varying over the step.
  const Vector3* end_torque = nullptr;
  //! false: a trial step; the history (a_n) is left as it was, so the step can be taken again
  //! from the same state (the closed loop's predictor-corrector does this).
  bool update_history = true;
};

//! One generalized-alpha step (the kGeneralizedAlpha branch of integrator_step). Returns
//! kNotConverged if Newton did not meet the tolerance within max_iterations; (q, qd) are then
//! unchanged.
Status generalized_alpha_step(const Model& model, Data& data, IntegratorWorkspace& ws, VectorRef q, VectorRef qd,
                              const ConstVectorRef& tau, double dt,
                              const GeneralizedAlphaStepInputs& inputs = GeneralizedAlphaStepInputs{}) noexcept;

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
