// Controller and closed-loop set-ups shared by the C++ tests and the benchmarks, built in C++
// alone (no Python design step): the paper's plant and gains, an RBF network laid out like the
// Python default (7 nodes on a line in [-1, 1] over all 9 + 2n features, width 3) and a small
// fixed hybrid gain K_F (the real one is an LQR design from Python; its values do not change
// what these tests check: allocations, determinism, file round trips, timing).
#pragma once

#include <cmath>
#include <vector>

#include "flexspace/sim/closed_loop.hpp"

namespace flexspace::testing {

inline PlantParams plant_params(int n_modes) {
  PlantParams p = PlantParams::paper();
  p.n_modes = n_modes;
  return p;
}

//! The paper's initial state th(0) = (0.1, 1.5, -0.5), eta(0) = 0.
inline VectorX initial_q(int n_modes) {
  VectorX q = VectorX::Zero(kNumRigid + n_modes);
  q.head<3>() << 0.1, 1.5, -0.5;
  return q;
}

//! P solving P A + A^T P = -q I for A = [[0, I], [-kp, -kv]] (diagonal gains, axis by axis),
//! row-major 6x6 over x = (e, e').
inline std::vector<double> lyapunov_P(const Vector3& kp, const Vector3& kv, double q) {
  std::vector<double> P(36, 0.0);
  for (int i = 0; i < 3; ++i) {
    const double p2 = q / (2.0 * kp(i));
    const double p3 = (p2 + 0.5 * q) / kv(i);
    const double p1 = kv(i) * p2 + kp(i) * p3;
    P[i * 6 + i] = p1;
    P[i * 6 + 3 + i] = P[(3 + i) * 6 + i] = p2;
    P[(3 + i) * 6 + 3 + i] = p3;
  }
  return P;
}

inline RbfConfig line_rbf(int n_modes, int nodes = 7, double width = 3.0, const Vector3& kp = Vector3::Ones(),
                          const Vector3& kv = Vector3::Constant(3.0)) {
  RbfConfig r;
  const int n_in = 3 * kNumRigid + 2 * n_modes;
  r.n_nodes = nodes;
  for (int i = 0; i < n_in; ++i) r.input_indices.push_back(i);
  r.input_offset.assign(n_in, 0.0);
  r.input_scale.assign(n_in, 1.0);
  for (int j = 0; j < nodes; ++j) {
    const double c = nodes == 1 ? 0.0 : -1.0 + 2.0 * j / (nodes - 1);
    for (int i = 0; i < n_in; ++i) r.centres.push_back(c);
  }
  r.widths.assign(nodes, width);
  r.gamma = 20.0;
  r.P = lyapunov_P(kp, kv, 50.0);
  return r;
}

//! 3 x (2n + 6), row-major, z = (eta, e, eta', e'): a mild fixed gain on e, e' and the modes.
inline std::vector<double> fixed_K_F(int n_modes) {
  const int m = 2 * n_modes + 2 * kNumRigid;
  std::vector<double> K(3 * m, 0.0);
  for (int i = 0; i < 3; ++i) {
    K[i * m + n_modes + i] = 0.5;                       // e_i
    K[i * m + 2 * n_modes + 3 + i] = 0.2;               // e'_i
    for (int k = 0; k < n_modes; ++k) {
      K[i * m + k] = 0.3 / (1 + k);                    // eta_k
      K[i * m + n_modes + 3 + k] = 0.05 / (1 + k);     // eta'_k
    }
  }
  return K;
}

inline ControllerConfig computed_torque_config(int n_modes) {
  ControllerConfig c;
  c.nominal.params = plant_params(n_modes);
  return c;
}

inline ControllerConfig rbf_config(int n_modes, int nodes = 7) {
  ControllerConfig c = computed_torque_config(n_modes);
  c.use_rbf = true;
  c.rbf = line_rbf(n_modes, nodes);
  return c;
}

inline ControllerConfig hybrid_rbf_config(int n_modes, int nodes = 7) {
  ControllerConfig c = rbf_config(n_modes, nodes);
  c.hybrid.enabled = true;
  c.hybrid.K_F = fixed_K_F(n_modes);
  return c;
}

//! The sampled-data flight structure with a synthetic, mild gain (a PD with integral action on
//! the joints, a little modal damping) scheduled on a 2 x 2 grid, the hybrid generator on top and
//! a 0.5 s smooth start: every code path of the flight step, not a tuned design.
//! An output-feedback config whose matrices are arbitrary but well-scaled (no design behind them):
//! for the contract and allocation tests, which check the update rule, not the design.
inline ControllerConfig output_feedback_config(int n_modes, int gauges = 3) {
  ControllerConfig c = computed_torque_config(n_modes);
  c.nominal.mass_scale = 1.0;
  c.nominal.bias_scale = 1.0;
  c.structure = ControlStructure::kOutputFeedback;
  OutputFeedbackConfig& o = c.output_feedback;
  o.period = 1e-3;
  for (int j = 0; j < gauges; ++j) o.gauges.push_back(0.05 + 0.3 * j);
  const int nd = kNumRigid + n_modes, ns = 2 * nd, nx = ns + kNumRigid, ny = 2 * kNumRigid + gauges;
  const auto fill = [](std::vector<double>& v, int rows, int cols, double diag, double off) {
    v.assign(static_cast<std::size_t>(rows) * cols, 0.0);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j) v[i * cols + j] = (i == j ? diag : 0.0) + off * std::sin(1.0 + i + 2.0 * j);
  };
  fill(o.Ad, ns, ns, 1.0, 1e-3);
  fill(o.Bd, ns, kNumRigid, 1e-4, 1e-5);
  fill(o.Bf, ns, n_modes, 1e-4, 1e-5);
  fill(o.L, nx, ny, 0.3, 0.01);
  fill(o.K, kNumRigid, ns + 2 * kNumRigid, 50.0, 1.0);
  o.torque_limit = Vector3::Constant(30.0);
  o.torque_rate_limit = Vector3::Constant(1e4);
  o.region_theta1[0] = 0.0;
  o.region_theta1[1] = 2.0;
  o.region_theta2[0] = -2.0;
  o.region_theta2[1] = 0.0;
  return c;
}

inline ControllerConfig observer_lqr_config(int n_modes, double period = 1e-3, bool hybrid = true) {
  ControllerConfig c = computed_torque_config(n_modes);
  c.structure = ControlStructure::kObserverLqr;
  c.start_blend.time = 0.5;
  c.observer_lqr.period = period;
  c.observer_lqr.observer_gain = 0.5;
  c.observer_lqr.schedule_theta1 = {1.0, 2.0};
  c.observer_lqr.schedule_theta2 = {-1.0, 0.0};
  const int m = 2 * n_modes + 3 * kNumRigid;  // x = (xi, e, eta, e', eta')
  for (int node = 0; node < 4; ++node) {
    for (int i = 0; i < 3; ++i) {
      std::vector<double> row(m, 0.0);
      row[i] = 200.0 * (1.0 + 0.1 * node);                  // xi
      row[3 + i] = 100.0;                                   // e
      row[6 + n_modes + i] = 20.0;                          // e'
      for (int k = 0; k < n_modes; ++k) row[9 + n_modes + k] = 1.0 / (1 + k);  // eta'
      c.observer_lqr.K.insert(c.observer_lqr.K.end(), row.begin(), row.end());
    }
  }
  if (hybrid) {
    c.hybrid.enabled = true;
    c.hybrid.K_F = fixed_K_F(n_modes);
  }
  return c;
}

//! Continuous mode, RK4, dt = 1 ms, exactly `steps` steps, every step recorded.
inline SimulationConfig short_simulation(int steps, double dt = 1e-3) {
  SimulationConfig s;
  s.dt = dt;
  s.duration = steps * dt;
  return s;
}

}  // namespace flexspace::testing
