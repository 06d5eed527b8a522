// The paper's controllers in one class: computed torque on the nominal model (Eq. 8), optional
// RBF compensation (Eq. 17, 25) and optional hybrid trajectory (Eq. 28-38; K_F from Python's
// LQR design). It takes time and measured (q, q') and returns tau: no plant object involved.
//
//   tau = D0 (th''_ref - kv e_r' - kp e_r) + C0 - D0 f_hat
//   reference = th_d (hybrid off) or th_h = th_d + e_h (hybrid on), e_r = th - reference
//   e_h'' = -a e_h' - b e_h + F,  F = -K_F z,  z = (eta, e, eta', e'),  e = th - th_d
//   W' = gamma alpha(X) x^T P B,  x = (e_r, e_r'),  X = (th, th', th''_est, eta, eta')
#pragma once

#include <cstddef>
#include <limits>
#include <optional>
#include <string>

#include "flexspace/control/gain_schedule.hpp"
#include "flexspace/control/measurement.hpp"
#include "flexspace/control/nominal_model.hpp"
#include "flexspace/control/observer_lqr.hpp"
#include "flexspace/control/output_feedback.hpp"
#include "flexspace/control/rbf_network.hpp"
#include "flexspace/control/safety.hpp"
#include "flexspace/control/trajectory.hpp"

namespace flexspace {

inline constexpr int kMaxLqrState = 2 * (kMaxModes + kNumRigid);
using LqrGain = Eigen::Matrix<double, kNumRigid, Eigen::Dynamic, 0, kNumRigid, kMaxLqrState>;

struct HybridConfig {
  bool enabled = false;
  Vector3 a = Vector3::Constant(1.0);   //!< [1/s] command-generator damping (diagonal)
  Vector3 b = Vector3::Constant(50.0);  //!< [1/s^2] command-generator stiffness (diagonal)
  //! 3 x (2n + 6) LQR gain, row-major, F = -K_F z with z = (eta, e, eta', e').
  std::vector<double> K_F;
  //! Optional gain schedule over the measured joint angles. When both axes are non-empty, K_F
  //! holds one 3 x (2n+6) gain per grid node, node (i, j) = (schedule_theta1[i],
  //! schedule_theta2[j]) at offset (i * size(theta2) + j) * 3 (2n+6), and F uses the bilinear
  //! interpolation of the gains around (th1, th2), clamped to the grid. Axes strictly increasing.
  std::vector<double> schedule_theta1, schedule_theta2;  //!< [rad]
};

struct ControllerConfig {
  ControlStructure structure = ControlStructure::kPaper;
  NominalModelConfig nominal;
  DesiredTrajectory trajectory = DesiredTrajectory::paper();
  Vector3 kp = Vector3::Constant(1.0);  //!< [1/s^2] diagonal, > 0
  Vector3 kv = Vector3::Constant(3.0);  //!< [1/s] diagonal, > 0
  bool use_rbf = false;
  RbfConfig rbf;
  HybridConfig hybrid;
  ObserverLqrConfig observer_lqr;  //!< structure == kObserverLqr only
  OutputFeedbackConfig output_feedback;  //!< structure == kOutputFeedback only
  StartBlendConfig start_blend;    //!< applied by step() (the sampled-data entry) only
  SafetyConfig safety;             //!< what step() checks around every structure's law (safety.hpp)
};

//! Empty, or the first field of `config` that a Controller for `n_modes` modal coordinates
//! refuses, named with its value: every field of every structure in use (sizes, ranges, schedule
//! axes strictly increasing, gains finite, the period, the observer gain, the safety bounds).
//! The constructor, Controller::create and the file reader all apply it. Never throws.
std::string validation_error(const ControllerConfig& config, int n_modes);

//! Internal states of the controller: the RBF weights and the command generator.
struct ControllerState {
  RbfWeights W;
  Vector3 eh = Vector3::Zero(), ehd = Vector3::Zero();
  // Sampled-data states (step() only): the observer-LQR's integral of the error, disturbance
  // estimate, previous measured rate and previous commanded acceleration; the blend's initial
  // error; how many samples have been taken.
  Vector3 xi = Vector3::Zero(), d_hat = Vector3::Zero();
  Vector3 rate_prev = Vector3::Zero(), acc_prev = Vector3::Zero(), tau_prev = Vector3::Zero();
  Vector3 blend_e0 = Vector3::Zero(), blend_ed0 = Vector3::Zero();
  long samples = 0;
  // The safety layer's: the first sample's time (the start blend's and t_settle's origin), the
  // time the next sample is due, and the monitor's latched verdict (kOk, kTrackingLost, kDiverged).
  double t_first = 0.0, t_next = 0.0;
  Status monitor = Status::kOk;
  // Output feedback (structure kOutputFeedback; empty otherwise): the filter's prediction
  // x_{k|k-1} = (z, z', d), the torque deviation in flight and the reference's flexible forcing
  // over the interval in flight. xi and tau_prev above are shared with the observer-LQR.
  FilterVector x_pred;
  Vector3 p_flight = Vector3::Zero();
  ModalVector g_flight;
};

//! Everything a run records about one evaluation.
struct ControllerOutput {
  Vector3 tau = Vector3::Zero();  //!< [N m]
  TrajectorySample desired;       //!< th_d and its derivatives
  TrajectorySample reference;     //!< th_h (= th_d when hybrid is off) and its derivatives
  Vector3 e = Vector3::Zero(), ed = Vector3::Zero();    //!< th - th_d and its rate
  Vector3 er = Vector3::Zero(), erd = Vector3::Zero();  //!< th - reference and its rate
  Vector3 f_hat = Vector3::Zero();  //!< RBF output, or the observer's d_hat [rad/s^2] (zero when off)
  Vector3 F = Vector3::Zero();      //!< virtual control force (zero when hybrid is off)
  double weight_norm = 0.0;         //!< |W|_F
  Vector3 tau_demand = Vector3::Zero();  //!< [N m] step(): the law's torque before the clip to safety.torque_limit
  int clipped = 0;                       //!< step(): bit i set when axis i was clipped this sample
};

class Controller {
  struct Prevalidated {};

 public:
  //! Throws std::invalid_argument with validation_error(config, n_modes) when that is not empty.
  //! `n_modes` is the number of modal coordinates in the measured q (must equal the nominal's).
  //! (Without exceptions it prints the message and aborts: such builds use create().)
  Controller(const ControllerConfig& config, int n_modes);

  //! The error-code constructor: builds into `out` and returns kOk, or leaves `out` empty, writes
  //! the refusal into message[0..capacity) (NUL-terminated, truncated) and returns kBadConfig.
  //! Never throws, in builds with or without exceptions (allocation failure still terminates).
  static Status create(const ControllerConfig& config, int n_modes, std::optional<Controller>& out, char* message,
                       std::size_t capacity) noexcept;

  //! For create() only (the tag cannot be named outside the class): no validation.
  Controller(Prevalidated, const ControllerConfig& config, int n_modes);

  int n_modes() const noexcept { return n_modes_; }
  int n_dof() const noexcept { return kNumRigid + n_modes_; }
  const ControllerConfig& config() const noexcept { return config_; }

  //! State at t = 0: initial RBF weights, e_h = e_h' = 0.
  ControllerState initial_state() const noexcept;

  //! Pure evaluation at (t, q, qd) for state `s`; `qdd_rigid_estimate` is the th'' fed to the RBF
  //! (the algebraic loop is broken by the caller: docs/conventions.md, E7). Writes `out` and the
  //! state derivative `ds` (ds.W = W', ds.eh = e_h', ds.ehd = e_h''; zero/empty for disabled
  //! parts). `s.W` must be n_nodes x 3 (0 x 3 without RBF), as initial_state() makes it.
  //! Returns kBadSize / kNonFiniteInput for wrong-size or non-finite q, qd, estimate or t, and
  //! kNonFiniteState if tau or the derivatives come out non-finite; on failure out.tau and ds
  //! are zero. noexcept, allocation-free. (Not const: it uses the nominal model's workspace.)
  Status evaluate(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
                  const Vector3& qdd_rigid_estimate, const ControllerState& s,
                  ControllerOutput& out, ControllerState& ds) noexcept;

  //! Flight-software entry: the safety layer of safety.hpp around the structure's law.
  //! Inputs (frames and units of docs/conventions.md, C1-C3): q = (th0 [rad] base attitude,
  //! th1, th2 [rad] joint angles, eta_1..n [m] modal coordinates of the unnormalised shapes,
  //! tip deflection u(l2) = sum_i eta_i phi_i(l2)), qd their rates; t [s]; dt [s].
  //! Allocation-free when q and qd are stored vectors (VectorX, Eigen::VectorXd, a Map of a
  //! double array, a contiguous head()/segment() of one); an expression such as `q * 1.0` is
  //! evaluated into a heap temporary by Eigen::Ref (docs/flight.md, "Embedding the controller").
  //!   refused before the law (zero torque, state unchanged): kBadSize, kNonFiniteInput (q, q',
  //!     t, dt), kBadPeriod (dt <= 0, or not observer_lqr.period for that structure), kBadTime
  //!     (t off the sample grid t0 + sum of dt by more than safety.time_tolerance dt, or going
  //!     backwards), kImplausibleMeasurement (outside the safety bounds);
  //!   failed in the law (zero torque, state unchanged): kNonFiniteState;
  //!   after the law: out.tau clipped to +-safety.torque_limit (out.tau_demand, out.clipped say by
  //!     how much); kDiverged / kTrackingLost from the monitor with the step done (latched).
  //! Structure kObserverLqr: the law of observer_lqr.hpp (the observer is told the clipped
  //! torque; it does not use `qdd_rigid_estimate`, but a non-finite one is refused). Structure kPaper: evaluate with the internal state, then advance that state by dt:
  //!   W    += dt W'                         (explicit Euler, W' from this evaluation; with the
  //!                                          projection bound W is then clamped to the ball)
  //!   e_h' += dt e_h'';  e_h += dt e_h'     (semi-implicit Euler: e_h uses the updated e_h')
  //! The returned out.tau is the torque for the interval [t, t + dt) (held by the caller).
  //! With start_blend.time > 0 the reference is th_d + blend(t - t0), the blend of the error
  //! measured at the first step() after reset(), t0 that step's time.
  Status step(double t, const ConstVectorRef& q, const ConstVectorRef& qd,
              const Vector3& qdd_rigid_estimate, double dt, ControllerOutput& out) noexcept;

  //! Flight-software entry on sensor outputs (the same law as the step above, at t = m.t). The law
  //! is given q = (m.angle, eta) and q' = (m.rate, eta'), where eta, eta' are the first n_modes()
  //! entries of m.eta, m.eta_rate when the measurement carries them (the modal oracle of idealised
  //! studies; the plant may have more modes) and zeros otherwise: a structure that needs the modal
  //! state then gets none, as on flight hardware. The th'' fed to the RBF is the backward
  //! difference of m.rate over dt (zero at the first step after reset()). Returns kBadSize when
  //! m.eta or m.eta_rate holds fewer than n_modes() entries but not 0, else as the step above.
  //! Structure kOutputFeedback: the law of output_feedback.hpp at m.t on the file's trajectory
  //! (plus the start blend); it needs no modal coordinates. dt must equal output_feedback.period
  //! (else kBadPeriod); m.curvature must have one entry per design gauge (else kBadSize). The
  //! returned out.tau (already clipped to the design's limits) is the torque to apply from the next
  //! sample on. On failure the state is unchanged.
  Status step(const Measurement& m, double dt, ControllerOutput& out) noexcept;
  //! The same with the th'' fed to the RBF given by the caller (unused by kOutputFeedback).
  Status step(const Measurement& m, const Vector3& qdd_rigid_estimate, double dt, ControllerOutput& out) noexcept;
  //! Structure kOutputFeedback with the reference sample (r, r', r'') at m.t given by the caller
  //! (guidance at run time); the feed-forward extrapolates it to the instant the torque acts.
  //! Other structures: kBadSize.
  Status step(const Measurement& m, const TrajectorySample& reference, double dt, ControllerOutput& out) noexcept;

  const NominalModel& nominal() const noexcept { return nominal_; }
  const RbfNetwork& rbf() const noexcept { return rbf_; }  //!< default (0 nodes) without RBF
  const LqrGain& lqr_gain() const noexcept { return K_F_; }  //!< zero without hybrid
  const ObserverLqrGain& observer_lqr_gain() const noexcept { return K_obs_; }  //!< last used

  //! The internal state as a flat vector (W row-major, e_h, e_h', xi, d_hat, rate_prev, acc_prev,
  //! tau_prev, blend_e0, blend_ed0, samples, t_first, t_next, monitor; then for output feedback
  //! x_pred, p_flight, g_flight) and back: for linearizing the sampled closed loop from Python.
  int packed_state_size() const noexcept;
  void pack_state(double* out) const noexcept;
  void unpack_state(const double* in) noexcept;

  //! th_d(t) of the configured trajectory; the last time asked is kept, so asking again for the
  //! same t (RK4's middle stages, the record) costs nothing. noexcept, allocation-free.
  const TrajectorySample& desired_at(double t) noexcept;

  ControllerState& state() noexcept { return state_; }
  const ControllerState& state() const noexcept { return state_; }
  void reset() noexcept { state_ = initial_state(); }

 private:
  // The safety layer (safety.hpp), shared by every step overload and structure: screen_sample
  // before the law, finish_sample after it (clip unless the law did, time grid, monitor).
  Status screen_sample(double t, double dt, const Vector3& angle, const Vector3& rate, const ConstVectorRef& eta,
                       const ConstVectorRef& eta_rate) const noexcept;
  Status finish_sample(double t, double dt, bool first, ControllerOutput& out) noexcept;
  // out.tau_demand = out.tau, out.tau clipped to the limits, out.clipped set. A law that keeps
  // the torque it commanded calls it before committing its state, so it keeps the clipped one.
  void limit_torque(ControllerOutput& out) noexcept;
  // The start blend's clock: time since the first sample (0 at it).
  static double blend_clock(double t, const ControllerState& s) noexcept { return s.samples > 0 ? t - s.t_first : 0.0; }
  Status step_paper(double t, const ConstVectorRef& q, const ConstVectorRef& qd, const Vector3& qdd_rigid_estimate,
                    double dt, ControllerOutput& out) noexcept;

  Status step_observer_lqr(double t, const ConstVectorRef& q, const ConstVectorRef& qd, double dt,
                           ControllerOutput& out) noexcept;
  // sample += the start blend's offset at t when the blend is active (a step() has captured the
  // initial error).
  void apply_start_blend(double t, const ControllerState& s, TrajectorySample& sample) const noexcept;

 public:
  // The law instantiated for each n (chosen once, at construction): internal, public only so that
  // the table of instantiations in controller.cpp can name them.
  template <int N>
  Status evaluate_fixed(double t, const ConstVectorRef& q, const ConstVectorRef& qd, const Vector3& qdd_rigid_estimate,
                        const ControllerState& s, ControllerOutput& out, ControllerState& ds) noexcept;
  using EvaluateKernel = Status (Controller::*)(double, const ConstVectorRef&, const ConstVectorRef&, const Vector3&,
                                                const ControllerState&, ControllerOutput&, ControllerState&) noexcept;
  template <int N>
  Status step_observer_lqr_fixed(double t, const ConstVectorRef& q, const ConstVectorRef& qd, double dt,
                                 ControllerOutput& out) noexcept;
  using ObserverLqrKernel = Status (Controller::*)(double, const ConstVectorRef&, const ConstVectorRef&, double,
                                                   ControllerOutput&) noexcept;
  static ObserverLqrKernel observer_lqr_kernel_for(int n_modes) noexcept;
  template <int N>
  Status step_output_feedback_fixed(const Measurement& m, const TrajectorySample* reference, double dt,
                                    ControllerOutput& out) noexcept;
  using OutputFeedbackKernel = Status (Controller::*)(const Measurement&, const TrajectorySample*, double,
                                                      ControllerOutput&) noexcept;
  static OutputFeedbackKernel output_feedback_kernel_for(int n_modes) noexcept;

 private:
  EvaluateKernel evaluate_kernel_ = nullptr;
  ObserverLqrKernel observer_lqr_kernel_ = nullptr;
  OutputFeedbackKernel output_feedback_kernel_ = nullptr;
  double desired_time_ = std::numeric_limits<double>::quiet_NaN();
  TrajectorySample desired_cache_;

  ControllerConfig config_;
  int n_modes_;
  NominalModel nominal_;
  RbfNetwork rbf_;
  LqrGain K_F_;
  GainSchedule<LqrGain> hybrid_schedule_;
  GainSchedule<ObserverLqrGain> observer_schedule_;
  ObserverLqrGain K_obs_;
  double rbf_update_norm_ = 0.0;  //!< |P B|_2 of the RBF weight law (normalized update)
  Eigen::Matrix2d generator_Ad_[kNumRigid];  //!< the command generator at observer_lqr.period
  Eigen::Vector2d generator_Bd_[kNumRigid];
  ControllerState state_, scratch_derivative_;
  RbfInput features_;
  VectorX measured_q_, measured_qd_;  // the law's (q, q') built from a Measurement
  bool torque_limited_ = false;  //!< this step's law already called limit_torque
  void setup_output_feedback();
  // The output-feedback design as fixed-maximum-size matrices (built at construction), and the
  // buffers of the feed-forward's inverse dynamics.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 2 * kMaxOutputFeedbackDof, 2 * kMaxOutputFeedbackDof> of_Ad_;
  Eigen::Matrix<double, Eigen::Dynamic, kNumRigid, 0, 2 * kMaxOutputFeedbackDof, kNumRigid> of_Bd_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 2 * kMaxOutputFeedbackDof, kMaxOutputFeedbackModes> of_Bf_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxFilterState, kMaxFilterOutputs> of_L_;
  Eigen::Matrix<double, kNumRigid, Eigen::Dynamic, 0, kNumRigid, kMaxOutputFeedbackLqrState> of_K_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStrainGauges, kMaxOutputFeedbackModes> of_curvature_;
  ModalMatrix of_compliance_;  //!< K^-1 of the model's modes: the beam's quasi-static bending per force
  Data of_data_;
  VectorX of_q_, of_qd_, of_qdd_;
};

}  // namespace flexspace
