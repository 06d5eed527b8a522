// The sampled-data flight structure's contract: its update rule, the smooth start, the exact
// discretization of the command generator, the period it refuses, the state it keeps on failure.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "flexspace/control/controller.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

TEST(CommandGenerator, ZeroOrderHoldDiscretizationMatchesAFineIntegration) {
  // x' = [[0, 1], [-b, -a]] x + [0; 1] F with F held: integrate one period very finely (RK4,
  // 1e5 steps) from two initial states and a unit F, and compare with Ad, Bd.
  const double a = 1.0, b = 50.0, T = 4e-3;
  Eigen::Matrix2d Ad;
  Eigen::Vector2d Bd;
  fs::discretize_command_generator(a, b, T, Ad, Bd);
  const auto f = [&](const Eigen::Vector2d& x, double F) { return Eigen::Vector2d(x(1), -b * x(0) - a * x(1) + F); };
  const auto flow = [&](Eigen::Vector2d x, double F) {
    const int N = 100000;
    const double h = T / N;
    for (int k = 0; k < N; ++k) {
      const Eigen::Vector2d k1 = f(x, F), k2 = f(x + 0.5 * h * k1, F), k3 = f(x + 0.5 * h * k2, F),
                            k4 = f(x + h * k3, F);
      x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    return x;
  };
  const Eigen::Vector2d e0 = flow(Eigen::Vector2d(1, 0), 0.0), e1 = flow(Eigen::Vector2d(0, 1), 0.0);
  const Eigen::Vector2d g = flow(Eigen::Vector2d::Zero(), 1.0);
  EXPECT_NEAR((Ad.col(0) - e0).norm(), 0.0, 1e-13);
  EXPECT_NEAR((Ad.col(1) - e1).norm(), 0.0, 1e-13);
  EXPECT_NEAR((Bd - g).norm(), 0.0, 1e-15);
}

TEST(StartBlend, StartsAtTheErrorEndsAtZeroWithMatchedDerivatives) {
  const fs::Vector3 e0(0.5, -0.2, 0.1), ed0(0.0, 0.3, -1.0);
  const double tb = 0.8;
  fs::Vector3 d, dd, ddd;
  fs::start_blend_offset(0.0, tb, e0, ed0, d, dd, ddd);
  EXPECT_NEAR((d - e0).norm(), 0.0, 1e-15);
  EXPECT_NEAR((dd - ed0).norm(), 0.0, 1e-15);
  EXPECT_NEAR(ddd.norm(), 0.0, 1e-15);
  fs::start_blend_offset(tb * (1 - 1e-12), tb, e0, ed0, d, dd, ddd);
  EXPECT_LT(d.norm(), 1e-9);
  EXPECT_LT(dd.norm(), 1e-9);
  EXPECT_LT(ddd.norm(), 1e-9);
  // Derivatives are those of the offset: central differences at an interior time.
  const double t = 0.31, h = 1e-6;
  fs::Vector3 dp, ddp, dddp, dm, ddm, dddm;
  fs::start_blend_offset(t + h, tb, e0, ed0, dp, ddp, dddp);
  fs::start_blend_offset(t - h, tb, e0, ed0, dm, ddm, dddm);
  fs::start_blend_offset(t, tb, e0, ed0, d, dd, ddd);
  EXPECT_NEAR(((dp - dm) / (2 * h) - dd).norm(), 0.0, 1e-8);
  EXPECT_NEAR(((ddp - ddm) / (2 * h) - ddd).norm(), 0.0, 1e-6);
}

TEST(ObserverLqr, FirstReferenceIsTheMeasuredStateAndTheBlendEndsOnTheTrajectory) {
  const int n = 2;
  fs::Controller c(fs::testing::observer_lqr_config(n, 1e-3, false), n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput out;
  ASSERT_EQ(c.step(0.0, q, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
  EXPECT_NEAR((out.reference.position - q.head<3>()).norm(), 0.0, 1e-15);
  EXPECT_GT(out.e.norm(), 0.1);  // e is against th_d, which starts 0.55 rad away
  for (int k = 1; k <= 600; ++k) ASSERT_EQ(c.step(1e-3 * k, q, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
  EXPECT_NEAR((out.reference.position - out.desired.position).norm(), 0.0, 1e-15);  // t = 0.6 s > 0.5 s
}

TEST(ObserverLqr, RefusesAnotherPeriodAndKeepsItsStateOnFailure) {
  const int n = 3;
  fs::Controller c(fs::testing::observer_lqr_config(n), n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput out;
  ASSERT_EQ(c.step(0.0, q, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
  std::vector<double> before(c.packed_state_size()), after(c.packed_state_size());
  c.pack_state(before.data());
  EXPECT_EQ(c.step(1e-3, q, qd, fs::Vector3::Zero(), 2e-3, out), fs::Status::kBadPeriod);
  fs::VectorX bad = q;
  bad(1) = std::nan("");
  EXPECT_EQ(c.step(1e-3, bad, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kNonFiniteInput);
  // the law does not read the acceleration estimate, but a NaN there is refused, not ignored
  EXPECT_EQ(c.step(1e-3, q, qd, fs::Vector3(0.0, std::nan(""), 0.0), 1e-3, out), fs::Status::kNonFiniteInput);
  c.pack_state(after.data());
  EXPECT_EQ(before, after);
  EXPECT_EQ(out.tau, fs::Vector3::Zero());
}

TEST(ObserverLqr, PackedStateRoundTripsAndReproducesTheNextTorque) {
  const int n = 2;
  fs::Controller a(fs::testing::observer_lqr_config(n), n), b(fs::testing::observer_lqr_config(n), n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Constant(fs::kNumRigid + n, 0.01);
  fs::ControllerOutput oa, ob;
  for (int k = 0; k < 7; ++k) ASSERT_EQ(a.step(1e-3 * k, q, qd, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kOk);
  std::vector<double> s(a.packed_state_size());
  a.pack_state(s.data());
  b.unpack_state(s.data());
  qd(1) += 0.02;
  ASSERT_EQ(a.step(7e-3, q, qd, fs::Vector3::Zero(), 1e-3, oa), fs::Status::kOk);
  ASSERT_EQ(b.step(7e-3, q, qd, fs::Vector3::Zero(), 1e-3, ob), fs::Status::kOk);
  EXPECT_EQ(oa.tau, ob.tau);
}

TEST(ObserverLqr, ObserverCancelsAConstantModelErrorAtSteadyState) {
  // A rigid-body check of the update rule: measured acceleration = commanded + w (constant).
  // With L = 1 the estimate is w exactly after two samples, so the commanded acceleration
  // a = u - d_hat makes the measured one equal u.
  const int n = 1;
  fs::ControllerConfig cfg = fs::testing::observer_lqr_config(n, 1e-3, false);
  cfg.observer_lqr.observer_gain = 1.0;
  cfg.observer_lqr.prediction = fs::ObserverLqrConfig::Prediction::kCommanded;
  fs::Controller c(cfg, n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  const fs::Vector3 w(0.3, -2.0, 7.0);
  fs::ControllerOutput out;
  fs::Vector3 commanded = fs::Vector3::Zero();
  for (int k = 0; k < 5; ++k) {
    if (k > 0) qd.head<3>() += 1e-3 * (commanded + w);  // the "plant": mean acceleration a + w
    ASSERT_EQ(c.step(1e-3 * k, q, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
    commanded = c.state().acc_prev;
  }
  EXPECT_NEAR((out.f_hat - w).norm(), 0.0, 1e-9);
}

TEST(ObserverLqr, ClosedLoopRefusesContinuousModeAndAnotherPeriod) {
  fs::SimulationConfig sim = fs::testing::short_simulation(10);
  EXPECT_THROW(fs::ClosedLoop(fs::testing::plant_params(2), fs::testing::observer_lqr_config(2), sim),
               std::invalid_argument);
  sim.mode = fs::ControlMode::kSampled;
  sim.control_period = 2e-3;
  EXPECT_THROW(fs::ClosedLoop(fs::testing::plant_params(2), fs::testing::observer_lqr_config(2), sim),
               std::invalid_argument);
}

}  // namespace
