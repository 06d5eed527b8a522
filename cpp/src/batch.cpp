#include "flexspace/sim/batch.hpp"

#include "flexspace/dynamics/mode_shapes.hpp"
#include "flexspace/sim/stop.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <thread>

namespace flexspace {

namespace {

BatchMetrics run_one(const BatchItem& item, const BatchOptions& opt) {
  BatchMetrics m;
  m.deflection_late.fill(std::numeric_limits<double>::quiet_NaN());
  try {
    SimulationConfig sim = item.sim;
    sim.record_every = std::max(1, static_cast<int>(std::lround(sim.duration / sim.dt)));  // no trajectory
    ClosedLoop loop(item.plant, item.controller, sim);
    loop.reset(item.q0, item.qd0);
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
      const Vector3 rate = loop.qd().head<kNumRigid>();
      const Status st = loop.step();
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

}  // namespace

std::vector<BatchMetrics> run_batch(const std::vector<BatchItem>& items, const BatchOptions& options) {
  std::vector<BatchMetrics> results(items.size());
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (std::size_t i = next++; i < items.size(); i = next++) {
      if (stop_requested()) {
        results[i].status = Status::kInterrupted;  // not started
        continue;
      }
      results[i] = run_one(items[i], options);
    }
  };
  const int threads = std::max(1, std::min<int>(options.threads, static_cast<int>(items.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  return results;
}

}  // namespace flexspace
