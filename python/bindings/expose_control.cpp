// Thin layer over cpp/include/flexspace/control and sim: array conversion and string enums only.
#include <pybind11/stl.h>

#include <array>
#include <functional>
#include <memory>
#include <sstream>

#include "common.hpp"
#include "flexspace/control/config_io.hpp"
#include "python_controller.hpp"
#include "stop_on_sigint.hpp"
#include "flexspace/control/controller.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "flexspace/sim/sensors.hpp"

namespace flexspace::py_bindings {

namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

std::string shape_text(const Array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += std::to_string(a.shape(i)) + (i + 1 < a.ndim() ? ", " : "");
  return s + (a.ndim() == 1 ? ",)" : ")");
}

void check_finite_array(const Array& a, const char* name) {
  const double* p = a.data();
  for (py::ssize_t k = 0; k < a.size(); ++k) {
    if (!std::isfinite(p[k])) {
      std::ostringstream os;
      os.precision(17);
      os << name << " contains " << p[k] << " at flat index " << k << ": every entry must be finite";
      throw py::value_error(os.str());
    }
  }
}

// A 2-D float64 array with finite entries; rows/cols < 0 mean "any". ValueError naming `name`.
Eigen::Map<const RowMatrix> checked_matrix(const Array& a, const char* name, py::ssize_t rows, py::ssize_t cols) {
  if (a.ndim() != 2 || (rows >= 0 && a.shape(0) != rows) || (cols >= 0 && a.shape(1) != cols)) {
    throw py::value_error(std::string(name) + " must have shape (" + (rows >= 0 ? std::to_string(rows) : "N") + ", " +
                          (cols >= 0 ? std::to_string(cols) : "M") + "), got " + shape_text(a));
  }
  check_finite_array(a, name);
  return Eigen::Map<const RowMatrix>(a.data(), a.shape(0), a.shape(1));
}

// Any 1-D array (finite) into a std::vector.
std::vector<double> to_vector_1d(const Array& a, const char* name) {
  if (a.ndim() != 1) throw py::value_error(std::string(name) + " must be 1-D, got shape " + shape_text(a));
  check_finite_array(a, name);
  return std::vector<double>(a.data(), a.data() + a.size());
}

// A 2-D array (or an empty array when allowed) into row-major std::vector storage.
std::vector<double> to_vector_2d(const Array& a, const char* name, py::ssize_t cols, bool allow_empty) {
  if (allow_empty && a.size() == 0) return {};
  checked_matrix(a, name, -1, cols);
  return std::vector<double>(a.data(), a.data() + a.size());
}

// A gain schedule from NumPy: axes (N1,), (N2,) and gains (N1, N2, 3, m), C order = node-major.
void assign_gain_schedule(const Array& theta1, const Array& theta2, const Array& gains, const char* m,
                          std::vector<double>& axis1, std::vector<double>& axis2, std::vector<double>& flat) {
  if (theta1.ndim() != 1 || theta2.ndim() != 1 || gains.ndim() != 4 || gains.shape(0) != theta1.shape(0) ||
      gains.shape(1) != theta2.shape(0) || gains.shape(2) != kNumRigid) {
    throw py::value_error(std::string("set_gain_schedule: gains must have shape (len(theta1), len(theta2), 3, ") + m +
                          ")");
  }
  for (py::ssize_t k = 0; k < gains.size(); ++k) {
    if (!std::isfinite(gains.data()[k])) throw py::value_error("set_gain_schedule: gains contain NaN or inf");
  }
  axis1.assign(theta1.data(), theta1.data() + theta1.size());
  axis2.assign(theta2.data(), theta2.data() + theta2.size());
  flat.assign(gains.data(), gains.data() + gains.size());
}

RowMatrix as_matrix(const std::vector<double>& v, py::ssize_t cols) {
  if (cols <= 0 || v.size() % static_cast<std::size_t>(cols) != 0) {
    RowMatrix m(1, static_cast<Eigen::Index>(v.size()));
    for (std::size_t i = 0; i < v.size(); ++i) m(0, i) = v[i];
    return m;
  }
  const Eigen::Index rows = static_cast<Eigen::Index>(v.size() / cols);
  return Eigen::Map<const RowMatrix>(v.data(), rows, cols);
}

Eigen::VectorXd as_numpy(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

Vector3 vec3(const Array& a, const char* name) { return checked_vector(a, name, 3); }

// A limit per axis: inf means none, NaN is refused.
Vector3 vec3_allow_inf(const Array& a, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != 3) throw py::value_error(std::string(name) + " must have shape (3,), got " + shape_text(a));
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(a.data()[i])) throw py::value_error(std::string(name) + "[" + std::to_string(i) + "] is NaN");
  }
  return Eigen::Map<const Vector3>(a.data());
}

// The fast path of step_into: a native, aligned, C-contiguous float64 ndarray of length n with
// finite entries is used in place (no conversion object, no copy); anything else goes through
// Array (forcecast, copied into `holder`) and checked_vector, which also words the errors.
const double* fast_vector(const py::object& o, const char* name, py::ssize_t n, Array& holder, bool writable = false) {
  if (py::isinstance<py::array>(o)) {
    namespace d = py::detail;
    const auto* p = d::array_proxy(o.ptr());
    const auto* descr = d::array_descriptor_proxy(p->descr);
    int flags = d::npy_api::NPY_ARRAY_C_CONTIGUOUS_ | d::npy_api::NPY_ARRAY_ALIGNED_;
    if (writable) flags |= d::npy_api::NPY_ARRAY_WRITEABLE_;
    if (p->nd == 1 && p->dimensions[0] == n && descr->type_num == d::npy_api::NPY_DOUBLE_ &&
        descr->byteorder != '>' && (p->flags & flags) == flags) {
      const double* x = reinterpret_cast<const double*>(p->data);
      bool finite = true;
      for (py::ssize_t i = 0; i < n; ++i) finite = finite && std::isfinite(x[i]);
      if (finite || writable) return x;
    }
  }
  if (writable) {
    // Never converted: a list or tuple would be copied into a new array, the result written
    // into the copy and lost while the controller's state advanced.
    if (!py::isinstance<py::array>(o)) {
      throw py::value_error(std::string(name) + " must be a writable float64 numpy array of shape (" + std::to_string(n) +
                            ",) (it is written in place), got " + std::string(py::str(py::type::of(o).attr("__name__"))));
    }
    auto a = py::reinterpret_borrow<py::array>(o);
    return writable_vector(a, name, n).data();
  }
  holder = Array::ensure(o);
  if (!holder) throw py::value_error(std::string(name) + " must be a float array of shape (" + std::to_string(n) + ",)");
  return checked_vector(holder, name, n).data();
}

// String enums ---------------------------------------------------------------------------------

const char* bound_name(WeightBound b) {
  switch (b) {
    case WeightBound::kNone: return "none";
    case WeightBound::kProjection: return "projection";
    case WeightBound::kSigma: return "sigma";
  }
  return "unknown";
}
WeightBound parse_bound(const std::string& s) {
  if (s == "none") return WeightBound::kNone;
  if (s == "projection") return WeightBound::kProjection;
  if (s == "sigma") return WeightBound::kSigma;
  throw py::value_error("RbfConfig.bound = '" + s + "' is unknown: use 'none', 'projection' or 'sigma'");
}
const char* integrator_name(Integrator i) {
  return i == Integrator::kRK4                 ? "rk4"
         : i == Integrator::kSemiImplicitEuler ? "semi_implicit_euler"
         : i == Integrator::kGeneralizedAlpha  ? "generalized_alpha"
                                               : "unknown";
}
Integrator parse_sim_integrator(const std::string& s) {
  if (s == "rk4") return Integrator::kRK4;
  if (s == "semi_implicit_euler") return Integrator::kSemiImplicitEuler;
  if (s == "generalized_alpha") return Integrator::kGeneralizedAlpha;
  throw py::value_error("SimulationConfig.integrator = '" + s +
                        "' is unknown: use 'rk4', 'semi_implicit_euler' or 'generalized_alpha'");
}
const char* mode_name(ControlMode m) {
  return m == ControlMode::kContinuous ? "continuous" : m == ControlMode::kSampled ? "sampled" : "unknown";
}
ControlMode parse_mode(const std::string& s) {
  if (s == "continuous") return ControlMode::kContinuous;
  if (s == "sampled") return ControlMode::kSampled;
  throw py::value_error("SimulationConfig.mode = '" + s + "' is unknown: use 'continuous' or 'sampled'");
}
const char* source_name(AccelerationSource a) {
  return a == AccelerationSource::kPreviousComputed   ? "previous"
         : a == AccelerationSource::kFiniteDifference ? "finite_difference"
                                                      : "unknown";
}
AccelerationSource parse_source(const std::string& s) {
  if (s == "previous") return AccelerationSource::kPreviousComputed;
  if (s == "finite_difference") return AccelerationSource::kFiniteDifference;
  throw py::value_error("SimulationConfig.acceleration_source = '" + s +
                        "' is unknown: use 'previous' or 'finite_difference'");
}

const char* rate_source_name(RateSource r) {
  return r == RateSource::kGyro ? "gyro" : r == RateSource::kEncoderDifference ? "encoder_difference" : "unknown";
}
RateSource parse_rate_source(const std::string& s) {
  if (s == "gyro") return RateSource::kGyro;
  if (s == "encoder_difference") return RateSource::kEncoderDifference;
  throw py::value_error("SensorConfig.rate_source = '" + s + "' is unknown: use 'gyro' or 'encoder_difference'");
}

// A per-axis (3,) setting; NaN refused here, the range by the C++ validation that names the field.
Vector3 axis_vector(const Array& v, const std::string& name) {
  if (v.ndim() != 1 || v.shape(0) != 3) throw py::value_error(name + " must have shape (3,), got " + shape_text(v));
  for (int i = 0; i < 3; ++i) {
    if (std::isnan(v.data()[i])) throw py::value_error(name + "[" + std::to_string(i) + "] is NaN");
  }
  return Eigen::Map<const Vector3>(v.data());
}

std::string status_text(Status s) { return s == Status::kOk ? std::string() : std::string(to_string(s)); }

// Handles ---------------------------------------------------------------------------------------

struct ControllerHandle {
  ControllerHandle(const ControllerConfig& c, int n_modes) : ctl(c, n_modes) {}
  Controller ctl;
  ControllerOutput out;
  py::ssize_t nd() const { return ctl.n_dof(); }
};

struct RbfHandle {
  RbfHandle(const RbfConfig& c, int n_modes) : net(c, n_modes) {}
  RbfNetwork net;
  void activate(const Array& X) {
    const auto x = checked_vector(X, "X", net.n_features());
    RbfInput in = x;
    net.compute_activations(in);
  }
  RbfWeights weights(const Array& W) const {
    return RbfWeights(checked_matrix(W, "W", net.n_nodes(), kNumRigid));
  }
};

py::dict record_dict(const ClosedLoop& cl) {
  const SimulationRecord& r = cl.record();
  const Eigen::Index n = r.rows, nd = cl.plant().n_dof();
  const auto mat = [n](const std::vector<double>& v, Eigen::Index cols) {
    return RowMatrix(Eigen::Map<const RowMatrix>(v.data(), n, cols));
  };
  const auto vec = [n](const std::vector<double>& v) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(v.data(), n)); };
  py::dict d;
  d["t"] = vec(r.t);
  d["q"] = mat(r.q, nd);
  d["qd"] = mat(r.qd, nd);
  d["tau"] = mat(r.tau, 3);
  d["tau_command"] = mat(r.tau_command, 3);
  d["th_d"] = mat(r.th_d, 3);
  d["th_h"] = mat(r.th_h, 3);
  d["e"] = mat(r.e, 3);
  d["f_hat"] = mat(r.f_hat, 3);
  d["F"] = mat(r.F, 3);
  d["weight_norm"] = vec(r.weight_norm);
  d["status"] = status_text(cl.status());
  d["steps_completed"] = cl.steps();
  d["t_stop"] = cl.time();
  d["saturated_steps"] = cl.saturated_steps();
  return d;
}

// Reset to (q0, qd0), the whole run under `law` with the GIL released (Ctrl-C stops it), the record.
template <class Law>
py::dict run_loop(ClosedLoop& c, const Array& q0, const Array& qd0, Law& law) {
  const InUse one_thread(&c, "ClosedLoop.run");
  const py::ssize_t nd = c.plant().n_dof();
  c.reset(checked_vector(q0, "q0", nd), checked_vector(qd0, "qd0", nd), law);
  RunResult r;
  {
    const StopOnSigint ctrl_c;  // Ctrl-C ends the run with status 'interrupted ...'
    py::gil_scoped_release release;
    r = c.run(law);
  }
  py::dict out = record_dict(c);
  out["wall_time_s"] = r.wall_time_s;  // measured in C++ around the stepping loop
  return out;
}

}  // namespace

void expose_control(py::module_& m) {
  // ---- trajectories
  py::class_<DesiredTrajectory>(m, "DesiredTrajectory",
                                "Desired joint-space trajectory th_d(t) = (th0d, th1d, th2d) with derivatives.")
      .def(py::init<>(), "The paper's trajectory (same as DesiredTrajectory.paper()).")
      .def_static("paper", &DesiredTrajectory::paper,
                  "th0d = 0, th1d = cos(pi t/3) + pi/3, th2d = sin(pi t/3) - pi/3.")
      .def_static(
          "sinusoid",
          [](const Array& offset, const Array& amplitude, const Array& angular_frequency, const Array& phase) {
            SinusoidSpec s;
            s.offset = vec3(offset, "offset");
            s.amplitude = vec3(amplitude, "amplitude");
            s.angular_frequency = vec3(angular_frequency, "angular_frequency");
            s.phase = vec3(phase, "phase");
            return DesiredTrajectory::sinusoid(s);
          },
          py::arg("offset"), py::arg("amplitude"), py::arg("angular_frequency"), py::arg("phase"),
          "th = offset + amplitude * sin(angular_frequency * t + phase), per axis (3-vectors).")
      .def_static(
          "constant", [](const Array& position) { return DesiredTrajectory::constant(vec3(position, "position")); },
          py::arg("position"))
      .def_static(
          "quintic",
          [](const Array& start, const Array& goal, double t_start, double duration) {
            QuinticSpec s;
            s.start = vec3(start, "start");
            s.goal = vec3(goal, "goal");
            s.t_start = t_start;
            s.duration = duration;
            return DesiredTrajectory::quintic(s);
          },
          py::arg("start"), py::arg("goal"), py::arg("t_start"), py::arg("duration"),
          "Rest-to-rest quintic from start to goal over [t_start, t_start + duration], held outside.")
      .def_static(
          "table",
          [](const Array& time, const Array& position, const Array& velocity, const Array& acceleration) {
            if (time.ndim() != 1) throw py::value_error("time must be 1-D, got shape " + shape_text(time));
            const py::ssize_t n = time.shape(0);
            TableSpec s;
            s.time.assign(time.data(), time.data() + n);
            const auto P = checked_matrix(position, "position", n, 3);
            const auto V = checked_matrix(velocity, "velocity", n, 3);
            const auto A = checked_matrix(acceleration, "acceleration", n, 3);
            for (py::ssize_t k = 0; k < n; ++k) {
              s.position.emplace_back(P.row(k).transpose());
              s.velocity.emplace_back(V.row(k).transpose());
              s.acceleration.emplace_back(A.row(k).transpose());
            }
            return DesiredTrajectory::table(s);
          },
          py::arg("time"), py::arg("position"), py::arg("velocity"), py::arg("acceleration"),
          "Knots time (N,), position/velocity/acceleration (N, 3); quintic Hermite per segment, the end "
          "knots' positions held outside [time[0], time[-1]].")
      .def(
          "evaluate",
          [](const DesiredTrajectory& d, double t) {
            TrajectorySample s;
            d.evaluate(t, s);
            return py::make_tuple(Eigen::Vector3d(s.position), Eigen::Vector3d(s.velocity),
                                  Eigen::Vector3d(s.acceleration));
          },
          py::arg("t"), "(position, velocity, acceleration) at time t, each of shape (3,).")
      .def(
          "sample",
          [](const DesiredTrajectory& d, const Array& t) {
            if (t.ndim() != 1) throw py::value_error("t must be 1-D, got shape " + shape_text(t));
            RowMatrix P(t.shape(0), 3), V(t.shape(0), 3), A(t.shape(0), 3);
            TrajectorySample s;
            for (py::ssize_t k = 0; k < t.shape(0); ++k) {
              d.evaluate(t.data()[k], s);
              P.row(k) = s.position.transpose();
              V.row(k) = s.velocity.transpose();
              A.row(k) = s.acceleration.transpose();
            }
            return py::make_tuple(P, V, A);
          },
          py::arg("t"), "(position, velocity, acceleration), each (len(t), 3), at the times t.")
      .def_property_readonly("kind", [](const DesiredTrajectory& d) { return std::string(d.kind_name()); }, "'sinusoid', 'constant', 'quintic' or 'table' (the paper's is a sinusoid)")
      .def_property_readonly("sinusoid_spec",
                             [](const DesiredTrajectory& d) {
                               const SinusoidSpec& s = d.sinusoid_spec();
                               py::dict out;
                               out["offset"] = Eigen::Vector3d(s.offset);
                               out["amplitude"] = Eigen::Vector3d(s.amplitude);
                               out["angular_frequency"] = Eigen::Vector3d(s.angular_frequency);
                               out["phase"] = Eigen::Vector3d(s.phase);
                               return out;
                             },
                             "dict of (3,) offset [rad], amplitude [rad], angular_frequency [rad/s], phase [rad]")
      .def_property_readonly("constant_position",
                             [](const DesiredTrajectory& d) { return Eigen::Vector3d(d.constant_position()); },
                             "(3,) [rad] the held position (kind 'constant')")
      .def_property_readonly("quintic_spec",
                             [](const DesiredTrajectory& d) {
                               const QuinticSpec& s = d.quintic_spec();
                               py::dict out;
                               out["start"] = Eigen::Vector3d(s.start);
                               out["goal"] = Eigen::Vector3d(s.goal);
                               out["t_start"] = s.t_start;
                               out["duration"] = s.duration;
                               return out;
                             },
                             "dict of (3,) start, goal [rad], t_start, duration [s] (kind 'quintic')")
      .def_property_readonly("table_spec", [](const DesiredTrajectory& d) {
        const TableSpec& s = d.table_spec();
        const auto rows = static_cast<Eigen::Index>(s.time.size());
        RowMatrix P(rows, 3), V(rows, 3), A(rows, 3);
        for (Eigen::Index k = 0; k < rows; ++k) {
          P.row(k) = s.position[static_cast<std::size_t>(k)].transpose();
          V.row(k) = s.velocity[static_cast<std::size_t>(k)].transpose();
          A.row(k) = s.acceleration[static_cast<std::size_t>(k)].transpose();
        }
        py::dict out;
        out["time"] = Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(s.time.data(), rows));
        out["position"] = P;
        out["velocity"] = V;
        out["acceleration"] = A;
        return out;
      },
      "dict of time (N,) [s], position, velocity, acceleration (N, 3) [rad, rad/s, rad/s^2] (kind 'table')")
      .def("__repr__", [](const DesiredTrajectory& d) { return std::string("DesiredTrajectory(kind='") + d.kind_name() + "')"; });

  // ---- nominal model
  py::class_<NominalModelConfig>(m, "NominalModelConfig",
                                 "Controller's model: D0 = mass_scale D_req(params), C0 = bias_scale C_req(params).")
      .def(py::init<>(), "The paper's uncertainty: the plant's parameters, scales 0.9.")
      .def_readwrite("params", &NominalModelConfig::params, "PlantParamsCpp the controller believes")
      .def_readwrite("mass_scale", &NominalModelConfig::mass_scale, "s_D in D0 = s_D D_req")
      .def_readwrite("bias_scale", &NominalModelConfig::bias_scale, "s_C in C0 = s_C C_req");

  // ---- RBF
  py::class_<RbfConfig>(m, "RbfConfig", "Gaussian RBF network and its weight law (see rbf_network.hpp).")
      .def(py::init<>(), "Defaults of rbf_network.hpp (no nodes until configured).")
      .def_readwrite("n_nodes", &RbfConfig::n_nodes, "hidden nodes")
      .def_readwrite("input_indices", &RbfConfig::input_indices,
                     "Indices into X = (th, th', th'', eta, eta', e_r, e_r') (length 15 + 2n), in order.")
      .def_property(
          "input_offset", [](const RbfConfig& c) { return as_numpy(c.input_offset); },
          [](RbfConfig& c, const Array& a) { c.input_offset = to_vector_1d(a, "RbfConfig.input_offset"); },
          "Per selected input (empty = 0): X_scaled = (X - input_offset) / input_scale.")
      .def_property(
          "input_scale", [](const RbfConfig& c) { return as_numpy(c.input_scale); },
          [](RbfConfig& c, const Array& a) { c.input_scale = to_vector_1d(a, "RbfConfig.input_scale"); },
          "Per selected input, > 0 (empty = 1).")
      .def_property(
          "widths", [](const RbfConfig& c) { return as_numpy(c.widths); },
          [](RbfConfig& c, const Array& a) { c.widths = to_vector_1d(a, "RbfConfig.widths"); }, "(n_nodes,) sigma_j > 0.")
      .def_property(
          "centres",
          [](const RbfConfig& c) {
            const py::ssize_t cols = !c.input_indices.empty() ? static_cast<py::ssize_t>(c.input_indices.size())
                                     : c.n_nodes > 0          ? static_cast<py::ssize_t>(c.centres.size() / c.n_nodes)
                                                              : 0;
            return as_matrix(c.centres, cols);
          },
          [](RbfConfig& c, const Array& a) { c.centres = to_vector_2d(a, "RbfConfig.centres", -1, true); },
          "(n_nodes, n_inputs) centres in scaled input units.")
      .def_readwrite("gamma", &RbfConfig::gamma, "adaptation gain of W' = gamma alpha x^T P B")
      .def_property(
          "P", [](const RbfConfig& c) { return as_matrix(c.P, 6); },
          [](RbfConfig& c, const Array& a) {
            const auto P = checked_matrix(a, "RbfConfig.P", 6, 6);
            c.P.assign(P.data(), P.data() + 36);
          },
          "6x6 solution of P A + A^T P = -Q, A = [[0, I], [-kp, -kv]].")
      .def_property(
          "bound", [](const RbfConfig& c) { return std::string(bound_name(c.bound)); },
          [](RbfConfig& c, const std::string& s) { c.bound = parse_bound(s); }, "'none', 'projection' or 'sigma'.")
      .def_readwrite("max_weight_norm", &RbfConfig::max_weight_norm, "||W||_F bound of the projection (bound = 'projection')")
      .def_readwrite("sigma", &RbfConfig::sigma, "sigma-modification gain (bound = 'sigma')")
      .def_readwrite("normalized_update", &RbfConfig::normalized_update,
                     "step(): W += T W' / (1 + T gamma |alpha|^2 |P B|) instead of W += T W'")
      .def_property(
          "initial_weights",
          [](const RbfConfig& c) { return c.initial_weights.empty() ? RowMatrix(0, 3) : as_matrix(c.initial_weights, 3); },
          [](RbfConfig& c, const Array& a) {
            c.initial_weights = to_vector_2d(a, "RbfConfig.initial_weights", kNumRigid, true);
          },
          "(n_nodes, 3) or empty (zero).");

  py::class_<RbfHandle>(m, "RbfNetwork", "The RBF network on its own (for tests and analysis).")
      .def(py::init<const RbfConfig&, int>(), py::arg("config"), py::arg("n_modes"),
           "ValueError naming the field when config does not fit n_modes.")
      .def_property_readonly("n_nodes", [](const RbfHandle& h) { return h.net.n_nodes(); }, "hidden nodes")
      .def_property_readonly("n_inputs", [](const RbfHandle& h) { return h.net.n_inputs(); }, "selected inputs")
      .def_property_readonly("n_features", [](const RbfHandle& h) { return h.net.n_features(); }, "length of X = 15 + 2n")
      .def_property_readonly("initial_weights", [](const RbfHandle& h) { return RowMatrix(h.net.initial_weights()); }, "(n_nodes, 3) W at reset")
      .def(
          "activations",
          [](RbfHandle& h, const Array& X) {
            h.activate(X);
            return Eigen::VectorXd(h.net.activations());
          },
          py::arg("X"), "alpha(X), (n_nodes,), for the full feature vector X (15 + 2n,).")
      .def(
          "output",
          [](RbfHandle& h, const Array& W, const Array& X) {
            const RbfWeights w = h.weights(W);
            h.activate(X);
            return Eigen::Vector3d(h.net.output(w));
          },
          py::arg("W"), py::arg("X"), "f_hat = W^T alpha(X), (3,) [rad/s^2]; W: (n_nodes, 3), X: (15 + 2n,).")
      .def(
          "weight_derivative",
          [](RbfHandle& h, const Array& x6, const Array& W, const Array& X) {
            const TrackingState x = checked_vector(x6, "x", 6);
            const RbfWeights w = h.weights(W);
            h.activate(X);
            RbfWeights dW;
            h.net.weight_derivative(x, w, dW);
            return RowMatrix(dW);
          },
          py::arg("x"), py::arg("W"), py::arg("X"),
          "W' (n_nodes, 3) [1/s] for x = (e_r, e_r') (6,) [rad, rad/s], W (n_nodes, 3), X (15 + 2n,).");

  // ---- hybrid and controller config
  py::class_<HybridConfig>(m, "HybridConfig", "Hybrid trajectory: e_h'' + a e_h' + b e_h = F, F = -K_F z.")
      .def(py::init<>(), "Disabled, a = 1, b = 50 (the paper's).")
      .def_readwrite("enabled", &HybridConfig::enabled, "hybrid trajectory on/off")
      .def_property(
          "a", [](const HybridConfig& c) { return Eigen::Vector3d(c.a); },
          [](HybridConfig& c, const Array& v) { c.a = vec3(v, "HybridConfig.a"); },
          "(3,) [1/s] command-generator damping (diagonal)")
      .def_property(
          "b", [](const HybridConfig& c) { return Eigen::Vector3d(c.b); },
          [](HybridConfig& c, const Array& v) { c.b = vec3(v, "HybridConfig.b"); },
          "(3,) [1/s^2] command-generator stiffness (diagonal)")
      .def_property(
          "K_F",
          [](const HybridConfig& c) {
            if (c.K_F.empty()) return RowMatrix(3, 0);
            return as_matrix(c.K_F, c.K_F.size() % 3 == 0 ? static_cast<py::ssize_t>(c.K_F.size() / 3) : -1);
          },
          [](HybridConfig& c, const Array& a) {
            if (a.size() == 0) {
              c.K_F.clear();
              return;
            }
            const auto K = checked_matrix(a, "HybridConfig.K_F", kNumRigid, -1);
            c.K_F.assign(K.data(), K.data() + K.size());
          },
          "(3, 2n + 6) LQR gain, z = (eta, e, eta', e').")
      .def_readonly("schedule_theta1", &HybridConfig::schedule_theta1, "[rad] gain-schedule axis of th1 (empty: none)")
      .def_readonly("schedule_theta2", &HybridConfig::schedule_theta2, "[rad] gain-schedule axis of th2 (empty: none)")
      .def(
          "set_gain_schedule",
          [](HybridConfig& c, const Array& theta1, const Array& theta2, const Array& gains) {
            assign_gain_schedule(theta1, theta2, gains, "2n+6", c.schedule_theta1, c.schedule_theta2, c.K_F);
          },
          py::arg("theta1"), py::arg("theta2"), py::arg("gains"),
          "K_F per grid node over (th1, th2), bilinearly interpolated at the measured joint angles.");

  // The safety layer of Controller.step (safety.hpp); inf = no bound.
  auto safety = py::class_<SafetyConfig>(m, "SafetyConfig",
                                         "What Controller.step checks around every structure's law: sample time, "
                                         "plausibility bounds, torque clip, tracking monitor (inf = no bound).");
  safety.def(py::init<>(), "No bounds; time tolerance 0.25 periods.")
      .def_readwrite("time_tolerance", &SafetyConfig::time_tolerance, "[periods] in (0, 0.5]")
      .def_readwrite("modal_bound", &SafetyConfig::modal_bound, "[m] |eta_j| above: implausible measurement")
      .def_readwrite("modal_rate_bound", &SafetyConfig::modal_rate_bound, "[m/s] |eta_j'| above: implausible")
      .def_readwrite("tracking_error", &SafetyConfig::tracking_error, "[rad] tracking lost above, after t_settle")
      .def_readwrite("t_settle", &SafetyConfig::t_settle, "[s] from the first sample")
      .def_readwrite("diverged_error", &SafetyConfig::diverged_error, "[rad] diverged above (any time)")
      .def_readwrite("diverged_torque", &SafetyConfig::diverged_torque, "[N m] diverged when the demand exceeds it");
  const std::pair<const char*, Vector3 SafetyConfig::*> safety_vectors[] = {
      {"angle_bound", &SafetyConfig::angle_bound},
      {"rate_bound", &SafetyConfig::rate_bound},
      {"torque_limit", &SafetyConfig::torque_limit}};
  for (const auto& [name, field] : safety_vectors) {
    const std::string what = std::string("SafetyConfig.") + name;
    safety.def_property(
        name, [field = field](const SafetyConfig& g) { return Eigen::Vector3d(g.*field); },
        [field = field, what](SafetyConfig& g, const Array& v) { g.*field = vec3(v, what.c_str()); },
        "(3,) per axis th0, th1, th2 (angle [rad], rate [rad/s], torque limit [N m])");
  }

  py::class_<ObserverLqrConfig>(m, "ObserverLqrConfig",
                                "Sampled-data flight structure: disturbance observer + discrete integral LQR at a "
                                "fixed period (see observer_lqr.hpp).")
      .def(py::init<>(), "T = 1 ms, no gains yet, L = 1, prediction nominal_now (fill K from flexspace design or a controller file).")
      .def_readwrite("period", &ObserverLqrConfig::period, "[s] the control period the gains were designed for")
      .def_readwrite("observer_gain", &ObserverLqrConfig::observer_gain, "L in (0, 1]")
      .def_property(
          "prediction",
          [](const ObserverLqrConfig& c) {
            return std::string(c.prediction == ObserverLqrConfig::Prediction::kCommanded ? "commanded" : "nominal_now");
          },
          [](ObserverLqrConfig& c, const std::string& v) {
            if (v == "commanded") c.prediction = ObserverLqrConfig::Prediction::kCommanded;
            else if (v == "nominal_now") c.prediction = ObserverLqrConfig::Prediction::kNominalNow;
            else throw py::value_error("ObserverLqrConfig.prediction = '" + v + "' is not one of commanded, nominal_now");
          },
          "what the observer compares the measured mean acceleration with")
      .def_readonly("schedule_theta1", &ObserverLqrConfig::schedule_theta1, "[rad] gain-schedule axis of th1 (empty: none)")
      .def_readonly("schedule_theta2", &ObserverLqrConfig::schedule_theta2, "[rad] gain-schedule axis of th2 (empty: none)")
      .def_property_readonly(
          "K", [](const ObserverLqrConfig& c) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(c.K.data(), c.K.size())); },
          "every gain, flat: node-major, each 3 x (2n + 9) row-major")
      .def(
          "set_gain",
          [](ObserverLqrConfig& c, const Array& K) {
            const auto G = checked_matrix(K, "ObserverLqrConfig.K", kNumRigid, -1);
            c.schedule_theta1.clear();
            c.schedule_theta2.clear();
            c.K.assign(G.data(), G.data() + G.size());  // row-major
          },
          py::arg("K"), "One (3, 2n + 9) gain used at every configuration.")
      .def(
          "set_gain_schedule",
          [](ObserverLqrConfig& c, const Array& theta1, const Array& theta2, const Array& gains) {
            assign_gain_schedule(theta1, theta2, gains, "2n+9", c.schedule_theta1, c.schedule_theta2, c.K);
          },
          py::arg("theta1"), py::arg("theta2"), py::arg("gains"),
          "K per grid node over (th1, th2), bilinearly interpolated at the measured joint angles.");

  py::class_<OutputFeedbackCheckRecord>(m, "OutputFeedbackCheckRecord",
                                        "What an output-feedback design was checked against (recorded in the file).")
      .def(py::init<>(), "Nothing checked yet (plant_n_modes = 0).")
      .def_readwrite("plant_n_modes", &OutputFeedbackCheckRecord::plant_n_modes, "modes of the truth model (0 = none)")
      .def_readwrite("cases", &OutputFeedbackCheckRecord::cases, "plants checked (nominal + uncertainty corners)")
      .def_readwrite("worst_radius", &OutputFeedbackCheckRecord::worst_radius, "largest one-period spectral radius")
      .def_readwrite("worst_late_error", &OutputFeedbackCheckRecord::worst_late_error, "[rad] of the nonlinear runs")
      .def_readwrite("delay", &OutputFeedbackCheckRecord::delay, "[s] torque delay of the check")
      .def_readwrite("relative_uncertainty", &OutputFeedbackCheckRecord::relative_uncertainty,
                     "m1, EI, rho each +- this fraction")
      .def_readwrite("tip_mass_min", &OutputFeedbackCheckRecord::tip_mass_min, "[kg]")
      .def_readwrite("tip_mass_max", &OutputFeedbackCheckRecord::tip_mass_max, "[kg]");

  const auto matrix_property = [](std::vector<double> OutputFeedbackConfig::*field, const char* name) {
    return std::make_pair(
        std::function<RowMatrix(const OutputFeedbackConfig&)>([field](const OutputFeedbackConfig& c) {
          const std::vector<double>& v = c.*field;
          return RowMatrix(Eigen::Map<const RowMatrix>(v.data(), v.empty() ? 0 : 1, static_cast<Eigen::Index>(v.size())));
        }),
        std::function<void(OutputFeedbackConfig&, const Array&)>([field, name](OutputFeedbackConfig& c, const Array& a) {
          const auto M = checked_matrix(a, name, -1, -1);
          (c.*field).assign(M.data(), M.data() + M.size());
        }));
  };
  auto of = py::class_<OutputFeedbackConfig>(m, "OutputFeedbackConfig",
                                             "Output-feedback flight structure: Kalman filter + integral LQR on torque "
                                             "+ inverse-dynamics feed-forward (see output_feedback.hpp).");
  of.def(py::init<>(), "T = 1 ms, no gauges, no design matrices yet (fill them from flexspace.output_feedback).")
      .def_readwrite("period", &OutputFeedbackConfig::period, "[s] control period of the design")
      .def_readwrite("gauges", &OutputFeedbackConfig::gauges, "[m from joint 2] strain-gauge stations")
      .def_property(
          "torque_limit", [](const OutputFeedbackConfig& c) { return Eigen::Vector3d(c.torque_limit); },
          [](OutputFeedbackConfig& c, const Array& v) { c.torque_limit = vec3_allow_inf(v, "torque_limit"); },
          "(3,) [N m] the limits the step clips to (inf = none)")
      .def_property(
          "torque_rate_limit", [](const OutputFeedbackConfig& c) { return Eigen::Vector3d(c.torque_rate_limit); },
          [](OutputFeedbackConfig& c, const Array& v) { c.torque_rate_limit = vec3_allow_inf(v, "torque_rate_limit"); },
          "(3,) [N m/s] (inf = none)")
      .def_property(
          "region",
          [](const OutputFeedbackConfig& c) {
            return py::make_tuple(c.region_theta1[0], c.region_theta1[1], c.region_theta2[0], c.region_theta2[1]);
          },
          [](OutputFeedbackConfig& c, const std::array<double, 4>& r) {
            c.region_theta1[0] = r[0];
            c.region_theta1[1] = r[1];
            c.region_theta2[0] = r[2];
            c.region_theta2[1] = r[3];
          },
          "(th1_min, th1_max, th2_min, th2_max) [rad]: where the gains were checked")
      .def_property(
          "design_point",
          [](const OutputFeedbackConfig& c) { return py::make_tuple(c.design_point[0], c.design_point[1]); },
          [](OutputFeedbackConfig& c, const std::array<double, 2>& q) {
            c.design_point[0] = q[0];
            c.design_point[1] = q[1];
          },
          "(th1, th2) [rad] where Ad, Bd, Bf were linearized (nan = not recorded; the reader then cannot "
          "compare them with the nominal plant)")
      .def_readwrite("check", &OutputFeedbackConfig::check, "OutputFeedbackCheckRecord");
  for (const auto& [name, field] : {std::pair{"Ad", &OutputFeedbackConfig::Ad}, std::pair{"Bd", &OutputFeedbackConfig::Bd},
                                    std::pair{"Bf", &OutputFeedbackConfig::Bf}, std::pair{"L", &OutputFeedbackConfig::L},
                                    std::pair{"K", &OutputFeedbackConfig::K}}) {
    auto [get, set] = matrix_property(field, name);
    of.def_property(name, get, set, "design matrix (flat as one row when read; set from its 2-D array, row-major)");
  }

  py::class_<ControllerConfig>(m, "ControllerConfig", "Computed torque + optional RBF compensation + optional hybrid.")
      .def(py::init<>(), "Computed torque on the paper's nominal model, kp = 1, kv = 3.")
      .def_readwrite("nominal", &ControllerConfig::nominal, "NominalModelConfig")
      .def_readwrite("trajectory", &ControllerConfig::trajectory, "DesiredTrajectory")
      .def_property(
          "kp", [](const ControllerConfig& c) { return Eigen::Vector3d(c.kp); },
          [](ControllerConfig& c, const Array& v) { c.kp = vec3(v, "ControllerConfig.kp"); },
          "(3,) [1/s^2] proportional gains of e'' + kv e' + kp e = 0")
      .def_property(
          "kv", [](const ControllerConfig& c) { return Eigen::Vector3d(c.kv); },
          [](ControllerConfig& c, const Array& v) { c.kv = vec3(v, "ControllerConfig.kv"); },
          "(3,) [1/s] derivative gains")
      .def_readwrite("use_rbf", &ControllerConfig::use_rbf, "RBF compensation on/off")
      .def_readwrite("rbf", &ControllerConfig::rbf, "RbfConfig")
      .def_readwrite("hybrid", &ControllerConfig::hybrid, "HybridConfig")
      .def_property(
          "structure",
          [](const ControllerConfig& c) {
            return std::string(c.structure == ControlStructure::kObserverLqr      ? "observer_lqr"
                               : c.structure == ControlStructure::kOutputFeedback ? "output_feedback"
                                                                                  : "paper");
          },
          [](ControllerConfig& c, const std::string& v) {
            if (v == "paper") c.structure = ControlStructure::kPaper;
            else if (v == "observer_lqr") c.structure = ControlStructure::kObserverLqr;
            else if (v == "output_feedback") c.structure = ControlStructure::kOutputFeedback;
            else throw py::value_error("ControllerConfig.structure = '" + v + "' is not one of paper, observer_lqr, output_feedback");
          },
          "'paper' (computed torque [+ RBF] [+ hybrid]), 'observer_lqr' (sampled-data flight structure) or "
          "'output_feedback' (Kalman filter on sensor outputs + integral LQR on torque)")
      .def_readwrite("observer_lqr", &ControllerConfig::observer_lqr, "ObserverLqrConfig (structure 'observer_lqr')")
      .def_readwrite("output_feedback", &ControllerConfig::output_feedback,
                     "OutputFeedbackConfig (structure 'output_feedback')")
      .def_property(
          "start_blend_time", [](const ControllerConfig& c) { return c.start_blend.time; },
          [](ControllerConfig& c, double v) { c.start_blend.time = v; },
          "[s] smooth start (quintic blend from the first measured state to th_d); 0 = off; step() only")
      .def_readwrite("safety", &ControllerConfig::safety, "SafetyConfig: what step() checks around the law");

  // ---- controller
  py::class_<ControllerHandle>(m, "Controller", "The control law on measured (q, q'); holds W, e_h, e_h'.")
      .def(py::init<const ControllerConfig&, int>(), py::arg("config"), py::arg("n_modes"),
           "Sizes every workspace (the only allocation); ValueError naming the field when config is invalid.")
      .def_property_readonly("n_modes", [](const ControllerHandle& h) { return h.ctl.n_modes(); }, "assumed modes n of the nominal model")
      .def_property_readonly("n_dof", [](const ControllerHandle& h) { return h.ctl.n_dof(); }, "3 + n")
      .def(
          "evaluate",
          [](ControllerHandle& h, double t, const Array& q, const Array& qd, const Array& qdd_estimate) {
            const auto qv = checked_vector(q, "q", h.nd());
            const auto qdv = checked_vector(qd, "qd", h.nd());
            const Vector3 est = vec3(qdd_estimate, "qdd_estimate");
            ControllerOutput o;
            ControllerState ds = h.ctl.initial_state();
            raise_on(h.ctl.evaluate(t, qv, qdv, est, h.ctl.state(), o, ds), "Controller.evaluate");
            py::dict d;
            d["tau"] = Eigen::Vector3d(o.tau);
            d["th_d"] = Eigen::Vector3d(o.desired.position);
            d["thd_d"] = Eigen::Vector3d(o.desired.velocity);
            d["thdd_d"] = Eigen::Vector3d(o.desired.acceleration);
            d["th_h"] = Eigen::Vector3d(o.reference.position);
            d["thd_h"] = Eigen::Vector3d(o.reference.velocity);
            d["thdd_h"] = Eigen::Vector3d(o.reference.acceleration);
            d["e"] = Eigen::Vector3d(o.e);
            d["ed"] = Eigen::Vector3d(o.ed);
            d["er"] = Eigen::Vector3d(o.er);
            d["erd"] = Eigen::Vector3d(o.erd);
            d["f_hat"] = Eigen::Vector3d(o.f_hat);
            d["F"] = Eigen::Vector3d(o.F);
            d["weight_norm"] = o.weight_norm;
            d["dW"] = RowMatrix(ds.W);
            d["deh"] = Eigen::Vector3d(ds.eh);
            d["dehd"] = Eigen::Vector3d(ds.ehd);
            return d;
          },
          py::arg("t"), py::arg("q"), py::arg("qd"), py::arg("qdd_estimate"),
          "Evaluate the law with the internal state (not advanced); a dict of every signal and the "
          "state derivatives dW, deh (= e_h'), dehd (= e_h'').")
      .def(
          "step",
          [](ControllerHandle& h, double t, const Array& q, const Array& qd, const Array& qdd_estimate, double dt) {
            const auto qv = checked_vector(q, "q", h.nd());
            const auto qdv = checked_vector(qd, "qd", h.nd());
            const Vector3 est = vec3(qdd_estimate, "qdd_estimate");
            if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt = " + num(dt) + " must be positive and finite");
            raise_on(h.ctl.step(t, qv, qdv, est, dt, h.out), "Controller.step");
            return Eigen::Vector3d(h.out.tau);
          },
          py::arg("t"), py::arg("q"), py::arg("qd"), py::arg("qdd_estimate"), py::arg("dt"),
          "Evaluate, then advance W (explicit Euler) and e_h, e_h' (semi-implicit Euler) by dt; returns tau.")
      .def(
          "step_into",
          [](ControllerHandle& h, const py::object& tau_out, double t, const py::object& q, const py::object& qd,
             const py::object& qdd_estimate, double dt) {
            Array htau, hq, hqd, hest;
            double* tau = const_cast<double*>(fast_vector(tau_out, "tau_out", 3, htau, true));
            const Eigen::Map<const Eigen::VectorXd> qv(fast_vector(q, "q", h.nd(), hq), h.nd());
            const Eigen::Map<const Eigen::VectorXd> qdv(fast_vector(qd, "qd", h.nd(), hqd), h.nd());
            const Eigen::Map<const Vector3> est(fast_vector(qdd_estimate, "qdd_estimate", 3, hest));
            if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt = " + num(dt) + " must be positive and finite");
            raise_on(h.ctl.step(t, qv, qdv, est, dt, h.out), "Controller.step");
            Eigen::Map<Vector3> tau_map(tau);
            tau_map = h.out.tau;
          },
          py::arg("tau_out"), py::arg("t"), py::arg("q"), py::arg("qd"), py::arg("qdd_estimate"), py::arg("dt"),
          "As step, writing tau into tau_out (writable float64 (3,)) without allocating outputs.")
      .def(
          "step_measurement",
          [](ControllerHandle& h, const Measurement& m, double dt) {
            if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt = " + num(dt) + " must be positive and finite");
            raise_on(h.ctl.step(m, dt, h.out), "Controller.step");
            return Eigen::Vector3d(h.out.tau);
          },
          py::arg("measurement"), py::arg("dt"),
          "The flight entry on sensor outputs: q = (angle, eta), q' = (rate, eta') with the first n_modes "
          "entries of the measurement's modal oracle, zeros without it; th'' for the RBF by the backward "
          "difference of the measured rates. Returns tau.")
      .def(
          "step_sensors",
          [](ControllerHandle& h, double t, const Array& angle, const Array& rate, const Array& curvature, double dt,
             const py::object& reference) {
            Measurement meas;
            meas.t = t;
            meas.angle = vec3(angle, "angle");
            meas.rate = vec3(rate, "rate");
            if (curvature.ndim() != 1 || curvature.shape(0) > kMaxStrainGauges) {
              throw py::value_error("curvature must be 1-D with at most " + std::to_string(kMaxStrainGauges) +
                                    " entries, got shape " + shape_text(curvature));
            }
            meas.curvature = Eigen::Map<const Eigen::VectorXd>(curvature.data(), curvature.shape(0));
            if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt = " + num(dt) + " must be positive and finite");
            Status st;
            if (reference.is_none()) {
              st = h.ctl.step(meas, dt, h.out);
            } else {
              const auto r = reference.cast<std::tuple<Array, Array, Array>>();
              TrajectorySample ref;
              ref.position = vec3(std::get<0>(r), "reference[0]");
              ref.velocity = vec3(std::get<1>(r), "reference[1]");
              ref.acceleration = vec3(std::get<2>(r), "reference[2]");
              st = h.ctl.step(meas, ref, dt, h.out);
            }
            raise_on(st, "Controller.step_sensors");
            return Eigen::Vector3d(h.out.tau);
          },
          py::arg("t"), py::arg("angle"), py::arg("rate"), py::arg("curvature"), py::arg("dt"),
          py::arg("reference") = py::none(),
          "The flight step from sensor outputs (angles, rates, gauge curvatures at t); with reference = (r, r', r'') "
          "at t the caller's reference replaces the file's trajectory. Returns the torque to apply from the next "
          "sample on.")
      .def_property_readonly(
          "last_output",
          [](const ControllerHandle& h) {
            py::dict d;
            d["tau"] = Eigen::Vector3d(h.out.tau);
            d["e"] = Eigen::Vector3d(h.out.e);
            d["er"] = Eigen::Vector3d(h.out.er);
            d["th_d"] = Eigen::Vector3d(h.out.desired.position);
            d["th_ref"] = Eigen::Vector3d(h.out.reference.position);
            d["f_hat"] = Eigen::Vector3d(h.out.f_hat);
            return d;
          },
          "Signals of the last step: tau, e, er, th_d, th_ref, f_hat.")
      .def("reset", [](ControllerHandle& h) { h.ctl.reset(); }, "W = initial weights, e_h = e_h' = 0.")
      .def_property_readonly(
          "rbf_activations", [](const ControllerHandle& h) { return Eigen::VectorXd(h.ctl.rbf().activations()); },
          "alpha of the last evaluation (n_nodes,); empty without RBF")
      .def_property(
          "packed_state",
          [](const ControllerHandle& h) {
            Eigen::VectorXd v(h.ctl.packed_state_size());
            h.ctl.pack_state(v.data());
            return v;
          },
          [](ControllerHandle& h, const Array& v) {
            const auto x = checked_vector(v, "packed_state", h.ctl.packed_state_size());
            // The sample counter follows W and the nine 3-vectors: a whole number a long holds exactly.
            const Eigen::Index at = h.ctl.state().W.size() + 9 * kNumRigid;
            const double samples = x(at);
            if (!(samples >= 0.0 && samples <= 9007199254740992.0 && samples == std::floor(samples))) {
              throw py::value_error("packed_state[" + std::to_string(at) + "] = " + num(samples) +
                                    " (the sample counter) must be a whole number from 0 to 2**53");
            }
            h.ctl.unpack_state(x.data());
          },
          "Every internal state as one vector (W row-major, e_h, e_h', xi, d_hat, rate_prev, acc_prev, "
          "tau_prev, blend_e0, blend_ed0, samples, t_first, t_next, monitor; then output feedback's x_pred, "
          "p_flight, g_flight): for linearizing the sampled closed loop.")
      .def_property(
          "weights", [](const ControllerHandle& h) { return RowMatrix(h.ctl.state().W); },
          [](ControllerHandle& h, const Array& W) {
            h.ctl.state().W = checked_matrix(W, "weights", h.ctl.state().W.rows(), kNumRigid);
          },
          "RBF weights (n_nodes, 3); (0, 3) without RBF.")
      .def_property(
          "eh", [](const ControllerHandle& h) { return Eigen::Vector3d(h.ctl.state().eh); },
          [](ControllerHandle& h, const Array& v) { h.ctl.state().eh = vec3(v, "eh"); },
          "(3,) [rad] command-generator state e_h (th_h = th_d + e_h)")
      .def_property(
          "ehd", [](const ControllerHandle& h) { return Eigen::Vector3d(h.ctl.state().ehd); },
          [](ControllerHandle& h, const Array& v) { h.ctl.state().ehd = vec3(v, "ehd"); },
          "(3,) [rad/s] e_h'");

  // ---- sensors and actuators
  py::class_<Measurement>(m, "Measurement", "What a flight controller is given at one sample (measurement.hpp).")
      .def(py::init<>(), "An empty sample: zero angles and rates, no gauge, no accelerometer, no modal oracle.")
      .def_readwrite("t", &Measurement::t, "[s] sample instant")
      .def_property(
          "angle", [](const Measurement& x) { return Eigen::Vector3d(x.angle); },
          [](Measurement& x, const Array& v) { x.angle = axis_vector(v, "Measurement.angle"); },
          "(3,) [rad] th0, th1, th2")
      .def_property(
          "rate", [](const Measurement& x) { return Eigen::Vector3d(x.rate); },
          [](Measurement& x, const Array& v) { x.rate = axis_vector(v, "Measurement.rate"); }, "(3,) [rad/s]")
      .def_property(
          "curvature", [](const Measurement& x) { return Eigen::VectorXd(x.curvature); },
          [](Measurement& x, const Array& v) {
            if (v.ndim() != 1 || v.shape(0) > kMaxStrainGauges) {
              throw py::value_error("Measurement.curvature must be 1-D with at most " + std::to_string(kMaxStrainGauges) +
                                    " entries, got " + shape_text(v));
            }
            x.curvature = Eigen::Map<const Eigen::VectorXd>(v.data(), v.shape(0));
          },
          "(gauges,) [1/m] u'' at the strain gauges")
      .def_readwrite("has_tip_acceleration", &Measurement::has_tip_acceleration, "whether tip_acceleration was measured")
      .def_readwrite("tip_acceleration", &Measurement::tip_acceleration, "[m/s^2] along n(phi2)")
      .def_property(
          "eta", [](const Measurement& x) { return Eigen::VectorXd(x.eta); },
          [](Measurement& x, const Array& v) {
            if (v.ndim() != 1 || v.shape(0) > kMaxModes) throw py::value_error("Measurement.eta: at most MAX_MODES entries");
            x.eta = Eigen::Map<const Eigen::VectorXd>(v.data(), v.shape(0));
          },
          "[m] the modal oracle (empty: none)")
      .def_property(
          "eta_rate", [](const Measurement& x) { return Eigen::VectorXd(x.eta_rate); },
          [](Measurement& x, const Array& v) {
            if (v.ndim() != 1 || v.shape(0) > kMaxModes) throw py::value_error("Measurement.eta_rate: at most MAX_MODES entries");
            x.eta_rate = Eigen::Map<const Eigen::VectorXd>(v.data(), v.shape(0));
          },
          "[m/s] the modal oracle's rates (empty: none)");

  py::class_<SensorConfig>(m, "SensorConfig", "The sensor model of the sampled closed loop (sensors.hpp).")
      .def(py::init<>(), "Ideal sensors: the plant's state as it is, with the modal oracle.")
      .def_property(
          "encoder_quantum", [](const SensorConfig& c) { return Eigen::Vector3d(c.encoder_quantum); },
          [](SensorConfig& c, const Array& v) { c.encoder_quantum = axis_vector(v, "SensorConfig.encoder_quantum"); },
          "(3,) [rad] encoder resolution per axis (0 = none)")
      .def_property(
          "angle_noise_std", [](const SensorConfig& c) { return Eigen::Vector3d(c.angle_noise_std); },
          [](SensorConfig& c, const Array& v) { c.angle_noise_std = axis_vector(v, "SensorConfig.angle_noise_std"); },
          "(3,) [rad]")
      .def_property(
          "rate_source", [](const SensorConfig& c) { return std::string(rate_source_name(c.rate_source)); },
          [](SensorConfig& c, const std::string& s) { c.rate_source = parse_rate_source(s); },
          "'gyro' (true rate + noise) or 'encoder_difference' (backward difference of the quantised angles)")
      .def_property(
          "rate_noise_std", [](const SensorConfig& c) { return Eigen::Vector3d(c.rate_noise_std); },
          [](SensorConfig& c, const Array& v) { c.rate_noise_std = axis_vector(v, "SensorConfig.rate_noise_std"); },
          "(3,) [rad/s] gyro noise")
      .def_readwrite("strain_gauges", &SensorConfig::strain_gauges, "[m from joint 2] gauge stations")
      .def_readwrite("strain_noise_std", &SensorConfig::strain_noise_std, "[1/m]")
      .def_readwrite("tip_accelerometer", &SensorConfig::tip_accelerometer,
                     "measure the tip's inertial acceleration along the link normal n(phi2)")
      .def_readwrite("tip_acceleration_noise_std", &SensorConfig::tip_acceleration_noise_std, "[m/s^2]")
      .def_readwrite("modal_oracle", &SensorConfig::modal_oracle, "hand the plant's eta, eta' over (idealised)")
      .def_readwrite("seed", &SensorConfig::seed, "seed of the sensor noise")
      .def("ideal", &SensorConfig::ideal, "True when the controller gets the plant state as it is");

  py::class_<Sensors>(m, "Sensors", "The sensor model on its own, for tests and studies (sensors.hpp).")
      .def(py::init([](const PlantParams& p, const SensorConfig& c, double period) {
             const Model model(p);
             return Sensors(model, c, period);
           }),
           py::arg("plant_params"), py::arg("config"), py::arg("period"),
           "ValueError naming the field when the config is invalid.")
      .def("reset", &Sensors::reset, "Back to the seed, no previous sample.")
      .def(
          "sample",
          [](Sensors& s, double t, const Array& q, const Array& qd, const Array& qdd) {
            const py::ssize_t nd = kNumRigid + s.n_modes();
            const auto qv = checked_vector(q, "q", nd);
            const auto qdv = checked_vector(qd, "qd", nd);
            const auto qddv = checked_vector(qdd, "qdd", nd);
            Measurement m;
            raise_on(s.sample(t, qv, qdv, qddv, m), "Sensors.sample");
            return m;
          },
          py::arg("t"), py::arg("q"), py::arg("qd"), py::arg("qdd"), "One sample of the plant state: a Measurement.");

  py::class_<ActuatorConfig>(m, "ActuatorConfig", "The joint drives of the sampled closed loop (closed_loop.hpp).")
      .def(py::init<>(), "Pass-through: no limit, no lag, no delay.")
      .def_property(
          "torque_limit", [](const ActuatorConfig& c) { return Eigen::Vector3d(c.torque_limit); },
          [](ActuatorConfig& c, const Array& v) { c.torque_limit = axis_vector(v, "ActuatorConfig.torque_limit"); },
          "(3,) [N m] (inf = none)")
      .def_property(
          "torque_rate_limit", [](const ActuatorConfig& c) { return Eigen::Vector3d(c.torque_rate_limit); },
          [](ActuatorConfig& c, const Array& v) { c.torque_rate_limit = axis_vector(v, "ActuatorConfig.torque_rate_limit"); },
          "(3,) [N m/s] (inf = none)")
      .def_property(
          "bandwidth", [](const ActuatorConfig& c) { return Eigen::Vector3d(c.bandwidth); },
          [](ActuatorConfig& c, const Array& v) { c.bandwidth = axis_vector(v, "ActuatorConfig.bandwidth"); },
          "(3,) [rad/s] first-order lag (inf = none)")
      .def_property(
          "delay", [](const ActuatorConfig& c) { return Eigen::Vector3d(c.delay); },
          [](ActuatorConfig& c, const Array& v) { c.delay = axis_vector(v, "ActuatorConfig.delay"); },
          "(3,) [s] from the sample to the torque acting, a multiple of dt");

  // ---- simulation
  py::class_<SimulationConfig>(m, "SimulationConfig", "Closed-loop run settings (see closed_loop.hpp).")
      .def(py::init<>(), "Defaults of closed_loop.hpp: 8 s at dt = 1 ms, RK4, continuous mode.")
      .def_readwrite("duration", &SimulationConfig::duration, "[s] simulated time")
      .def_readwrite("dt", &SimulationConfig::dt, "[s] plant step")
      .def_property(
          "integrator", [](const SimulationConfig& c) { return std::string(integrator_name(c.integrator)); },
          [](SimulationConfig& c, const std::string& s) { c.integrator = parse_sim_integrator(s); },
          "'rk4', 'semi_implicit_euler' or 'generalized_alpha'")
      .def_readwrite("rho_inf", &SimulationConfig::rho_inf,
                     "generalized_alpha: spectral radius at infinite frequency in [0, 1] (1: no dissipation)")
      .def_property(
          "mode", [](const SimulationConfig& c) { return std::string(mode_name(c.mode)); },
          [](SimulationConfig& c, const std::string& s) { c.mode = parse_mode(s); },
          "'continuous' (the law at every integrator stage) or 'sampled' (torque held over control_period)")
      .def_readwrite("control_period", &SimulationConfig::control_period, "[s] controller period (sampled mode), a multiple of dt")
      .def_property(
          "acceleration_source", [](const SimulationConfig& c) { return std::string(source_name(c.acceleration_source)); },
          [](SimulationConfig& c, const std::string& s) { c.acceleration_source = parse_source(s); },
          "th'' fed to the RBF: 'previous' or 'finite_difference' (docs/conventions.md, E7)")
      .def_readwrite("record_every", &SimulationConfig::record_every, "record one sample every N plant steps")
      .def_property(
          "torque_saturation", [](const SimulationConfig& c) { return Eigen::Vector3d(c.torque_saturation); },
          [](SimulationConfig& c, const Array& v) {
            if (v.ndim() != 1 || v.shape(0) != 3) {
              throw py::value_error("SimulationConfig.torque_saturation must have shape (3,), got " + shape_text(v));
            }
            for (int i = 0; i < 3; ++i) {
              if (std::isnan(v.data()[i])) throw py::value_error("SimulationConfig.torque_saturation[" + std::to_string(i) + "] is NaN");
            }
            c.torque_saturation = Eigen::Map<const Vector3>(v.data());
          },
          "[N m] per-axis limit (inf = none).")
      .def_readwrite("max_abs_state", &SimulationConfig::max_abs_state, "divergence guard on max |q|, |q'|")
      .def_readwrite("max_abs_torque", &SimulationConfig::max_abs_torque, "[N m] divergence guard on max |tau|")
      .def_readwrite("max_energy", &SimulationConfig::max_energy, "[J] divergence guard on T + U")
      .def_readwrite("noise_angle_std", &SimulationConfig::noise_angle_std, "[rad] measured angle noise std")
      .def_readwrite("noise_rate_std", &SimulationConfig::noise_rate_std, "[rad/s] measured rate noise std")
      .def_readwrite("noise_modal_std", &SimulationConfig::noise_modal_std, "[m] measured eta noise std")
      .def_readwrite("noise_modal_rate_std", &SimulationConfig::noise_modal_rate_std, "[m/s] measured eta' noise std")
      .def_readwrite("quantization_angle", &SimulationConfig::quantization_angle, "[rad] encoder resolution (0 = none)")
      .def_readwrite("quantization_rate", &SimulationConfig::quantization_rate, "[rad/s] rate resolution (0 = none)")
      .def_readwrite("noise_seed", &SimulationConfig::noise_seed, "seed of the sensor noise")
      .def_readwrite("sensors", &SimulationConfig::sensors, "SensorConfig (sampled mode)")
      .def_readwrite("actuators", &SimulationConfig::actuators, "ActuatorConfig (sampled mode)");

  // ---- the flight controller file, read and written by the C++ library itself
  m.def("load_controller_config", &load_controller_config, py::arg("path"),
        "Read a controller configuration file exactly as a flight build does (ValueError naming the key and "
        "line on any defect).");
  m.def(
      "parse_controller_config",
      [](const std::string& text, const std::string& source) { return parse_controller_config_text(text, source); },
      py::arg("text"), py::arg("source") = "<string>", "As load_controller_config, from the file's text.");
  m.def(
      "read_controller_config",
      [](const std::string& path) {
        ControllerConfig config;
        char message[1024];
        const Status status = read_controller_config(path, config, message, sizeof message);
        return py::make_tuple(status == Status::kOk ? std::string("ok") : std::string(to_string(status)),
                              std::string(message), status == Status::kOk ? py::cast(config) : py::none());
      },
      py::arg("path"),
      "The no-exceptions entry point a flight build calls: (status, message, config or None); status is "
      "'ok' or the C++ status text, message the reader's refusal.");
  m.def("save_controller_config", &save_controller_config, py::arg("config"), py::arg("path"),
        "Write the file with the C++ writer (atomic: temporary file, then rename).");

  py::class_<ClosedLoop>(m, "ClosedLoop", "Plant + controller stepped together (continuous or sampled-data).")
      .def(py::init<const PlantParams&, const ControllerConfig&, const SimulationConfig&>(), py::arg("plant_params"),
           py::arg("controller_config"), py::arg("sim_config"),
           "Plant, controller and settings; every workspace sized here. ValueError naming a bad field.")
      .def_property_readonly("n_dof", [](const ClosedLoop& c) { return c.plant().n_dof(); }, "3 + n")
      .def_property_readonly("total_steps", &ClosedLoop::total_steps, "plant steps of the whole duration")
      .def_property_readonly("steps_per_control", &ClosedLoop::steps_per_control, "plant steps per control period")
      .def_property_readonly("plant_modes", &ClosedLoop::plant_modes, "modal coordinates of the plant")
      .def_property_readonly("model_modes", &ClosedLoop::model_modes, "modal coordinates of the controller's model")
      .def_property_readonly("saturated_steps", &ClosedLoop::saturated_steps, "plant steps with a limit active")
      .def_property_readonly("measurement", [](const ClosedLoop& c) { return c.last_measurement(); },
                             "the last Measurement the controller was given (sampled mode)")
      .def(
          "run",
          [](ClosedLoop& c, const Array& q0, const Array& qd0) { return run_loop(c, q0, qd0, c.controller()); },
          py::arg("q0"), py::arg("qd0"),
          "Reset to (q0, qd0) at t = 0 and run the whole duration in C++ (GIL released). Returns a dict of "
          "arrays t (N,), q, qd (N, n_dof), tau, th_d, th_h, e, f_hat, F (N, 3), weight_norm (N,) and status "
          "('' if ok), steps_completed, t_stop, wall_time_s (the C++ loop's time). On failure the rows up to it are kept.")
      .def(
          "run_with",
          [](ClosedLoop& c, py::object step, py::object reset, const std::string& name, const Array& q0,
             const Array& qd0) {
            PythonController law(std::move(step), std::move(reset), name);
            py::dict out = run_loop(c, q0, qd0, law);
            out["controller_error"] = law.error();
            out["controller_exception"] = law.exception();
            return out;
          },
          py::arg("step"), py::arg("reset"), py::arg("name"), py::arg("q0"), py::arg("qd0"),
          "As run, sampled mode, with a Python controller in the built-in one's place: step(t, measurement) -> (3,) "
          "torques, called once per control period with the GIL taken for the call only (measurement: a copy of "
          "the Measurement), reset() (or None) first. The dict adds controller_error (why the controller stopped the "
          "run, '' if it did not) and controller_exception (what it raised, or None).")
      .def(
          "reset",
          [](ClosedLoop& c, const Array& q0, const Array& qd0) {
            InUse::check_idle(&c, "ClosedLoop.reset");
            const py::ssize_t nd = c.plant().n_dof();
            c.reset(checked_vector(q0, "q0", nd), checked_vector(qd0, "qd0", nd));
          },
          py::arg("q0"), py::arg("qd0"), "Plant state (q0, qd0) ((n_dof,) each) at t = 0, controller reset, record cleared.")
      .def(
          "step",
          [](ClosedLoop& c) {
            InUse::check_idle(&c, "ClosedLoop.step");
            raise_on(c.step(), "ClosedLoop.step");
          },
          "One plant step of dt; RuntimeError with the status text on failure.")
      .def(
          "record",
          [](const ClosedLoop& c) {
            InUse::check_idle(&c, "ClosedLoop.record");
            return record_dict(c);
          },
          "The record so far, as run() returns it.")
      .def_property_readonly("status", [](const ClosedLoop& c) { return status_text(c.status()); }, "'' while ok, else why the run stopped")
      .def_property_readonly("steps", &ClosedLoop::steps, "plant steps done")
      .def_property_readonly("t", &ClosedLoop::time, "[s] current time")
      .def_property_readonly("q", [](const ClosedLoop& c) { return Eigen::VectorXd(c.q()); }, "(n_dof,) current state q")
      .def_property_readonly("qd", [](const ClosedLoop& c) { return Eigen::VectorXd(c.qd()); }, "(n_dof,) current q'")
      .def_property_readonly("tau", [](const ClosedLoop& c) { return Eigen::Vector3d(c.last_output().tau); },
                             "Last commanded torque (before saturation).");
}

}  // namespace flexspace::py_bindings
