// Thin layer over cpp/include/flexspace/dynamics and integrators: array conversion only.
#include <pybind11/stl.h>

#include <cmath>
#include <memory>

#include "common.hpp"
#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/dynamics/modal_analysis.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"
#include "flexspace/integrators/integrators.hpp"

namespace flexspace::py_bindings {

namespace {

Integrator parse_integrator(const std::string& name) {
  if (name == "rk4") return Integrator::kRK4;
  if (name == "semi_implicit_euler") return Integrator::kSemiImplicitEuler;
  if (name == "generalized_alpha") return Integrator::kGeneralizedAlpha;
  throw py::value_error("integrator = '" + name +
                        "' is unknown: use 'rk4', 'semi_implicit_euler' or 'generalized_alpha'");
}

// The generalized-alpha spectral radius of the handle's workspace (a ValueError naming rho_inf).
void set_rho_inf(IntegratorWorkspace& ws, double rho_inf) {
  if (ws.generalized_alpha().rho_inf == rho_inf) return;  // keeps the history of a continued run
  GeneralizedAlphaOptions o = ws.generalized_alpha();
  o.rho_inf = rho_inf;
  try {
    ws.set_generalized_alpha(o);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
}

JointCondition parse_joints(const std::string& name) {
  if (name == "free") return JointCondition::kFree;
  if (name == "locked") return JointCondition::kLocked;
  if (name == "clamped") return JointCondition::kClamped;
  throw py::value_error("joints = '" + name + "' is unknown: use 'free', 'locked' or 'clamped'");
}

// A double as Python prints it (shortest round-trip; std::to_string prints 1e-12 as 0.000000).
std::string repr(double v) { return std::string(py::repr(py::float_(v))); }

void check_dt(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw py::value_error("dt = " + repr(dt) + " is invalid: must be positive and finite");
}

// The in-place state of `step`: a float64 numpy array (not a list, which would be copied and the
// result lost) of the right length, writable and contiguous, with finite entries.
Eigen::Map<Eigen::VectorXd> in_place_state(const py::object& obj, const char* name, py::ssize_t size) {
  const double* p = float64_vector_data(obj, size);
  if (!p || !(py::detail::array_proxy(obj.ptr())->flags & py::detail::npy_api::NPY_ARRAY_WRITEABLE_)) {
    refuse_non_real(obj, name);
    if (!py::isinstance<py::array>(obj)) {
      throw py::value_error(std::string(name) + " must be a numpy float64 array of shape (" + std::to_string(size) +
                            ",) (it is updated in place), got " + std::string(py::str(py::type::of(obj).attr("__name__"))));
    }
    auto a = py::reinterpret_borrow<py::array>(obj);
    p = writable_vector(a, name, size).data();
  }
  for (py::ssize_t i = 0; i < size; ++i) {
    if (!std::isfinite(p[i])) throw py::value_error(std::string(name) + "[" + std::to_string(i) + "] = " + repr(p[i]) + " is not finite");
  }
  return Eigen::Map<Eigen::VectorXd>(const_cast<double*>(p), size);
}

// The plant as Python sees it: a Model plus one workspace. Not thread-safe (one per thread).
struct PlantHandle {
  explicit PlantHandle(const PlantParams& p) : model(p), data(model), ws(model) {}
  Model model;
  Data data;
  IntegratorWorkspace ws;
  py::ssize_t nd() const { return model.n_dof(); }
};

}  // namespace

void expose_dynamics(py::module_& m) {
  py::enum_<ShapeFamily>(m, "ShapeFamily", "Assumed-mode shape family: cantilever eigenfunctions or polynomials (x/l2)^(i+1).")
      .value("cantilever", ShapeFamily::kCantilever)
      .value("polynomial", ShapeFamily::kPolynomial);

  py::class_<PlantParams>(m, "PlantParamsCpp", "C++ PlantParams (use flexspace.PlantParams).")
      .def(py::init<>(), "The paper's parameter set.")
      .def_readwrite("m0", &PlantParams::m0, "[kg] base mass")
      .def_readwrite("l0", &PlantParams::l0, "[m] base centroid to joint 1")
      .def_readwrite("J0", &PlantParams::J0, "[kg m^2] base inertia about its centroid")
      .def_readwrite("m1", &PlantParams::m1, "[kg] rigid link mass")
      .def_readwrite("l1", &PlantParams::l1, "[m] rigid link length")
      .def_readwrite("a1", &PlantParams::a1, "[m] joint 1 to the rigid link's centroid")
      .def_readwrite("J1", &PlantParams::J1, "[kg m^2] rigid link inertia about its centroid")
      .def_readwrite("l2", &PlantParams::l2, "[m] flexible link length")
      .def_readwrite("rho", &PlantParams::rho, "[kg/m] flexible link linear density")
      .def_readwrite("EI", &PlantParams::EI, "[N m^2] flexible link bending stiffness")
      .def_readwrite("n_modes", &PlantParams::n_modes, "assumed modes n, 1..MAX_MODES")
      .def_readwrite("shapes", &PlantParams::shapes, "ShapeFamily of the assumed modes")
      .def_readwrite("damping_ratio", &PlantParams::damping_ratio, "modal damping ratio per mode (MAX_MODES entries, first n used)")
      .def_readwrite("rotor_inertia", &PlantParams::rotor_inertia, "[kg m^2] (2,) motor rotor inertia of joints 1 and 2 (0 = none)")
      .def_readwrite("gear_ratio", &PlantParams::gear_ratio, "[-] (2,) gear ratios of joints 1 and 2 (rotor rate / joint rate)")
      .def_readwrite("tip_mass", &PlantParams::tip_mass, "[kg] payload point mass at the flexible link's tip")
      .def_readwrite("tip_inertia", &PlantParams::tip_inertia, "[kg m^2] payload inertia turning with the tip's tangent");

  m.def("validation_error", &validation_error, "validation_error(params) -> str: empty if the PlantParamsCpp is valid, else a message naming the field.");
  m.def("cantilever_root", &cantilever_root, py::arg("i"), "z_i = b_i l2, the i-th root (i >= 1) of 1 + cos z cosh z = 0 (dimensionless).");
  m.def(
      "shape_function",
      [](ShapeFamily f, int i, double l2, const Array& x, int derivative) {
        Array out(x.request().shape);
        for (py::ssize_t k = 0; k < x.size(); ++k) out.mutable_data()[k] = shape_function(f, i, l2, x.data()[k], derivative);
        return out;
      },
      py::arg("family"), py::arg("i"), py::arg("l2"), py::arg("x"), py::arg("derivative") = 0,
      "phi_i(x) or its derivative (0..4) for shape family `family` on a link of length l2 [m], at the\n"
      "abscissae x [m] (array of any shape; the result has that shape; phi is dimensionless, its k-th\n"
      "derivative in 1/m^k).");

  py::class_<PlantHandle>(m, "PlantCore", "Model and workspaces of one plant (the base of flexspace.Plant); one per thread.")
      .def(py::init<const PlantParams&>(), py::arg("params"), "ValueError naming the field when params is invalid.")
      .def_property_readonly("n_modes", [](const PlantHandle& p) { return p.model.n_modes(); }, "assumed modes n")
      .def_property_readonly("n_dof", [](const PlantHandle& p) { return p.model.n_dof(); }, "3 + n")
      .def_property_readonly("total_mass", [](const PlantHandle& p) { return p.model.total_mass(); }, "[kg] m0 + m1 + rho l2 + tip_mass")
      .def_property_readonly("stiffness", [](const PlantHandle& p) { return Eigen::MatrixXd(p.model.stiffness()); }, "(n, n) [N m] K_ij = EI int phi_i'' phi_j'' dx")
      .def_property_readonly("damping", [](const PlantHandle& p) { return Eigen::MatrixXd(p.model.damping()); }, "(n, n) [N m s] modal damping matrix")
      .def_property_readonly("wavenumbers", [](const PlantHandle& p) { return Eigen::VectorXd(p.model.wavenumbers()); }, "(n,) [rad/m] cantilever wavenumbers b_i (NaN for other families)")
      .def_property_readonly("shape_gram", [](const PlantHandle& p) { return Eigen::MatrixXd(p.model.shape_gram()); }, "(n, n) [m] int phi_i phi_j dx")
      .def_property_readonly("shape_integral", [](const PlantHandle& p) { return Eigen::VectorXd(p.model.shape_integral()); }, "(n,) [m] int phi_i dx")
      .def_property_readonly(
          "shape_first_moment", [](const PlantHandle& p) { return Eigen::VectorXd(p.model.shape_first_moment()); },
          "(n,) [m^2] int x phi_i dx")
      .def(
          "mass_matrix",
          [](PlantHandle& p, ArrayArg q) {
            Array kq;
            return finite_result(Eigen::MatrixXd(mass_matrix(p.model, p.data, vector_arg(q, "q", p.nd(), kq))),
                                 "mass_matrix");
          },
          py::arg("q"),
          "Mass matrix D(q), (n_dof, n_dof), symmetric positive definite [kg m^2, kg m, kg].\nq: (n_dof,) = (th0, th1, th2, eta_1..eta_n) [rad, m].")
      .def(
          "bias_forces",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd) {
            Array kq, kqd;
            return finite_result(Eigen::VectorXd(bias_forces(p.model, p.data, vector_arg(q, "q", p.nd(), kq),
                                                             vector_arg(qd, "qd", p.nd(), kqd))),
                                 "bias_forces");
          },
          py::arg("q"), py::arg("qd"),
          "Bias forces h(q, q') = C q' + [0; K eta + C_d eta'], (n_dof,) [N m, N].\nq: (n_dof,) = (th0, th1, th2, eta_1..eta_n) [rad, m]; qd: (n_dof,) = q'.")
      .def(
          "inverse_dynamics",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd, ArrayArg qdd) {
            Array kq, kqd, kqdd;
            return finite_result(Eigen::VectorXd(inverse_dynamics(p.model, p.data, vector_arg(q, "q", p.nd(), kq),
                                                                  vector_arg(qd, "qd", p.nd(), kqd),
                                                                  vector_arg(qdd, "qdd", p.nd(), kqdd))),
                                 "inverse_dynamics");
          },
          py::arg("q"), py::arg("qd"), py::arg("qdd"),
          "Generalized force D(q) q'' + h(q, q'), (n_dof,) [N m, N], without forming D: [tau; 0] when\n"
          "qdd is the free motion under tau. q, qd, qdd: (n_dof,).")
      .def(
          "forward_dynamics",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd, ArrayArg tau) {
            Array kq, kqd, ktau;
            raise_on(forward_dynamics(p.model, p.data, vector_arg(q, "q", p.nd(), kq), vector_arg(qd, "qd", p.nd(), kqd),
                                      vector_arg(tau, "tau", 3, ktau)),
                     "forward_dynamics");
            const auto& acc = p.data.acceleration;
            if (!acc.allFinite()) finite_result(acc.head(p.nd()).eval(), "forward_dynamics");  // raises
            Array out(p.nd());  // written directly: no Eigen temporary, no capsule
            std::copy(acc.data(), acc.data() + p.nd(), out.mutable_data());
            return out;
          },
          py::arg("q"), py::arg("qd"), py::arg("tau"),
          "q'' (n_dof,) [rad/s^2, m/s^2] from D q'' + h = [tau; 0].\nq: (n_dof,) = (th0, th1, th2, eta_1..eta_n) [rad, m]; qd: (n_dof,); tau: (3,) [N m].")
      .def(
          "reduced_dynamics",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd) {
            Array kq, kqd;
            reduced_dynamics(p.model, p.data, vector_arg(q, "q", p.nd(), kq), vector_arg(qd, "qd", p.nd(), kqd));
            return py::make_tuple(finite_result(Eigen::Matrix3d(p.data.reduced_mass), "reduced_dynamics"),
                                  finite_result(Eigen::Vector3d(p.data.reduced_bias), "reduced_dynamics"));
          },
          py::arg("q"), py::arg("qd"),
          "(D_req (3, 3) [kg m^2], C_req (3,) [N m]) with D_req th'' + C_req = tau exactly\n"
          "(the flexible rows eliminated). q, qd: (n_dof,).")
      .def(
          "kinetic_energy",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd) {
            Array kq, kqd;
            return finite_result(
                kinetic_energy(p.model, p.data, vector_arg(q, "q", p.nd(), kq), vector_arg(qd, "qd", p.nd(), kqd)),
                "kinetic_energy");
          },
          py::arg("q"), py::arg("qd"), "Kinetic energy T [J] (exact, base translation eliminated). q, qd: (n_dof,).")
      .def(
          "potential_energy",
          [](PlantHandle& p, ArrayArg q) {
            Array kq;
            return finite_result(potential_energy(p.model, vector_arg(q, "q", p.nd(), kq)), "potential_energy");
          },
          py::arg("q"), "Elastic energy U = eta^T K eta / 2 [J]. q: (n_dof,).")
      .def(
          "energy",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd) {
            Array kq, kqd;
            return finite_result(
                total_energy(p.model, p.data, vector_arg(q, "q", p.nd(), kq), vector_arg(qd, "qd", p.nd(), kqd)), "energy");
          },
          py::arg("q"), py::arg("qd"), "Total energy T + U [J]. q, qd: (n_dof,).")
      .def(
          "angular_momentum",
          [](PlantHandle& p, ArrayArg q, ArrayArg qd) {
            Array kq, kqd;
            return finite_result(
                angular_momentum(p.model, vector_arg(q, "q", p.nd(), kq), vector_arg(qd, "qd", p.nd(), kqd)),
                "angular_momentum");
          },
          py::arg("q"), py::arg("qd"),
          "Angular momentum about the system centre of mass [N m s] (conserved when tau0 = 0). q, qd: (n_dof,).")
      .def(
          "center_of_mass_offset",
          [](PlantHandle& p, ArrayArg q) {
            Array kq;
            return finite_result(Eigen::Vector2d(center_of_mass_offset(p.model, vector_arg(q, "q", p.nd(), kq))),
                                 "center_of_mass_offset");
          },
          py::arg("q"), "(2,) system centre of mass relative to the base centroid [m], inertial axes. q: (n_dof,).")
      .def(
          "body_positions",
          [](PlantHandle& p, ArrayArg q) {
            Array kq;
            const BodyPositions b = body_positions(p.model, vector_arg(q, "q", p.nd(), kq));
            py::dict d;
            d["base"] = finite_result(Eigen::Vector2d(b.base), "body_positions");
            d["joint1"] = finite_result(Eigen::Vector2d(b.joint1), "body_positions");
            d["link1_centroid"] = finite_result(Eigen::Vector2d(b.link1_centroid), "body_positions");
            d["joint2"] = finite_result(Eigen::Vector2d(b.joint2), "body_positions");
            d["tip"] = finite_result(Eigen::Vector2d(b.tip), "body_positions");
            return d;
          },
          py::arg("q"),
          "dict of (2,) points [m] (base, joint1, link1_centroid, joint2, tip), inertial axes, system centre of\n"
          "mass at the origin. q: (n_dof,).")
      .def(
          "flexible_link_points",
          [](PlantHandle& p, ArrayArg q, ArrayArg x_arg) {
            Array kq;
            const auto qv = vector_arg(q, "q", p.nd(), kq);
            const Array x = float_array(x_arg, "x");
            const double l2 = p.model.params().l2;
            for (py::ssize_t k = 0; k < x.size(); ++k) {
              const double xk = x.data()[k];
              if (!(xk >= 0.0 && xk <= l2)) {
                throw py::value_error("x[" + std::to_string(k) + "] = " + repr(xk) + " is invalid: must lie on the link, 0 <= x <= l2 = " + repr(l2));
              }
            }
            RowMatrix out(x.size(), 2);
            for (py::ssize_t k = 0; k < x.size(); ++k) out.row(k) = flexible_link_point(p.model, qv, x.data()[k]).transpose();
            return finite_result(std::move(out), "flexible_link_points");
          },
          py::arg("q"), py::arg("x"),
          "(len(x), 2) [m] points of the deformed flexible link at abscissae x [m] (0 <= x <= l2), same frame as\n"
          "body_positions. q: (n_dof,).")
      .def(
          "modal_analysis",
          [](PlantHandle& p, ArrayArg q, const std::string& joints) {
            Array kq;
            const ModalAnalysis a =
                modal_analysis(p.model, Eigen::VectorXd(vector_arg(q, "q", p.nd(), kq)), parse_joints(joints));
            return py::make_tuple(finite_result(a.frequencies_rad_s, "modal_analysis"),
                                  finite_result(a.mode_shapes, "modal_analysis"));
          },
          py::arg("q"), py::arg("joints") = "free",
          "(frequencies (n,) [rad/s], mode shapes (n, n) in eta space as columns) of the linearisation about q at\n"
          "rest. joints: 'free', 'locked' (joints 1-2) or 'clamped' (base attitude too). q: (n_dof,).")
      .def(
          "step",
          [](PlantHandle& p, const py::object& q, const py::object& qd, ArrayArg tau, double dt,
             const std::string& integrator, double rho_inf) {
            InUse::check_idle(&p, "Plant.step");
            auto qm = in_place_state(q, "q", p.nd());
            auto qdm = in_place_state(qd, "qd", p.nd());
            Array ktau;
            const auto tauv = vector_arg(tau, "tau", 3, ktau);
            const std::size_t state_bytes = sizeof(double) * static_cast<std::size_t>(p.nd()), tau_bytes = 3 * sizeof(double);
            if (overlaps(qm.data(), state_bytes, qdm.data(), state_bytes) ||
                overlaps(qm.data(), state_bytes, tauv.data(), tau_bytes) ||
                overlaps(qdm.data(), state_bytes, tauv.data(), tau_bytes)) {
              throw py::value_error("q, qd and tau share memory (the same array or views of one): q and qd are "
                                    "updated in place, so each must be an array of its own");
            }
            check_dt(dt);
            set_rho_inf(p.ws, rho_inf);
            raise_on(integrator_step(p.model, p.data, p.ws, parse_integrator(integrator), qm, qdm,
                                     Eigen::Map<const Eigen::Vector3d>(tauv.data()), dt),
                     "step");
          },
          py::arg("q"), py::arg("qd"), py::arg("tau"), py::arg("dt"), py::arg("integrator") = "rk4",
          py::arg("rho_inf") = 1.0,
          "Advance q, qd ((n_dof,) float64 arrays, modified in place) by dt [s] with tau (3,) [N m] held;\n"
          "integrator 'rk4', 'semi_implicit_euler' or 'generalized_alpha' (rho_inf: its spectral radius at\n"
          "infinite frequency in [0, 1], 1 = no numerical dissipation). RuntimeError with the status when the\n"
          "state would become non-finite or the implicit iteration does not converge (q, qd unchanged).")
      .def(
          "_rollout",
          [](PlantHandle& p, ArrayArg q0, ArrayArg qd0, ArrayArg tau_arg, int steps, double dt,
             const std::string& integrator, double rho_inf) {
            Array kq0, kqd0;
            const auto q0v = vector_arg(q0, "q0", p.nd(), kq0);
            const auto qd0v = vector_arg(qd0, "qd0", p.nd(), kqd0);
            const Array tau = float_array(tau_arg, "tau");
            if (steps < 0) throw py::value_error("steps = " + std::to_string(steps) + " is invalid: must be >= 0");
            check_dt(dt);
            const bool per_step = tau.ndim() == 2;
            if (per_step ? (tau.shape(0) != steps || tau.shape(1) != 3) : (tau.ndim() != 1 || tau.shape(0) != 3)) {
              throw py::value_error("tau must have shape (3,) or (steps, 3) = (" + std::to_string(steps) + ", 3)");
            }
            for (py::ssize_t k = 0; k < tau.size(); ++k) {
              if (!std::isfinite(tau.data()[k])) throw py::value_error("tau contains NaN or inf at flat index " + std::to_string(k));
            }
            const Integrator method = parse_integrator(integrator);
            set_rho_inf(p.ws, rho_inf);
            const InUse one_thread(&p, "Plant.rollout");  // runs with the GIL released
            p.ws.restart();  // a rollout starts afresh from q0, qd0
            RowMatrix Q(steps + 1, p.nd()), QD(steps + 1, p.nd());
            RolloutResult r;
            {
              py::gil_scoped_release release;
              r = rollout(p.model, p.data, p.ws, method, q0v, qd0v, tau.data(), per_step, steps, dt, Q.data(), QD.data());
            }
            const int rows = (r.status == Status::kOk ? steps : r.steps_completed) + 1;
            return py::make_tuple(RowMatrix(Q.topRows(rows)), RowMatrix(QD.topRows(rows)), r.steps_completed,
                                  std::string(r.status == Status::kOk ? "" : to_string(r.status)));
          },
          py::arg("q0"), py::arg("qd0"), py::arg("tau"), py::arg("steps"), py::arg("dt"), py::arg("integrator") = "rk4",
          py::arg("rho_inf") = 1.0,
          "(q (N+1, n_dof), qd (N+1, n_dof), steps_completed, status) of `steps` steps of dt [s] from (q0, qd0);\n"
          "tau (3,) held or (steps, 3) per step [N m]; rho_inf for generalized_alpha. Use flexspace.Plant.rollout.");
}

}  // namespace flexspace::py_bindings
