// Rigid-flexible dynamics of the free-floating arm (docs/conventions.md, C1-C5).
//
// Free functions over (Model, Data), named after what they compute. Inputs are the generalized
// coordinates q = (th0, th1, th2, eta_1..eta_n) and rates qd; all are noexcept and allocation-free.
// Functions that return a reference return a member of `data`.
#pragma once

#include "flexspace/dynamics/data.hpp"

namespace flexspace {

//! D(q): symmetric positive definite, independent of th0. Writes data.mass_matrix.
const MatrixX& mass_matrix(const Model& model, Data& data, const ConstVectorRef& q) noexcept;

//! h(q, qd) = C(q, qd) qd + [0; K eta + C_d eta']. Writes data.bias_forces.
const VectorX& bias_forces(const Model& model, Data& data, const ConstVectorRef& q,
                           const ConstVectorRef& qd) noexcept;

//! D and h in one kinematics pass (cheaper than calling both).
void mass_matrix_and_bias(const Model& model, Data& data, const ConstVectorRef& q,
                          const ConstVectorRef& qd) noexcept;

//! D(q) qdd + h(q, qd): the generalized force that gives the acceleration qdd ([tau; 0] when qdd
//! is the free motion under tau), computed without forming D, so cheaper than mass_matrix_and_bias
//! and a product. Writes data.generalized_force (NaN if a size does not match the model).
const VectorX& inverse_dynamics(const Model& model, Data& data, const ConstVectorRef& q, const ConstVectorRef& qd,
                                const ConstVectorRef& qdd) noexcept;

//! qdd solving D qdd = [tau; 0] - h by block elimination: the constant modal block's Cholesky
//! factor is the Model's, the 3x3 Schur complement D_req (left in data.reduced_mass) is inverted
//! per call. tau = (tau0, tau1, tau2) [N m]. Writes
//! data.acceleration. Returns kNonFiniteInput for NaN/inf input, kSingularMassMatrix if D is not
//! positive definite.
Status forward_dynamics(const Model& model, Data& data, const ConstVectorRef& q,
                        const ConstVectorRef& qd, const ConstVectorRef& tau) noexcept;

//! qdd from a mass matrix and bias already evaluated at (q, qd), e.g. by another Data of a Model
//! with identical parameters (the closed loop shares the controller's nominal evaluation this way
//! when the nominal model is the plant). Same results and statuses as forward_dynamics.
Status forward_dynamics_from(const Model& model, Data& data, const MatrixX& mass_matrix, const VectorX& bias_forces,
                             const ConstVectorRef& tau) noexcept;

//! qdd from the reduced dynamics already evaluated in `reduced` by reduced_dynamics (a Data of a
//! Model with identical parameters, at the same (q, qd)): D_req th'' = tau - C_req, then the modal
//! accelerations from the constant modal block. No assembly: the closed loop uses it when the
//! controller's nominal model is the plant. Writes data.acceleration; kSingularMassMatrix if that
//! evaluation found D_req not positive definite.
Status forward_dynamics_reduced(const Model& model, const Data& reduced, Data& data, const Vector3& tau) noexcept;

//! Reduced rigid dynamics D_req th'' + C_req = tau (docs/conventions.md, C5). Writes data.reduced_mass
//! (3x3) and data.reduced_bias (3). Calls mass_matrix_and_bias.
void reduced_dynamics(const Model& model, Data& data, const ConstVectorRef& q,
                      const ConstVectorRef& qd) noexcept;

//! [J] 1/2 qd^T D qd, 1/2 eta^T K eta, and their sum.
double kinetic_energy(const Model& model, Data& data, const ConstVectorRef& q,
                      const ConstVectorRef& qd) noexcept;
double potential_energy(const Model& model, const ConstVectorRef& q) noexcept;
double total_energy(const Model& model, Data& data, const ConstVectorRef& q,
                    const ConstVectorRef& qd) noexcept;

//! [N m s] angular momentum about the system's centre of mass, computed body by body from
//! positions and velocities (independently of D). Conserved when tau0 = 0.
double angular_momentum(const Model& model, const ConstVectorRef& q,
                        const ConstVectorRef& qd) noexcept;

//! [m] position of the system's centre of mass relative to the base centroid O0, inertial axes.
Vector2 center_of_mass_offset(const Model& model, const ConstVectorRef& q) noexcept;

//! Named points, in inertial axes with the (fixed) system centre of mass at the origin.
struct BodyPositions {
  Vector2 base;         //!< O0, base centroid
  Vector2 joint1;       //!< O1
  Vector2 link1_centroid;
  Vector2 joint2;       //!< O2, root of the flexible link
  Vector2 tip;          //!< deformed tip of the flexible link
};
BodyPositions body_positions(const Model& model, const ConstVectorRef& q) noexcept;

//! Point of the deformed flexible link at abscissa x in [0, l2], same frame as body_positions.
Vector2 flexible_link_point(const Model& model, const ConstVectorRef& q, double x) noexcept;

}  // namespace flexspace
