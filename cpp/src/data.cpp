#include "flexspace/dynamics/data.hpp"

namespace flexspace {

Data::Data(const Model& model) : n_dof(model.n_dof()) {
  const int n = model.n_modes(), nb = model.n_basis();
  mass_matrix = MatrixX::Zero(n_dof, n_dof);
  bias_forces = VectorX::Zero(n_dof);
  acceleration = VectorX::Zero(n_dof);
  reduced_mass = MatrixX::Zero(kNumRigid, kNumRigid);
  reduced_bias = VectorX::Zero(kNumRigid);
  mass_cholesky.compute(MatrixX::Identity(n_dof, n_dof));
  basis_jacobian = StackedJacobian::Zero(2 * nb, n_dof);
  basis_bias = StackedVector::Zero(2 * nb);
  factored_jacobian = StackedJacobian::Zero(2 * nb, n_dof);
  factored_bias = StackedVector::Zero(2 * nb);
  link1_jacobian = Jacobian2::Zero(2, n_dof);
  link1_bias.setZero();
  momentum_jacobian = Jacobian2::Zero(2, n_dof);
  momentum_bias.setZero();
  tmp_rhs = VectorX::Zero(n_dof);
  flexible_block = ModalMatrix::Identity(n, n);
  flexible_ldlt.compute(flexible_block);
  flexible_solve = RigidToModal::Zero(n, kNumRigid);
}

}  // namespace flexspace
