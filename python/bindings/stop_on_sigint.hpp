// Ctrl-C during a long C++ loop that runs with the GIL released: Python's own SIGINT handler only
// sets a flag that the interpreter checks between bytecodes, so the loop would never see it. While
// a StopOnSigint is alive (on the main thread), SIGINT calls flexspace::request_stop() instead;
// the loop stops at its next poll with Status::kInterrupted and keeps its rows. The previous
// handler is restored afterwards; a second Ctrl-C during the same run goes to it (the default
// KeyboardInterrupt), so a loop that does not poll can still be interrupted.
#pragma once

#include <csignal>

#include <pybind11/pybind11.h>

#include "flexspace/sim/stop.hpp"

namespace flexspace::py_bindings {

class StopOnSigint {
 public:
  StopOnSigint() {
    clear_stop_request();
    namespace py = pybind11;
    const py::module_ threading = py::module_::import("threading");
    if (!threading.attr("current_thread")().is(threading.attr("main_thread")())) return;  // signals go to main
    struct sigaction action {};
    action.sa_handler = &StopOnSigint::handle;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;  // a second Ctrl-C reaches the default handler
    installed_ = sigaction(SIGINT, &action, &previous_) == 0;
  }
  ~StopOnSigint() {
    if (installed_) sigaction(SIGINT, &previous_, nullptr);
    clear_stop_request();
  }
  StopOnSigint(const StopOnSigint&) = delete;
  StopOnSigint& operator=(const StopOnSigint&) = delete;

 private:
  static void handle(int) { request_stop(); }
  struct sigaction previous_ {};
  bool installed_ = false;
};

}  // namespace flexspace::py_bindings
