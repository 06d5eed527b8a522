// flexspace::Plant, the convenience type that owns Model, Data, integrator workspace and state:
// same numbers as the explicit Model/Data/integrator_step path, a noexcept step, clear statuses
// for bad input, and the umbrella and version headers usable on their own.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

#include "flexspace/flexspace.hpp"

namespace fs = flexspace;

static_assert(noexcept(std::declval<fs::Plant&>().step(std::declval<const fs::Vector3&>(), 1e-3)));
static_assert(noexcept(std::declval<fs::Plant&>().set_state(std::declval<const fs::ConstVectorRef&>(),
                                                           std::declval<const fs::ConstVectorRef&>())));

TEST(SimPlant, StepsExactlyLikeTheExplicitPath) {
  for (const fs::Integrator method : {fs::Integrator::kRK4, fs::Integrator::kSemiImplicitEuler}) {
    fs::PlantParams params = fs::PlantParams::paper();
    params.n_modes = 3;
    fs::Plant plant(params, method);
    const fs::Model model(params);
    fs::Data data(model);
    fs::IntegratorWorkspace ws(model);
    fs::VectorX q = fs::VectorX::Zero(model.n_dof()), qd = fs::VectorX::Zero(model.n_dof());
    q.head<3>() << 0.1, 1.5, -0.5;
    qd(1) = 0.3;
    ASSERT_EQ(plant.set_state(q, qd), fs::Status::kOk);
    for (int k = 0; k < 200; ++k) {
      const fs::Vector3 tau(0.0, 0.2, -0.01 * k);
      ASSERT_EQ(plant.step(tau, 5e-4), fs::Status::kOk);
      ASSERT_EQ(fs::integrator_step(model, data, ws, method, q, qd, tau, 5e-4), fs::Status::kOk);
    }
    EXPECT_EQ(plant.q(), q);  // bitwise: the same code on the same numbers
    EXPECT_EQ(plant.qd(), qd);
    // t is the running sum of the steps: 200 additions, each rounded by at most half an ulp.
    EXPECT_NEAR(plant.time(), 200 * 5e-4, 200 * 0.1 * std::numeric_limits<double>::epsilon());
    EXPECT_EQ(plant.integrator(), method);
  }
}

TEST(SimPlant, RefusesBadInputAndKeepsItsState) {
  fs::Plant plant(fs::PlantParams::paper());
  const fs::VectorX before = plant.q();
  EXPECT_EQ(plant.set_state(fs::VectorX::Zero(3), fs::VectorX::Zero(5)), fs::Status::kBadSize);
  fs::VectorX bad = fs::VectorX::Zero(5);
  bad(4) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(plant.set_state(bad, fs::VectorX::Zero(5)), fs::Status::kNonFiniteInput);
  EXPECT_EQ(plant.step(fs::Vector3(std::numeric_limits<double>::infinity(), 0, 0), 1e-3), fs::Status::kNonFiniteInput);
  EXPECT_EQ(plant.step(fs::Vector3::Zero(), -1e-3), fs::Status::kNonFiniteInput);
  EXPECT_EQ(plant.q(), before);
  EXPECT_EQ(plant.time(), 0.0);
}

TEST(SimPlant, InvalidParametersThrowNamingTheField) {
  fs::PlantParams params = fs::PlantParams::paper();
  params.EI = -1.0;
  try {
    fs::Plant plant(params);
    FAIL() << "constructed with EI < 0";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("EI"), std::string::npos) << e.what();
  }
}

TEST(SimPlant, VersionHeaderIsTheProjectVersion) {
  EXPECT_STREQ(fs::kVersionString, FLEXSPACE_PROJECT_VERSION);
  EXPECT_EQ(FLEXSPACE_VERSION, 10000 * fs::kVersionMajor + 100 * fs::kVersionMinor + fs::kVersionPatch);
}
