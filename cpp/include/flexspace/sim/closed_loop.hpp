// Closed-loop simulation: the plant stepped by a fixed-step integrator under a Controller.
//
// Continuous mode (reproducing the paper): the control law is evaluated at every integrator
// stage and the controller states (W, e_h, e_h') are integrated together with the plant.
// Sampled-data mode (flight software): the controller runs every control_period, its torque is
// held in between, and the plant is sub-stepped with dt.
//
// Continuous mode in detail. The augmented state (q, q', W, e_h, e_h') is advanced by classical
// RK4 with the controller evaluated at each of the 4 stages at the stage time and stage state
// (Integrator::kSemiImplicitEuler: one evaluation, q' += dt q''; q += dt q'; W += dt W';
// e_h' += dt e_h''; e_h += dt e_h'; Integrator::kGeneralizedAlpha: Heun over the controller, a
// trial implicit plant step with the first-stage torque held, the controller evaluated at its end
// state, then the plant step taken again with the torque going from the first-stage to that end
// torque, and the controller states advanced by the trapezoidal rule: two evaluations). The th'' fed to the RBF (docs/conventions.md, E7) is held over
// the step: with AccelerationSource::kPreviousComputed it is the plant's rigid acceleration
// computed at the FIRST stage of the PREVIOUS step (zero at step 0); with kFiniteDifference it
// is (th'_k - th'_{k-1}) / dt (zero at step 0). Saturation clips each stage's torque. With the
// projection weight bound, W is clamped onto |W|_F <= max_weight_norm after each step.
//
// Sampled mode in detail. Every steps_per_control = control_period / dt plant steps (at t = 0
// included) the Sensors turn the plant state into a Measurement (SimulationConfig::sensors; the
// ideal default hands over the plant's angles, rates and modal coordinates as they are) and
// Controller::step(Measurement, th''_est, control_period) runs on it; its command, clipped by
// torque_saturation, is held and reaches the plant through the actuators (ActuatorConfig) while
// the plant is advanced by integrator_step. th''_est is the plant's rigid acceleration at the
// start of the previous plant step (kPreviousComputed; zero at t = 0) or (rate_k - rate_{k-1}) /
// control_period of the measured rates (kFiniteDifference; zero at t = 0). The tip accelerometer
// reads the plant's acceleration just before the sample, under the torque acting then.
//
// Plant and model. The plant has plant_modes() modal coordinates, the controller's model
// (ControllerConfig::nominal.params.n_modes) model_modes() <= plant_modes(): the law sees the
// first model_modes() of them (the modal oracle, continuous mode and the noise_* model) or none.
//
// Recording. Row 0 is t = 0 (the controller is evaluated once in reset()), then one row every
// record_every plant steps, plus the final step of the run and, on failure, the row at which the
// failure was detected (when the state had been advanced). In every row: t, q, q' and th_d, e =
// th - th_d at that time; tau (what the plant gets over the next step), tau_command, th_h, f_hat,
// F, weight_norm are the
// controller's latest evaluation (continuous: at that row's time and state = the first stage of
// the next step; sampled: the last sample, held).
//
// Failures. Commanded |tau_i| > max_abs_torque (checked at every evaluation, before saturation)
// or any |q_i|, |q'_i| > max_abs_state after a step -> Status::kDiverged; a non-finite state ->
// kNonFiniteState (the state is then not advanced). After a failure step() returns the same
// status without doing anything until reset().
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>
#include <vector>

#include "flexspace/control/controller.hpp"
#include "flexspace/integrators/integrators.hpp"
#include "flexspace/sim/sensors.hpp"
#include "flexspace/sim/stop.hpp"

namespace flexspace {

//! A controller of the caller's own for the sampled-data loop (ClosedLoop::reset/step/run(law),
//! run_batch with a factory): any type with the step of the built-in Controller on sensor outputs,
//!   Status step(const Measurement& m, const Vector3& qdd_estimate, double period, ControllerOutput& out) noexcept
//! called at every sample t_k = k period with the bench's Measurement (m.t = t_k), the loop's th''
//! estimate (SimulationConfig::acceleration_source) and the period; it writes the torque for
//! [t_k, t_k+1) into out.tau and returns kOk, or any other status to stop the run with it. The loop
//! has filled `out` before the call with the trajectory sample at t_k (out.desired = out.reference)
//! and the measured errors (out.e = out.er = m.angle - th_d, out.ed = out.erd = m.rate - th_d'), the
//! rest zero; what the law leaves there is recorded as the built-in controller's (th_h, f_hat, F,
//! weight_norm). Optionally `void reset()`, called by ClosedLoop::reset. Statically dispatched: the
//! law's step is inlined into the loop, no virtual call.
template <class Law, class = void>
struct is_sampled_law : std::false_type {};
template <class Law>
struct is_sampled_law<Law, std::void_t<decltype(std::declval<Law&>().step(
                               std::declval<const Measurement&>(), std::declval<const Vector3&>(),
                               std::declval<double>(), std::declval<ControllerOutput&>()))>>
    : std::bool_constant<std::is_same_v<decltype(std::declval<Law&>().step(
                                            std::declval<const Measurement&>(), std::declval<const Vector3&>(),
                                            std::declval<double>(), std::declval<ControllerOutput&>())),
                                        Status> &&
                         noexcept(std::declval<Law&>().step(std::declval<const Measurement&>(),
                                                            std::declval<const Vector3&>(), std::declval<double>(),
                                                            std::declval<ControllerOutput&>()))> {};
template <class Law>
inline constexpr bool is_sampled_law_v = is_sampled_law<Law>::value;

namespace detail {
template <class Law, class = void>
struct has_reset : std::false_type {};
template <class Law>
struct has_reset<Law, std::void_t<decltype(std::declval<Law&>().reset())>> : std::true_type {};
}  // namespace detail

enum class ControlMode : int { kContinuous = 0, kSampled = 1 };

//! Which th'' the RBF sees (docs/conventions.md, E7).
enum class AccelerationSource : int {
  kPreviousComputed = 0,  //!< plant th'' computed at the start of the previous integration step
  kFiniteDifference = 1,  //!< (th'_k - th'_{k-1}) / control period, what sensors allow
};

//! The joint drives between the controller's command and the plant, per axis (th0, th1, th2),
//! sampled mode only. Per plant step j of dt, with c_j the command held at t_j:
//!   c' = c_{j - delay / dt} (0 before the first command arrives), clipped to |c'| <= torque_limit
//!   target = c' (bandwidth inf) or tau_{j-1} + (1 - exp(-bandwidth dt)) (c' - tau_{j-1})
//!   tau_j = target, its change from tau_{j-1} clipped to torque_rate_limit dt
//! tau_j acts over [t_j, t_j + dt); tau_{-1} = 0 (the drives start at rest). The defaults (inf
//! limits and bandwidth, no delay) pass the command through unchanged.
struct ActuatorConfig {
  Vector3 torque_limit = Vector3::Constant(std::numeric_limits<double>::infinity());       //!< [N m] > 0
  Vector3 torque_rate_limit = Vector3::Constant(std::numeric_limits<double>::infinity());  //!< [N m/s] > 0
  Vector3 bandwidth = Vector3::Constant(std::numeric_limits<double>::infinity());  //!< [rad/s] > 0, first-order lag
  //! [s] >= 0 from the sample to the torque acting: a multiple of dt (0, a fraction of the control
  //! period, or whole periods: one period is what flight software applying at t_{k+1} does).
  Vector3 delay = Vector3::Zero();

  //! True when every field is at its default (the command reaches the plant unchanged).
  bool pass_through() const noexcept;
};

struct SimulationConfig {
  double duration = 8.0;  //!< [s] run length: round(duration / dt) steps (ceil if not a multiple)
  double dt = 1e-3;       //!< [s] plant integration step
  Integrator integrator = Integrator::kRK4;
  //! kGeneralizedAlpha only: spectral radius at infinite frequency in [0, 1] (1: no numerical
  //! dissipation, the right choice to verify a controller, since dissipation can hide spillover).
  double rho_inf = 1.0;
  ControlMode mode = ControlMode::kContinuous;
  double control_period = 1e-3;  //!< [s] sampled mode only; an integer multiple of dt (1e-9 rel.)
  AccelerationSource acceleration_source = AccelerationSource::kPreviousComputed;
  int record_every = 1;  //!< record one sample every this many plant steps
  //! Actuator limit: |tau_i| clipped to this value (per axis) before it reaches the plant.
  Vector3 torque_saturation = Vector3::Constant(std::numeric_limits<double>::infinity());
  // Divergence guards: the run stops with Status::kDiverged when exceeded.
  double max_abs_state = 1e6;                                        //!< any |q_i|, |q'_i|
  double max_abs_torque = std::numeric_limits<double>::infinity();  //!< any commanded |tau_i|
  double max_energy = std::numeric_limits<double>::infinity();      //!< [J] T + U of the plant
  // Sensor model, off by default: the controller sees round((x + w) / step) * step for each
  // measured coordinate x, w ~ N(0, std^2) drawn once per plant step (held over the RK4 stages)
  // from a seeded generator, so a noisy run is still reproducible bit for bit.
  double noise_angle_std = 0.0;       //!< [rad] on th
  double noise_rate_std = 0.0;        //!< [rad/s] on th'
  double noise_modal_std = 0.0;       //!< [m] on eta
  double noise_modal_rate_std = 0.0;  //!< [m/s] on eta'
  double quantization_angle = 0.0;    //!< [rad] encoder resolution on th (0 = none)
  double quantization_rate = 0.0;     //!< [rad/s] resolution on th' (0 = none)
  std::uint64_t noise_seed = 1;
  //! What the controller is given in sampled mode (SensorConfig::ideal(): the plant state, as
  //! before sensors existed). Not combinable with the noise_* / quantization_* model above;
  //! continuous mode takes the ideal sensors only.
  SensorConfig sensors;
  ActuatorConfig actuators;  //!< sampled mode only (continuous mode: pass-through only)
};

//! One recorded sample per row; arrays are row-major with the widths noted. The vectors are sized
//! in reset() for the whole run (capacity total_steps / record_every + 3 rows); only the first
//! `rows` rows are valid (the rest stay zero).
struct SimulationRecord {
  int rows = 0;            //!< samples recorded so far
  std::vector<double> t;   //!< [s] (rows)
  std::vector<double> q, qd;     //!< (rows, n_dof)
  std::vector<double> tau;       //!< (rows, 3) what the plant got (after saturation and the actuators)
  std::vector<double> tau_command;  //!< (rows, 3) the controller's latest command, before any limit
  std::vector<double> th_d, th_h, e, f_hat, F;  //!< (rows, 3)
  std::vector<double> weight_norm;              //!< (rows)
};

struct RunResult {
  Status status = Status::kOk;
  int steps_completed = 0;
  double t_stop = 0.0;  //!< [s] time reached
  double wall_time_s = 0.0;  //!< [s] steady-clock time of run()'s stepping loop
  //! Plant steps during which a limit was active on some axis: the command clipped by
  //! torque_saturation or an actuator's torque_limit, or an actuator's rate limit reached.
  int saturated_steps = 0;
};

class ClosedLoop {
 public:
  //! Throws std::invalid_argument (mismatched n_modes, dt <= 0, period not a multiple of dt...).
  ClosedLoop(const PlantParams& plant, const ControllerConfig& controller, const SimulationConfig& sim);

  const Model& plant() const noexcept { return plant_; }
  Controller& controller() noexcept { return controller_; }
  const SimulationConfig& config() const noexcept { return sim_; }
  int total_steps() const noexcept { return total_steps_; }

  //! Sets the initial plant state (t = 0), resets the controller and the record (which is sized
  //! for the whole duration here, so that step() and run() never allocate).
  void reset(const ConstVectorRef& q0, const ConstVectorRef& qd0);
  //! One plant step of dt. noexcept, allocation-free.
  Status step() noexcept;

  //! The same loop under a controller of the caller's own (is_sampled_law), sampled mode only: it
  //! takes the built-in controller's place at every sample, with the same sensors, actuators,
  //! limits, guards and record; the built-in controller only gives the trajectory th_d that the
  //! record's e is measured against. reset() also calls law.reset() when the law has one, and
  //! throws std::invalid_argument in continuous mode. Then step(law) / run(law) with the same law
  //! (no allocation of the loop's own; whatever the law's step does is its own).
  template <class Law>
  void reset(const ConstVectorRef& q0, const ConstVectorRef& qd0, Law& law);
  template <class Law>
  Status step(Law& law) noexcept;
  template <class Law>
  RunResult run(Law& law) noexcept;
  Status status() const noexcept { return status_; }  //!< kOk until a failure
  int steps() const noexcept { return steps_; }
  int steps_per_control() const noexcept { return steps_per_control_; }
  //! Modal coordinates of the plant (its n_modes) and of the controller's model (<= the plant's).
  int plant_modes() const noexcept { return plant_.n_modes(); }
  int model_modes() const noexcept { return controller_.n_modes(); }
  int saturated_steps() const noexcept { return saturated_steps_; }  //!< see RunResult
  //! The last sample the controller was given (sampled mode).
  const Measurement& last_measurement() const noexcept { return measurement_; }
  const Sensors& sensors() const noexcept { return sensors_; }
  //! Steps until duration (or failure). Everything up to a failure stays in record(). A stop
  //! request (flexspace/sim/stop.hpp, e.g. Ctrl-C) is polled every kStopPollSteps steps and ends
  //! the run with Status::kInterrupted, the state reached recorded as the last row.
  RunResult run() noexcept;

  double time() const noexcept { return t_; }
  const VectorX& q() const noexcept { return q_; }
  const VectorX& qd() const noexcept { return qd_; }
  const SimulationRecord& record() const noexcept { return record_; }
  const ControllerOutput& last_output() const noexcept { return out_; }

  // The continuous-mode RK4 stages instantiated for each n (internal; public only so that the
  // table of instantiations in closed_loop.cpp can name them).
  template <int N>
  Status rk4_stages_fixed() noexcept;
  using Rk4StagesKernel = Status (ClosedLoop::*)() noexcept;

 private:
  Model plant_;
  Data data_;
  IntegratorWorkspace ws_;
  Controller controller_;
  SimulationConfig sim_;
  int total_steps_ = 0, steps_ = 0, steps_per_control_ = 1;
  // Continuous mode with the nominal model equal to the plant: the controller's evaluation of
  // D and h at a stage is the plant's too, so the plant reuses it instead of assembling again.
  bool share_dynamics_ = false;
  bool sensor_model_ = false;
  std::uint64_t rng_state_ = 0;
  VectorX noise_q_, noise_qd_, measured_q_, measured_qd_;
  double t_ = 0.0;
  VectorX q_, qd_;
  Vector3 tau_held_ = Vector3::Zero(), qdd_prev_ = Vector3::Zero(), thd_prev_ = Vector3::Zero();
  Status status_ = Status::kOk;
  ControllerOutput out_, stage_out_;
  // Sensors (sampled mode): the bench model, or the plant state as it is (ideal_sensors_), then
  // through the noise_* model when that is on.
  Sensors sensors_;
  bool ideal_sensors_ = true;
  Measurement measurement_;
  Data sensor_data_;  // the plant's acceleration for the tip accelerometer
  // Actuators (sampled mode): the commands of the last delay steps on the plant-step grid, the
  // torque acting over the current plant step, per-axis constants.
  bool actuators_pass_through_ = true;
  std::vector<Vector3> command_ring_;
  int delay_steps_[kNumRigid] = {0, 0, 0};
  Vector3 lag_gain_ = Vector3::Ones(), rate_step_ = Vector3::Zero();
  Vector3 applied_ = Vector3::Zero();
  bool command_clipped_ = false, saturated_now_ = false;
  int saturated_steps_ = 0;
  // Stage buffers of the augmented RK4 (continuous mode).
  ControllerState s_stage_, ds_[4];
  VectorX q_stage_, qd_stage_, kq_[4], kqd_[4];
  SimulationRecord record_;
  int record_capacity_ = 0;

  Rk4StagesKernel rk4_stages_ = nullptr;  // rk4_stages_fixed<n>, chosen at construction

  // The loop's steps around the law's call (the templates below):
  void prepare(const ConstVectorRef& q0, const ConstVectorRef& qd0);  // reset() up to the first sample
  template <class Law>
  Status sample(Law& law) noexcept;  // evaluate (continuous) / step (sampled) at t_, sets tau_held_
  Status evaluate_continuous() noexcept;  // the built-in law at t_ (continuous mode)
  Vector3 acceleration_estimate() noexcept;  // th''_est for the sample at t_ (sampled mode)
  void preset_output() noexcept;             // out_ before a law of the caller's own writes it
  Status hold_command() noexcept;            // out_.tau checked, clipped and held
  Status advance() noexcept;                 // time, guards and noise after a plant step
  Status finish_step(Status guards, Status sampled) noexcept;  // actuators, record
  void poll_stop() noexcept;
  RunResult run_result(std::chrono::steady_clock::time_point start) const noexcept;
  Status continuous_step() noexcept;
  Status plant_acceleration(const VectorX& q, const VectorX& qd, const Vector3& tau) noexcept;
  // The sensor model: what the controller is given in place of the true (q, qd).
  const VectorX& measured_q(const VectorX& q) noexcept;
  const VectorX& measured_qd(const VectorX& qd) noexcept;
  void draw_sensor_noise() noexcept;
  Status sampled_step() noexcept;
  void record_row() noexcept;
  Status check_torque(const Vector3& tau) const noexcept;
  Status take_measurement() noexcept;  // measurement_ at t_ (sampled mode)
  void actuate() noexcept;             // applied_ for the plant step from t_, from tau_held_
  // The law's view of a plant vector: its rigid part and the first model_modes() modal entries.
  auto model_part(const VectorX& v) const noexcept { return v.head(controller_.n_dof()); }
  Vector3 saturate(const Vector3& tau) const noexcept;
};

// The loop's templates: the built-in controller's step() and run() are these with Law = Controller,
// so a law of the caller's own runs the same sequence of operations.

template <class Law>
Status ClosedLoop::sample(Law& law) noexcept {
  constexpr bool builtin = std::is_same_v<Law, Controller>;
  Status st;
  if (sim_.mode == ControlMode::kContinuous) {
    st = evaluate_continuous();  // the built-in law only: reset(q0, qd0, law) refuses the others here
  } else {
    if (steps_ % steps_per_control_ != 0) return Status::kOk;  // torque held
    st = take_measurement();
    if (st != Status::kOk) return st;
    const Vector3 estimate = acceleration_estimate();
    if constexpr (!builtin) preset_output();
    st = law.step(measurement_, estimate, sim_.control_period, out_);
    if constexpr (!builtin) {
      if (st == Status::kOk && !out_.tau.allFinite()) st = Status::kControllerError;
    }
  }
  if (st != Status::kOk) return st;
  return hold_command();
}

template <class Law>
void ClosedLoop::reset(const ConstVectorRef& q0, const ConstVectorRef& qd0, Law& law) {
  static_assert(is_sampled_law_v<Law>,
                "flexspace::ClosedLoop: a controller type needs the member "
                "`Status step(const Measurement&, const Vector3& qdd_estimate, double period, ControllerOutput& out) "
                "noexcept` (see is_sampled_law in closed_loop.hpp)");
  const bool own = static_cast<const void*>(&law) == static_cast<const void*>(&controller_);
  if (!own && sim_.mode != ControlMode::kSampled) {
    throw std::invalid_argument(
        "SimulationConfig.mode = continuous: a controller of your own runs in the sampled-data loop (mode = sampled, "
        "one step per control_period)");
  }
  prepare(q0, qd0);
  if constexpr (detail::has_reset<Law>::value) {
    if (!own) law.reset();
  }
  status_ = sample(law);
  actuate();
  record_row();
}

template <class Law>
Status ClosedLoop::step(Law& law) noexcept {
  static_assert(is_sampled_law_v<Law>, "flexspace::ClosedLoop::step: see is_sampled_law in closed_loop.hpp");
  if (status_ != Status::kOk) return status_;
  if constexpr (!std::is_same_v<Law, Controller>) {
    if (sim_.mode != ControlMode::kSampled) return status_ = Status::kBadConfig;  // reset(q0, qd0, law) says why
  }
  if (saturated_now_) ++saturated_steps_;  // a limit acts over this step
  Status st = sim_.mode == ControlMode::kContinuous ? continuous_step() : sampled_step();
  if (st == Status::kOk) {
    st = advance();
    const Status sampled = sample(law);  // outputs for this row = next step's first stage
    st = finish_step(st, sampled);
  }
  status_ = st;
  return st;
}

template <class Law>
RunResult ClosedLoop::run(Law& law) noexcept {
  const auto start = std::chrono::steady_clock::now();
  while (status_ == Status::kOk && steps_ < total_steps_) {
    step(law);
    if (steps_ % kStopPollSteps == 0) poll_stop();
  }
  return run_result(start);
}

}  // namespace flexspace
