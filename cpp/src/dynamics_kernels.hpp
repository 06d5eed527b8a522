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
  //! data.flexible_solve, data.reduced_mass and its factor from data.mass_matrix; false if D_req is not PD.
  bool (*schur_complement)(const Model&, Data&) noexcept;
  //! data.acceleration from data.mass_matrix, data.bias_forces, the Schur factors and tau.
  Status (*solve_for_acceleration)(const Model&, Data&, const double* tau) noexcept;
};

//! The table for n_modes in 1..kMaxModes.
const DynamicsKernels& dynamics_kernels(int n_modes) noexcept;

}  // namespace flexspace
