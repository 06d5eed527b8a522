// The test bench: sensors against hand-computed samples, the actuators against a hand-stepped
// loop, a plant with more modes than the controller's model, and reproducible noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexspace/dynamics/mode_shapes.hpp"
#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"
#include "flexspace/integrators/integrators.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "flexspace/sim/sensors.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

// The clamped-free eigenfunction's curvature in its textbook form, b^2 (cosh bx + cos bx -
// s (sinh bx + sin bx)), s = (cosh bl + cos bl) / (sinh bl + sin bl): accurate where b x is small
// (the gauges below), and written independently of the library's cancellation-free form.
double textbook_curvature(double bl, double l2, double x) {
  const double b = bl / l2, bx = b * x;
  const double s = (std::cosh(bl) + std::cos(bl)) / (std::sinh(bl) + std::sin(bl));
  return b * b * (std::cosh(bx) + std::cos(bx) - s * (std::sinh(bx) + std::sin(bx)));
}

fs::VectorX state(int n, double scale) {
  fs::VectorX v = fs::VectorX::Zero(fs::kNumRigid + n);
  v.head<3>() << 0.3 * scale, 1.1 * scale, -0.7 * scale;
  for (int i = 0; i < n; ++i) v(3 + i) = scale * 1e-2 * (i % 2 == 0 ? 1.0 : -0.5) / (1 + i);
  return v;
}

TEST(Sensors, GaugesMeasureTheCurvatureOfEveryPlantMode) {
  fs::PlantParams p = fs::PlantParams::paper();
  p.n_modes = 6;
  const fs::Model model(p);
  fs::SensorConfig c;
  c.strain_gauges = {0.05, 0.35, 0.65};
  fs::Sensors sensors(model, c, 1e-3);
  const fs::VectorX q = state(6, 1.0), qd = state(6, 0.5);
  fs::Measurement m;
  ASSERT_EQ(sensors.sample(0.0, q, qd, qd, m), fs::Status::kOk);
  ASSERT_EQ(m.curvature.size(), 3);
  for (int j = 0; j < 3; ++j) {
    double expected = 0.0;
    for (int i = 0; i < 6; ++i) expected += textbook_curvature(fs::cantilever_root(i + 1), p.l2, c.strain_gauges[j]) * q(3 + i);
    EXPECT_NEAR(m.curvature(j), expected, 1e-9 * std::abs(expected)) << "gauge " << j;
  }
  // The sixth mode alone moves the gauges: they see modes a 2-mode model does not have.
  fs::VectorX q6 = fs::VectorX::Zero(9);
  q6(8) = 1e-3;
  ASSERT_EQ(sensors.sample(0.0, q6, qd, qd, m), fs::Status::kOk);
  EXPECT_NEAR(m.curvature(1), 1e-3 * textbook_curvature(fs::cantilever_root(6), p.l2, 0.35), 1e-12);
  EXPECT_GT(std::abs(m.curvature(1)), 1e-3);
  // Ideal otherwise: angles, rates and the modal oracle as they are.
  EXPECT_EQ(m.angle, q6.head<3>());
  EXPECT_EQ(m.eta.size(), 6);
  EXPECT_EQ(m.eta(5), 1e-3);
}

TEST(Sensors, EncodersRoundToTheirQuantumAndDifferenceOverThePeriod) {
  const fs::Model model(fs::PlantParams::paper());
  fs::SensorConfig c;
  c.encoder_quantum = fs::Vector3::Constant(6e-6);
  c.rate_source = fs::RateSource::kEncoderDifference;
  c.modal_oracle = false;
  fs::Sensors sensors(model, c, 1e-3);
  fs::VectorX q = fs::VectorX::Zero(5), qd = fs::VectorX::Zero(5);
  q.head<3>() << 0.1, 1.5 + 2.4e-6, 1.5 + 3.1e-6;  // 16666.67, 250000.4 and 250000.52 quanta
  qd.head<3>() << 7.0, 7.0, 7.0;                      // ignored by the encoder difference
  fs::Measurement m;
  ASSERT_EQ(sensors.sample(0.0, q, qd, qd, m), fs::Status::kOk);
  EXPECT_NEAR(m.angle(0), 16667 * 6e-6, 1e-15);
  EXPECT_NEAR(m.angle(1), 1.5, 1e-15);
  EXPECT_NEAR(m.angle(2), 250001 * 6e-6, 1e-15);
  EXPECT_EQ(m.rate, fs::Vector3::Zero()) << "no previous sample: the first difference is 0";
  EXPECT_EQ(m.eta.size(), 0) << "no modal oracle";
  q(0) = 0.1001;  // 16683.33 quanta: 16 quanta in one period
  ASSERT_EQ(sensors.sample(1e-3, q, qd, qd, m), fs::Status::kOk);
  EXPECT_NEAR(m.rate(0), 16 * 6e-6 / 1e-3, 1e-12);
  EXPECT_NEAR(m.rate(1), 0.0, 1e-12);
  sensors.reset();
  ASSERT_EQ(sensors.sample(2e-3, q, qd, qd, m), fs::Status::kOk);
  EXPECT_EQ(m.rate(0), 0.0) << "reset() forgets the previous sample";
}

TEST(Sensors, TipAccelerometerIsTheSecondDerivativeOfTheTipAlongTheNormal) {
  fs::PlantParams p = fs::PlantParams::paper();
  p.n_modes = 3;
  const fs::Model model(p);
  fs::SensorConfig c;
  c.tip_accelerometer = true;
  fs::Sensors sensors(model, c, 1e-3);
  const fs::VectorX q = state(3, 1.0), qd = state(3, 0.8), qdd = state(3, -1.3);
  // d^2/ds^2 of the tip position along q(s) = q + s qd + s^2/2 qdd at s = 0, by a Richardson-
  // extrapolated central difference of the library's own tip position.
  const auto tip = [&](double s) {
    const fs::VectorX qs = q + s * qd + 0.5 * s * s * qdd;
    return fs::body_positions(model, qs).tip;
  };
  const auto second = [&](double h) { return ((tip(h) - 2.0 * tip(0.0) + tip(-h)) / (h * h)).eval(); };
  const fs::Vector2 acc = (4.0 * second(1e-3) - second(2e-3)) / 3.0;
  const double phi2 = q(0) + q(1) + q(2);
  const double along_normal = acc.dot(fs::Vector2(-std::sin(phi2), std::cos(phi2)));
  fs::Measurement m;
  ASSERT_EQ(sensors.sample(0.0, q, qd, qdd, m), fs::Status::kOk);
  EXPECT_TRUE(m.has_tip_acceleration);
  EXPECT_NEAR(m.tip_acceleration, along_normal, 1e-6 * (1.0 + std::abs(along_normal)));
  EXPECT_GT(std::abs(along_normal), 0.1) << "a state where the tip accelerates";
}

TEST(Sensors, SameSeedSameBytesAndTheNoiseHasItsStd) {
  const fs::Model model(fs::PlantParams::paper());
  fs::SensorConfig c;
  c.rate_noise_std = fs::Vector3(1e-4, 2e-4, 3e-4);
  c.angle_noise_std = fs::Vector3::Constant(1e-5);
  c.strain_gauges = {0.1, 0.5};
  c.strain_noise_std = 2e-4;
  c.seed = 42;
  const auto samples = [&](std::uint64_t seed) {
    fs::SensorConfig cs = c;
    cs.seed = seed;
    fs::Sensors s(model, cs, 1e-3);
    std::vector<double> out;
    fs::VectorX q = state(2, 1.0), qd = state(2, 0.1);
    fs::Measurement m;
    for (int k = 0; k < 4000; ++k) {
      EXPECT_EQ(s.sample(1e-3 * k, q, qd, qd, m), fs::Status::kOk);
      for (int i = 0; i < 3; ++i) out.push_back(m.rate(i) - qd(i));
      out.push_back(m.angle(0) - q(0));
      out.push_back(m.curvature(1));
    }
    return out;
  };
  const std::vector<double> a = samples(42), b = samples(42), other = samples(43);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0) << "same seed, different bytes";
  EXPECT_NE(std::memcmp(a.data(), other.data(), a.size() * sizeof(double)), 0);
  for (int i = 0; i < 3; ++i) {
    double sum2 = 0.0;
    for (int k = 0; k < 4000; ++k) sum2 += a[5 * k + i] * a[5 * k + i];
    EXPECT_NEAR(std::sqrt(sum2 / 4000), c.rate_noise_std(i), 0.06 * c.rate_noise_std(i)) << "axis " << i;
  }
}

TEST(Sensors, BadConfigurationsAreRefusedByName) {
  const fs::Model model(fs::PlantParams::paper());
  fs::SensorConfig c;
  c.strain_gauges = {0.2, 1.5};
  try {
    fs::Sensors s(model, c, 1e-3);
    FAIL() << "a gauge beyond the link was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("strain_gauges[1] = 1.5"), std::string::npos) << e.what();
  }
  c = fs::SensorConfig();
  c.rate_noise_std(2) = -1.0;
  EXPECT_THROW(fs::Sensors(model, c, 1e-3), std::invalid_argument);
  c = fs::SensorConfig();
  c.strain_gauges.assign(fs::kMaxStrainGauges + 1, 0.5);
  EXPECT_THROW(fs::Sensors(model, c, 1e-3), std::invalid_argument);
}

// The sampled observer-LQR loop of the tests' scenarios with the given drives.
fs::SimulationConfig sampled(int steps, const fs::ActuatorConfig& a) {
  fs::SimulationConfig sim = fs::testing::short_simulation(steps, 2.5e-4);
  sim.mode = fs::ControlMode::kSampled;
  sim.control_period = 1e-3;
  sim.actuators = a;
  return sim;
}

TEST(Actuators, DelayRateLimitAndLagFollowAHandSteppedDrive) {
  fs::ActuatorConfig a;
  a.torque_limit = fs::Vector3(50.0, 3.0, 2.0);
  a.torque_rate_limit = fs::Vector3(1e4, 200.0, 1e3);
  a.bandwidth = fs::Vector3(std::numeric_limits<double>::infinity(), 300.0, 100.0);
  a.delay = fs::Vector3(0.0, 1e-3, 5e-4);  // none, one period, half a period
  const int steps = 2000;
  const double dt = 2.5e-4;
  fs::ClosedLoop loop(fs::testing::plant_params(2), fs::testing::observer_lqr_config(2), sampled(steps, a));
  const fs::VectorX q0 = fs::testing::initial_q(2), qd0 = fs::VectorX::Zero(5);
  loop.reset(q0, qd0);
  ASSERT_EQ(loop.run().status, fs::Status::kOk);
  const fs::SimulationRecord& r = loop.record();
  ASSERT_EQ(r.rows, steps + 1);
  // The drive stepped by hand from the recorded commands.
  const int delay[3] = {0, 4, 2};
  fs::Vector3 tau = fs::Vector3::Zero();
  int limited = 0;
  for (int j = 0; j < steps; ++j) {
    for (int i = 0; i < 3; ++i) {
      double c = j >= delay[i] ? r.tau_command[3 * (j - delay[i]) + i] : 0.0;
      c = std::max(-a.torque_limit(i), std::min(a.torque_limit(i), c));
      const double target = i == 0 ? c : tau(i) + (1.0 - std::exp(-a.bandwidth(i) * dt)) * (c - tau(i));
      const double step = a.torque_rate_limit(i) * dt;
      tau(i) = std::max(tau(i) - step, std::min(tau(i) + step, target));
      EXPECT_NEAR(r.tau[3 * j + i], tau(i), 1e-12 * (1.0 + std::abs(tau(i)))) << "row " << j << ", axis " << i;
    }
    if (std::abs(r.tau_command[3 * j + 1]) > 3.0) ++limited;
  }
  EXPECT_GT(limited, 0) << "the 3 N m limit was never reached: the test would not see it";
  EXPECT_GT(loop.saturated_steps(), 0);
  EXPECT_EQ(r.tau[1], 0.0) << "nothing acts before the first command arrives";
  // The plant got exactly the recorded torque: a plant stepped by hand with it is the same.
  const fs::Model model(fs::testing::plant_params(2));
  fs::Data data(model);
  fs::IntegratorWorkspace ws(model);
  fs::VectorX q = q0, qd = qd0;
  for (int j = 0; j < steps; ++j) {
    ASSERT_EQ(fs::integrator_step(model, data, ws, fs::Integrator::kRK4, q, qd,
                                  Eigen::Map<const fs::Vector3>(&r.tau[3 * j]), dt),
              fs::Status::kOk);
  }
  for (int i = 0; i < 5; ++i) EXPECT_EQ(q(i), r.q[5 * steps + i]) << i;
}

TEST(Actuators, PassThroughChangesNothingAndAPeriodDelayShiftsByOnePeriod) {
  const int steps = 400;
  fs::ClosedLoop plain(fs::testing::plant_params(2), fs::testing::observer_lqr_config(2),
                       sampled(steps, fs::ActuatorConfig()));
  fs::ActuatorConfig a;
  a.delay = fs::Vector3::Constant(1e-3);
  fs::ClosedLoop late(fs::testing::plant_params(2), fs::testing::observer_lqr_config(2), sampled(steps, a));
  for (fs::ClosedLoop* loop : {&plain, &late}) {
    loop->reset(fs::testing::initial_q(2), fs::VectorX::Zero(5));
    ASSERT_EQ(loop->run().status, fs::Status::kOk);
  }
  const fs::SimulationRecord& p = plain.record();
  const fs::SimulationRecord& l = late.record();
  for (int j = 0; j < steps; ++j) {
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(p.tau[3 * j + i], p.tau_command[3 * j + i]);  // no limit: the command itself
      EXPECT_EQ(l.tau[3 * j + i], j >= 4 ? l.tau_command[3 * (j - 4) + i] : 0.0) << j;
    }
  }
  EXPECT_EQ(plain.saturated_steps(), 0);
}

TEST(Actuators, ADelayOffThePlantStepGridIsRefusedByName) {
  fs::ActuatorConfig a;
  a.delay(2) = 3e-4;  // dt = 2.5e-4
  try {
    fs::ClosedLoop loop(fs::testing::plant_params(2), fs::testing::observer_lqr_config(2), sampled(100, a));
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("actuators.delay[2] = 0.0003 s is not a multiple of the plant step dt = 0.00025"),
              std::string::npos)
        << what;
  }
  fs::SimulationConfig continuous = fs::testing::short_simulation(10);
  continuous.actuators.torque_limit(0) = 5.0;
  EXPECT_THROW(fs::ClosedLoop(fs::testing::plant_params(2), fs::testing::hybrid_rbf_config(2), continuous),
               std::invalid_argument);
}

TEST(PlantAndModel, AModelWithFewerModesRunsAndOneWithMoreIsRefusedNamingBoth) {
  // A 6-mode plant under a controller designed on 2 modes: it is given the first two.
  fs::SimulationConfig sim = sampled(400, fs::ActuatorConfig());
  fs::ClosedLoop loop(fs::testing::plant_params(6), fs::testing::observer_lqr_config(2), sim);
  EXPECT_EQ(loop.plant_modes(), 6);
  EXPECT_EQ(loop.model_modes(), 2);
  loop.reset(fs::testing::initial_q(6), fs::VectorX::Zero(9));
  EXPECT_EQ(loop.run().status, fs::Status::kOk);
  EXPECT_EQ(loop.last_measurement().eta.size(), 6);
  try {
    fs::ClosedLoop bad(fs::testing::plant_params(2), fs::testing::observer_lqr_config(4), sim);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("model has n_modes = 4 but the plant only n_modes = 2"), std::string::npos) << what;
  }
}

TEST(ControllerMeasurement, TheOracleGivesTheStateStepAndNoOracleGivesZeroModes) {
  const int n = 2;
  fs::Controller a(fs::testing::observer_lqr_config(n), n), b(fs::testing::observer_lqr_config(n), n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(5);
  q(3) = 1e-3;
  qd(4) = -2e-2;
  fs::Measurement m;
  m.angle = q.head<3>();
  m.rate = qd.head<3>();
  m.eta = q.tail(n);
  m.eta_rate = qd.tail(n);
  fs::ControllerOutput oa, ob;
  for (int k = 0; k < 5; ++k) {
    m.t = 1e-3 * k;
    ASSERT_EQ(a.step(m, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kOk);
    ASSERT_EQ(b.step(m.t, q, qd, fs::Vector3::Zero(), 1e-3, ob), fs::Status::kOk);
    EXPECT_EQ(oa.tau, ob.tau);
  }
  // Without the oracle the law sees eta = eta' = 0.
  fs::Controller c(fs::testing::observer_lqr_config(n), n), d(fs::testing::observer_lqr_config(n), n);
  m.eta.resize(0);
  m.eta_rate.resize(0);
  fs::VectorX q0 = q, qd0 = qd;
  q0.tail(n).setZero();
  qd0.tail(n).setZero();
  m.t = 0.0;
  ASSERT_EQ(c.step(m, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kOk);
  ASSERT_EQ(d.step(0.0, q0, qd0, fs::Vector3::Zero(), 1e-3, ob), fs::Status::kOk);
  EXPECT_EQ(oa.tau, ob.tau);
  // A modal vector shorter than the model's is a size error, not a silent zero.
  m.eta = fs::ModalVector::Zero(1);
  EXPECT_EQ(c.step(m, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kBadSize);
}

TEST(BenchDeterminism, NoisySensorsAndDrivesGiveTheSameBytesForTheSameSeed) {
  fs::ActuatorConfig a;
  a.torque_limit = fs::Vector3::Constant(30.0);
  a.torque_rate_limit = fs::Vector3::Constant(1e4);
  a.delay = fs::Vector3::Constant(1e-3);
  fs::SimulationConfig sim = sampled(800, a);
  sim.sensors.encoder_quantum = fs::Vector3::Constant(6e-6);
  sim.sensors.rate_noise_std = fs::Vector3::Constant(1e-4);
  sim.sensors.strain_gauges = {0.05, 0.35, 0.65};
  sim.sensors.strain_noise_std = 2e-4;
  sim.sensors.tip_accelerometer = true;
  sim.sensors.tip_acceleration_noise_std = 1e-2;
  const auto run = [&](std::uint64_t seed) {
    fs::SimulationConfig s = sim;
    s.sensors.seed = seed;
    fs::ClosedLoop loop(fs::testing::plant_params(4), fs::testing::observer_lqr_config(2), s);
    loop.reset(fs::testing::initial_q(4), fs::VectorX::Zero(7));
    EXPECT_EQ(loop.run().status, fs::Status::kOk);
    return loop.record().q;
  };
  const std::vector<double> a1 = run(7), a2 = run(7), b = run(8);
  ASSERT_EQ(a1.size(), a2.size());
  EXPECT_EQ(std::memcmp(a1.data(), a2.data(), a1.size() * sizeof(double)), 0);
  EXPECT_NE(std::memcmp(a1.data(), b.data(), a1.size() * sizeof(double)), 0) << "the noise reached nothing";
}

}  // namespace
