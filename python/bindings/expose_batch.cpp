// Thin layer over cpp/include/flexspace/sim/batch.hpp: many closed loops on C++ threads.
#include <pybind11/stl.h>

#include "common.hpp"
#include "stop_on_sigint.hpp"
#include "flexspace/sim/batch.hpp"

#include <string>
#include <utility>

namespace flexspace::py_bindings {

void expose_batch(py::module_& m) {
  m.def(
      "run_batch",
      [](const py::list& items, int threads, double t_settle, double t_late) {
        if (threads < 1) throw py::value_error("threads = " + std::to_string(threads) + " must be >= 1");
        const std::pair<const char*, double> windows[] = {{"t_settle", t_settle}, {"t_late", t_late}};
        for (const auto& [name, value] : windows) {
          if (!(value >= 0.0) || !std::isfinite(value)) {
            throw py::value_error(std::string(name) + " = " + std::string(py::repr(py::float_(value))) +
                                  " must be a finite time >= 0 [s]: the metric windows start there");
          }
        }
        std::vector<BatchItem> batch;
        batch.reserve(items.size());
        for (std::size_t i = 0; i < items.size(); ++i) {
          const auto t = items[i].cast<py::tuple>();
          if (t.size() != 5) {
            throw py::value_error("run_batch: item " + std::to_string(i) +
                                  " must be (PlantParamsCpp, ControllerConfig, SimulationConfig, q0, qd0)");
          }
          BatchItem it;
          it.plant = t[0].cast<PlantParams>();
          it.controller = t[1].cast<ControllerConfig>();
          it.sim = t[2].cast<SimulationConfig>();
          it.q0 = t[3].cast<Eigen::VectorXd>();
          it.qd0 = t[4].cast<Eigen::VectorXd>();
          batch.push_back(std::move(it));
        }
        BatchOptions opt;
        opt.threads = threads;
        opt.t_settle = t_settle;
        opt.t_late = t_late;
        std::vector<BatchMetrics> res;
        {
          const StopOnSigint ctrl_c;  // Ctrl-C: runs not finished get status 'interrupted ...'
          py::gil_scoped_release release;
          res = run_batch(batch, opt);
        }
        const auto n = static_cast<py::ssize_t>(res.size());
        RowMatrix err(n, 3), peak(n, 3), peak_command(n, 3), defl(n, kMaxModes);
        Eigen::VectorXd t_stop(n), energy(n), tip(n), wall(n), saturated(n);
        py::list status;
        for (py::ssize_t i = 0; i < n; ++i) {
          const auto& r = res[static_cast<std::size_t>(i)];
          err.row(i) = r.tracking_error_after.transpose();
          peak.row(i) = r.peak_torque.transpose();
          peak_command.row(i) = r.peak_torque_command.transpose();
          saturated(i) = r.saturated_fraction;
          for (int k = 0; k < kMaxModes; ++k) defl(i, k) = r.deflection_late[static_cast<std::size_t>(k)];
          t_stop(i) = r.t_stop;
          energy(i) = r.energy_used;
          tip(i) = r.tip_deflection_max;
          wall(i) = r.wall_time_s;
          status.append(!r.error.empty() ? "invalid: " + r.error : (r.status == Status::kOk ? "" : to_string(r.status)));
        }
        py::dict out;
        out["status"] = status;
        out["t_stop"] = t_stop;
        out["tracking_error_after"] = err;
        out["peak_torque"] = peak;
        out["peak_torque_command"] = peak_command;
        out["saturated_fraction"] = saturated;
        out["deflection_late"] = defl;
        out["energy_used"] = energy;
        out["tip_deflection_max"] = tip;
        out["wall_time_s"] = wall;
        return out;
      },
      py::arg("items"), py::arg("threads") = 1, py::arg("t_settle") = 4.0, py::arg("t_late") = 7.0,
      "Run closed loops on C++ threads (GIL released). items: list of (PlantParamsCpp, ControllerConfig,\n"
      "SimulationConfig, q0 (n_dof,), qd0 (n_dof,)). Returns a dict of per-run arrays: status (list of str),\n"
      "t_stop (N,) [s], tracking_error_after (N, 3) [rad] (max |e| for t >= t_settle [s]), peak_torque (N, 3)\n"
      "[N m], peak_torque_command (N, 3) [N m] (commanded, before any limit), saturated_fraction (N,) (of the plant\n"
      "steps, with a torque or rate limit active), deflection_late (N, MAX_MODES) [m] (max |eta| for t >= t_late [s]),\n"
      "energy_used (N,) [J].");
}

}  // namespace flexspace::py_bindings
