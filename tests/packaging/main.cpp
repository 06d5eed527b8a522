// Consumer of the installed flexspace package, through the umbrella header: checks the version
// header against the CMake package's version, builds the paper's plant, evaluates the mass
// matrix, takes one forward-dynamics step and one RK4 step, then closes the loop for 0.1 s:
// a controller configured from a file written and read back by the library, around a
// flexspace::Plant (the simulated plant in three lines). Exits non-zero if anything is off.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include <Eigen/Cholesky>

#include <flexspace/flexspace.hpp>

int main() {
  using namespace flexspace;
  if (std::string(FLEXSPACE_VERSION_STRING) != FLEXSPACE_EXPECTED_VERSION || kVersionMajor != FLEXSPACE_VERSION_MAJOR) {
    std::fprintf(stderr, "version header says %s, the CMake package %s\n", FLEXSPACE_VERSION_STRING,
                 FLEXSPACE_EXPECTED_VERSION);
    return 1;
  }
  const Model model(PlantParams::paper());
  Data data(model);
  IntegratorWorkspace ws(model);
  const int nd = model.n_dof();

  VectorX q = VectorX::Zero(nd), qd = VectorX::Zero(nd);
  q.head<3>() << 0.1, 1.5, -0.5;
  const Vector3 tau(0.0, 0.1, -0.05);

  const MatrixX& D = mass_matrix(model, data, q);
  const double D00 = D(0, 0);
  const double asym = (D - D.transpose()).norm();
  if (D.rows() != nd || !(asym < 1e-12) || data.mass_matrix.llt().info() != Eigen::Success) {
    std::fprintf(stderr, "mass matrix check failed (asym %g)\n", asym);
    return 1;
  }
  Status s = forward_dynamics(model, data, q, qd, tau);
  if (s != Status::kOk) {
    std::fprintf(stderr, "forward_dynamics: %s\n", to_string(s));
    return 1;
  }
  const Vector3 qdd = data.acceleration.head<3>();
  s = integrator_step(model, data, ws, Integrator::kRK4, q, qd, tau, 1e-3);
  if (s != Status::kOk || !q.allFinite()) {
    std::fprintf(stderr, "integrator_step: %s\n", to_string(s));
    return 1;
  }
  std::printf("flexspace consumer: n_dof = %d, D(0,0) = %.6f, qdd_rigid = (%.6g, %.6g, %.6g), "
              "q1 after 1 ms = %.9f\n",
              nd, D00, qdd(0), qdd(1), qdd(2), q(1));

  // The controller on measured (q, qd) only, configured from a file.
  try {
    ControllerConfig config;  // computed torque on the paper's nominal model
    config.kp = Vector3(1.0, 2.0, 2.0);
    const std::string path = "flexspace_consumer_controller.cfg";
    save_controller_config(config, path);
    const ControllerConfig loaded = load_controller_config(path);
    Controller controller(loaded, model.n_modes());
    ControllerOutput out;

    Plant plant(PlantParams::paper());  // the simulated plant: three lines
    s = plant.set_state(q, qd);
    for (int k = 0; k < 100 && s == Status::kOk; ++k) {
      s = controller.step(plant.time(), plant.q(), plant.qd(), qdd, 1e-3, out);
      if (s == Status::kOk) s = plant.step(out.tau, 1e-3);
    }
    if (s != Status::kOk || !out.tau.allFinite() || loaded.kp != config.kp || !(plant.time() > 0.0999)) {
      std::fprintf(stderr, "closed loop: %s at t = %g\n", to_string(s), plant.time());
      return 1;
    }
    std::printf("flexspace %s consumer: controller %s, t = %.3f s -> tau = (%.6g, %.6g, %.6g), th = (%.6g, %.6g, %.6g)\n",
                kVersionString, summarize_controller_config(loaded).c_str(), plant.time(), out.tau(0), out.tau(1),
                out.tau(2), plant.q()(0), plant.q()(1), plant.q()(2));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "controller: %s\n", e.what());
    return 1;
  }
  return 0;
}
