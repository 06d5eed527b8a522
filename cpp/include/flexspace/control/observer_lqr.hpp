// The sampled-data flight structure: a disturbance observer feeding a discrete-time LQR with
// integral action, designed for one fixed control period T (see docs/controllers.md, "Flight-rate
// control"). Per sample k, on the measured (q, q'):
//
//   reference r = th_d + blend(t) [+ e_h]            (smooth start; hybrid trajectory optional)
//   x_k = (xi, th - r, eta, th' - r', eta')          (2n + 9 entries), xi = integral of (th - r)
//   u_k = r'' - K(th1, th2) x_k                      (commanded joint acceleration [rad/s^2])
//   d_k = d_{k-1} + L ((th'_k - th'_{k-1}) / T - p_k - d_{k-1} [+ d_{k-1}])   (disturbance observer)
//        p_k = D0(q_k)^-1 (tau_{k-1} - C0(q_k, q'_k)) + d_{k-1}   (kNominalNow), or a_{k-1} (kCommanded)
//   a_k = u_k - d_k,  tau_k = D0 a_k + C0            (computed torque on the nominal model)
//   xi_{k+1} = xi_k + T (th_k - r_k)
//
// tau_k is held over [t_k, t_k + T). K is a discrete Riccati gain computed in Python on the exact
// one-step map of the nominal plant under that held torque and scheduled over (th1, th2).
#pragma once

#include <vector>

#include "flexspace/types.hpp"

namespace flexspace {

enum class ControlStructure : int {
  kPaper = 0,        //!< computed torque [+ RBF] [+ hybrid], continuous-time law (the paper's)
  kObserverLqr = 1,  //!< disturbance observer + discrete integral LQR at a fixed period
  kOutputFeedback = 2,  //!< Kalman filter on sensor outputs + integral LQR on torque (output_feedback.hpp)
};

//! [s] The control periods a configuration may state (a sampled-data design below 1 us or above
//! 10 s is a unit error, not a design).
inline constexpr double kMinControlPeriod = 1e-6, kMaxControlPeriod = 10.0;

inline constexpr int kMaxObserverLqrState = 2 * kMaxDof + kNumRigid;  // (xi, e, eta, e', eta')
using ObserverLqrGain =
    Eigen::Matrix<double, kNumRigid, Eigen::Dynamic, 0, kNumRigid, kMaxObserverLqrState>;

struct ObserverLqrConfig {
  double period = 1e-3;  //!< [s] the control period T the gains were designed for
  //! 3 x (2n + 9) gain per node, row-major, on x = (xi, e, eta, e', eta'); with the schedule axes
  //! non-empty, one gain per grid node (i, j) at offset (i * size(theta2) + j) * 3 (2n + 9).
  std::vector<double> K;
  std::vector<double> schedule_theta1, schedule_theta2;  //!< [rad] strictly increasing, or empty
  double observer_gain = 1.0;  //!< L in (0, 1]: 1 = the raw one-period estimate
  //! What the measured mean acceleration of the last period is compared with: kCommanded, the
  //! acceleration a_{k-1} commanded then; kNominalNow, D0(q_k)^-1 (tau_{k-1} - C0(q_k, q'_k)),
  //! the nominal model's acceleration under the held torque at the new state.
  enum class Prediction : int { kCommanded = 0, kNominalNow = 1 } prediction = Prediction::kNominalNow;
};

//! Smooth start: the reference starts at the measured state and reaches th_d after `time`
//! seconds through a quintic Hermite blend of the initial error (position and rate), so that a
//! fast loop does not turn the initial offset into a torque step. 0 = off.
struct StartBlendConfig {
  double time = 0.0;  //!< [s] >= 0
};

//! The blend offset delta(t) (and its two derivatives) for initial error e0, rate ed0, length tb.
void start_blend_offset(double t, double tb, const Vector3& e0, const Vector3& ed0, Vector3& delta,
                        Vector3& delta_rate, Vector3& delta_acc) noexcept;

//! Exact zero-order-hold discretization of x' = [[0, 1], [-b, -a]] x + [0; 1] F over T:
//! x_{k+1} = Ad x_k + Bd F_k. Used for the hybrid command generator at the flight rate.
void discretize_command_generator(double a, double b, double T, Eigen::Matrix2d& Ad, Eigen::Vector2d& Bd) noexcept;

}  // namespace flexspace
