// A controller of your own in the flexspace sampled-data loop: PD on the measured joint angles and
// rates plus the feed-forward of the desired acceleration, through one constant inertia matrix.
//
//   tau = clip(M (th_d'' + kd (th_d' - rate) + kp (th_d - angle)), +-torque_limit)
//
// M is the rigid block D_rr of the mass matrix at one pose (the inertia the joints move at
// frequencies below the flexible link's modes; the reduced D_req, with the modes eliminated, is the
// one above them and far too small for joint 2), computed once; kp [1/s^2] and kd [1/s] are per
// axis; the command is kept within the drives' limit, so that it never asks for what the drives
// cannot give. The law reads only
// what the bench's sensors give (Measurement: encoders, rates; it ignores the gauges and never
// needs the modal coordinates) and keeps no state but a sample counter. Any type with this step
// signature runs in ClosedLoop::run(law) and run_batch(items, options, make_law) with the
// bench's sensors, drives, limits and metrics (docs/controllers.md, "Bring your own controller").
#pragma once

#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/sim/closed_loop.hpp"

namespace flexspace_example {

namespace fs = flexspace;

class PdFeedForward {
 public:
  PdFeedForward(const fs::DesiredTrajectory& trajectory, const fs::Matrix3& inertia, const fs::Vector3& kp,
                const fs::Vector3& kd, double torque_limit)
      : trajectory_(trajectory), inertia_(inertia), kp_(kp), kd_(kd), torque_limit_(torque_limit) {}

  //! Critically damped axes of natural frequency `wn` [rad/s].
  static PdFeedForward critically_damped(const fs::DesiredTrajectory& trajectory, const fs::Matrix3& inertia,
                                         double wn, double torque_limit) {
    return PdFeedForward(trajectory, inertia, fs::Vector3::Constant(wn * wn), fs::Vector3::Constant(2.0 * wn),
                         torque_limit);
  }

  // The loop's calling convention (flexspace::is_sampled_law): the torque for [m.t, m.t + period).
  // The th'' estimate and the period are not needed by this law.
  fs::Status step(const fs::Measurement& m, const fs::Vector3& /*qdd_estimate*/, double /*period*/,
                  fs::ControllerOutput& out) noexcept {
    fs::TrajectorySample desired;
    trajectory_.evaluate(m.t, desired);
    const fs::Vector3 tau = inertia_ * (desired.acceleration + kd_.cwiseProduct(desired.velocity - m.rate) +
                                         kp_.cwiseProduct(desired.position - m.angle));
    out.tau = tau.cwiseMax(-torque_limit_).cwiseMin(torque_limit_);
    ++samples_;
    return fs::Status::kOk;
  }

  void reset() noexcept { samples_ = 0; }  // called by ClosedLoop::reset
  long samples() const noexcept { return samples_; }

 private:
  fs::DesiredTrajectory trajectory_;
  fs::Matrix3 inertia_;
  fs::Vector3 kp_, kd_;
  double torque_limit_;  // [N m]
  long samples_ = 0;
};
static_assert(fs::is_sampled_law_v<PdFeedForward>);

//! D_rr of `params` at the rigid pose (th0, th1, th2), the link undeformed.
inline fs::Matrix3 rigid_inertia(const fs::PlantParams& params, const fs::Vector3& theta) {
  const fs::Model model(params);
  fs::Data data(model);
  fs::VectorX q = fs::VectorX::Zero(model.n_dof());
  q.head<fs::kNumRigid>() = theta;
  return fs::mass_matrix(model, data, q).topLeftCorner<fs::kNumRigid, fs::kNumRigid>();
}

}  // namespace flexspace_example
