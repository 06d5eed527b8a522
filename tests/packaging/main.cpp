// Consumer of the installed flexspace package: builds the paper's plant, evaluates the mass
// matrix, takes one forward-dynamics step and one RK4 step, then one controller step from a
// configuration file written and read back by the library; exits non-zero if anything is off.
#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

#include <Eigen/Cholesky>

#include <flexspace/control/config_io.hpp>
#include <flexspace/control/controller.hpp>
#include <flexspace/dynamics/dynamics.hpp>
#include <flexspace/integrators/integrators.hpp>

int main() {
  using namespace flexspace;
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
    s = controller.step(1e-3, q, qd, qdd, 1e-3, out);
    if (s != Status::kOk || !out.tau.allFinite() || loaded.kp != config.kp) {
      std::fprintf(stderr, "controller step: %s\n", to_string(s));
      return 1;
    }
    std::printf("flexspace consumer: controller %s -> tau = (%.6g, %.6g, %.6g)\n",
                summarize_controller_config(loaded).c_str(), out.tau(0), out.tau(1), out.tau(2));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "controller: %s\n", e.what());
    return 1;
  }
  return 0;
}
