// A controller of the caller's own in the sampled-data loop and the batch runner: the same loop as
// the built-in controller's (a law that delegates to a Controller reproduces the built-in run bit
// for bit), the bench's drives applied to its command, its failures stopping the run with the
// rows kept, and the compile-time check of its signature.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "flexspace/sim/batch.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "pd_feedforward.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;
using flexspace_example::PdFeedForward;

namespace {

// The built-in controller as a law of the caller's own: a second Controller of the same
// configuration, stepped through the template.
struct Delegate {
  Delegate(const fs::ControllerConfig& c, int n_modes) : controller(c, n_modes) {}
  fs::Status step(const fs::Measurement& m, const fs::Vector3& qdd, double period, fs::ControllerOutput& out) noexcept {
    return controller.step(m, qdd, period, out);
  }
  void reset() noexcept {
    controller.reset();
    ++resets;
  }
  fs::Controller controller;
  int resets = 0;
};

// Records what it was given and commands a fixed torque; fails on request.
struct Probe {
  fs::Status step(const fs::Measurement& m, const fs::Vector3&, double period, fs::ControllerOutput& out) noexcept {
    if (calls < static_cast<int>(times.size())) {
      times[static_cast<std::size_t>(calls)] = m.t;
      errors[static_cast<std::size_t>(calls)] = out.e(1);
    }
    ++calls;
    last_period = period;
    out.tau = m.t >= fail_at ? failure : command;
    return m.t >= status_at ? status : fs::Status::kOk;
  }
  fs::Vector3 command = fs::Vector3(0.0, 50.0, -2.0);
  fs::Vector3 failure = fs::Vector3::Constant(std::numeric_limits<double>::quiet_NaN());
  double fail_at = std::numeric_limits<double>::infinity(), status_at = std::numeric_limits<double>::infinity();
  fs::Status status = fs::Status::kBadSize;
  std::vector<double> times = std::vector<double>(64, -1.0), errors = std::vector<double>(64, 0.0);
  int calls = 0;
  double last_period = 0.0;
};

struct NotNoexcept {
  fs::Status step(const fs::Measurement&, const fs::Vector3&, double, fs::ControllerOutput&) { return fs::Status::kOk; }
};
struct WrongResult {
  double step(const fs::Measurement&, const fs::Vector3&, double, fs::ControllerOutput&) noexcept { return 0.0; }
};
struct WrongArguments {
  fs::Status step(double, fs::ControllerOutput&) noexcept { return fs::Status::kOk; }
};
static_assert(fs::is_sampled_law_v<fs::Controller>);
static_assert(fs::is_sampled_law_v<Delegate>);
static_assert(fs::is_sampled_law_v<Probe>);
static_assert(!fs::is_sampled_law_v<int>);
static_assert(!fs::is_sampled_law_v<NotNoexcept>);
static_assert(!fs::is_sampled_law_v<WrongResult>);
static_assert(!fs::is_sampled_law_v<WrongArguments>);

// The bench of the flight tests: a 4-mode plant, every sensor and drive effect, sampled at 1 ms
// with 4 plant steps per period.
fs::SimulationConfig bench(double duration) {
  fs::SimulationConfig sim = fs::testing::short_simulation(static_cast<int>(std::lround(duration / 2.5e-4)), 2.5e-4);
  sim.mode = fs::ControlMode::kSampled;
  sim.control_period = 1e-3;
  sim.sensors.encoder_quantum = fs::Vector3::Constant(6e-6);
  sim.sensors.rate_noise_std = fs::Vector3::Constant(1e-4);
  sim.sensors.strain_gauges = {0.05, 0.35, 0.65};
  sim.sensors.strain_noise_std = 2e-4;
  sim.sensors.tip_accelerometer = true;
  sim.sensors.modal_oracle = false;
  sim.actuators.torque_limit = fs::Vector3::Constant(30.0);
  sim.actuators.torque_rate_limit = fs::Vector3::Constant(1e4);
  sim.actuators.bandwidth = fs::Vector3::Constant(500.0);
  sim.actuators.delay = fs::Vector3::Constant(1e-3);
  return sim;
}

fs::VectorX zeros(int n) { return fs::VectorX::Zero(fs::kNumRigid + n); }

TEST(OwnController, ADelegatingLawReproducesTheBuiltInRunBitForBit) {
  const int n = 4, n_model = 2;
  const fs::ControllerConfig config = fs::testing::observer_lqr_config(n_model);
  const fs::SimulationConfig sim = bench(0.3);
  fs::ClosedLoop builtin(fs::testing::plant_params(n), config, sim);
  builtin.reset(fs::testing::initial_q(n), zeros(n));
  const fs::RunResult a = builtin.run();

  fs::ClosedLoop own(fs::testing::plant_params(n), config, sim);
  Delegate law(config, n_model);
  own.reset(fs::testing::initial_q(n), zeros(n), law);
  EXPECT_EQ(law.resets, 1);
  const fs::RunResult b = own.run(law);

  ASSERT_EQ(a.status, fs::Status::kOk) << fs::to_string(a.status);
  EXPECT_EQ(b.status, a.status);
  EXPECT_EQ(b.steps_completed, a.steps_completed);
  EXPECT_EQ(b.saturated_steps, a.saturated_steps);
  EXPECT_GT(a.saturated_steps, 0);  // the drives' limits acted: the comparison covers them
  const fs::SimulationRecord &ra = builtin.record(), &rb = own.record();
  ASSERT_EQ(rb.rows, ra.rows);
  EXPECT_EQ(rb.q, ra.q);
  EXPECT_EQ(rb.qd, ra.qd);
  EXPECT_EQ(rb.tau, ra.tau);
  EXPECT_EQ(rb.tau_command, ra.tau_command);
  EXPECT_EQ(rb.e, ra.e);
  EXPECT_EQ(rb.th_h, ra.th_h);
  EXPECT_EQ(rb.F, ra.F);
}

TEST(OwnController, CalledOncePerPeriodOnTheBenchMeasurementWithItsCommandThroughTheDrives) {
  const int n = 3;
  fs::SimulationConfig sim = bench(0.02);  // 80 plant steps, 20 periods
  sim.actuators.bandwidth = fs::Vector3::Constant(std::numeric_limits<double>::infinity());
  fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::computed_torque_config(2), sim);
  Probe law;
  loop.reset(fs::testing::initial_q(n), zeros(n), law);
  const fs::RunResult r = loop.run(law);
  ASSERT_EQ(r.status, fs::Status::kOk) << fs::to_string(r.status);
  EXPECT_EQ(law.calls, 21);  // t = 0, 1 ms, ..., 20 ms (the last sample's torque is never applied)
  EXPECT_EQ(law.last_period, 1e-3);
  for (int k = 0; k < law.calls; ++k) EXPECT_NEAR(law.times[static_cast<std::size_t>(k)], 1e-3 * k, 1e-15) << k;
  // The preset error is the measured one: th1(0) = 1.5 against th_d1(0) = 1 + pi/3, quantised to 6e-6.
  EXPECT_NEAR(law.errors[0], 1.5 - (1.0 + M_PI / 3.0), 6e-6);
  const fs::SimulationRecord& rec = loop.record();
  for (int k = 0; k < rec.rows; ++k) {
    const double t = rec.t[k];
    // The command: 50 N m on joint 1 (limit 30), -2 on joint 2, after the 1 ms delay and rising
    // at most 1e4 N m/s, i.e. 2.5 N m per plant step.
    const double since = t - 1e-3;  // when the first command started to act
    const double expected1 = since < -1e-12 ? 0.0 : std::min(30.0, 2.5 * (std::round(since / 2.5e-4) + 1.0));
    const double expected2 = since < -1e-12 ? 0.0 : -2.0;
    EXPECT_NEAR(rec.tau[3 * k + 1], expected1, 1e-9) << "t = " << t;
    EXPECT_NEAR(rec.tau[3 * k + 2], expected2, 1e-9) << "t = " << t;
    EXPECT_EQ(rec.tau_command[3 * k + 1], 50.0);
  }
  EXPECT_GT(r.saturated_steps, 60);  // clipped to 30 N m from the first applied step on
}

TEST(OwnController, ANonFiniteTorqueStopsTheRunWithTheRowsKept) {
  const int n = 2;
  fs::SimulationConfig sim = bench(0.05);
  fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::computed_torque_config(n), sim);
  Probe law;
  law.command = fs::Vector3(0.0, 1.0, -1.0);
  law.fail_at = 0.0105;  // the sample at t = 11 ms
  loop.reset(fs::testing::initial_q(n), zeros(n), law);
  const fs::RunResult r = loop.run(law);
  EXPECT_EQ(r.status, fs::Status::kControllerError);
  EXPECT_EQ(law.calls, 12);
  EXPECT_NEAR(r.t_stop, 0.011, 1e-12);
  const fs::SimulationRecord& rec = loop.record();
  ASSERT_GE(rec.rows, 40);
  EXPECT_NEAR(rec.t[static_cast<std::size_t>(rec.rows - 1)], 0.011, 1e-12);
  for (int k = 0; k < rec.rows * 3; ++k) EXPECT_TRUE(std::isfinite(rec.tau[static_cast<std::size_t>(k)]));
  EXPECT_EQ(loop.step(law), fs::Status::kControllerError);  // latched until reset
  loop.reset(fs::testing::initial_q(n), zeros(n), law);
  EXPECT_EQ(loop.status(), fs::Status::kOk);
}

TEST(OwnController, ItsStatusStopsTheRun) {
  const int n = 2;
  fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::computed_torque_config(n), bench(0.05));
  Probe law;
  law.command = fs::Vector3::Zero();
  law.status_at = 0.0195;
  loop.reset(fs::testing::initial_q(n), zeros(n), law);
  EXPECT_EQ(loop.run(law).status, fs::Status::kBadSize);
  EXPECT_EQ(law.calls, 21);
}

TEST(OwnController, ContinuousModeIsRefused) {
  const int n = 2;
  fs::ClosedLoop loop(fs::testing::plant_params(n), fs::testing::computed_torque_config(n),
                      fs::testing::short_simulation(10));
  Probe law;
  try {
    loop.reset(fs::testing::initial_q(n), zeros(n), law);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mode = sampled"), std::string::npos) << e.what();
  }
  EXPECT_EQ(law.calls, 0);
}

TEST(OwnController, PdFeedForwardHoldsTheArmOnTheBench) {
  // The example's law, 3 s of the paper's trajectory on the arm as built (damped modes, the
  // motors' rotors): the late error is small and the law was sampled once per period; a far lower
  // bandwidth tracks measurably worse (the check can fail).
  const int n = 4;
  fs::PlantParams plant = fs::testing::plant_params(n);
  plant.damping_ratio.fill(0.005);
  plant.rotor_inertia = {1e-5, 2e-6};
  plant.gear_ratio = {100.0, 100.0};
  const fs::Matrix3 inertia = flexspace_example::rigid_inertia(plant, fs::Vector3(0.1, 1.5, -0.5));
  double late[2] = {0.0, 0.0};
  const double wn[2] = {20.0, 2.0};
  for (int j = 0; j < 2; ++j) {
    fs::SimulationConfig sim = bench(3.0);
    sim.actuators.bandwidth = fs::Vector3::Constant(std::numeric_limits<double>::infinity());
    fs::ClosedLoop loop(plant, fs::testing::computed_torque_config(2), sim);
    PdFeedForward law = PdFeedForward::critically_damped(fs::DesiredTrajectory::paper(), inertia, wn[j], 30.0);
    loop.reset(fs::testing::initial_q(n), zeros(n), law);
    const fs::RunResult r = loop.run(law);
    ASSERT_EQ(r.status, fs::Status::kOk) << fs::to_string(r.status);
    EXPECT_EQ(law.samples(), 3001);
    const fs::SimulationRecord& rec = loop.record();
    for (int k = 0; k < rec.rows; ++k) {
      if (rec.t[k] < 2.0) continue;
      for (int i = 0; i < 3; ++i) late[j] = std::max(late[j], std::abs(rec.e[3 * k + i]));
    }
  }
  EXPECT_LT(late[0], 2e-2);
  EXPECT_GT(late[1], 3.0 * late[0]);
}

TEST(OwnController, BatchRunsALawPerItemAcrossThreads) {
  const int n = 3;
  const fs::PlantParams plant = fs::testing::plant_params(n);
  const fs::Matrix3 inertia = flexspace_example::rigid_inertia(plant, fs::Vector3(0.1, 1.5, -0.5));
  std::vector<fs::BatchItem> items;
  for (int i = 0; i < 4; ++i) {
    items.push_back({plant, fs::testing::computed_torque_config(2), bench(0.4), fs::testing::initial_q(n), zeros(n)});
  }
  items[3].sim.mode = fs::ControlMode::kContinuous;  // refused for a law of the caller's own
  items[3].sim.sensors = fs::SensorConfig();
  items[3].sim.actuators = fs::ActuatorConfig();
  fs::BatchOptions options;
  options.threads = 2;
  options.t_settle = 0.2;
  const auto make = [&](const fs::BatchItem& item) {
    const double wn = 5.0 + 5.0 * static_cast<double>(&item - items.data());
    return PdFeedForward::critically_damped(fs::DesiredTrajectory::paper(), inertia, wn, 30.0);
  };
  const auto results = fs::run_batch(items, options, make);
  ASSERT_EQ(results.size(), 4u);
  for (int i = 0; i < 3; ++i) {
    // Each equals a single run of the same law, stepped here (the metric: max |e| the loop's
    // output holds for t >= t_settle, e measured at the samples).
    const fs::BatchItem& item = items[static_cast<std::size_t>(i)];
    fs::ClosedLoop loop(plant, item.controller, item.sim);
    PdFeedForward law = make(item);
    loop.reset(item.q0, item.qd0, law);
    double late = 0.0;
    while (loop.steps() < loop.total_steps()) {
      ASSERT_EQ(loop.step(law), fs::Status::kOk);
      if (loop.time() >= 0.2 - 1e-12) late = std::max(late, loop.last_output().e.cwiseAbs().maxCoeff());
    }
    const fs::BatchMetrics& m = results[static_cast<std::size_t>(i)];
    EXPECT_EQ(m.status, fs::Status::kOk) << i;
    EXPECT_TRUE(m.error.empty()) << m.error;
    EXPECT_NEAR(m.t_stop, 0.4, 1e-12);
    EXPECT_EQ(m.tracking_error_after.maxCoeff(), late) << i;
    EXPECT_GT(late, 0.0);
  }
  EXPECT_NE(results[3].error.find("mode = sampled"), std::string::npos) << results[3].error;
  // Different bandwidths, different runs: the factory's law was the one used.
  EXPECT_NE(results[0].tracking_error_after.maxCoeff(), results[2].tracking_error_after.maxCoeff());
}

}  // namespace
