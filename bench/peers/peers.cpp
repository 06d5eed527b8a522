// flexspace beside Pinocchio (ABA, CRBA) and MuJoCo (mj_forward, mj_step with RK4) on the rigid
// equivalent of the paper's arm: a planar free base (x, y, rotation) carrying two revolute
// links with our masses and inertias (the flexible link as a rigid rod, rho l2, rho l2^3 / 12).
// The rigid chain has 5 velocities; our flexible arm with n = 2 modes has 5 too (the base
// translation is eliminated by momentum conservation instead of integrated).
#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include <cstdio>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/multibody.hpp>
#include <string>
#include <vector>

#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/integrators/integrators.hpp"
#include "flexspace/sim/closed_loop.hpp"

namespace {

const flexspace::PlantParams kP = flexspace::PlantParams::paper();

pinocchio::Inertia planar_inertia(double m, double cx, double Jz) {
  // Out-of-plane inertias are irrelevant for planar motion but must be positive.
  return pinocchio::Inertia(m, Eigen::Vector3d(cx, 0, 0), Eigen::Vector3d(Jz, Jz, Jz).asDiagonal());
}

pinocchio::Model rigid_equivalent_pinocchio() {
  pinocchio::Model m;
  const auto base = m.addJoint(0, pinocchio::JointModelPlanar(), pinocchio::SE3::Identity(), "base");
  m.appendBodyToJoint(base, planar_inertia(kP.m0, 0.0, kP.J0));
  pinocchio::SE3 to_j1 = pinocchio::SE3::Identity();
  to_j1.translation() << kP.l0, 0, 0;
  const auto j1 = m.addJoint(base, pinocchio::JointModelRZ(), to_j1, "joint1");
  m.appendBodyToJoint(j1, planar_inertia(kP.m1, kP.a1, kP.J1));
  pinocchio::SE3 to_j2 = pinocchio::SE3::Identity();
  to_j2.translation() << kP.l1, 0, 0;
  const auto j2 = m.addJoint(j1, pinocchio::JointModelRZ(), to_j2, "joint2");
  const double mb = kP.rho * kP.l2;
  m.appendBodyToJoint(j2, planar_inertia(mb, 0.5 * kP.l2, mb * kP.l2 * kP.l2 / 12.0));
  return m;
}

std::string rigid_equivalent_mjcf() {
  const double mb = kP.rho * kP.l2;
  char xml[4096];
  std::snprintf(xml, sizeof xml, R"(<mujoco>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0"/>
  <worldbody>
    <body name="base">
      <joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/><joint type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="%g" diaginertia="%g %g %g"/>
      <body name="link1" pos="%g 0 0">
        <joint type="hinge" axis="0 0 1"/>
        <inertial pos="%g 0 0" mass="%g" diaginertia="%g %g %g"/>
        <body name="link2" pos="%g 0 0">
          <joint type="hinge" axis="0 0 1"/>
          <inertial pos="%g 0 0" mass="%g" diaginertia="%g %g %g"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>)",
                kP.m0, kP.J0, kP.J0, kP.J0, kP.l0, kP.a1, kP.m1, kP.J1, kP.J1, kP.J1, kP.l1, 0.5 * kP.l2, mb,
                mb * kP.l2 * kP.l2 / 12, mb * kP.l2 * kP.l2 / 12, mb * kP.l2 * kP.l2 / 12);
  return xml;
}

// Every single-call benchmark cycles through kPool states (flexspace keeps the sines and cosines
// of the last joint angles it saw; repeating one state would time that shortcut). The peers cycle
// through the same angles, so every engine pays its trigonometry on every call.
constexpr int kPool = 16;
double pool_offset(int k, int joint) { return (joint == 0 ? 1e-3 : -7e-4) * k; }

// kPool copies of q with th1, th2 shifted by the pool's offsets.
std::vector<Eigen::VectorXd> flexspace_pool(const Eigen::VectorXd& q) {
  std::vector<Eigen::VectorXd> qs(kPool, q);
  for (int k = 0; k < kPool; ++k) {
    qs[k](1) += pool_offset(k, 0);
    qs[k](2) += pool_offset(k, 1);
  }
  return qs;
}

void BM_flexspace_forward_dynamics_n2(benchmark::State& st) {
  flexspace::Model model(kP);
  flexspace::Data data(model);
  Eigen::VectorXd q(5), qd(5), tau(3);
  q << 0.1, 1.5, -0.5, 3e-3, -1e-4;
  qd << 0.05, 0.3, -0.2, 0.1, 0.01;
  tau << 0.1, 0.2, 0.01;
  const std::vector<Eigen::VectorXd> qs = flexspace_pool(q);
  int k = 0;
  for (auto _ : st) {
    k = (k + 1) % kPool;
    benchmark::DoNotOptimize(flexspace::forward_dynamics(model, data, qs[k], qd, tau));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_flexspace_forward_dynamics_n2);

void BM_flexspace_mass_matrix_n2(benchmark::State& st) {
  flexspace::Model model(kP);
  flexspace::Data data(model);
  Eigen::VectorXd q(5);
  q << 0.1, 1.5, -0.5, 3e-3, -1e-4;
  const std::vector<Eigen::VectorXd> qs = flexspace_pool(q);
  int k = 0;
  for (auto _ : st) {
    k = (k + 1) % kPool;
    benchmark::DoNotOptimize(flexspace::mass_matrix(model, data, qs[k]).data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_flexspace_mass_matrix_n2);

// hybrid + RBF for n modes: 7 nodes over the angles, rates and the modal coordinates and rates.
flexspace::ControllerConfig hybrid_rbf(int n) {
  flexspace::ControllerConfig cfg;
  cfg.nominal.params.n_modes = n;
  cfg.use_rbf = true;
  cfg.rbf.n_nodes = 7;
  cfg.rbf.input_indices = {0, 1, 2, 3, 4, 5};
  cfg.rbf.input_scale = {1, 1, 1, 1, 1, 1};
  for (int i = 0; i < 2 * n; ++i) {
    cfg.rbf.input_indices.push_back(9 + i);
    cfg.rbf.input_scale.push_back(i < n ? 0.03 : 3.0);
  }
  const int inputs = static_cast<int>(cfg.rbf.input_indices.size());
  cfg.rbf.input_offset.assign(static_cast<std::size_t>(inputs), 0.0);
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < inputs; ++i) cfg.rbf.centres.push_back(-1.0 + j / 3.0);
  cfg.rbf.widths.assign(7, 4.0);
  cfg.rbf.gamma = 300;
  cfg.rbf.P.assign(36, 0.0);
  for (int i = 0; i < 6; ++i) cfg.rbf.P[static_cast<std::size_t>(7 * i)] = 20.0;
  cfg.hybrid.enabled = true;
  cfg.hybrid.K_F.assign(static_cast<std::size_t>(3 * (2 * n + 6)), 0.01);
  return cfg;
}

void closed_loop_step(benchmark::State& st, int n, flexspace::Integrator integrator) {
  flexspace::PlantParams p = kP;
  p.n_modes = n;
  flexspace::SimulationConfig sim;
  sim.duration = 1e5;  // 1e8 steps: more than any benchmark run takes
  sim.record_every = 10000000;
  sim.integrator = integrator;
  flexspace::ClosedLoop loop(p, hybrid_rbf(n), sim);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(3 + n), qd0 = Eigen::VectorXd::Zero(3 + n);
  q0.head<3>() << 0.1, 1.5, -0.5;
  loop.reset(q0, qd0);
  for (auto _ : st) benchmark::DoNotOptimize(loop.step());
}

void BM_flexspace_closed_loop_step_hybrid_rbf_n2(benchmark::State& st) { closed_loop_step(st, 2, flexspace::Integrator::kRK4); }
BENCHMARK(BM_flexspace_closed_loop_step_hybrid_rbf_n2);

// The rigid equivalent at flexspace's benchmark angles (th1, th2 = 1.5, -0.5 plus the pool's
// offsets), base at rest: q = integrate(neutral, v) with v along the two revolute joints.
std::vector<Eigen::VectorXd> pinocchio_pool(const pinocchio::Model& m) {
  std::vector<Eigen::VectorXd> qs;
  for (int k = 0; k < kPool; ++k) {
    Eigen::VectorXd v = Eigen::VectorXd::Zero(m.nv);
    v(m.nv - 2) = 1.5 + pool_offset(k, 0);
    v(m.nv - 1) = -0.5 + pool_offset(k, 1);
    qs.push_back(pinocchio::integrate(m, pinocchio::neutral(m), v));
  }
  return qs;
}

void BM_pinocchio_aba_rigid_equivalent(benchmark::State& st) {
  const pinocchio::Model m = rigid_equivalent_pinocchio();
  pinocchio::Data d(m);
  Eigen::VectorXd v(m.nv), tau(m.nv);
  v << 0.01, -0.02, 0.05, 0.3, -0.2;
  tau << 0, 0, 0.1, 0.2, 0.01;
  const std::vector<Eigen::VectorXd> qs = pinocchio_pool(m);
  int k = 0;
  for (auto _ : st) {
    k = (k + 1) % kPool;
    benchmark::DoNotOptimize(pinocchio::aba(m, d, qs[k], v, tau).data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_pinocchio_aba_rigid_equivalent);

void BM_pinocchio_crba_rigid_equivalent(benchmark::State& st) {
  const pinocchio::Model m = rigid_equivalent_pinocchio();
  pinocchio::Data d(m);
  const std::vector<Eigen::VectorXd> qs = pinocchio_pool(m);
  int k = 0;
  for (auto _ : st) {
    k = (k + 1) % kPool;
    benchmark::DoNotOptimize(pinocchio::crba(m, d, qs[k]).data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_pinocchio_crba_rigid_equivalent);

struct MjModelHolder {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  MjModelHolder() {
    char err[1000] = "";
    mjSpec* spec = mj_parseXMLString(rigid_equivalent_mjcf().c_str(), nullptr, err, sizeof err);
    if (!spec) {
      std::fprintf(stderr, "mujoco: %s\n", err);
      return;
    }
    m = mj_compile(spec, nullptr);
    mj_deleteSpec(spec);
    if (m) d = mj_makeData(m);
  }
  ~MjModelHolder() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

void BM_mujoco_forward_rigid_equivalent(benchmark::State& st) {
  MjModelHolder h;
  if (!h.d) {
    st.SkipWithError("could not build the MuJoCo model");
    return;
  }
  for (auto _ : st) {
    mj_forward(h.m, h.d);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_mujoco_forward_rigid_equivalent);

void BM_mujoco_step_rk4_rigid_equivalent(benchmark::State& st) {
  MjModelHolder h;
  if (!h.d) {
    st.SkipWithError("could not build the MuJoCo model");
    return;
  }
  for (auto _ : st) {
    mj_step(h.m, h.d);
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_mujoco_step_rk4_rigid_equivalent);

void BM_flexspace_rk4_plant_step_n2(benchmark::State& st) {
  flexspace::Model model(kP);
  flexspace::Data data(model);
  flexspace::IntegratorWorkspace ws(model);
  Eigen::VectorXd q(5), qd(5), tau(3);
  q << 0.1, 1.5, -0.5, 3e-3, -1e-4;
  qd << 0.05, 0.3, -0.2, 0.1, 0.01;
  tau << 0.0, 0.0, 0.0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(flexspace::integrator_step(model, data, ws, flexspace::Integrator::kRK4, q, qd, tau, 1e-6));
  }
}
BENCHMARK(BM_flexspace_rk4_plant_step_n2);

void BM_flexspace_forward_dynamics_n6(benchmark::State& st) {
  flexspace::PlantParams p = kP;
  p.n_modes = 6;
  flexspace::Model model(p);
  flexspace::Data data(model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(9), qd = Eigen::VectorXd::Zero(9), tau(3);
  q.head<5>() << 0.1, 1.5, -0.5, 3e-3, -1e-4;
  qd.head<5>() << 0.05, 0.3, -0.2, 0.1, 0.01;
  tau << 0.1, 0.2, 0.01;
  const std::vector<Eigen::VectorXd> qs = flexspace_pool(q);
  int k = 0;
  for (auto _ : st) {
    k = (k + 1) % kPool;
    benchmark::DoNotOptimize(flexspace::forward_dynamics(model, data, qs[k], qd, tau));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_flexspace_forward_dynamics_n6);

void BM_flexspace_closed_loop_step_hybrid_rbf_n6(benchmark::State& st) { closed_loop_step(st, 6, flexspace::Integrator::kRK4); }
BENCHMARK(BM_flexspace_closed_loop_step_hybrid_rbf_n6);

#ifdef FLEXSPACE_PEERS_GENERALIZED_ALPHA
// One closed-loop step of 1 ms on generalized-alpha (Heun over the controller: two evaluations,
// two implicit plant steps). At n = 6 RK4 needs 1 ms / 9 steps for its stability margin.
void BM_flexspace_closed_loop_step_hybrid_rbf_ga_n2(benchmark::State& st) {
  closed_loop_step(st, 2, flexspace::Integrator::kGeneralizedAlpha);
}
BENCHMARK(BM_flexspace_closed_loop_step_hybrid_rbf_ga_n2);
void BM_flexspace_closed_loop_step_hybrid_rbf_ga_n6(benchmark::State& st) {
  closed_loop_step(st, 6, flexspace::Integrator::kGeneralizedAlpha);
}
BENCHMARK(BM_flexspace_closed_loop_step_hybrid_rbf_ga_n6);
#endif

}  // namespace

BENCHMARK_MAIN();
