// The dynamics instantiated per number of modes (internal header, not installed).
//
// D, h, the Schur complement of D and the acceleration solve are templates on n = 1..kMaxModes,
// so that every loop has a compile-time length and every block a fixed size; Model picks the
// table for its n once, at construction, and the public free functions call through it (one
// indirect call per function, no dispatch on n inside, no virtual call).
#pragma once

#include "flexspace/dynamics/data.hpp"

namespace flexspace {

struct DynamicsKernels {
  //! D and/or h at (q, qd) into data.mass_matrix / data.bias_forces.
  void (*assemble)(const Model&, Data&, const double* q, const double* qd, bool with_mass, bool with_bias) noexcept;
  //! Y, D_req (checked positive definite), y and C_req from data.mass_matrix / data.bias_forces;
  //! false if D_req is not positive definite.
  bool (*reduce)(const Model&, Data&) noexcept;
  //! assemble (D and h) then reduce (with the bias) in one call.
  bool (*assemble_and_reduce)(const Model&, Data&, const double* q, const double* qd) noexcept;
  //! q'' into acc (n_dof) from the reduced quantities of a Data after reduce.
  Status (*accelerate)(const Model&, const Data& reduced, const double* tau, double* acc) noexcept;
};

//! The table for n_modes in 1..kMaxModes.
const DynamicsKernels& dynamics_kernels(int n_modes) noexcept;

}  // namespace flexspace
