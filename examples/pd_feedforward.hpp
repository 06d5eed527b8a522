// A controller of your own in the flexspace sampled-data loop: PD on the measured joint angles and
// rates plus the feed-forward of the desired acceleration, through one constant inertia matrix.
//
//   tau = M (th_d'' + kd (th_d' - rate) + kp (th_d - angle))
//
// M is the rigid arm's reduced inertia D_req (what the joints feel with the flexible link's modes
// eliminated) at one pose, computed once; kp [1/s^2] and kd [1/s] are per axis. The law reads only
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
                const fs::Vector3& kd)
      : trajectory_(trajectory), inertia_(inertia), kp_(kp), kd_(kd) {}

  //! Critically damped axes of natural frequency `wn` [rad/s].
  static PdFeedForward critically_damped(const fs::DesiredTrajectory& trajectory, const fs::Matrix3& inertia,
                                         double wn) {
    return PdFeedForward(trajectory, inertia, fs::Vector3::Constant(wn * wn), fs::Vector3::Constant(2.0 * wn));
  }

  // The loop's calling convention (flexspace::is_sampled_law): the torque for [m.t, m.t + period).
  // The th'' estimate and the period are not needed by this law.
  fs::Status step(const fs::Measurement& m, const fs::Vector3& /*qdd_estimate*/, double /*period*/,
                  fs::ControllerOutput& out) noexcept {
    fs::TrajectorySample desired;
    trajectory_.evaluate(m.t, desired);
    out.tau = inertia_ * (desired.acceleration + kd_.cwiseProduct(desired.velocity - m.rate) +
                          kp_.cwiseProduct(desired.position - m.angle));
    ++samples_;
    return fs::Status::kOk;
  }

  void reset() noexcept { samples_ = 0; }  // called by ClosedLoop::reset
  long samples() const noexcept { return samples_; }

 private:
  fs::DesiredTrajectory trajectory_;
  fs::Matrix3 inertia_;
  fs::Vector3 kp_, kd_;
  long samples_ = 0;
};
static_assert(fs::is_sampled_law_v<PdFeedForward>);

//! D_req of `params` at the rigid pose (th0, th1, th2), the modes at rest.
inline fs::Matrix3 reduced_inertia(const fs::PlantParams& params, const fs::Vector3& theta) {
  const fs::Model model(params);
  fs::Data data(model);
  fs::VectorX q = fs::VectorX::Zero(model.n_dof()), qd = fs::VectorX::Zero(model.n_dof());
  q.head<fs::kNumRigid>() = theta;
  fs::reduced_dynamics(model, data, q, qd);
  return data.reduced_mass.topLeftCorner<fs::kNumRigid, fs::kNumRigid>();
}

}  // namespace flexspace_example
