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

// What a cast to float64 would change silently is refused: strings, and arrays (or lists and
// tuples) of complex numbers, booleans, strings or objects. Other objects go to the cast.
inline void refuse_non_real(py::handle obj, const char* name) {
  if (PyUnicode_Check(obj.ptr()) || PyBytes_Check(obj.ptr())) {
    throw py::value_error(std::string(name) + " = " + std::string(py::repr(obj)) +
                          " is invalid: must be a float array");
  }
  if (!(PyList_Check(obj.ptr()) || PyTuple_Check(obj.ptr()) || py::isinstance<py::array>(obj))) return;
  const py::array a = py::module_::import("numpy").attr("asarray")(obj);  // numpy's own error for ragged lists
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u' && kind != 'f') {
    throw py::value_error(std::string(name) + " has dtype " + std::string(py::str(a.dtype())) + " (" +
                          (kind == 'c' ? "complex" : "not real numbers") + "): must be a real float array");
  }
}

// The data of `obj` when it is already what the dynamics read: a 1-D, aligned, C-contiguous,
// native-endian (byte order '=') float64 array of `size` entries, the common case, read with no
// conversion and no copy; else nullptr.
inline const double* float64_vector_data(py::handle obj, py::ssize_t size) {
  const auto& api = py::detail::npy_api::get();
  if (!api.PyArray_Check_(obj.ptr())) return nullptr;
  const auto* a = py::detail::array_proxy(obj.ptr());
  const auto* d = py::detail::array_descriptor_proxy(a->descr);
  using api_flags = py::detail::npy_api;
  constexpr int kContiguousAligned = api_flags::NPY_ARRAY_C_CONTIGUOUS_ | api_flags::NPY_ARRAY_ALIGNED_;
  if (d->type_num != py::detail::npy_api::NPY_DOUBLE_ || d->byteorder != '=' || a->nd != 1 ||
      a->dimensions[0] != size || (a->flags & kContiguousAligned) != kContiguousAligned) {
    return nullptr;
  }
  return reinterpret_cast<const double*>(a->data);
}

// An array argument as the caller passed it (the binding's loader converts nothing): the method
// reads it with `vector_arg`, which checks it at the cost of a few comparisons when it is a
// float64 vector already, and converts (or refuses, naming the argument) anything else.
struct ArrayArg {
  py::handle obj;
};

// `arg` as a C-contiguous float64 array of any shape (refusing what the cast would change).
inline Array float_array(ArrayArg arg, const char* name) {
  refuse_non_real(arg.obj, name);
  Array a = Array::ensure(arg.obj);
  if (!a) {
    throw py::type_error(std::string(name) + " must be a float array, got " +
                         std::string(py::str(py::type::of(arg.obj).attr("__name__"))));
  }
  return a;
}

// `arg` as a 1-D float64 vector of `size` finite entries, or ValueError naming `name`. A
// converted copy, when one was needed, is held by `keep` (which must outlive the result).
inline Eigen::Map<const Eigen::VectorXd> vector_arg(ArrayArg arg, const char* name, py::ssize_t size, Array& keep) {
  if (const double* p = float64_vector_data(arg.obj, size)) {
    for (py::ssize_t i = 0; i < size; ++i) {
      if (!std::isfinite(p[i])) {
        throw py::value_error(std::string(name) + "[" + std::to_string(i) + "] = " + std::to_string(p[i]) +
                              " is not finite");
      }
    }
    return Eigen::Map<const Eigen::VectorXd>(p, size);
  }
  keep = float_array(arg, name);
  return checked_vector(keep, name, size);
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

// A Plant method's result computed from finite but huge inputs (q = 1e154, l2 = 1e300) can
// overflow: refuse it rather than return NaN or inf.
template <typename T>
inline T finite_result(T value, const char* method) {
  if constexpr (std::is_arithmetic_v<T>) {
    if (!std::isfinite(value)) {
      throw py::value_error("Plant." + std::string(method) + " gives " + std::string(py::repr(py::float_(value))) +
                            ": the state or the plant parameters are out of range");
    }
  } else if (!value.allFinite()) {
    throw py::value_error("Plant." + std::string(method) +
                          " gives non-finite values: the state or the plant parameters are outside the range the "
                          "model can evaluate in double precision");
  }
  return value;
}

// Whether two arrays' memory overlaps (the same array, or views of one buffer): an in-place
// output that is also an input would be read after it was partly written.
inline bool overlaps(const void* a, std::size_t na, const void* b, std::size_t nb) {
  const auto* pa = static_cast<const char*>(a);
  const auto* pb = static_cast<const char*>(b);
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

namespace pybind11::detail {

// Loads any object (the method checks it); typed in the stubs as the array it must be.
template <>
struct type_caster<flexspace::py_bindings::ArrayArg> {
  PYBIND11_TYPE_CASTER(flexspace::py_bindings::ArrayArg,
                       const_name("typing.Annotated[numpy.typing.ArrayLike, numpy.float64]"));
  bool load(handle src, bool) {
    value.obj = src;
    return static_cast<bool>(src);
  }
};

}  // namespace pybind11::detail
