// Plant: a simulated arm in one object, for embedding tests and examples.
//
// It owns the Model (constants), the Data (dynamics workspace), the integrator workspace and the
// state (q, q', t), so the simulated plant around a controller is three lines:
//
//   flexspace::Plant plant(flexspace::PlantParams::paper());
//   plant.set_state(q0, qd0);
//   plant.step(tau, dt);               // noexcept, allocation-free; read plant.q(), plant.qd()
//
// Everything is sized at construction; step() neither allocates nor throws. One Plant per
// thread (its workspaces are not shared).
#pragma once

#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/integrators/integrators.hpp"

namespace flexspace {

class Plant {
 public:
  //! The plant at rest at q = 0. Throws std::invalid_argument naming the field when `params`
  //! is invalid.
  explicit Plant(const PlantParams& params, Integrator method = Integrator::kRK4);

  //! Sets (q, q') [rad, m; rad/s, m/s], n_dof() each, and t = 0. kBadSize or kNonFiniteInput
  //! leave the state unchanged.
  Status set_state(const ConstVectorRef& q, const ConstVectorRef& qd) noexcept;

  //! Advances the state by dt [s] with tau [N m] (tau0, tau1, tau2) held. On failure the state
  //! is unchanged and the status says why (kNonFiniteInput, kNonFiniteState, ...).
  Status step(const Vector3& tau, double dt) noexcept;

  const VectorX& q() const noexcept { return q_; }    //!< (th0, th1, th2, eta_1..eta_n)
  const VectorX& qd() const noexcept { return qd_; }  //!< q'
  double time() const noexcept { return t_; }         //!< [s] sum of the completed steps' dt
  int n_dof() const noexcept { return model_.n_dof(); }
  const Model& model() const noexcept { return model_; }
  //! The dynamics workspace (e.g. data().mass_matrix after a call of mass_matrix(model(), data(), q())).
  Data& data() noexcept { return data_; }
  Integrator integrator() const noexcept { return method_; }

 private:
  Model model_;
  Data data_;
  IntegratorWorkspace workspace_;
  Integrator method_;
  VectorX q_, qd_;
  double t_ = 0.0;
};

}  // namespace flexspace
