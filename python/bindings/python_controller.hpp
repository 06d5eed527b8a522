// A Python controller as a law of the sampled-data loop (is_sampled_law in closed_loop.hpp): at
// every sample the loop, running with the GIL released, takes the GIL for one call of the Python
// step(t, measurement) and converts its torque. Whatever goes wrong in that call (an exception, a
// torque that is not 3 finite numbers) is kept as a message and stops the run with
// Status::kControllerError, the rows up to it recorded; a KeyboardInterrupt stops it as a stop
// request does (Status::kInterrupted).
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "common.hpp"
#include "flexspace/sim/closed_loop.hpp"

namespace flexspace::py_bindings {

class PythonController {
 public:
  //! `step` is called as step(t, measurement) with a copy of the Measurement; `reset` (None for
  //! none) at ClosedLoop::reset; `name` opens every message ("PD.step").
  PythonController(py::object step, py::object reset, std::string name)
      : step_(std::move(step)), reset_(std::move(reset)), name_(std::move(name)), exception_(py::none()) {}

  void reset() {
    if (!reset_.is_none()) reset_();
  }

  Status step(const Measurement& m, const Vector3& /*qdd_estimate*/, double /*period*/,
              ControllerOutput& out) noexcept {
    py::gil_scoped_acquire gil;
    try {
      const py::object torque = step_(m.t, py::cast(m, py::return_value_policy::copy));
      return to_torque(torque, m.t, out.tau);
    } catch (py::error_already_set& e) {
      if (e.matches(PyExc_KeyboardInterrupt)) return Status::kInterrupted;
      exception_ = e.value();
      if (e.trace()) PyException_SetTraceback(exception_.ptr(), e.trace().ptr());  // for the user's debugging
      error_ = name_ + " raised " + text(e.type().attr("__name__")) + ": " + text(e.value()) + " at t = " +
               seconds(m.t);
    } catch (const std::exception& e) {  // a C++ error under the call (a cast, an allocation)
      error_ = name_ + " failed at t = " + seconds(m.t) + ": " + e.what();
    }
    return Status::kControllerError;
  }

  //! Why the run stopped when it was this controller ("" otherwise) and the exception it raised.
  const std::string& error() const noexcept { return error_; }
  const py::object& exception() const noexcept { return exception_; }

 private:
  Status to_torque(const py::object& value, double t, Vector3& tau) {
    using Torque = py::array_t<double, py::array::c_style | py::array::forcecast>;
    if (value.is_none()) {  // NumPy would read None as NaN
      error_ = name_ + " returned None at t = " + seconds(t) +
               ": it must return 3 torques [N m] (base, joint 1, joint 2)";
      return Status::kControllerError;
    }
    Torque a = Torque::ensure(value);
    if (!a || a.ndim() != 1 || a.shape(0) != kNumRigid) {
      const std::string got = a ? "an array of shape " + shape(a) : "a " + text(py::type::of(value).attr("__name__"));
      error_ = name_ + " returned " + got + " at t = " + seconds(t) +
               ": it must return 3 torques [N m] (base, joint 1, joint 2), e.g. a numpy array of shape (3,)";
      return Status::kControllerError;
    }
    for (int i = 0; i < kNumRigid; ++i) {
      if (!std::isfinite(a.data()[i])) {
        error_ = name_ + " returned a non-finite torque " + text(py::repr(value)) + " at t = " + seconds(t);
        return Status::kControllerError;
      }
      tau(i) = a.data()[i];
    }
    return Status::kOk;
  }
  static std::string shape(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += std::to_string(a.shape(i)) + (i + 1 < a.ndim() ? ", " : "");
    return s + (a.ndim() == 1 ? ",)" : ")");
  }
  // str(x), or a stand-in when even that raises (the message must not fail).
  static std::string text(const py::handle& x) noexcept {
    try {
      return py::str(x);
    } catch (...) {
      PyErr_Clear();
      return "<unprintable>";
    }
  }
  static std::string seconds(double t) {
    char text[32];
    std::snprintf(text, sizeof text, "%.6g s", t);
    return text;
  }

  py::object step_, reset_;
  std::string name_;
  std::string error_;
  py::object exception_;
};

}  // namespace flexspace::py_bindings
