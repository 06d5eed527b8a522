#include "common.hpp"

namespace flexspace::py_bindings {
void expose_dynamics(py::module_& m);
void expose_control(py::module_& m);
void expose_batch(py::module_& m);
}

PYBIND11_MODULE(_core, m) {
  m.doc() = "flexspace C++ core (Eigen): dynamics, integrators, controllers, closed-loop simulation";
  m.attr("MAX_MODES") = flexspace::kMaxModes;
  flexspace::py_bindings::expose_dynamics(m);
  flexspace::py_bindings::expose_control(m);
  flexspace::py_bindings::expose_batch(m);
}
