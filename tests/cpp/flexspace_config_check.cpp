// flexspace_config_check FILE: loads a controller configuration file (the C++ reader a flight
// build uses), builds the Controller, steps it once at the paper's initial state at the file's
// own control period (observer_lqr.period; 1 ms for the paper's structure) and prints
//   ok <summary> tau0=(...)
// Exit status 0 when the file loads, 1 with the reader's message on stderr otherwise.
// flexspace_config_check FILE OUT also writes the loaded configuration to OUT with the C++
// writer (so the Python tests can check the C++ writer's checksum and numbers).
#include <cstdio>
#include <exception>

#include "flexspace/control/config_io.hpp"

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) {
    std::fprintf(stderr, "usage: %s CONFIG_FILE [OUT]\n", argv[0]);
    return 2;
  }
  try {
    using namespace flexspace;
    const ControllerConfig cfg = load_controller_config(argv[1]);
    if (argc == 3) save_controller_config(cfg, argv[2]);
    const int n = cfg.nominal.params.n_modes;
    Controller controller(cfg, n);
    VectorX q = VectorX::Zero(kNumRigid + n), qd = VectorX::Zero(kNumRigid + n);
    q.head<3>() << 0.1, 1.5, -0.5;
    ControllerOutput out;
    const double period = cfg.structure == ControlStructure::kObserverLqr ? cfg.observer_lqr.period : 1e-3;
    const Status s = controller.step(0.0, q, qd, Vector3::Zero(), period, out);
    if (s != Status::kOk && !is_monitor_status(s)) {
      std::fprintf(stderr, "%s: controller step failed: %s\n", argv[1], to_string(s));
      return 1;
    }
    std::printf("ok %s tau0=(%.17g,%.17g,%.17g)\n", summarize_controller_config(cfg).c_str(), out.tau(0),
                out.tau(1), out.tau(2));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
