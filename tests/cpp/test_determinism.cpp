// Determinism: the same inputs give bit-identical trajectories, run to run and object to object.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "flexspace/sim/closed_loop.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void expect_identical(const fs::SimulationRecord& a, const fs::SimulationRecord& b) {
  ASSERT_EQ(a.rows, b.rows);
  EXPECT_TRUE(same_bits(a.t, b.t));
  EXPECT_TRUE(same_bits(a.q, b.q));
  EXPECT_TRUE(same_bits(a.qd, b.qd));
  EXPECT_TRUE(same_bits(a.tau, b.tau));
  EXPECT_TRUE(same_bits(a.th_d, b.th_d));
  EXPECT_TRUE(same_bits(a.th_h, b.th_h));
  EXPECT_TRUE(same_bits(a.e, b.e));
  EXPECT_TRUE(same_bits(a.f_hat, b.f_hat));
  EXPECT_TRUE(same_bits(a.F, b.F));
  EXPECT_TRUE(same_bits(a.weight_norm, b.weight_norm));
}

class Determinism : public ::testing::TestWithParam<fs::ControlMode> {};

TEST_P(Determinism, TwoIdenticalRunsAreBitIdentical) {
  for (const int n : {2, 6}) {
   // generalized-alpha keeps a history (its algorithmic acceleration, its Newton matrix) that
   // reset() must clear for the rerun below to repeat bit for bit.
   for (const fs::Integrator integrator : {fs::Integrator::kRK4, fs::Integrator::kGeneralizedAlpha}) {
    fs::SimulationConfig sim = fs::testing::short_simulation(3000);
    sim.mode = GetParam();
    sim.integrator = integrator;
    if (sim.mode == fs::ControlMode::kSampled) {
      sim.dt = 5e-4;
      sim.control_period = 1e-3;
      sim.acceleration_source = fs::AccelerationSource::kFiniteDifference;
    }
    const fs::ControllerConfig cfg = fs::testing::hybrid_rbf_config(n);
    const fs::VectorX q0 = fs::testing::initial_q(n), qd0 = fs::VectorX::Zero(fs::kNumRigid + n);

    fs::ClosedLoop a(fs::testing::plant_params(n), cfg, sim);
    a.reset(q0, qd0);
    const fs::RunResult ra = a.run();
    fs::ClosedLoop b(fs::testing::plant_params(n), cfg, sim);
    b.reset(q0, qd0);
    const fs::RunResult rb = b.run();

    ASSERT_EQ(ra.status, fs::Status::kOk) << fs::to_string(ra.status);
    ASSERT_EQ(rb.status, fs::Status::kOk);
    EXPECT_EQ(ra.steps_completed, rb.steps_completed);
    EXPECT_GT(a.record().rows, 1000);
    expect_identical(a.record(), b.record());

    // The same object, reset and run again.
    const fs::SimulationRecord first = a.record();
    a.reset(q0, qd0);
    a.run();
    expect_identical(first, a.record());
   }
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, Determinism,
                         ::testing::Values(fs::ControlMode::kContinuous, fs::ControlMode::kSampled),
                         [](const auto& info) {
                           return info.param == fs::ControlMode::kContinuous ? "continuous" : "sampled";
                         });

TEST(Determinism, ControllerStepSequenceIsBitIdentical) {
  const int n = 3;
  const fs::ControllerConfig cfg = fs::testing::hybrid_rbf_config(n);
  fs::Controller c1(cfg, n), c2(cfg, n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput o1, o2;
  for (int k = 0; k < 2000; ++k) {
    const double t = 1e-3 * k;
    q(2) = -0.5 + 0.2 * std::sin(3.0 * t);
    qd(2) = 0.6 * std::cos(3.0 * t);
    ASSERT_EQ(c1.step(t, q, qd, fs::Vector3::Zero(), 1e-3, o1), fs::Status::kOk);
    ASSERT_EQ(c2.step(t, q, qd, fs::Vector3::Zero(), 1e-3, o2), fs::Status::kOk);
    ASSERT_EQ(std::memcmp(o1.tau.data(), o2.tau.data(), sizeof(double) * 3), 0) << "step " << k;
  }
  EXPECT_EQ(std::memcmp(c1.state().W.data(), c2.state().W.data(), sizeof(double) * c1.state().W.size()), 0);
}

}  // namespace
