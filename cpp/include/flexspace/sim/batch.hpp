// Many independent closed loops across threads, each with its own workspaces.
//
// Only summary metrics are kept per run (computed on the fly while stepping), so a sweep of
// thousands of runs needs no memory for trajectories.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "flexspace/sim/closed_loop.hpp"

namespace flexspace {

struct BatchItem {
  PlantParams plant;
  ControllerConfig controller;
  SimulationConfig sim;
  Eigen::VectorXd q0, qd0;
};

struct BatchOptions {
  int threads = 1;       //!< worker threads (>= 1)
  double t_settle = 4.0; //!< [s] tracking error is measured for t >= t_settle
  double t_late = 7.0;   //!< [s] modal amplitudes are measured for t >= t_late
};

struct BatchMetrics {
  Status status = Status::kOk;
  std::string error;  //!< construction error (invalid configuration), empty otherwise
  double t_stop = 0.0;
  Vector3 tracking_error_after = Vector3::Constant(std::numeric_limits<double>::quiet_NaN());  //!< max |e_i|
  std::array<double, kMaxModes> deflection_late{};  //!< max |eta_i| (NaN if never reached)
  Vector3 peak_torque = Vector3::Zero();            //!< max |tau_i| applied
  Vector3 peak_torque_command = Vector3::Zero();    //!< max |tau_i| the controller commanded, before any limit
  double saturated_fraction = 0.0;                   //!< of the plant steps, with a torque or rate limit active
  double energy_used = 0.0;                          //!< [J] integral of |tau . th'| dt
  double tip_deflection_max = 0.0;                   //!< [m] max |u(l2)| = |sum phi_i(l2) eta_i| over the run
  double wall_time_s = 0.0;                          //!< [s] steady-clock time of the stepping loop
};

//! Runs every item; results in item order. Never throws for a bad item: its `error` says why.
std::vector<BatchMetrics> run_batch(const std::vector<BatchItem>& items, const BatchOptions& options);

}  // namespace flexspace
