// The controller layer's hot path is noexcept (checked at compile time) and reports failure
// through Status, leaving its state untouched.
#include <gtest/gtest.h>

#include <limits>
#include <utility>

#include "flexspace/sim/closed_loop.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

static_assert(noexcept(std::declval<fs::ClosedLoop&>().step()));
static_assert(noexcept(std::declval<fs::ClosedLoop&>().run()));
static_assert(noexcept(std::declval<fs::Controller&>().step(
    0.0, std::declval<const fs::ConstVectorRef&>(), std::declval<const fs::ConstVectorRef&>(),
    std::declval<const fs::Vector3&>(), 1e-3, std::declval<fs::ControllerOutput&>())));
static_assert(noexcept(std::declval<fs::Controller&>().evaluate(
    0.0, std::declval<const fs::ConstVectorRef&>(), std::declval<const fs::ConstVectorRef&>(),
    std::declval<const fs::Vector3&>(), std::declval<const fs::ControllerState&>(),
    std::declval<fs::ControllerOutput&>(), std::declval<fs::ControllerState&>())));
static_assert(noexcept(std::declval<fs::Controller&>().reset()));
static_assert(noexcept(std::declval<fs::NominalModel&>().evaluate(std::declval<const fs::ConstVectorRef&>(),
                                                                  std::declval<const fs::ConstVectorRef&>())));
static_assert(noexcept(std::declval<fs::RbfNetwork&>().compute_activations(std::declval<const fs::RbfInput&>())));
static_assert(noexcept(std::declval<const fs::RbfNetwork&>().output(std::declval<const fs::RbfWeights&>())));
static_assert(noexcept(std::declval<const fs::RbfNetwork&>().weight_derivative(
    std::declval<const fs::TrackingState&>(), std::declval<const fs::RbfWeights&>(), std::declval<fs::RbfWeights&>())));
static_assert(noexcept(std::declval<const fs::DesiredTrajectory&>().evaluate(0.0, std::declval<fs::TrajectorySample&>())));

TEST(ControllerContract, BadMeasurementsAreReportedAndLeaveTheStateUnchanged) {
  const int n = 2;
  fs::Controller c(fs::testing::hybrid_rbf_config(n), n);
  fs::VectorX q = fs::testing::initial_q(n), qd = fs::VectorX::Zero(fs::kNumRigid + n);
  fs::ControllerOutput out;
  ASSERT_EQ(c.step(0.0, q, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
  const fs::ControllerState before = c.state();

  fs::VectorX bad = q;
  bad(4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(c.step(1e-3, bad, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kNonFiniteInput);
  EXPECT_EQ(out.tau, fs::Vector3::Zero());
  const fs::VectorX longer = fs::VectorX::Zero(fs::kNumRigid + n + 1);
  EXPECT_EQ(c.step(1e-3, longer, longer, fs::Vector3::Zero(), 1e-3, out), fs::Status::kBadSize);
  EXPECT_EQ(c.step(1e-3, q, qd, fs::Vector3(0.0, std::numeric_limits<double>::infinity(), 0.0), 1e-3, out),
            fs::Status::kNonFiniteInput);

  EXPECT_EQ(c.state().W, before.W);
  EXPECT_EQ(c.state().eh, before.eh);
  EXPECT_EQ(c.state().ehd, before.ehd);
  EXPECT_EQ(c.step(1e-3, q, qd, fs::Vector3::Zero(), 1e-3, out), fs::Status::kOk);
}

}  // namespace
