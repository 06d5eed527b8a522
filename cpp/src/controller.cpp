#include "flexspace/control/controller.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <string>

#include "format.hpp"
#include "refuse.hpp"

namespace flexspace {

namespace {

std::string positive_error(const Vector3& v, const char* field) {
  for (int i = 0; i < 3; ++i) {
    if (!(v(i) > 0.0) || !std::isfinite(v(i))) {
      return std::string(field) + "[" + std::to_string(i) + "] = " + detail::format_number(v(i)) +
             " must be positive and finite";
    }
  }
  return {};
}

// A gain (schedule) of `what`.`gain`: axes both empty or both strictly increasing, one 3 x m gain
// per node, all finite.
std::string schedule_error(const char* what, const char* gain, const char* shape, const std::vector<double>& ax1,
                           const std::vector<double>& ax2, const std::vector<double>& K, std::size_t m, int n_modes) {
  const std::string where(what);
  if (ax1.empty() != ax2.empty()) {
    return where + ".schedule_theta1 and schedule_theta2 must both be given or both be empty (got " +
           std::to_string(ax1.size()) + " and " + std::to_string(ax2.size()) + " knots)";
  }
  const struct {
    const char* name;
    const std::vector<double>& axis;
  } axes[] = {{"schedule_theta1", ax1}, {"schedule_theta2", ax2}};
  for (const auto& a : axes) {
    for (std::size_t i = 0; i < a.axis.size(); ++i) {
      if (!std::isfinite(a.axis[i]) || (i > 0 && !(a.axis[i] > a.axis[i - 1]))) {
        return where + "." + a.name + "[" + std::to_string(i) + "] = " + detail::format_number(a.axis[i]) +
               " must be finite and strictly increasing" +
               (i > 0 ? " (previous knot " + detail::format_number(a.axis[i - 1]) + ")" : std::string());
      }
    }
  }
  const std::size_t nodes = ax1.empty() ? 1 : ax1.size() * ax2.size();
  if (K.size() != nodes * kNumRigid * m) {
    const std::string expected = nodes == 1 ? std::string(shape) : std::to_string(nodes) + " grid nodes x " + shape;
    return where + "." + gain + " has " + std::to_string(K.size()) + " entries, expected " + expected + " = " +
           std::to_string(nodes * kNumRigid * m) + " (n = " + std::to_string(n_modes) + ")";
  }
  for (std::size_t i = 0; i < K.size(); ++i) {
    if (!std::isfinite(K[i])) {
      return where + "." + gain + "[" + std::to_string(i / m) + "][" + std::to_string(i % m) +
             "] = " + detail::format_number(K[i]) + " is not finite";
    }
  }
  return {};
}

// value > 0 (infinity allowed: "no bound"), never NaN.
std::string bound_error(double v, const char* field) {
  return v > 0.0 ? std::string()
                 : std::string("SafetyConfig.") + field + " = " + detail::format_number(v) +
                       " must be positive (inf: no bound)";
}

std::string safety_error(const SafetyConfig& g) {
  if (!(g.time_tolerance > 0.0 && g.time_tolerance <= 0.5)) {
    return "SafetyConfig.time_tolerance = " + detail::format_number(g.time_tolerance) +
           " must be in (0, 0.5] periods";
  }
  const std::pair<const Vector3&, const char*> vectors[] = {
      {g.angle_bound, "angle_bound"}, {g.rate_bound, "rate_bound"}, {g.torque_limit, "torque_limit"}};
  for (const auto& [v, field] : vectors) {
    for (int i = 0; i < kNumRigid; ++i) {
      if (std::string e = bound_error(v(i), field); !e.empty()) {
        return "SafetyConfig." + std::string(field) + "[" + std::to_string(i) + "]" + e.substr(e.find(" = "));
      }
    }
  }
  const std::pair<double, const char*> scalars[] = {{g.modal_bound, "modal_bound"},
                                                    {g.modal_rate_bound, "modal_rate_bound"},
                                                    {g.tracking_error, "tracking_error"},
                                                    {g.diverged_error, "diverged_error"},
                                                    {g.diverged_torque, "diverged_torque"}};
  for (const auto& [v, field] : scalars) {
    if (std::string e = bound_error(v, field); !e.empty()) return e;
  }
  if (!(g.t_settle >= 0.0) || !std::isfinite(g.t_settle)) {
    return "SafetyConfig.t_settle = " + detail::format_number(g.t_settle) + " must be finite and >= 0 s";
  }
  return {};
}

std::string observer_lqr_error(const ObserverLqrConfig& o, int n_modes) {
  if (!(o.period >= kMinControlPeriod && o.period <= kMaxControlPeriod)) {
    return "ObserverLqrConfig.period = " + detail::format_number(o.period) + " must be in " +
           detail::format_number(kMinControlPeriod) + ".." + detail::format_number(kMaxControlPeriod) + " s";
  }
  if (!(o.observer_gain > 0.0 && o.observer_gain <= 1.0)) {
    return "ObserverLqrConfig.observer_gain = " + detail::format_number(o.observer_gain) + " must be in (0, 1]";
  }
  if (o.prediction != ObserverLqrConfig::Prediction::kCommanded &&
      o.prediction != ObserverLqrConfig::Prediction::kNominalNow) {
    return "ObserverLqrConfig.prediction = " + std::to_string(static_cast<int>(o.prediction)) + " is unknown";
  }
  return schedule_error("ObserverLqrConfig", "K", "3*(2n+9)", o.schedule_theta1, o.schedule_theta2, o.K,
                        2 * static_cast<std::size_t>(n_modes) + 3 * kNumRigid, n_modes);
}

// One gain per node from the flat row-major vector.
template <class Gain>
GainSchedule<Gain> make_schedule(const std::vector<double>& ax1, const std::vector<double>& ax2,
                                 const std::vector<double>& K, int cols) {
  const std::size_t nodes = ax1.empty() ? 1 : ax1.size() * ax2.size();
  std::vector<Gain> gains;
  gains.reserve(nodes);
  for (std::size_t k = 0; k < nodes; ++k) {
    Gain G = Gain::Zero(kNumRigid, cols);
    for (int i = 0; i < kNumRigid; ++i)
      for (int j = 0; j < cols; ++j) G(i, j) = K[(k * kNumRigid + i) * cols + j];
    gains.push_back(G);
  }
  return GainSchedule<Gain>(ax1, ax2, std::move(gains));
}

// The design's matrices sized for the model's n and its gauges, finite; limits positive.
std::string output_feedback_error(const OutputFeedbackConfig& o, int n_modes, double l2) {
  if (n_modes > kMaxOutputFeedbackModes) {
    return "OutputFeedbackConfig: the model's n_modes = " + std::to_string(n_modes) +
                                " exceeds the output-feedback step's " + std::to_string(kMaxOutputFeedbackModes);
  }
  if (!(o.period >= kMinControlPeriod && o.period <= kMaxControlPeriod)) {
    return "OutputFeedbackConfig.period = " + detail::format_number(o.period) + " must be in " +
           detail::format_number(kMinControlPeriod) + ".." + detail::format_number(kMaxControlPeriod) + " s";
  }
  if (o.gauges.size() > static_cast<std::size_t>(kMaxStrainGauges)) {
    return "OutputFeedbackConfig.gauges has " + std::to_string(o.gauges.size()) +
                                " stations, at most " + std::to_string(kMaxStrainGauges);
  }
  for (std::size_t j = 0; j < o.gauges.size(); ++j) {
    const double x = o.gauges[j];
    if (!(x >= 0.0 && x <= l2) || (j > 0 && !(x > o.gauges[j - 1]))) {
      return "OutputFeedbackConfig.gauges[" + std::to_string(j) + "] = " + detail::format_number(x) +
             " m: the stations must lie on the flexible link, in [0, l2 = " + detail::format_number(l2) +
             " m], strictly increasing";
    }
  }
  const std::size_t nd = kNumRigid + static_cast<std::size_t>(n_modes), ns = 2 * nd, G = o.gauges.size();
  const struct {
    const char* name;
    const std::vector<double>& v;
    std::size_t rows, cols;
  } blocks[] = {{"Ad", o.Ad, ns, ns},
                {"Bd", o.Bd, ns, kNumRigid},
                {"Bf", o.Bf, ns, static_cast<std::size_t>(n_modes)},
                {"L", o.L, ns + kNumRigid, 2 * kNumRigid + G},
                {"K", o.K, kNumRigid, ns + 2 * kNumRigid}};
  for (const auto& b : blocks) {
    if (b.v.size() != b.rows * b.cols) {
      return std::string("OutputFeedbackConfig.") + b.name + " has " + std::to_string(b.v.size()) +
                                  " entries, expected " + std::to_string(b.rows) + " x " + std::to_string(b.cols) +
                                  " (n = " + std::to_string(n_modes) + ", " + std::to_string(G) + " gauges)";
    }
    for (std::size_t i = 0; i < b.v.size(); ++i) {
      if (!std::isfinite(b.v[i])) {
        return std::string("OutputFeedbackConfig.") + b.name + "[" + std::to_string(i / b.cols) +
                                    "][" + std::to_string(i % b.cols) + "] = " + detail::format_number(b.v[i]) +
                                    " is not finite";
      }
    }
  }
  for (int i = 0; i < kNumRigid; ++i) {
    if (!(o.torque_limit(i) > 0.0)) {
      return "OutputFeedbackConfig.torque_limit[" + std::to_string(i) +
                                  "] = " + detail::format_number(o.torque_limit(i)) + " must be positive";
    }
    if (!(o.torque_rate_limit(i) > 0.0)) {
      return "OutputFeedbackConfig.torque_rate_limit[" + std::to_string(i) +
                                  "] = " + detail::format_number(o.torque_rate_limit(i)) + " must be positive";
    }
  }
  return {};
}

const ControllerConfig& validated(const ControllerConfig& c, int n_modes) {
  if (std::string e = validation_error(c, n_modes); !e.empty()) detail::refuse(e);
  return c;
}

RbfNetwork make_rbf(const ControllerConfig& c, int n_modes) {
  return c.use_rbf ? RbfNetwork(c.rbf, n_modes) : RbfNetwork();
}

}  // namespace

std::string validation_error(const ControllerConfig& c, int n_modes) {
  if (n_modes < 1 || n_modes > kMaxModes) {
    return "Controller: n_modes = " + std::to_string(n_modes) + " must be in 1.." + std::to_string(kMaxModes);
  }
  if (std::string e = validation_error(c.nominal); !e.empty()) return "ControllerConfig.nominal: " + e;
  if (c.nominal.params.n_modes != n_modes) {
    return "ControllerConfig.nominal.params.n_modes = " + std::to_string(c.nominal.params.n_modes) +
           " must equal the plant's (measured) n_modes = " + std::to_string(n_modes);
  }
  const bool observer = c.structure == ControlStructure::kObserverLqr;
  const bool output_feedback = c.structure == ControlStructure::kOutputFeedback;
  if (!observer && !output_feedback && c.structure != ControlStructure::kPaper) {
    return "ControllerConfig.structure = " + std::to_string(static_cast<int>(c.structure)) + " is unknown";
  }
  if (std::string e = positive_error(c.kp, "ControllerConfig.kp"); !e.empty()) return e;
  if (std::string e = positive_error(c.kv, "ControllerConfig.kv"); !e.empty()) return e;
  if (c.use_rbf) {
    if (observer || output_feedback) {
      return std::string("ControllerConfig.use_rbf = true with structure = ") +
             (observer ? "observer_lqr" : "output_feedback") +
             ": the flight structures have no RBF compensation (use_rbf = false)";
    }
    if (std::string e = RbfNetwork::validation_error(c.rbf, n_modes); !e.empty()) return "ControllerConfig.rbf: " + e;
  }
  if (c.hybrid.enabled) {
    if (std::string e = positive_error(c.hybrid.a, "HybridConfig.a"); !e.empty()) return e;
    if (std::string e = positive_error(c.hybrid.b, "HybridConfig.b"); !e.empty()) return e;
    if (std::string e = schedule_error("HybridConfig", "K_F", "3*(2n+6)", c.hybrid.schedule_theta1,
                                       c.hybrid.schedule_theta2, c.hybrid.K_F,
                                       2 * static_cast<std::size_t>(n_modes) + 2 * kNumRigid, n_modes);
        !e.empty()) {
      return e;
    }
  }
  if (observer) {
    if (std::string e = observer_lqr_error(c.observer_lqr, n_modes); !e.empty()) return e;
  }
  if (output_feedback) {
    if (std::string e = output_feedback_error(c.output_feedback, n_modes, c.nominal.params.l2); !e.empty()) return e;
  }
  if (!(c.start_blend.time >= 0.0) || !std::isfinite(c.start_blend.time)) {
    return "StartBlendConfig.time = " + detail::format_number(c.start_blend.time) + " must be finite and >= 0 s";
  }
  return safety_error(c.safety);
}

namespace {
constexpr Controller::EvaluateKernel kEvaluate[kMaxModes] = {
    &Controller::evaluate_fixed<1>, &Controller::evaluate_fixed<2>, &Controller::evaluate_fixed<3>,
    &Controller::evaluate_fixed<4>, &Controller::evaluate_fixed<5>, &Controller::evaluate_fixed<6>,
    &Controller::evaluate_fixed<7>, &Controller::evaluate_fixed<8>, &Controller::evaluate_fixed<9>,
    &Controller::evaluate_fixed<10>, &Controller::evaluate_fixed<11>, &Controller::evaluate_fixed<12>};
}  // namespace

Controller::Controller(const ControllerConfig& config, int n_modes)
    : Controller(Prevalidated{}, validated(config, n_modes), n_modes) {}

Controller::Controller(Prevalidated, const ControllerConfig& config, int n_modes)
    : config_(config), n_modes_(n_modes), nominal_(config_.nominal), rbf_(make_rbf(config_, n_modes)),
      of_data_(nominal_.model()) {
  const int m = 2 * n_modes_ + 2 * kNumRigid;
  K_F_ = LqrGain::Zero(kNumRigid, m);
  if (config_.hybrid.enabled) {
    hybrid_schedule_ = make_schedule<LqrGain>(config_.hybrid.schedule_theta1, config_.hybrid.schedule_theta2,
                                              config_.hybrid.K_F, m);
    K_F_ = hybrid_schedule_.node(0);
  }
  if (config_.use_rbf && config_.rbf.P.size() == 36) {
    // |P B|_2 with B = [0; I]: the largest singular value of the right 6 x 3 block of P.
    Eigen::Matrix<double, 6, 3> PB;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 3; ++j) PB(i, j) = config_.rbf.P[i * 6 + 3 + j];
    rbf_update_norm_ = std::sqrt((PB.transpose() * PB).eigenvalues().real().maxCoeff());
  }
  const int mo = 2 * n_modes_ + 3 * kNumRigid;
  K_obs_ = ObserverLqrGain::Zero(kNumRigid, mo);
  if (config_.structure == ControlStructure::kObserverLqr) {
    const ObserverLqrConfig& o = config_.observer_lqr;
    observer_schedule_ = make_schedule<ObserverLqrGain>(o.schedule_theta1, o.schedule_theta2, o.K, mo);
    K_obs_ = observer_schedule_.node(0);
    for (int i = 0; i < kNumRigid; ++i) {
      discretize_command_generator(config_.hybrid.a(i), config_.hybrid.b(i), o.period, generator_Ad_[i],
                                   generator_Bd_[i]);
    }
  }
  features_ = RbfInput::Zero(rbf_feature_count(n_modes_));
  measured_q_ = VectorX::Zero(n_dof());
  measured_qd_ = VectorX::Zero(n_dof());
  evaluate_kernel_ = kEvaluate[n_modes_ - 1];
  observer_lqr_kernel_ = observer_lqr_kernel_for(n_modes_);
  if (config_.structure == ControlStructure::kOutputFeedback) {
    setup_output_feedback();
    output_feedback_kernel_ = output_feedback_kernel_for(n_modes_);
  }
  state_ = initial_state();
  scratch_derivative_ = initial_state();
  scratch_derivative_.W.setZero();
}

Status Controller::create(const ControllerConfig& config, int n_modes, std::optional<Controller>& out, char* message,
                          std::size_t capacity) noexcept {
  out.reset();
  std::string error = validation_error(config, n_modes);
  if (error.empty()) {
#if FLEXSPACE_HAS_EXCEPTIONS
    try {
      out.emplace(Prevalidated{}, config, n_modes);
    } catch (const std::exception& e) {  // what validation cannot foresee (a singular beam Gram)
      error = std::string("ControllerConfig.nominal: ") + e.what();
    }
#else
    out.emplace(Prevalidated{}, config, n_modes);
#endif
    if (error.empty() && out && !out->nominal().model().construction_error().empty()) {
      error = "ControllerConfig.nominal: " + out->nominal().model().construction_error();
    }
  }
  if (error.empty()) return Status::kOk;
  out.reset();
  detail::copy_message(error, message, capacity);
  return Status::kBadConfig;
}

ControllerState Controller::initial_state() const noexcept {
  ControllerState s;
  if (config_.use_rbf) {
    s.W = rbf_.initial_weights();
  } else {
    s.W.resize(0, kNumRigid);
  }
  s.eh.setZero();
  s.ehd.setZero();
  if (config_.structure == ControlStructure::kOutputFeedback) {
    s.x_pred = FilterVector::Zero(2 * (kNumRigid + n_modes_) + kNumRigid);
    s.g_flight = ModalVector::Zero(n_modes_);
  }
  return s;
}

const TrajectorySample& Controller::desired_at(double t) noexcept {
  // RK4's middle stages share one time, and a run asks for each time at least twice (the law,
  // the record): evaluate each time once. Compared bit for bit, so the result is the same.
  if (!(t == desired_time_)) {
    config_.trajectory.evaluate(t, desired_cache_);
    desired_time_ = t;
  }
  return desired_cache_;
}

Status Controller::evaluate(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
                            const Vector3& qdd_rigid_estimate, const ControllerState& s, ControllerOutput& out,
                            ControllerState& ds) noexcept {
  return (this->*evaluate_kernel_)(t, q, qd, qdd_rigid_estimate, s, out, ds);
}

// The law for a fixed number of modes N: every vector over q, z and the RBF features has a
// compile-time length (the storage keeps its fixed maximum size and is viewed through maps).
template <int N>
Status Controller::evaluate_fixed(double t, const ConstVectorRef& q_in, const ConstVectorRef& qd_in,
                                  const Vector3& qdd_rigid_estimate, const ControllerState& s, ControllerOutput& out,
                                  ControllerState& ds) noexcept {
  constexpr int ND = kNumRigid + N, M = 2 * N + 2 * kNumRigid;
  const auto fail = [&](Status st) {
    out.tau.setZero();
    ds.W.setZero(s.W.rows(), kNumRigid);
    ds.eh.setZero();
    ds.ehd.setZero();
    return st;
  };
  if (q_in.size() != ND || qd_in.size() != ND) return fail(Status::kBadSize);
  const Eigen::Map<const Eigen::Matrix<double, ND, 1>> q(q_in.data()), qd(qd_in.data());
  if (!q.allFinite() || !qd.allFinite() || !qdd_rigid_estimate.allFinite() || !std::isfinite(t)) {
    return fail(Status::kNonFiniteInput);
  }
  const Vector3 th = q.template head<kNumRigid>(), thd = qd.template head<kNumRigid>();

  // Desired trajectory and the measured tracking error.
  out.desired = desired_at(t);
  out.e = th - out.desired.position;
  out.ed = thd - out.desired.velocity;
  // What the law tracks: th_d, or th_d + blend(t) during a smooth start (e stays th - th_d).
  TrajectorySample target = out.desired;
  apply_start_blend(t, s, target);
  const Vector3 e_law = th - target.position, ed_law = thd - target.velocity;

  // Hybrid trajectory: th_h = th_d + e_h, e_h'' = -a e_h' - b e_h + F, F = -K_F z.
  if (config_.hybrid.enabled) {
    // F = -K_F z by blocks of z = (eta, e, eta', e'), from the pieces where they are (assembling
    // z in memory first and reading it back as pairs stalls on the odd-sized pieces' stores).
    if (hybrid_schedule_.scheduled()) hybrid_schedule_.interpolate(q(1), q(2), K_F_);
    const Eigen::Map<const Eigen::Matrix<double, kNumRigid, M>> K(K_F_.data());
    out.F.noalias() = -K.template middleCols<N>(0) * q.template tail<N>();
    out.F.noalias() -= K.template middleCols<kNumRigid>(N) * e_law;
    out.F.noalias() -= K.template middleCols<N>(N + kNumRigid) * qd.template tail<N>();
    out.F.noalias() -= K.template middleCols<kNumRigid>(2 * N + kNumRigid) * ed_law;
    ds.eh = s.ehd;
    ds.ehd = -config_.hybrid.a.cwiseProduct(s.ehd) - config_.hybrid.b.cwiseProduct(s.eh) + out.F;
    out.reference.position = target.position + s.eh;
    out.reference.velocity = target.velocity + s.ehd;
    out.reference.acceleration = target.acceleration + ds.ehd;
  } else {
    out.F.setZero();
    ds.eh.setZero();
    ds.ehd.setZero();
    out.reference = target;
  }
  out.er = th - out.reference.position;
  out.erd = thd - out.reference.velocity;

  // Nominal model at the measured state.
  nominal_.evaluate(q_in, qd_in);

  // RBF compensation and its weight law on x = (e_r, e_r').
  if (config_.use_rbf) {
    Eigen::Map<Eigen::Matrix<double, rbf_feature_count(N), 1>> X(features_.data());
    X.template segment<kNumRigid>(0) = th;
    X.template segment<kNumRigid>(kNumRigid) = thd;
    X.template segment<kNumRigid>(2 * kNumRigid) = qdd_rigid_estimate;
    X.template segment<N>(3 * kNumRigid) = q.template tail<N>();
    X.template segment<N>(3 * kNumRigid + N) = qd.template tail<N>();
    X.template segment<kNumRigid>(3 * kNumRigid + 2 * N) = out.er;
    X.template segment<kNumRigid>(4 * kNumRigid + 2 * N) = out.erd;
    rbf_.compute_activations(features_);
    out.f_hat = rbf_.output(s.W);
    TrackingState x;
    x.head<kNumRigid>() = out.er;
    x.tail<kNumRigid>() = out.erd;
    rbf_.weight_derivative(x, s.W, ds.W);
    out.weight_norm = s.W.norm();
  } else {
    out.f_hat.setZero();
    ds.W.resize(0, kNumRigid);
    out.weight_norm = 0.0;
  }

  // tau = D0 (th''_ref - kv e_r' - kp e_r - f_hat) + C0.
  const Vector3 v = out.reference.acceleration - config_.kv.cwiseProduct(out.erd) -
                    config_.kp.cwiseProduct(out.er) - out.f_hat;
  out.tau.noalias() = nominal_.D0() * v;
  out.tau += nominal_.C0();
  if (!out.tau.allFinite() || !ds.W.allFinite() || !ds.ehd.allFinite()) return fail(Status::kNonFiniteState);
  return Status::kOk;
}

Status Controller::step(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
                        const Vector3& qdd_rigid_estimate, double dt, ControllerOutput& out) noexcept {
  const auto refuse = [&out](Status st) {
    out.tau.setZero();
    out.tau_demand.setZero();
    out.clipped = 0;
    return st;
  };
  if (q.size() != n_dof() || qd.size() != n_dof()) return refuse(Status::kBadSize);
  // The observer-LQR law does not read the estimate, but a non-finite one is refused by every
  // structure: a caller's broken acceleration signal must not pass unnoticed.
  if (!q.allFinite() || !qd.allFinite() || !qdd_rigid_estimate.allFinite() || !std::isfinite(t) ||
      !std::isfinite(dt)) {
    return refuse(Status::kNonFiniteInput);
  }
  const Status screened = screen_sample(t, dt, q.head<kNumRigid>(), qd.head<kNumRigid>(), q.tail(n_modes_),
                                        qd.tail(n_modes_));
  if (screened != Status::kOk) return refuse(screened);
  const bool first = state_.samples == 0;
  torque_limited_ = false;
  const Status st = config_.structure == ControlStructure::kObserverLqr
                        ? step_observer_lqr(t, q, qd, dt, out)
                        : step_paper(t, q, qd, qdd_rigid_estimate, dt, out);
  if (st != Status::kOk) return refuse(st);
  return finish_sample(t, dt, first, out);
}

Status Controller::screen_sample(double t, double dt, const Vector3& angle, const Vector3& rate,
                                 const ConstVectorRef& eta, const ConstVectorRef& eta_rate) const noexcept {
  if (!(dt > 0.0)) return Status::kBadPeriod;
  if (config_.structure == ControlStructure::kObserverLqr &&
      std::abs(dt - config_.observer_lqr.period) > 1e-9 * config_.observer_lqr.period) {
    return Status::kBadPeriod;
  }
  const SafetyConfig& g = config_.safety;
  // Against the sample grid, not the previous sample: a clock that drifts by a fraction of a
  // period each sample is caught once the drift reaches the tolerance.
  if (state_.samples > 0 && !(std::abs(t - state_.t_next) <= g.time_tolerance * dt)) return Status::kBadTime;
  if (g.bounds_measurements()) {
    const bool plausible = (angle.cwiseAbs().array() <= g.angle_bound.array()).all() &&
                           (rate.cwiseAbs().array() <= g.rate_bound.array()).all() &&
                           (eta.size() == 0 || eta.cwiseAbs().maxCoeff() <= g.modal_bound) &&
                           (eta_rate.size() == 0 || eta_rate.cwiseAbs().maxCoeff() <= g.modal_rate_bound);
    if (!plausible) return Status::kImplausibleMeasurement;
  }
  return Status::kOk;
}

void Controller::limit_torque(ControllerOutput& out) noexcept {
  const Vector3& limit = config_.safety.torque_limit;
  out.tau_demand = out.tau;
  out.clipped = 0;
  for (int i = 0; i < kNumRigid; ++i) {
    if (std::abs(out.tau(i)) > limit(i)) {
      out.tau(i) = std::copysign(limit(i), out.tau(i));
      out.clipped |= 1 << i;
    }
  }
  torque_limited_ = true;
}

Status Controller::finish_sample(double t, double dt, bool first, ControllerOutput& out) noexcept {
  if (!torque_limited_) limit_torque(out);
  ControllerState& s = state_;
  if (first) s.t_first = s.t_next = t;
  s.t_next += dt;
  const SafetyConfig& g = config_.safety;
  const double error = out.e.cwiseAbs().maxCoeff(), demand = out.tau_demand.cwiseAbs().maxCoeff();
  if (demand > g.diverged_torque || error > g.diverged_error) {
    s.monitor = Status::kDiverged;
  } else if (s.monitor == Status::kOk && t - s.t_first >= g.t_settle && error > g.tracking_error) {
    s.monitor = Status::kTrackingLost;
  }
  return s.monitor;
}

Status Controller::step_paper(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
                              const Vector3& qdd_rigid_estimate, double dt, ControllerOutput& out) noexcept {
  const bool capture = state_.samples == 0 && config_.start_blend.time > 0.0;
  if (capture && q.size() == n_dof() && qd.size() == n_dof()) {
    out.desired = desired_at(t);
    state_.blend_e0 = q.head<kNumRigid>() - out.desired.position;
    state_.blend_ed0 = qd.head<kNumRigid>() - out.desired.velocity;
    state_.t_first = t;
    state_.samples = 1;  // the blend is active from this evaluation on
  }
  const Status st = evaluate(t, q, qd, qdd_rigid_estimate, state_, out, scratch_derivative_);
  if (st != Status::kOk) {
    if (capture) state_.samples = 0;
    return st;
  }
  if (!capture) ++state_.samples;
  if (config_.use_rbf) {  // explicit Euler (then back onto the ball with the projection bound)
    double step = dt;
    if (config_.rbf.normalized_update) {
      step = dt / (1.0 + dt * config_.rbf.gamma * rbf_.activations().squaredNorm() * rbf_update_norm_);
    }
    state_.W += step * scratch_derivative_.W;
    rbf_.clamp_to_bound(state_.W);
  }
  if (config_.hybrid.enabled) {  // semi-implicit Euler
    state_.ehd += dt * scratch_derivative_.ehd;
    state_.eh += dt * state_.ehd;
  }
  return Status::kOk;
}

Status Controller::step(const Measurement& m, double dt, ControllerOutput& out) noexcept {
  if (config_.structure == ControlStructure::kOutputFeedback) return (this->*output_feedback_kernel_)(m, nullptr, dt, out);
  Vector3 estimate = Vector3::Zero();
  if (state_.samples > 0 && dt > 0.0) estimate = (m.rate - state_.rate_prev) / dt;
  return step(m, estimate, dt, out);
}

Status Controller::step(const Measurement& m, const Vector3& qdd_rigid_estimate, double dt,
                        ControllerOutput& out) noexcept {
  if (config_.structure == ControlStructure::kOutputFeedback) return (this->*output_feedback_kernel_)(m, nullptr, dt, out);
  const int n = n_modes_;
  const auto modal_size_ok = [n](const ModalVector& v) { return v.size() == 0 || v.size() >= n; };
  if (!modal_size_ok(m.eta) || !modal_size_ok(m.eta_rate)) {
    out.tau.setZero();
    return Status::kBadSize;
  }
  measured_q_.head<kNumRigid>() = m.angle;
  measured_qd_.head<kNumRigid>() = m.rate;
  if (m.eta.size() > 0) {
    measured_q_.tail(n) = m.eta.head(n);
  } else {
    measured_q_.tail(n).setZero();
  }
  if (m.eta_rate.size() > 0) {
    measured_qd_.tail(n) = m.eta_rate.head(n);
  } else {
    measured_qd_.tail(n).setZero();
  }
  const Status st = step(m.t, measured_q_, measured_qd_, qdd_rigid_estimate, dt, out);
  // The observer-LQR keeps its own previous rate; the paper's structure leaves the slot free, and
  // it holds the rate the next backward difference starts from.
  if (st == Status::kOk && config_.structure == ControlStructure::kPaper) state_.rate_prev = m.rate;
  return st;
}

}  // namespace flexspace
