// Linearised vibration analysis at a configuration (not for the hot loop: it allocates).
#pragma once

#include <Eigen/Core>

#include "flexspace/dynamics/model.hpp"

namespace flexspace {

enum class JointCondition : int {
  kFree = 0,     //!< all three rigid coordinates torque-free (free-floating, attitude control off)
  kLocked = 1,   //!< joints 1 and 2 locked, base attitude free
  kClamped = 2,  //!< base attitude and both joints locked (the link as a cantilever on the arm)
};

struct ModalAnalysis {
  Eigen::VectorXd frequencies_rad_s;  //!< [rad/s] ascending, one per flexible mode
  Eigen::MatrixXd mode_shapes;        //!< columns: eta-space shapes, mass-normalised
};

//! Flexible natural frequencies about q at rest: eig(K, D_eff) with D_eff the flexible block of D
//! after eliminating the free rigid coordinates (Schur complement). Throws std::invalid_argument
//! on a wrong-size q.
ModalAnalysis modal_analysis(const Model& model, const Eigen::VectorXd& q, JointCondition joints);

}  // namespace flexspace
