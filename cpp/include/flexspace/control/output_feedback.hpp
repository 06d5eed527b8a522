// The output-feedback flight structure: per sample, from a Measurement (encoders, rates, strain
// gauges; never the plant's state), a steady-state Kalman filter on the controller's sampled model,
// an integral LQR acting on torque and the model's inverse dynamics as feed-forward. Designed in
// Python (flexspace.output_feedback); docs/flight.md says what it needs from the hardware.
//
// Error coordinates: z = q - (r, 0) and z' (the model's n modes), u = tau - tau_ff. The torque
// computed at t_k acts on [t_{k+1}, t_{k+2}): p_k, the deviation in flight now, is the one the
// controller commanded at t_{k-1} after its own clipping, so the filter never sees a torque that
// was not applied and nothing winds up. Per sample k, with x = (z, z', d) the filter's state:
//
//   x_k|k     = x_k|k-1 + L (y_k - Cy x_k|k-1),   y = (th - r, th' - r', u''(x_j))
//   u_k       = -K (xi_k, z_k|k - z_qs, z'_k|k - z'_qs, p_k) - d_k|k
//   tau_k     = clip(tau_ff + u_k)               tau_ff from the inverse dynamics at t_k + 3T/2
//   xi_{k+1}  = xi_k + T (th_k - r_k)             (frozen on a joint whose torque was clipped)
//   x_{k+1|k} = Af x_k|k + Bp p_k + Bg g_k,       p_{k+1} = tau_k - tau_ff
//
// with Af = [[Ad, Bd], [0, I]], Bp = [Bd; 0], Bg = [Bf; 0] and g_k the flexible rows of the
// inverse dynamics of the reference over the interval in flight. z_qs = (0, K^-1 g_k) is the
// beam's quasi-static bending under the reference (z'_qs its change over the period), which the
// LQR leaves alone. Nothing inverts D_req.
#pragma once

#include <limits>
#include <vector>

#include "flexspace/control/measurement.hpp"

namespace flexspace {

//! Largest model the output-feedback step is instantiated for. The plant may have up to kMaxModes;
//! the controller's model stays small (2-4 modes in practice), and each fixed-size instance of the
//! filter (2 (3 + n) + 3 states) costs minutes of compile time beyond n = 6.
inline constexpr int kMaxOutputFeedbackModes = 6;
inline constexpr int kMaxOutputFeedbackDof = kNumRigid + kMaxOutputFeedbackModes;
inline constexpr int kMaxFilterState = 2 * kMaxOutputFeedbackDof + kNumRigid;  // (z, z', d)
inline constexpr int kMaxFilterOutputs = 2 * kNumRigid + kMaxStrainGauges;     // (th, th', u'')
inline constexpr int kMaxOutputFeedbackLqrState = 2 * kMaxOutputFeedbackDof + 2 * kNumRigid;  // (xi, z, z', p)

using FilterVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxFilterState, 1>;

//! What the design was checked against (recorded in the file; the reader returns it).
struct OutputFeedbackCheckRecord {
  int plant_n_modes = 0;              //!< the truth model's modes (0 = not checked)
  int cases = 0;                      //!< plants checked: nominal + the uncertainty set's corners
  double worst_radius = std::numeric_limits<double>::quiet_NaN();  //!< of the one-period loop
  double worst_late_error = std::numeric_limits<double>::quiet_NaN();  //!< [rad] nonlinear runs
  double delay = 0.0;                 //!< [s] torque delay the check used
  double relative_uncertainty = 0.0;  //!< m1, EI, rho each +- this fraction
  double tip_mass_min = 0.0, tip_mass_max = 0.0;  //!< [kg]
};

struct OutputFeedbackConfig {
  double period = 1e-3;  //!< [s] the control period T the filter and gains were designed for
  std::vector<double> gauges;  //!< [m from joint 2] strain-gauge stations, in the Measurement's order
  //! Row-major matrices of the design (nd = 3 + n model modes, G gauges):
  std::vector<double> Ad;  //!< (2nd x 2nd) one period of the model, zero-order hold
  std::vector<double> Bd;  //!< (2nd x 3) torque over one period
  std::vector<double> Bf;  //!< (2nd x n) flexible generalized force over one period
  std::vector<double> L;   //!< (2nd + 3) x (6 + G) Kalman gain (filter form)
  std::vector<double> K;   //!< 3 x (2nd + 6) LQR gain on (xi, z, z', p)
  //! The actuator limits the design clips to (the filter is told the clipped torque).
  Vector3 torque_limit = Vector3::Constant(std::numeric_limits<double>::infinity());       //!< [N m]
  Vector3 torque_rate_limit = Vector3::Constant(std::numeric_limits<double>::infinity());  //!< [N m/s]
  //! The workspace region (th1, th2) [rad] the fixed gains were checked over: {min, max} each.
  double region_theta1[2] = {0.0, 0.0}, region_theta2[2] = {0.0, 0.0};
  //! (th1, th2) [rad] where the model was linearized for Ad, Bd, Bf (NaN = not recorded). When
  //! recorded, the reader recomputes the model's continuous-time matrices there from the file's
  //! nominal plant and refuses a file whose one-period map is not that plant's.
  double design_point[2] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN()};
  OutputFeedbackCheckRecord check;
};

}  // namespace flexspace
