// Data: the workspace of the dynamics algorithms (Pinocchio's Data idea).
//
// Sized once from a Model; every algorithm writes its results and scratch here, so evaluating
// the dynamics never allocates. One Data per thread.
#pragma once

#include <Eigen/Cholesky>

#include "flexspace/dynamics/model.hpp"

namespace flexspace {

using Jacobian2 = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, kMaxDof>;
using StackedJacobian = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 2 * kMaxBasis, kMaxDof>;
using StackedVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 2 * kMaxBasis, 1>;

struct Data {
  explicit Data(const Model& model);

  int n_dof;
  // Results.
  MatrixX mass_matrix;      //!< D(q)
  VectorX bias_forces;      //!< h(q, q') = C(q, q') q' + [0; K eta + C_d eta']
  VectorX acceleration;     //!< q'' from forward_dynamics
  MatrixX reduced_mass;     //!< D_req (3x3 in the top-left block)
  VectorX reduced_bias;     //!< C_req (first 3 entries)
  Eigen::LLT<MatrixX> mass_cholesky;  //!< Cholesky factor of D from forward_dynamics

  // Scratch of the kinematics pass (see docs/model.md for the meaning of each).
  StackedJacobian basis_jacobian;  //!< rows 2k..2k+1: M_k, velocity coefficient of basis k
  StackedVector basis_bias;        //!< rows 2k..2k+1: b_k, velocity-product acceleration of basis k
  StackedJacobian factored_jacobian;
  StackedVector factored_bias;
  Jacobian2 link1_jacobian;        //!< velocity of C1 = link1_jacobian q'
  Vector2 link1_bias;
  Jacobian2 momentum_jacobian;     //!< total linear momentum relative to O0 = momentum_jacobian q'
  Vector2 momentum_bias;
  VectorX tmp_rhs;
  ModalMatrix flexible_block;
  Eigen::LDLT<ModalMatrix> flexible_ldlt;
  RigidToModal flexible_solve;
};

}  // namespace flexspace
