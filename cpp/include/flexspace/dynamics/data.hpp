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
  MatrixX reduced_mass;     //!< D_req (3x3 in the top-left block)
  VectorX reduced_bias;     //!< C_req (first 3 entries)
  MatrixX mass_factor;      //!< lower triangle: L with L L^T = D, from forward_dynamics

  // Scratch.
  ModalMatrix flexible_factor;  //!< lower triangle: L_f with L_f L_f^T = D_ff
  RigidToModal flexible_solve;  //!< L_f^-1 D_fr
  ModalVector flexible_rhs;     //!< L_f^-1 h_f
};

}  // namespace flexspace
