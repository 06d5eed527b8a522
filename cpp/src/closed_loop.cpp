#include "flexspace/sim/closed_loop.hpp"

#include "flexspace/sim/stop.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "format.hpp"
#include "random.hpp"

namespace flexspace {

namespace {

using detail::quantize;
using detail::standard_normal;

constexpr double kMaxRecordBytes = 8.0 * 1073741824.0;  // the recorded signals of one ClosedLoop

[[noreturn]] void fail(const std::string& msg) { throw std::invalid_argument("SimulationConfig." + msg); }

void check_positive(double v, const char* field, bool allow_inf) {
  if (!(v > 0.0) || (!allow_inf && !std::isfinite(v))) {
    fail(std::string(field) + " = " + detail::format_number(v) + (allow_inf ? " must be positive" : " must be positive and finite"));
  }
}

const SimulationConfig& validated(const SimulationConfig& s) {
  check_positive(s.duration, "duration", false);
  check_positive(s.dt, "dt", false);
  if (s.integrator != Integrator::kRK4 && s.integrator != Integrator::kSemiImplicitEuler &&
      s.integrator != Integrator::kGeneralizedAlpha) {
    fail("integrator = " + std::to_string(static_cast<int>(s.integrator)) + " is unknown");
  }
  if (!(s.rho_inf >= 0.0 && s.rho_inf <= 1.0)) fail("rho_inf = " + detail::format_number(s.rho_inf) + " must be in [0, 1]");
  if (s.mode != ControlMode::kContinuous && s.mode != ControlMode::kSampled) {
    fail("mode = " + std::to_string(static_cast<int>(s.mode)) + " is unknown");
  }
  if (s.acceleration_source != AccelerationSource::kPreviousComputed &&
      s.acceleration_source != AccelerationSource::kFiniteDifference) {
    fail("acceleration_source = " + std::to_string(static_cast<int>(s.acceleration_source)) + " is unknown");
  }
  if (s.mode == ControlMode::kSampled) {
    check_positive(s.control_period, "control_period", false);
    const double r = s.control_period / s.dt;
    const double k = std::round(r);
    if (k < 1.0 || std::abs(r - k) > 1e-9 * std::max(1.0, r) || k > INT_MAX) {
      fail("control_period = " + detail::format_number(s.control_period) + " must be an integer multiple (>= 1) of dt = " + detail::format_number(s.dt));
    }
  }
  if (s.record_every < 1) fail("record_every = " + std::to_string(s.record_every) + " must be >= 1");
  for (int i = 0; i < 3; ++i) {
    if (!(s.torque_saturation(i) > 0.0)) {
      fail("torque_saturation[" + std::to_string(i) + "] = " + detail::format_number(s.torque_saturation(i)) +
           " must be positive (inf = no limit)");
    }
  }
  check_positive(s.max_abs_state, "max_abs_state", true);
  check_positive(s.max_abs_torque, "max_abs_torque", true);
  check_positive(s.max_energy, "max_energy", true);
  const struct {
    const char* name;
    double value;
  } sensor[] = {{"noise_angle_std", s.noise_angle_std},       {"noise_rate_std", s.noise_rate_std},
                {"noise_modal_std", s.noise_modal_std},       {"noise_modal_rate_std", s.noise_modal_rate_std},
                {"quantization_angle", s.quantization_angle}, {"quantization_rate", s.quantization_rate}};
  for (const auto& f : sensor) {
    if (!(f.value >= 0.0) || !std::isfinite(f.value)) fail(std::string(f.name) + " = " + detail::format_number(f.value) + " must be >= 0 and finite");
  }
  // An angle sensor coarser or noisier than half a turn measures nothing (every reading 0 or pi).
  for (const auto& f : {sensor[0], sensor[4]}) {
    if (!(f.value < 3.141592653589793)) fail(std::string(f.name) + " = " + detail::format_number(f.value) + " must be below pi rad");
  }
  const double n = s.duration / s.dt;
  if (n > 1e9) fail("duration / dt = " + detail::format_number(n) + " steps is too many (at most 1e9)");
  const ActuatorConfig& a = s.actuators;
  const struct {
    const char* name;
    const Vector3& v;
  } limits[] = {{"torque_limit", a.torque_limit}, {"torque_rate_limit", a.torque_rate_limit},
                {"bandwidth", a.bandwidth}};
  for (const auto& f : limits) {
    for (int i = 0; i < kNumRigid; ++i) {
      if (!(f.v(i) > 0.0)) {
        fail(std::string("actuators.") + f.name + "[" + std::to_string(i) + "] = " + detail::format_number(f.v(i)) +
             " must be positive (inf = none)");
      }
    }
  }
  for (int i = 0; i < kNumRigid; ++i) {
    const double d = a.delay(i);
    const std::string field = "actuators.delay[" + std::to_string(i) + "] = " + detail::format_number(d) + " s";
    if (!(d >= 0.0) || !std::isfinite(d)) fail(field + " must be >= 0 and finite");
    const double k = std::round(d / s.dt);
    if (std::abs(d / s.dt - k) > 1e-9 * std::max(1.0, k)) {
      fail(field + " is not a multiple of the plant step dt = " + detail::format_number(s.dt) +
           " s (the delay is applied on the plant-step grid)");
    }
    if (k > 1e6) fail(field + " is more than 1e6 plant steps");
  }
  const bool legacy_noise = s.noise_angle_std > 0.0 || s.noise_rate_std > 0.0 || s.noise_modal_std > 0.0 ||
                            s.noise_modal_rate_std > 0.0 || s.quantization_angle > 0.0 || s.quantization_rate > 0.0;
  if (!s.sensors.ideal()) {
    if (s.mode != ControlMode::kSampled) {
      fail("sensors: a sensor model needs mode = sampled (the continuous law is evaluated at integrator stages)");
    }
    if (legacy_noise) fail("sensors cannot be combined with the noise_* / quantization_* sensor model: use one");
  }
  if (!a.pass_through() && s.mode != ControlMode::kSampled) {
    fail("actuators: actuator limits, lag and delay need mode = sampled");
  }
  return s;
}

int step_count(const SimulationConfig& s) {
  const double n = s.duration / s.dt;
  const double k = std::round(n);
  const double steps = std::abs(n - k) <= 1e-9 * std::max(1.0, n) ? k : std::ceil(n);
  return std::max(1, static_cast<int>(steps));
}

// a = b + c * d over the controller state.
inline void axpy(ControllerState& a, const ControllerState& b, double c, const ControllerState& d) noexcept {
  a.W = b.W + c * d.W;
  a.eh = b.eh + c * d.eh;
  a.ehd = b.ehd + c * d.ehd;
}

}  // namespace

namespace {
constexpr ClosedLoop::Rk4StagesKernel kRk4Stages[kMaxModes] = {
    &ClosedLoop::rk4_stages_fixed<1>, &ClosedLoop::rk4_stages_fixed<2>, &ClosedLoop::rk4_stages_fixed<3>,
    &ClosedLoop::rk4_stages_fixed<4>, &ClosedLoop::rk4_stages_fixed<5>, &ClosedLoop::rk4_stages_fixed<6>,
    &ClosedLoop::rk4_stages_fixed<7>, &ClosedLoop::rk4_stages_fixed<8>, &ClosedLoop::rk4_stages_fixed<9>,
    &ClosedLoop::rk4_stages_fixed<10>, &ClosedLoop::rk4_stages_fixed<11>, &ClosedLoop::rk4_stages_fixed<12>};
// The controller's model may have fewer modes than the plant, never more: checked before the
// controller is built, so that the message names both numbers.
int model_modes_for(const Model& plant, const ControllerConfig& controller) {
  const int n_model = controller.nominal.params.n_modes, n_plant = plant.n_modes();
  if (n_model > n_plant) {
    throw std::invalid_argument("the controller's model has n_modes = " + std::to_string(n_model) +
                                " but the plant only n_modes = " + std::to_string(n_plant) +
                                ": the model may have fewer modes than the plant, not more");
  }
  return n_model;
}

}  // namespace

bool ActuatorConfig::pass_through() const noexcept {
  return torque_limit.array().isInf().all() && torque_rate_limit.array().isInf().all() &&
         bandwidth.array().isInf().all() && delay.isZero(0.0);
}

ClosedLoop::ClosedLoop(const PlantParams& plant, const ControllerConfig& controller, const SimulationConfig& sim)
    : plant_(plant),
      data_(plant_),
      ws_(plant_),
      controller_(controller, model_modes_for(plant_, controller)),
      sim_(validated(sim)),
      sensors_(plant_, sim_.sensors, sim_.control_period),
      sensor_data_(plant_) {
  if (controller.structure == ControlStructure::kObserverLqr) {
    if (sim_.mode != ControlMode::kSampled) {
      fail("mode = continuous cannot run the sampled-data observer_lqr structure (use mode = sampled)");
    }
    const double T = controller.observer_lqr.period;
    if (std::abs(sim_.control_period - T) > 1e-9 * T) {
      fail("control_period = " + detail::format_number(sim_.control_period) +
           " differs from the period the observer_lqr controller was designed for (" + detail::format_number(T) + ")");
    }
  }
  rk4_stages_ = kRk4Stages[plant_.n_modes() - 1];
  total_steps_ = step_count(sim_);
  {  // the record is sized for the whole run in reset(): refuse a size no machine gives, before allocating
    const double rows = static_cast<double>(total_steps_ / sim_.record_every) + 3.0;
    const double bytes = rows * (2.0 * plant_.n_dof() + 20.0) * sizeof(double);
    if (bytes > kMaxRecordBytes) {
      fail("record_every = " + std::to_string(sim_.record_every) + ": recording " + detail::format_number(rows) +
           " samples of a " + detail::format_number(sim_.duration) + " s run would take " +
           detail::format_number(bytes / 1073741824.0) + " GiB (at most 8 GiB): raise record_every or shorten the run");
    }
  }
  steps_per_control_ =
      sim_.mode == ControlMode::kSampled ? static_cast<int>(std::round(sim_.control_period / sim_.dt)) : 1;
  sensor_model_ = sim_.noise_angle_std > 0.0 || sim_.noise_rate_std > 0.0 || sim_.noise_modal_std > 0.0 ||
                  sim_.noise_modal_rate_std > 0.0 || sim_.quantization_angle > 0.0 || sim_.quantization_rate > 0.0;
  // With a sensor model the controller evaluates at the measured state, not the plant's.
  share_dynamics_ = !sensor_model_ && sim_.mode == ControlMode::kContinuous &&
                    same_plant(plant_.params(), controller_.nominal().model().params());
  const int nd = plant_.n_dof();
  q_ = VectorX::Zero(nd);
  noise_q_ = noise_qd_ = measured_q_ = measured_qd_ = VectorX::Zero(nd);
  qd_ = VectorX::Zero(nd);
  q_stage_ = VectorX::Zero(nd);
  qd_stage_ = VectorX::Zero(nd);
  for (int i = 0; i < 4; ++i) {
    kq_[i] = VectorX::Zero(nd);
    kqd_[i] = VectorX::Zero(nd);
    ds_[i] = controller_.initial_state();
  }
  s_stage_ = controller_.initial_state();
  ideal_sensors_ = sim_.sensors.ideal();
  actuators_pass_through_ = sim_.actuators.pass_through();
  int max_delay = 0;
  for (int i = 0; i < kNumRigid; ++i) {
    const ActuatorConfig& a = sim_.actuators;
    delay_steps_[i] = static_cast<int>(std::round(a.delay(i) / sim_.dt));
    max_delay = std::max(max_delay, delay_steps_[i]);
    // The lag's exact step response over dt with its input held; inf: no lag.
    lag_gain_(i) = std::isinf(a.bandwidth(i)) ? 1.0 : -std::expm1(-a.bandwidth(i) * sim_.dt);
    rate_step_(i) = a.torque_rate_limit(i) * sim_.dt;
  }
  command_ring_.assign(static_cast<std::size_t>(max_delay) + 1, Vector3::Zero());
  measurement_.eta = ModalVector::Zero(plant_.n_modes());
  measurement_.eta_rate = ModalVector::Zero(plant_.n_modes());
  GeneralizedAlphaOptions ga;
  ga.rho_inf = sim_.rho_inf;
  ws_.set_generalized_alpha(ga);
}

void ClosedLoop::reset(const ConstVectorRef& q0, const ConstVectorRef& qd0) { reset(q0, qd0, controller_); }

void ClosedLoop::prepare(const ConstVectorRef& q0, const ConstVectorRef& qd0) {
  const int nd = plant_.n_dof();
  const auto check = [nd](const ConstVectorRef& v, const char* name) {
    if (v.size() != nd) {
      throw std::invalid_argument(std::string(name) + " has " + std::to_string(v.size()) + " entries, expected n_dof = " +
                                  std::to_string(nd));
    }
    for (int i = 0; i < nd; ++i) {
      if (!std::isfinite(v(i))) {
        throw std::invalid_argument(std::string(name) + "[" + std::to_string(i) + "] = " + detail::format_number(v(i)) + " is not finite");
      }
    }
  };
  check(q0, "q0");
  check(qd0, "qd0");
  q_ = q0;
  qd_ = qd0;
  t_ = 0.0;
  steps_ = 0;
  status_ = Status::kOk;
  controller_.reset();
  qdd_prev_.setZero();
  thd_prev_ = qd0.head<kNumRigid>();
  tau_held_.setZero();
  applied_.setZero();
  command_clipped_ = saturated_now_ = false;
  saturated_steps_ = 0;
  for (Vector3& c : command_ring_) c.setZero();
  sensors_.reset();
  ws_.restart();
  rng_state_ = sim_.noise_seed;
  draw_sensor_noise();
  s_stage_ = controller_.initial_state();
  for (int i = 0; i < 4; ++i) ds_[i] = controller_.initial_state();

  // Size the record once for the whole run: regular rows, the final step and a failure row.
  record_capacity_ = total_steps_ / sim_.record_every + 3;
  const std::size_t cap = static_cast<std::size_t>(record_capacity_);
  record_.rows = 0;
  record_.t.assign(cap, 0.0);
  record_.q.assign(cap * nd, 0.0);
  record_.qd.assign(cap * nd, 0.0);
  for (auto* v : {&record_.tau, &record_.tau_command, &record_.th_d, &record_.th_h, &record_.e, &record_.f_hat, &record_.F}) {
    v->assign(cap * 3, 0.0);
  }
  record_.weight_norm.assign(cap, 0.0);
}

Vector3 ClosedLoop::saturate(const Vector3& tau) const noexcept {
  return tau.cwiseMax(-sim_.torque_saturation).cwiseMin(sim_.torque_saturation);
}

Status ClosedLoop::check_torque(const Vector3& tau) const noexcept {
  return tau.cwiseAbs().maxCoeff() > sim_.max_abs_torque ? Status::kDiverged : Status::kOk;
}

Status ClosedLoop::evaluate_continuous() noexcept {
  if (sim_.acceleration_source == AccelerationSource::kFiniteDifference) {
    qdd_prev_ = steps_ == 0 ? Vector3::Zero() : Vector3((measured_qd(qd_).head<kNumRigid>() - thd_prev_) / sim_.dt);
    thd_prev_ = measured_qd(qd_).head<kNumRigid>();
  }
  return controller_.evaluate(t_, model_part(measured_q(q_)), model_part(measured_qd(qd_)), qdd_prev_,
                              controller_.state(), out_, ds_[0]);
}

Vector3 ClosedLoop::acceleration_estimate() noexcept {
  Vector3 estimate = qdd_prev_;
  if (sim_.acceleration_source == AccelerationSource::kFiniteDifference) {
    estimate = steps_ == 0 ? Vector3::Zero() : Vector3((measurement_.rate - thd_prev_) / sim_.control_period);
    thd_prev_ = measurement_.rate;
  }
  return estimate;
}

void ClosedLoop::preset_output() noexcept {
  // A law of the caller's own need not know the trajectory: the record's th_h and the batch's
  // tracking metric read out_, so it starts as what the built-in law reports without hybrid or RBF.
  const TrajectorySample& desired = controller_.desired_at(t_);
  out_ = ControllerOutput();
  out_.desired = desired;
  out_.reference = desired;
  out_.e = out_.er = measurement_.angle - desired.position;
  out_.ed = out_.erd = measurement_.rate - desired.velocity;
}

Status ClosedLoop::hold_command() noexcept {
  const Status st = check_torque(out_.tau);
  tau_held_ = saturate(out_.tau);
  command_clipped_ = (out_.tau.cwiseAbs().array() > sim_.torque_saturation.array()).any();
  return st;
}

Status ClosedLoop::take_measurement() noexcept {
  if (!ideal_sensors_) {
    const VectorX* qdd = &qd_;  // any vector of the right size when there is no accelerometer
    if (sim_.sensors.tip_accelerometer) {
      // The acceleration just before the sample: the state now under the torque of the last step.
      const Status st = forward_dynamics(plant_, sensor_data_, q_, qd_, applied_);
      if (st != Status::kOk) return st;
      qdd = &sensor_data_.acceleration;
    }
    return sensors_.sample(t_, q_, qd_, *qdd, measurement_);
  }
  // The plant state as it is, or through the noise_* model when that is on.
  const VectorX& q = measured_q(q_);
  const VectorX& qd = measured_qd(qd_);
  const int n = plant_.n_modes();
  measurement_.t = t_;
  measurement_.angle = q.head<kNumRigid>();
  measurement_.rate = qd.head<kNumRigid>();
  measurement_.eta = q.tail(n);
  measurement_.eta_rate = qd.tail(n);
  return Status::kOk;
}

void ClosedLoop::actuate() noexcept {
  if (actuators_pass_through_) {
    applied_ = tau_held_;
    saturated_now_ = command_clipped_;
    return;
  }
  const ActuatorConfig& a = sim_.actuators;
  const int size = static_cast<int>(command_ring_.size());
  command_ring_[static_cast<std::size_t>(steps_ % size)] = tau_held_;
  bool saturated = command_clipped_;
  for (int i = 0; i < kNumRigid; ++i) {
    const int from = steps_ - delay_steps_[i];
    double c = from >= 0 ? command_ring_[static_cast<std::size_t>(from % size)](i) : 0.0;
    if (std::abs(c) > a.torque_limit(i)) {
      c = std::copysign(a.torque_limit(i), c);
      saturated = true;
    }
    const double previous = applied_(i);
    double next = lag_gain_(i) == 1.0 ? c : previous + lag_gain_(i) * (c - previous);
    if (std::abs(next - previous) > rate_step_(i)) {
      next = previous + std::copysign(rate_step_(i), next - previous);
      saturated = true;
    }
    applied_(i) = next;
  }
  saturated_now_ = saturated;
}

Status ClosedLoop::plant_acceleration(const VectorX& q, const VectorX& qd, const Vector3& tau) noexcept {
  // The controller was last evaluated at exactly (q, qd): reuse its D and h when they are ours.
  if (share_dynamics_) {
    const Data& nominal = controller_.nominal().data();
    return forward_dynamics_reduced(plant_, nominal, data_, tau);
  }
  return forward_dynamics(plant_, data_, q, qd, tau);
}

void ClosedLoop::draw_sensor_noise() noexcept {
  if (!sensor_model_) return;
  const int n = plant_.n_modes();
  for (int i = 0; i < kNumRigid; ++i) {
    noise_q_(i) = sim_.noise_angle_std * standard_normal(rng_state_);
    noise_qd_(i) = sim_.noise_rate_std * standard_normal(rng_state_);
  }
  for (int i = 0; i < n; ++i) {
    noise_q_(kNumRigid + i) = sim_.noise_modal_std * standard_normal(rng_state_);
    noise_qd_(kNumRigid + i) = sim_.noise_modal_rate_std * standard_normal(rng_state_);
  }
}

const VectorX& ClosedLoop::measured_q(const VectorX& q) noexcept {
  if (!sensor_model_) return q;
  measured_q_ = q + noise_q_;
  for (int i = 0; i < kNumRigid; ++i) measured_q_(i) = quantize(measured_q_(i), sim_.quantization_angle);
  return measured_q_;
}

const VectorX& ClosedLoop::measured_qd(const VectorX& qd) noexcept {
  if (!sensor_model_) return qd;
  measured_qd_ = qd + noise_qd_;
  for (int i = 0; i < kNumRigid; ++i) measured_qd_(i) = quantize(measured_qd_(i), sim_.quantization_rate);
  return measured_qd_;
}

// RK4 over the augmented state (q, q', W, e_h, e_h') for a fixed number of modes N: stages 2-4
// (stage 1 is in out_/ds_[0] and data_.acceleration), the combination into q_stage_, qd_stage_
// and s_stage_. The plant vectors are viewed at their compile-time length.
template <int N>
Status ClosedLoop::rk4_stages_fixed() noexcept {
  constexpr int ND = kNumRigid + N;
  using V = Eigen::Matrix<double, ND, 1>;
  using M = Eigen::Map<V>;
  const double h = sim_.dt;
  const ControllerState& s = controller_.state();
  const M q(q_.data()), qd(qd_.data());
  M qs(q_stage_.data()), qds(qd_stage_.data());
  M kq[4] = {M(kq_[0].data()), M(kq_[1].data()), M(kq_[2].data()), M(kq_[3].data())};
  M kqd[4] = {M(kqd_[0].data()), M(kqd_[1].data()), M(kqd_[2].data()), M(kqd_[3].data())};
  const Eigen::Map<const V> acc(data_.acceleration.data());
  kq[0] = qd;
  kqd[0] = acc;
  const double c[3] = {0.5 * h, 0.5 * h, h};
  for (int i = 1; i < 4; ++i) {
    qs = q + c[i - 1] * kq[i - 1];
    qds = qd + c[i - 1] * kqd[i - 1];
    axpy(s_stage_, s, c[i - 1], ds_[i - 1]);
    // The last stage's time is written as the next step's time, so that the trajectory evaluated
    // there is the one the next sample asks for (the same number, not t + h rounded differently).
    const double t_stage = i == 3 ? (steps_ + 1) * sim_.dt : t_ + c[i - 1];
    Status st = controller_.evaluate(t_stage, model_part(measured_q(q_stage_)), model_part(measured_qd(qd_stage_)),
                                     qdd_prev_, s_stage_, stage_out_, ds_[i]);
    if (st != Status::kOk) return st;
    st = check_torque(stage_out_.tau);
    if (st != Status::kOk) return st;
    st = plant_acceleration(q_stage_, qd_stage_, saturate(stage_out_.tau));
    if (st != Status::kOk) return st;
    kq[i] = qds;
    kqd[i] = acc;
  }
  const double w = h / 6.0;
  qs = q + w * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3]);
  qds = qd + w * (kqd[0] + 2.0 * kqd[1] + 2.0 * kqd[2] + kqd[3]);
  s_stage_.W = s.W + w * (ds_[0].W + 2.0 * ds_[1].W + 2.0 * ds_[2].W + ds_[3].W);
  s_stage_.eh = s.eh + w * (ds_[0].eh + 2.0 * ds_[1].eh + 2.0 * ds_[2].eh + ds_[3].eh);
  s_stage_.ehd = s.ehd + w * (ds_[0].ehd + 2.0 * ds_[1].ehd + 2.0 * ds_[2].ehd + ds_[3].ehd);
  return Status::kOk;
}

Status ClosedLoop::continuous_step() noexcept {
  const double h = sim_.dt;
  ControllerState& s = controller_.state();
  // Stage 1 was evaluated at the end of the previous step (or in reset): out_, ds_[0], tau_held_.
  Status st = plant_acceleration(q_, qd_, tau_held_);
  if (st != Status::kOk) return st;
  const Vector3 first_stage_acceleration = data_.acceleration.head<kNumRigid>();
  if (sim_.integrator == Integrator::kGeneralizedAlpha) {
    // Predictor-corrector (Heun) over the controller: a trial implicit step with the torque held
    // gives the end state; the controller evaluated there gives the end torque and the end
    // derivatives of its states; the plant step is then taken again with the torque varying over
    // the step (start torque at t, end torque at t + h) and the controller states advanced by
    // the trapezoidal rule. Two controller evaluations per step (RK4: four). Holding the torque
    // over the step instead (one evaluation) is a half-step delay that the paper's gains do not
    // tolerate at 1 ms (measured: th2 ran away).
    GeneralizedAlphaStepInputs in;
    kqd_[0] = data_.acceleration;  // q''(q_, qd_, tau_held_): the step need not evaluate it again
    in.start_acceleration = &kqd_[0];
    in.update_history = false;
    q_stage_ = q_;
    qd_stage_ = qd_;
    st = generalized_alpha_step(plant_, data_, ws_, q_stage_, qd_stage_, tau_held_, h, in);
    if (st != Status::kOk) return st;
    axpy(s_stage_, s, h, ds_[0]);
    st = controller_.evaluate(t_ + h, model_part(measured_q(q_stage_)), model_part(measured_qd(qd_stage_)), qdd_prev_,
                              s_stage_, stage_out_, ds_[1]);
    if (st != Status::kOk) return st;
    st = check_torque(stage_out_.tau);
    if (st != Status::kOk) return st;
    const Vector3 tau_end = saturate(stage_out_.tau);
    in.end_torque = &tau_end;
    in.update_history = true;
    q_stage_ = q_;
    qd_stage_ = qd_;
    st = generalized_alpha_step(plant_, data_, ws_, q_stage_, qd_stage_, tau_held_, h, in);
    if (st != Status::kOk) return st;
    const double w = 0.5 * h;
    s_stage_.W = s.W + w * (ds_[0].W + ds_[1].W);
    s_stage_.eh = s.eh + w * (ds_[0].eh + ds_[1].eh);
    s_stage_.ehd = s.ehd + w * (ds_[0].ehd + ds_[1].ehd);
  } else if (sim_.integrator == Integrator::kSemiImplicitEuler) {
    qd_stage_ = qd_ + h * data_.acceleration;
    q_stage_ = q_ + h * qd_stage_;
    s_stage_.W = s.W + h * ds_[0].W;
    s_stage_.ehd = s.ehd + h * ds_[0].ehd;
    s_stage_.eh = s.eh + h * s_stage_.ehd;
  } else {
    st = (this->*rk4_stages_)();
    if (st != Status::kOk) return st;
  }
  if (!q_stage_.allFinite() || !qd_stage_.allFinite() || !s_stage_.W.allFinite() || !s_stage_.eh.allFinite() ||
      !s_stage_.ehd.allFinite()) {
    return Status::kNonFiniteState;
  }
  q_ = q_stage_;
  qd_ = qd_stage_;
  s.W = s_stage_.W;
  if (controller_.config().use_rbf) controller_.rbf().clamp_to_bound(s.W);
  s.eh = s_stage_.eh;
  s.ehd = s_stage_.ehd;
  if (sim_.acceleration_source == AccelerationSource::kPreviousComputed) qdd_prev_ = first_stage_acceleration;
  return Status::kOk;
}

Status ClosedLoop::sampled_step() noexcept {
  const Status st = integrator_step(plant_, data_, ws_, sim_.integrator, q_, qd_, applied_, sim_.dt);
  if (st != Status::kOk) return st;
  // The plant's rigid acceleration at the start of this plant step (RK4 keeps stage 1 in k_qd[0]).
  qdd_prev_ = sim_.integrator == Integrator::kRK4                 ? Vector3(ws_.k_qd[0].head<kNumRigid>())
              : sim_.integrator == Integrator::kGeneralizedAlpha ? Vector3(ws_.ga_start_acceleration.head<kNumRigid>())
                                                                 : Vector3(data_.acceleration.head<kNumRigid>());
  return Status::kOk;
}

Status ClosedLoop::advance() noexcept {
  ++steps_;
  t_ = steps_ * sim_.dt;
  Status st = Status::kOk;
  const double limit = sim_.max_abs_state;
  if (q_.cwiseAbs().maxCoeff() > limit || qd_.cwiseAbs().maxCoeff() > limit) st = Status::kDiverged;
  if (st == Status::kOk && std::isfinite(sim_.max_energy) && total_energy(plant_, data_, q_, qd_) > sim_.max_energy) {
    st = Status::kDiverged;
  }
  draw_sensor_noise();
  return st;
}

Status ClosedLoop::finish_step(Status guards, Status sampled) noexcept {
  actuate();
  Status st = guards;
  if (st == Status::kOk) st = sampled;
  if (st != Status::kOk || steps_ % sim_.record_every == 0 || steps_ == total_steps_) record_row();
  return st;
}

Status ClosedLoop::step() noexcept { return step(controller_); }

RunResult ClosedLoop::run() noexcept { return run(controller_); }

void ClosedLoop::poll_stop() noexcept {
  if (status_ == Status::kOk && steps_ < total_steps_ && stop_requested()) {
    status_ = Status::kInterrupted;
    if (steps_ % sim_.record_every != 0) record_row();  // the state reached is kept
  }
}

RunResult ClosedLoop::run_result(std::chrono::steady_clock::time_point start) const noexcept {
  RunResult r;
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  r.status = status_;
  r.steps_completed = steps_;
  r.t_stop = t_;
  r.saturated_steps = saturated_steps_;
  return r;
}

void ClosedLoop::record_row() noexcept {
  if (record_.rows >= record_capacity_) return;  // stepping past the configured duration
  const int nd = plant_.n_dof();
  const std::size_t r = static_cast<std::size_t>(record_.rows);
  const TrajectorySample& desired = controller_.desired_at(t_);
  record_.t[r] = t_;
  for (int i = 0; i < nd; ++i) {
    record_.q[r * nd + i] = q_(i);
    record_.qd[r * nd + i] = qd_(i);
  }
  for (int i = 0; i < 3; ++i) {
    record_.tau[3 * r + i] = applied_(i);
    record_.tau_command[3 * r + i] = out_.tau(i);
    record_.th_d[3 * r + i] = desired.position(i);
    record_.th_h[3 * r + i] = out_.reference.position(i);
    record_.e[3 * r + i] = q_(i) - desired.position(i);
    record_.f_hat[3 * r + i] = out_.f_hat(i);
    record_.F[3 * r + i] = out_.F(i);
  }
  record_.weight_norm[r] = out_.weight_norm;
  ++record_.rows;
}

}  // namespace flexspace
