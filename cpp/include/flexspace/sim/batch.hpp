// Many independent closed loops across threads, each with its own workspaces.
//
// Only summary metrics are kept per run (computed on the fly while stepping), so a sweep of
// thousands of runs needs no memory for trajectories.
#pragma once

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <exception>
#include <functional>
#include <string>
#include <type_traits>
#include <vector>

#include "flexspace/dynamics/mode_shapes.hpp"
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

//! The same, each run under a controller of the caller's own (is_sampled_law in closed_loop.hpp):
//! `make_law(item)` returns a new law for that item; it is called in the worker thread that runs
//! the item, from several threads at once when options.threads > 1. item.sim must be sampled
//! mode; item.controller only gives the trajectory th_d the metrics measure against. A law that
//! cannot be made (make_law throws) is reported like an invalid item, its `error` the what().
template <class MakeLaw>
std::vector<BatchMetrics> run_batch(const std::vector<BatchItem>& items, const BatchOptions& options,
                                    const MakeLaw& make_law);

namespace detail {

struct BuiltInLaw {};  // run_batch's tag for the loop's own Controller

//! run(i) for i = 0..count-1 across `threads` threads (the calling one included).
void for_each_index_in_parallel(std::size_t count, int threads, const std::function<void(std::size_t)>& run);

template <class MakeLaw>
BatchMetrics run_one(const BatchItem& item, const BatchOptions& opt, [[maybe_unused]] const MakeLaw& make_law) {
  BatchMetrics m;
  m.deflection_late.fill(std::numeric_limits<double>::quiet_NaN());
  try {
    SimulationConfig sim = item.sim;
    sim.record_every = std::max(1, static_cast<int>(std::lround(sim.duration / sim.dt)));  // no trajectory
    ClosedLoop loop(item.plant, item.controller, sim);
    [[maybe_unused]] auto law = [&] {
      if constexpr (std::is_same_v<MakeLaw, BuiltInLaw>) {
        return 0;
      } else {
        return make_law(item);
      }
    }();
    if constexpr (std::is_same_v<MakeLaw, BuiltInLaw>) {
      loop.reset(item.q0, item.qd0);
    } else {
      loop.reset(item.q0, item.qd0, law);
    }
    const int n = loop.plant().n_modes();
    const double dt = sim.dt;
    const Vector3 sat = sim.torque_saturation;
    std::array<double, kMaxModes> tip_shape{};  // phi_i(l2): u(l2) = sum phi_i(l2) eta_i
    for (int i = 0; i < n; ++i) {
      tip_shape[static_cast<std::size_t>(i)] = shape_function(item.plant.shapes, i + 1, item.plant.l2, item.plant.l2);
    }
    bool settled = false, late = false;
    m.peak_torque_command = loop.last_output().tau.cwiseAbs();  // the command of t = 0
    const auto start = std::chrono::steady_clock::now();
    for (int k = 0; k < loop.total_steps(); ++k) {
      const Vector3 tau = loop.last_output().tau.cwiseMax(-sat).cwiseMin(sat);  // applied over this step
      const Vector3 rate = loop.qd().template head<kNumRigid>();
      Status st;
      if constexpr (std::is_same_v<MakeLaw, BuiltInLaw>) {
        st = loop.step();
      } else {
        st = loop.step(law);
      }
      m.peak_torque = m.peak_torque.cwiseMax(tau.cwiseAbs());
      m.peak_torque_command = m.peak_torque_command.cwiseMax(loop.last_output().tau.cwiseAbs());
      m.energy_used += std::abs(tau.dot(rate)) * dt;
      if (st != Status::kOk) {
        m.status = st;
        break;
      }
      if ((k + 1) % kStopPollSteps == 0 && stop_requested()) {
        m.status = Status::kInterrupted;
        break;
      }
      double tip = 0.0;
      for (int i = 0; i < n; ++i) tip += tip_shape[static_cast<std::size_t>(i)] * loop.q()(kNumRigid + i);
      m.tip_deflection_max = std::max(m.tip_deflection_max, std::abs(tip));
      const double t = loop.time();
      if (t >= opt.t_settle - 1e-12) {
        if (!settled) m.tracking_error_after.setZero();
        settled = true;
        m.tracking_error_after = m.tracking_error_after.cwiseMax(loop.last_output().e.cwiseAbs());
      }
      if (t >= opt.t_late - 1e-12) {
        for (int i = 0; i < n; ++i) {
          const double a = std::abs(loop.q()(kNumRigid + i));
          m.deflection_late[static_cast<std::size_t>(i)] = late ? std::max(m.deflection_late[static_cast<std::size_t>(i)], a) : a;
        }
        late = true;
      }
    }
    m.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    m.t_stop = loop.time();
    m.saturated_fraction = loop.steps() > 0 ? static_cast<double>(loop.saturated_steps()) / loop.steps() : 0.0;
  } catch (const std::exception& e) {
    m.error = e.what();
    m.status = Status::kBadSize;
  }
  return m;
}

}  // namespace detail

template <class MakeLaw>
std::vector<BatchMetrics> run_batch(const std::vector<BatchItem>& items, const BatchOptions& options,
                                    const MakeLaw& make_law) {
  std::vector<BatchMetrics> results(items.size());
  detail::for_each_index_in_parallel(items.size(), options.threads, [&](std::size_t i) {
    if (stop_requested()) {
      results[i].status = Status::kInterrupted;  // not started
      return;
    }
    results[i] = detail::run_one(items[i], options, make_law);
  });
  return results;
}

}  // namespace flexspace
