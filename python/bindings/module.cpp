#include "common.hpp"
#include "flexspace/control/measurement.hpp"

namespace flexspace::py_bindings {
void expose_dynamics(py::module_& m);
void expose_control(py::module_& m);
void expose_batch(py::module_& m);
}

PYBIND11_MODULE(_core, m) {
  m.doc() = "flexspace C++ core (Eigen): dynamics, integrators, controllers, closed-loop simulation";
  m.attr("MAX_MODES") = flexspace::kMaxModes;
  m.attr("MAX_STRAIN_GAUGES") = flexspace::kMaxStrainGauges;
  // The Eigen compiled in, from its own headers (what `flexspace --version` reports), and where the
  // build took it from: "system <include dir>" or "PyPI cmeel-eigen".
  m.attr("eigen_version") = std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  m.attr("eigen_source") = FLEXSPACE_EIGEN_SOURCE;
  flexspace::py_bindings::expose_dynamics(m);
  flexspace::py_bindings::expose_control(m);
  flexspace::py_bindings::expose_batch(m);
}
