#include "flexspace/dynamics/data.hpp"

namespace flexspace {

Data::Data(const Model& model) : n_dof(model.n_dof()) {
  const int n = model.n_modes();
  mass_matrix = MatrixX::Zero(n_dof, n_dof);
  bias_forces = VectorX::Zero(n_dof);
  acceleration = VectorX::Zero(n_dof);
  generalized_force = VectorX::Zero(n_dof);
  reduced_mass = MatrixX::Zero(kNumRigid, kNumRigid);
  reduced_bias = VectorX::Zero(kNumRigid);
  flexible_solve = RigidToModal::Zero(n, kNumRigid);
  flexible_rhs = ModalVector::Zero(n);
  flexible_factor_inverse = ModalMatrix::Identity(n, n);
}

}  // namespace flexspace
