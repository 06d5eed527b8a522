// Data: the workspace of the dynamics algorithms (Pinocchio's Data idea).
//
// Sized once from a Model; every algorithm writes its results and scratch here, so evaluating
// the dynamics never allocates. One Data per thread.
#pragma once

#include "flexspace/dynamics/model.hpp"

namespace flexspace {

struct Data {
  explicit Data(const Model& model);

  int n_dof;
  // Results.
  MatrixX mass_matrix;      //!< D(q)
  VectorX bias_forces;      //!< h(q, q') = C(q, q') q' + [0; K eta + C_d eta']
  VectorX acceleration;     //!< q'' from forward_dynamics
  VectorX generalized_force;  //!< D q'' + h from inverse_dynamics
  MatrixX reduced_mass;     //!< D_req = D_rr - D_rf D_ff^-1 D_fr (3x3); forward_dynamics fills it too
  VectorX reduced_bias;     //!< C_req (first 3 entries)

  // Scratch.
  RigidToModal flexible_solve;  //!< Y = L_f^-1 D_fr (L_f: Model::flexible_mass_factor, or the one below)
  ModalVector flexible_rhs;     //!< L_f^-1 h_f
  //! L_f^-1 of this evaluation's D_ff when that depends on q (a payload with rotary inertia);
  //! otherwise unused (the Model's constant factor serves).
  ModalMatrix flexible_factor_inverse;
};

}  // namespace flexspace
