// Model: the constants of the plant, computed once from PlantParams (Pinocchio's Model idea).
//
// Everything that depends only on the parameters lives here: the modal integrals of the shape
// functions, the stiffness and damping matrices and the mass Gram matrix of the beam basis
// (1, x, phi_1 .. phi_n). A Model is immutable after construction and may be shared by any
// number of Data workspaces and threads.
#pragma once

#include "flexspace/dynamics/params.hpp"

namespace flexspace {

struct DynamicsKernels;  // the dynamics instantiated for this model's n_modes (dynamics.cpp)

using BasisMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxBasis, kMaxBasis>;
using BasisVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxBasis, 1>;
using ExtendedBasisMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxBasis + 1, kMaxBasis + 1>;

class Model {
 public:
  //! Throws std::invalid_argument naming the field when `params` is invalid.
  explicit Model(const PlantParams& params);

  const PlantParams& params() const noexcept { return params_; }
  int n_modes() const noexcept { return params_.n_modes; }
  int n_dof() const noexcept { return kNumRigid + params_.n_modes; }
  int n_basis() const noexcept { return params_.n_modes + 2; }
  double total_mass() const noexcept { return total_mass_; }  //!< [kg] m0 + m1 + rho l2

  //! [rad/m] cantilever wavenumbers b_i (b_i l2 solves 1 + cos cosh = 0); NaN for other families.
  const ModalVector& wavenumbers() const noexcept { return wavenumbers_; }
  //! [N m] K_ij = EI * int phi_i'' phi_j'' dx.
  const ModalMatrix& stiffness() const noexcept { return stiffness_; }
  //! [N m s] modal damping C_ij = 2 zeta_i sqrt(k_ii m_ii) delta_ij (zero by default).
  const ModalMatrix& damping() const noexcept { return damping_; }
  //! K has no off-diagonal entry (the cantilever eigenfunctions are orthogonal); the dynamics then
  //! multiply by its diagonal only.
  bool stiffness_is_diagonal() const noexcept { return stiffness_is_diagonal_; }
  //! The modal block of effective_gram() is diag(d) - w w^T (w the modes' first moments over
  //! sqrt(M)) when the shapes are orthogonal: then d and w are kept, and products with the block
  //! cost 2n rather than n^2 multiplications.
  bool flexible_gram_is_diagonal_plus_rank_one() const noexcept { return flexible_gram_structured_; }
  const ModalVector& flexible_gram_diagonal() const noexcept { return flexible_gram_diagonal_; }
  const ModalVector& flexible_gram_moment() const noexcept { return flexible_gram_moment_; }
  //! [m] int phi_i phi_j dx over the link (no density).
  const ModalMatrix& shape_gram() const noexcept { return shape_gram_; }
  //! [m], [m^2] int phi_i dx and int x phi_i dx.
  const ModalVector& shape_integral() const noexcept { return shape_integral_; }
  const ModalVector& shape_first_moment() const noexcept { return shape_first_moment_; }

  //! rho * int beta_k beta_l dx for the basis beta = (1, x, phi_1..phi_n): the beam's mass Gram.
  const BasisMatrix& beam_gram() const noexcept { return beam_gram_; }
  //! The mass Gram of every moving point relative to the system's centre of mass: the beam basis
  //! (1, x, phi_1..phi_n) extended by the link-1 centroid (index n_basis()), minus g g^T / M with
  //! g the first moments. Folding the fixed centre of mass into this constant is what makes
  //! D and h closed-form sums over the basis (docs/model.md).
  const ExtendedBasisMatrix& effective_gram() const noexcept { return effective_gram_; }
  //! Cholesky factor of the flexible block D_ff of the mass matrix, which does not depend on q
  //! (it is effective_gram()'s modal block): L below the diagonal, 1 / L_jj on it.
  const ModalMatrix& flexible_mass_factor() const noexcept { return flexible_mass_factor_; }
  //! L^-1 of that factor (lower triangular, an ordinary matrix): the dynamics multiply by it
  //! instead of substituting, which keeps the small solves in registers.
  const ModalMatrix& flexible_mass_factor_inverse() const noexcept { return flexible_mass_factor_inverse_; }
  //! The rigid-modal block of D is D_fr(q) = U C(q), with U these three constant modal columns
  //! and C(q) a 3x3 matrix of cosines of the joint angles; with them the block elimination of a
  //! torque costs no product with L_f^-1 per call.
  const RigidToModal& coupling_basis() const noexcept { return coupling_basis_; }
  const Matrix3& coupling_gram() const noexcept { return coupling_gram_; }        //!< U^T D_ff^-1 U
  const RigidToModal& coupling_solve() const noexcept { return coupling_solve_; }  //!< D_ff^-1 U
  //! rho * int beta_k dx.
  const BasisVector& beam_moment() const noexcept { return beam_moment_; }

  //! The joint rotors' constant share of the rigid block D_rr (relative angles):
  //! sum_i J_rotor,i r_i r_i^T with r_1 = (1, N_1, 0), r_2 = (1, 1, N_2), the rotor rates over q'.
  const Matrix3& rotor_block() const noexcept { return rotor_block_; }
  //! Some rotor inertia is nonzero (without rotors the dynamics skip rotor_block()).
  bool has_rotors() const noexcept { return has_rotors_; }

  //! The fixed-size instantiation of the dynamics for n_modes(), chosen once at construction so
  //! that no call dispatches on n (internal).
  const DynamicsKernels& kernels() const noexcept { return *kernels_; }

 private:
  const DynamicsKernels* kernels_ = nullptr;
  PlantParams params_;
  double total_mass_ = 0.0;
  ModalVector wavenumbers_;
  ModalMatrix stiffness_, damping_, shape_gram_;
  bool stiffness_is_diagonal_ = false;
  bool flexible_gram_structured_ = false;
  RigidToModal coupling_basis_, coupling_solve_;
  Matrix3 coupling_gram_ = Matrix3::Zero();
  Matrix3 rotor_block_ = Matrix3::Zero();
  bool has_rotors_ = false;
  ModalVector flexible_gram_diagonal_, flexible_gram_moment_;
  ModalVector shape_integral_, shape_first_moment_;
  BasisMatrix beam_gram_;
  ExtendedBasisMatrix effective_gram_;
  ModalMatrix flexible_mass_factor_, flexible_mass_factor_inverse_;
  BasisVector beam_moment_;
};

}  // namespace flexspace
