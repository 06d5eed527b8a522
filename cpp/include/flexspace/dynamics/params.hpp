// Physical parameters of the planar free-floating manipulator (docs/conventions.md, C1).
#pragma once

#include <array>
#include <string>

#include "flexspace/types.hpp"

namespace flexspace {

// Assumed-mode shape family of the flexible link.
enum class ShapeFamily : int {
  kCantilever = 0,  // clamped-free eigenfunctions, unnormalised: phi_i(l2) = +-2, int phi_i^2 = l2
  kPolynomial = 1,  // phi_i(x) = (x / l2)^(i + 1): admissible, not orthogonal (K, mass Gram full)
};

struct PlantParams {
  double m0 = 40.0;   //!< [kg] base mass
  double l0 = 1.5;    //!< [m] base centroid O0 to joint O1, along x0
  double J0 = 35.0;   //!< [kg m^2] base inertia about its centroid
  double m1 = 2.0;    //!< [kg] rigid link mass
  double l1 = 2.0;    //!< [m] rigid link length O1 -> O2
  double a1 = 1.0;    //!< [m] O1 to the rigid link's centroid, 0 <= a1 <= l1
  double J1 = 2.0;    //!< [kg m^2] rigid link inertia about its centroid
  double l2 = 1.0;    //!< [m] flexible link length
  double rho = 1.0;   //!< [kg/m] flexible link linear density
  double EI = 40.0;   //!< [N m^2] flexible link bending stiffness
  int n_modes = 2;    //!< number of assumed modes, 1..kMaxModes
  ShapeFamily shapes = ShapeFamily::kCantilever;
  //! [-] modal damping ratio per mode (only the first n_modes are used); 0 = undamped (paper)
  std::array<double, kMaxModes> damping_ratio{};
  //! [kg m^2] rotor inertia of the motors of joints 1 and 2 about their own axes; rotor i sits on the
  //! body upstream of joint i (the base, the rigid link) and spins at gear_ratio[i] th_i' relative to
  //! it, so its reflected inertia is rotor_inertia[i] gear_ratio[i]^2. 0 = no rotor (paper).
  std::array<double, 2> rotor_inertia{};
  //! [-] gear ratios N_1, N_2 of the joints' gearboxes (rotor rate over joint rate), > 0.
  std::array<double, 2> gear_ratio{1.0, 1.0};
  //! [kg] payload at the flexible link's deformed tip (a point mass). 0 = none (paper).
  double tip_mass = 0.0;
  //! [kg m^2] the payload's inertia about the tip, turning with the tip's tangent. 0 = none (paper).
  double tip_inertia = 0.0;

  //! The paper's Section 4 parameter set (n = 2 cantilever modes, undamped).
  static PlantParams paper() noexcept { return PlantParams{}; }
};

//! True when a and b describe the same plant (every field used for n_modes modes equal).
bool same_plant(const PlantParams& a, const PlantParams& b) noexcept;

//! Empty when `p` is valid; otherwise a message naming the offending field and its value.
std::string validation_error(const PlantParams& p);

}  // namespace flexspace
