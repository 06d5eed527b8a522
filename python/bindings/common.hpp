// Array conversion and checking shared by the binding files. No physics here.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <unordered_set>

#include "flexspace/types.hpp"

namespace flexspace::py_bindings {

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A 1-D float64 array of the given length with finite entries, or ValueError naming `name`.
inline Eigen::Map<const Eigen::VectorXd> checked_vector(const Array& a, const char* name, py::ssize_t size) {
  if (a.ndim() != 1 || a.shape(0) != size) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += std::to_string(a.shape(i)) + (i + 1 < a.ndim() ? ", " : "");
    shape += a.ndim() == 1 ? ",)" : ")";
    throw py::value_error(std::string(name) + " must have shape (" + std::to_string(size) + ",), got " + shape);
  }
  const double* p = a.data();
  for (py::ssize_t i = 0; i < size; ++i) {
    if (!std::isfinite(p[i])) {
      throw py::value_error(std::string(name) + "[" + std::to_string(i) + "] = " + std::to_string(p[i]) +
                            " is not finite");
    }
  }
  return Eigen::Map<const Eigen::VectorXd>(p, size);
}

// A writable, C-contiguous float64 1-D array of the given length (for in-place stepping).
inline Eigen::Map<Eigen::VectorXd> writable_vector(py::array& a, const char* name, py::ssize_t size) {
  if (!py::isinstance<py::array_t<double>>(a) || a.ndim() != 1 || a.shape(0) != size ||
      !(a.flags() & py::array::c_style) || !a.writeable()) {
    throw py::value_error(std::string(name) + " must be a writable, contiguous float64 array of shape (" +
                          std::to_string(size) + ",)");
  }
  return Eigen::Map<Eigen::VectorXd>(static_cast<double*>(a.mutable_data()), size);
}

// Results computed from finite but huge inputs can overflow: refuse them rather than return NaN.
template <typename T>
inline T finite_result(T value, const char* what) {
  bool ok;
  if constexpr (std::is_arithmetic_v<T>) {
    ok = std::isfinite(value);
  } else {
    ok = value.allFinite();
  }
  if (!ok) {
    throw py::value_error(std::string(what) +
                          ": the result overflowed (not finite); the input state is far outside the model's range");
  }
  return value;
}

// Whether two arrays' memory overlaps (the same array, or views of one buffer): an in-place
// output that is also an input would be read after it was partly written.
inline bool overlaps(const py::array& a, const py::array& b) {
  const auto* pa = static_cast<const char*>(a.data());
  const auto* pb = static_cast<const char*>(b.data());
  const auto na = static_cast<std::size_t>(a.nbytes()), nb = static_cast<std::size_t>(b.nbytes());
  return na && nb && pa < pb + nb && pb < pa + na;
}

// Marks an object busy while a call runs on it with the GIL released, so that a second thread
// calling into the same object (whose workspaces are not shared) is refused instead of
// corrupting both calls. The set is only read and written with the GIL held: race-free.
class InUse {
 public:
  InUse(const void* object, const char* what) : object_(object) {
    if (!running().insert(object_).second) refuse(what);
  }
  ~InUse() { running().erase(object_); }
  InUse(const InUse&) = delete;
  InUse& operator=(const InUse&) = delete;

  // For the calls that do not release the GIL but would read or reset what a running call writes.
  static void check_idle(const void* object, const char* what) {
    if (running().count(object)) refuse(what);
  }

 private:
  [[noreturn]] static void refuse(const char* what) {
    throw std::runtime_error(std::string(what) +
                             ": this object is running a call in another thread; use one object per thread "
                             "(its workspaces are its own)");
  }
  static std::unordered_set<const void*>& running() {
    static std::unordered_set<const void*> objects;
    return objects;
  }
  const void* object_;
};

inline void raise_on(Status status, const char* what) {
  if (status != Status::kOk) throw std::runtime_error(std::string(what) + " failed: " + to_string(status));
}

}  // namespace flexspace::py_bindings
