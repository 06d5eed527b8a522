// The hot path allocates nothing: counted heap allocations (replaced operator new + malloc
// family, see support/alloc_counter.hpp) over 10,000 plant RK4 steps and 10,000 closed-loop
// steps, for n_modes = 1..12. Construction and reset() may allocate; the loop may not.
//
// Built with -DEIGEN_RUNTIME_NO_MALLOC (preset check-malloc), the loops additionally run under
// Eigen::internal::set_is_malloc_allowed(false), so an Eigen allocation asserts at its source.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/integrators/integrators.hpp"
#include "flexspace/sim/plant.hpp"
#include "support/alloc_counter.hpp"
#ifdef FLEXSPACE_HAVE_CONTROLLER
#include "flexspace/sim/closed_loop.hpp"
#include "pd_feedforward.hpp"
#include "support/scenarios.hpp"
#endif

namespace fs = flexspace;
using fs::testing::AllocationScope;

namespace {

constexpr int kSteps = 10000;
// Open-loop plant step: 0.2 ms (at 1 ms the n = 6 arm's stiffest free-floating mode is beyond
// RK4's stability limit under a constant torque; the closed loop at 1 ms is fine).
constexpr double kPlantDt = 2e-4;

//! Forbids Eigen heap allocations in scope when EIGEN_RUNTIME_NO_MALLOC is defined.
struct EigenNoMalloc {
#ifdef EIGEN_RUNTIME_NO_MALLOC
  EigenNoMalloc() { Eigen::internal::set_is_malloc_allowed(false); }
  ~EigenNoMalloc() { Eigen::internal::set_is_malloc_allowed(true); }
#endif
};

volatile double g_sink = 0.0;

TEST(AllocationCounter, SeesOperatorNewAndEigenMalloc) {
  // The harness must be able to fail: a vector and a dynamic Eigen vector are both counted.
  {
    AllocationScope scope;
    std::vector<double> v(100, 1.0);
    g_sink = g_sink + v[7];
    EXPECT_GE(scope.news(), 1);
    EXPECT_GE(scope.total(), 1);
  }
  if (fs::testing::malloc_counted()) {
    AllocationScope scope;
    Eigen::VectorXd x = Eigen::VectorXd::Constant(100, 2.0);
    g_sink = g_sink + x.sum();
    EXPECT_GE(scope.mallocs(), 1) << "Eigen's malloc is not counted";
  } else {
    GTEST_SKIP() << "malloc-family calls are not counted on this platform (operator new only)";
  }
}

#if defined(EIGEN_RUNTIME_NO_MALLOC) && !defined(NDEBUG)
TEST(AllocationCounter, EigenNoMallocGuardAborts) {
  // The check-malloc build's guard is live: a dynamic Eigen allocation under it asserts.
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        [[maybe_unused]] EigenNoMalloc guard;
        Eigen::VectorXd x = Eigen::VectorXd::Constant(100, 2.0);
        g_sink = g_sink + x.sum();
      },
      "heap allocation is forbidden");
}
#endif

class PlantAllocations : public ::testing::TestWithParam<int> {};

// The set-ups below (step, state, test design) were chosen for n <= 6: beyond, they do not hold
// the arm for 10^4 steps, so a count there would cover a short run.
constexpr int kSetUpModes = 6;
constexpr const char* kBeyondTheSetUp =
    "set-up chosen for n <= 6: its step and its test design do not hold the arm with more modes (diverged before "
    "10^4 steps), so the count would cover a short run";

TEST_P(PlantAllocations, Rk4StepsAllocateNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  fs::PlantParams params = fs::PlantParams::paper();
  params.n_modes = GetParam();
  params.damping_ratio.fill(0.01);
  const fs::Model model(params);
  fs::Data data(model);
  fs::IntegratorWorkspace ws(model);
  const int nd = model.n_dof();
  fs::VectorX q = fs::VectorX::Zero(nd), qd = fs::VectorX::Zero(nd);
  q.head<3>() << 0.1, 1.5, -0.5;
  fs::Vector3 tau;
  fs::Status status = fs::Status::kOk;
  std::int64_t allocations = 0, news = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
      const double t = kPlantDt * k;
      tau << 0.0, 0.1 * std::sin(t), -0.01 * std::cos(t);
      status = fs::integrator_step(model, data, ws, fs::Integrator::kRK4, q, qd, tau, kPlantDt);
      if (k % 2 == 1) {  // the other hot-path entry points, too
        fs::reduced_dynamics(model, data, q, qd);
        g_sink = g_sink + fs::total_energy(model, data, q, qd);
        g_sink = g_sink + fs::inverse_dynamics(model, data, q, qd, data.acceleration)(0);
      }
    }
    allocations = scope.total();
    news = scope.news();
  }
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps << " RK4 steps, n_modes = " << GetParam();
  EXPECT_EQ(news, 0);
  EXPECT_TRUE(q.allFinite());
}

TEST_P(PlantAllocations, PlantConvenienceStepAllocatesNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  fs::PlantParams params = fs::PlantParams::paper();
  params.n_modes = GetParam();
  fs::Plant plant(params);
  fs::VectorX q0 = fs::VectorX::Zero(plant.n_dof());
  q0.head<3>() << 0.1, 1.5, -0.5;
  fs::Status status = plant.set_state(q0, fs::VectorX::Zero(plant.n_dof()));
  std::int64_t allocations = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
      status = plant.step(fs::Vector3(0.0, 0.1 * std::sin(kPlantDt * k), 0.0), kPlantDt);
    }
    allocations = scope.total();
  }
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps << " Plant::step, n_modes = " << GetParam();
}

TEST_P(PlantAllocations, SemiImplicitEulerAndRolloutAllocateNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  fs::PlantParams params = fs::PlantParams::paper();
  params.n_modes = GetParam();
  const fs::Model model(params);
  fs::Data data(model);
  fs::IntegratorWorkspace ws(model);
  const int nd = model.n_dof();
  fs::VectorX q0 = fs::VectorX::Zero(nd), qd0 = fs::VectorX::Zero(nd);
  q0.head<3>() << 0.1, 1.5, -0.5;
  const int steps = 1000;
  std::vector<double> q_out((steps + 1) * nd), qd_out((steps + 1) * nd);
  const double tau[3] = {0.0, 0.05, -0.01};
  fs::RolloutResult result;
  fs::Status status = fs::Status::kOk;
  std::int64_t allocations = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    result = fs::rollout(model, data, ws, fs::Integrator::kRK4, q0, qd0, tau, false, steps, kPlantDt,
                         q_out.data(), qd_out.data());
    fs::VectorX q = q0, qd = qd0;
    for (int k = 0; k < steps && status == fs::Status::kOk; ++k) {
      status = fs::integrator_step(model, data, ws, fs::Integrator::kSemiImplicitEuler, q, qd,
                                   Eigen::Map<const fs::Vector3>(tau), 1e-4);
    }
    allocations = scope.total();
  }
  EXPECT_EQ(result.status, fs::Status::kOk);
  EXPECT_EQ(result.steps_completed, steps);
  EXPECT_EQ(status, fs::Status::kOk);
  EXPECT_EQ(allocations, 0);
}

TEST_P(PlantAllocations, GeneralizedAlphaStepsAllocateNothing) {
  // 1 ms steps (beyond RK4's limit for n >= 5), a torque that changes every step (a fresh start
  // acceleration each step) and rho_inf < 1, so that every branch of the Newton loop is run.
  fs::PlantParams params = fs::PlantParams::paper();
  params.n_modes = GetParam();
  params.damping_ratio.fill(0.01);
  const fs::Model model(params);
  fs::Data data(model);
  fs::IntegratorWorkspace ws(model);
  fs::GeneralizedAlphaOptions options;
  options.rho_inf = 0.8;
  ws.set_generalized_alpha(options);
  const int nd = model.n_dof();
  fs::VectorX q = fs::VectorX::Zero(nd), qd = fs::VectorX::Zero(nd);
  q.head<3>() << 0.1, 1.5, -0.5;
  fs::Vector3 tau;
  fs::Status status = fs::Status::kOk;
  std::int64_t allocations = 0;
  int jacobians = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
      const double t = 1e-3 * k;
      tau << 0.0, 0.1 * std::sin(t), -0.001 * std::cos(t);
      status = fs::integrator_step(model, data, ws, fs::Integrator::kGeneralizedAlpha, q, qd, tau, 1e-3);
      jacobians += ws.ga_jacobians;
    }
    allocations = scope.total();
  }
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps << " generalized-alpha steps, n_modes = " << GetParam();
  EXPECT_GE(jacobians, 1);
  EXPECT_TRUE(q.allFinite());
}

TEST_P(PlantAllocations, ArmAsBuiltStepsAllocateNothing) {
  // Joint rotors and a payload with rotary inertia: the rotor block, the eta-dependent D_ff (its
  // factor formed per evaluation) and the rank-one torque response are on the hot path too.
  fs::PlantParams params = fs::PlantParams::paper();
  params.n_modes = GetParam();
  params.rotor_inertia = {1e-5, 2e-6};
  params.gear_ratio = {100.0, 100.0};
  params.tip_mass = 0.5;
  params.tip_inertia = 1e-2;
  const fs::Model model(params);
  fs::Data data(model);
  fs::IntegratorWorkspace rk4(model), ga(model);
  const int nd = model.n_dof();
  fs::VectorX q = fs::VectorX::Zero(nd), qd = fs::VectorX::Zero(nd);
  q.head<3>() << 0.1, 1.5, -0.5;
  fs::VectorX q2 = q, qd2 = qd;
  fs::Vector3 tau;
  fs::Status status = fs::Status::kOk;
  std::int64_t allocations = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
      const double t = 1e-4 * k;
      tau << 0.0, 0.1 * std::sin(t), -0.001 * std::cos(t);
      status = fs::integrator_step(model, data, rk4, fs::Integrator::kRK4, q, qd, tau, 1e-5);
      if (status == fs::Status::kOk) {
        status = fs::integrator_step(model, data, ga, fs::Integrator::kGeneralizedAlpha, q2, qd2, tau, 1e-4);
      }
      fs::reduced_dynamics(model, data, q, qd);
      g_sink = g_sink + fs::angular_momentum(model, q, qd) + fs::inverse_dynamics(model, data, q, qd, qd)(0);
    }
    allocations = scope.total();
  }
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0) << "heap allocations with rotors and payload, n_modes = " << GetParam();
  EXPECT_TRUE(q.allFinite() && q2.allFinite());
}

INSTANTIATE_TEST_SUITE_P(Modes, PlantAllocations, ::testing::Range(1, fs::kMaxModes + 1),
                         [](const auto& info) { return "n" + std::to_string(info.param); });

#ifdef FLEXSPACE_HAVE_CONTROLLER
class ClosedLoopAllocations : public ::testing::TestWithParam<int> {};

TEST_P(ClosedLoopAllocations, HybridRbfStepsAllocateNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  const int n = GetParam();
  for (const fs::ControlMode mode : {fs::ControlMode::kContinuous, fs::ControlMode::kSampled}) {
   for (const fs::Integrator integrator : {fs::Integrator::kRK4, fs::Integrator::kGeneralizedAlpha}) {
    fs::SimulationConfig sim = fs::testing::short_simulation(kSteps);
    sim.mode = mode;
    sim.integrator = integrator;
    if (mode == fs::ControlMode::kSampled) {
      sim.dt = 5e-4;
      sim.control_period = 1e-3;
      sim.acceleration_source = fs::AccelerationSource::kFiniteDifference;
      sim.duration = kSteps * sim.dt;
    }
    fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::hybrid_rbf_config(n), sim);
    loop.reset(fs::testing::initial_q(n), fs::VectorX::Zero(fs::kNumRigid + n));  // may allocate
    fs::Status status = fs::Status::kOk;
    int steps = 0;
    std::int64_t allocations = 0, news = 0;
    {
      AllocationScope scope;
      [[maybe_unused]] EigenNoMalloc guard;
      for (; steps < kSteps && status == fs::Status::kOk; ++steps) status = loop.step();
      allocations = scope.total();
      news = scope.news();
    }
    EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status) << " after " << steps << " steps";
    EXPECT_EQ(steps, kSteps);
    EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps
                              << " closed-loop steps, n_modes = " << n << ", mode "
                              << static_cast<int>(mode) << ", integrator " << static_cast<int>(integrator);
    EXPECT_EQ(news, 0);
    EXPECT_GT(loop.last_output().weight_norm, 0.0) << "the RBF did not adapt: not the hot path tested";
   }
  }
}

// 10,000 controller steps on a slowly moving measured state: (status, heap allocations).
std::pair<fs::Status, std::int64_t> controller_step_allocations(fs::Controller& controller, int n,
                                                                fs::ControllerOutput& out) {
  controller.reset();
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::Status status = fs::Status::kOk;
  AllocationScope scope;
  [[maybe_unused]] EigenNoMalloc guard;
  for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
    const double t = 1e-3 * k;
    q(1) = 1.5 + 0.1 * std::sin(t);
    qd(1) = 0.1 * std::cos(t);
    status = controller.step(t, q, qd, fs::Vector3::Zero(), 1e-3, out);
  }
  return {status, scope.total()};
}

TEST_P(ClosedLoopAllocations, ControllerStepAllocatesNothing) {
  // The flight-software entry point on its own: measured (q, qd) in, tau out, no plant.
  const int n = GetParam();
  fs::Controller controller(fs::testing::hybrid_rbf_config(n), n);
  fs::ControllerOutput out;
  const auto [status, allocations] = controller_step_allocations(controller, n, out);
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(out.tau.allFinite());
}

TEST_P(ClosedLoopAllocations, ObserverLqrFlightStepAllocatesNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  // The sampled-data flight structure (observer + scheduled integral LQR + hybrid generator +
  // smooth start), alone and inside the sampled closed loop.
  const int n = GetParam();
  fs::Controller controller(fs::testing::observer_lqr_config(n), n);
  fs::ControllerOutput out;
  auto [status, allocations] = controller_step_allocations(controller, n, out);
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(out.tau.allFinite());

  fs::SimulationConfig sim = fs::testing::short_simulation(kSteps, 5e-4);
  sim.mode = fs::ControlMode::kSampled;
  sim.control_period = 1e-3;
  fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::observer_lqr_config(n), sim);
  loop.reset(fs::testing::initial_q(n), fs::VectorX::Zero(fs::kNumRigid + n));  // may allocate
  int steps = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (; steps < kSteps && loop.status() == fs::Status::kOk; ++steps) loop.step();
    allocations = scope.total();
  }
  EXPECT_EQ(steps, kSteps) << fs::to_string(loop.status());
  EXPECT_EQ(allocations, 0);
}

TEST_P(ClosedLoopAllocations, OutputFeedbackStepAllocatesNothing) {
  // The output-feedback flight step from a Measurement, on the file's trajectory and on a
  // reference given at run time.
  const int n = GetParam();
  if (n > fs::kMaxOutputFeedbackModes) GTEST_SKIP() << "beyond the output-feedback model's size";
  fs::Controller controller(fs::testing::output_feedback_config(n), n);
  fs::ControllerOutput out;
  fs::Measurement m;
  m.angle = fs::Vector3(0.1, 1.2, -0.9);
  m.curvature = fs::GaugeVector::Constant(3, 1e-3);
  fs::TrajectorySample reference;
  fs::Status status = fs::Status::kOk;
  long allocations = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
      // The test config's matrices are arbitrary (not a design): restart before its state grows.
      if (k % 50 == 0) controller.reset();
      m.t = (k % 50) * 1e-3;
      status = k % 2 ? controller.step(m, 1e-3, out) : controller.step(m, reference, 1e-3, out);
    }
    allocations = scope.total();
  }
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(out.tau.allFinite());
}


TEST_P(ClosedLoopAllocations, TestBenchSensorsAndDrivesAllocateNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  // The bench: a plant of n modes under a controller designed on min(n, 2), every sensor (encoder
  // quantum and difference, gauges, tip accelerometer, noise) and every drive effect (limit, rate
  // limit, lag, delay); and Sensors::sample on its own.
  const int n = GetParam(), n_model = std::min(n, 2);
  fs::SimulationConfig sim = fs::testing::short_simulation(kSteps, 2.5e-4);
  sim.mode = fs::ControlMode::kSampled;
  sim.control_period = 1e-3;
  sim.sensors.encoder_quantum = fs::Vector3::Constant(6e-6);
  sim.sensors.rate_source = fs::RateSource::kEncoderDifference;
  sim.sensors.strain_gauges = {0.05, 0.35, 0.65};
  sim.sensors.strain_noise_std = 2e-4;
  sim.sensors.tip_accelerometer = true;
  sim.sensors.tip_acceleration_noise_std = 1e-2;
  sim.sensors.modal_oracle = false;
  sim.actuators.torque_limit = fs::Vector3::Constant(30.0);
  sim.actuators.torque_rate_limit = fs::Vector3::Constant(1e4);
  sim.actuators.bandwidth = fs::Vector3::Constant(500.0);
  sim.actuators.delay = fs::Vector3(1e-3, 5e-4, 0.0);
  fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::observer_lqr_config(n_model), sim);
  loop.reset(fs::testing::initial_q(n), fs::VectorX::Zero(fs::kNumRigid + n));  // may allocate
  int steps = 0;
  std::int64_t allocations = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (; steps < kSteps && loop.status() == fs::Status::kOk; ++steps) loop.step();
    allocations = scope.total();
  }
  EXPECT_EQ(steps, kSteps) << fs::to_string(loop.status());
  EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps << " bench steps, n_modes = " << n;
  EXPECT_EQ(loop.last_measurement().curvature.size(), 3);

  const fs::Model model(fs::testing::plant_params(n));
  fs::Sensors sensors(model, sim.sensors, 1e-3);
  fs::Measurement m;
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::Status status = fs::Status::kOk;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps && status == fs::Status::kOk; ++k) {
      q(1) = 1.5 + 0.1 * std::sin(1e-3 * k);
      status = sensors.sample(1e-3 * k, q, qd, qd, m);
      g_sink = g_sink + m.curvature(0) + m.tip_acceleration;
    }
    allocations = scope.total();
  }
  EXPECT_EQ(status, fs::Status::kOk);
  EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps << " Sensors::sample, n_modes = " << n;
}

TEST_P(ClosedLoopAllocations, OwnControllerOnTheBenchAllocatesNothing) {
  if (GetParam() > kSetUpModes) GTEST_SKIP() << kBeyondTheSetUp;
  // The templated loop under a law of the caller's own (the example's PD + feed-forward) on the
  // bench of the test above: every sensor and drive effect.
  const int n = GetParam();
  fs::SimulationConfig sim = fs::testing::short_simulation(kSteps, 2.5e-4);
  sim.mode = fs::ControlMode::kSampled;
  sim.control_period = 1e-3;
  sim.sensors.encoder_quantum = fs::Vector3::Constant(6e-6);
  sim.sensors.strain_gauges = {0.05, 0.35, 0.65};
  sim.sensors.tip_accelerometer = true;
  sim.sensors.modal_oracle = false;
  sim.actuators.torque_limit = fs::Vector3::Constant(30.0);
  sim.actuators.torque_rate_limit = fs::Vector3::Constant(1e4);
  sim.actuators.bandwidth = fs::Vector3::Constant(500.0);
  sim.actuators.delay = fs::Vector3(1e-3, 5e-4, 0.0);
  const fs::PlantParams plant = fs::testing::plant_params(n);
  fs::ClosedLoop loop(plant, fs::testing::computed_torque_config(std::min(n, 2)), sim);
  auto law = flexspace_example::PdFeedForward::critically_damped(
      fs::DesiredTrajectory::paper(), flexspace_example::rigid_inertia(plant, fs::Vector3(0.1, 1.5, -0.5)), 20.0, 30.0);
  loop.reset(fs::testing::initial_q(n), fs::VectorX::Zero(fs::kNumRigid + n), law);  // may allocate
  int steps = 0;
  std::int64_t allocations = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (; steps < kSteps && loop.status() == fs::Status::kOk; ++steps) loop.step(law);
    allocations = scope.total();
  }
  EXPECT_EQ(steps, kSteps) << fs::to_string(loop.status());
  EXPECT_EQ(allocations, 0) << "heap allocations in " << kSteps << " steps of an own controller, n_modes = " << n;
  EXPECT_EQ(law.samples(), kSteps / 4 + 1);
}

TEST_P(ClosedLoopAllocations, SafetyLayerAllocatesNothing) {
  // Every check of the safety layer active: plausibility bounds, a torque limit that clips, the
  // monitor (a tracking limit it reports as lost after 0.1 s, latched), the time grid.
  const int n = GetParam();
  fs::ControllerConfig cfg = fs::testing::observer_lqr_config(n);
  cfg.safety.angle_bound = fs::Vector3::Constant(10.0);
  cfg.safety.rate_bound = fs::Vector3::Constant(100.0);
  cfg.safety.modal_bound = 1.0;
  cfg.safety.modal_rate_bound = 10.0;
  cfg.safety.torque_limit = fs::Vector3::Constant(1.0);
  cfg.safety.tracking_error = 1e-6;
  cfg.safety.t_settle = 0.1;
  fs::Controller controller(cfg, n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput out;
  int clipped = 0, lost = 0, other = 0;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    for (int k = 0; k < kSteps; ++k) {
      const double t = 1e-3 * k;
      q(1) = 1.5 + 0.1 * std::sin(t);
      const fs::Status st = controller.step(t, q, qd, fs::Vector3::Zero(), 1e-3, out);
      clipped += out.clipped != 0;
      lost += st == fs::Status::kTrackingLost;
      other += st != fs::Status::kOk && st != fs::Status::kTrackingLost;
    }
    EXPECT_EQ(scope.total(), 0);
  }
  EXPECT_GT(clipped, 0);
  EXPECT_GE(lost, kSteps - 101);  // from t = t_settle on (k = 100, give or take the rounding of 1e-3 k)
  EXPECT_LE(lost, kSteps - 100);
  EXPECT_EQ(other, 0);
}

INSTANTIATE_TEST_SUITE_P(Modes, ClosedLoopAllocations, ::testing::Range(1, fs::kMaxModes + 1),
                         [](const auto& info) { return "n" + std::to_string(info.param); });
#endif

}  // namespace

#ifdef FLEXSPACE_HAVE_CONTROLLER
// Which argument types the controller's and the dynamics' Eigen::Ref<const VectorXd> parameters
// take without a copy (docs/flight.md, "Embedding the controller"): stored vectors and contiguous
// views bind directly; an expression is evaluated into a heap temporary by Eigen::Ref.
TEST(ArgumentTypes, StoredVectorsAndContiguousViewsBindWithoutAllocation) {
  const int n = 2, dof = fs::kNumRigid + n;
  fs::Controller controller(fs::testing::hybrid_rbf_config(n), n);
  fs::ControllerOutput out;
  const fs::VectorX q_fixed = fs::testing::initial_q(n), qd_fixed = fs::VectorX::Zero(dof);
  const Eigen::VectorXd q_dynamic = q_fixed, qd_dynamic = qd_fixed;  // allocated here, outside the count
  double q_array[fs::kMaxDof] = {}, qd_array[fs::kMaxDof] = {};
  for (int i = 0; i < dof; ++i) q_array[i] = q_fixed(i);
  Eigen::Matrix<double, fs::kMaxDof + 2, 1> packed = Eigen::Matrix<double, fs::kMaxDof + 2, 1>::Zero();
  packed.head(dof) = q_fixed;  // q stored at the front of a larger telemetry vector
  fs::Plant plant(fs::testing::plant_params(n));
  plant.set_state(q_fixed, qd_fixed);
  std::int64_t allocations = 0;
  fs::Status status = fs::Status::kOk;
  {
    AllocationScope scope;
    [[maybe_unused]] EigenNoMalloc guard;
    auto step = [&](const auto& q, const auto& qd) {
      const fs::Status st = controller.step(0.0, q, qd, fs::Vector3::Zero(), 1e-3, out);
      if (st != fs::Status::kOk) status = st;
      controller.reset();
    };
    step(q_fixed, qd_fixed);                                                  // fs::VectorX (fixed maximum size)
    step(q_dynamic, qd_dynamic);                                              // Eigen::VectorXd
    step(Eigen::Map<const Eigen::VectorXd>(q_array, dof), Eigen::Map<const Eigen::VectorXd>(qd_array, dof));
    step(packed.head(dof), qd_fixed.head(dof));                               // contiguous blocks
    plant.step(fs::Vector3(0.0, 0.1, 0.0), 1e-4);                             // the Plant's own state
    allocations = scope.total();
  }
  EXPECT_EQ(status, fs::Status::kOk) << fs::to_string(status);
  EXPECT_EQ(allocations, 0);
}

TEST(ArgumentTypes, AnExpressionArgumentAllocatesATemporary) {
  // What the documentation warns about: `q * 1.0` is not a stored vector, Eigen::Ref evaluates it
  // into a heap temporary (twice per call here, q and qd).
  if (!fs::testing::malloc_counted()) GTEST_SKIP() << "Eigen's malloc is not counted on this platform";
  const int n = 2;
  fs::Controller controller(fs::testing::hybrid_rbf_config(n), n);
  fs::ControllerOutput out;
  const Eigen::VectorXd q = fs::testing::initial_q(n), qd = Eigen::VectorXd::Zero(fs::kNumRigid + n);
  std::int64_t allocations = 0;
  {
    AllocationScope scope;
    EXPECT_EQ(controller.step(0.0, q * 1.0, qd * 1.0, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
    allocations = scope.mallocs();
  }
  EXPECT_GE(allocations, 2);
}
#endif
