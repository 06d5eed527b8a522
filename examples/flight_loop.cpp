// flight_loop: a flight-software-style control loop around the flexspace controller.
//
// A fixed-rate loop (1 kHz by default) paced by absolute deadlines on CLOCK_MONOTONIC
// (clock_nanosleep with TIMER_ABSTIME, so timing errors do not accumulate). Each cycle:
//   sense    read the plant's (q, q') as a sensor would (a copy; the controller never sees the
//            plant object) and estimate th'' by finite differences of the measured rates;
//   control  Controller::step(t, q, q', th''_est, period) -> tau (noexcept, allocation-free);
//   actuate  hold tau over the period and advance the simulated plant (flexspace::Plant::step).
// A cycle whose work ends after its deadline is a deadline miss. The loop does not try to
// catch up lost time with bursts: after a miss the next deadline is the first one still ahead.
// At the end one line summarises steps, misses, the worst cycle time and the tracking error,
// with late_max_abs_error_rad = max over joints of |e| for t >= --late-from (4 s). The status
// means what the Python run statuses mean (nothing verified is not ok):
//   ok                 the run reached its duration, a late window existed and its error is
//                      within --max-late-error, and no torque or deflection limit was passed (exit 0);
//   torque_absurd / deflection_absurd / tracking_lost / the controller's or plant's status
//                      a failure (exit 1);
//   unverified: ...    the run ended before the late window (too short, or a single step): the
//                      control was not verified (exit 3). A paced timing run says so.
//
//   flight_loop [--duration S] [--rate HZ] [--config FILE] [--substeps N] [--cpu N] [--no-sleep]
//               [--late-from S] [--max-late-error RAD] [--max-torque NM] [--max-tip-deflection M]
//
// The rate defaults to the file's own control period (observer_lqr.period); another --rate is
// refused for that structure.
//
// An output-feedback file (structure output_feedback) runs on the bench it was designed for:
// the plant is the file's model with --plant-modes modes (default 6; the extra modes get the
// model's last damping ratio), the controller sees only the Sensors' Measurement (encoders of
// 6e-6 rad, gyro 1e-4 rad/s, the file's gauges with 2e-4 1/m, seed --seed), and the torque it
// computes at t_k acts from t_{k+1} (one period in flight), clipped and rate-limited to the file's
// limits. Its late error is measured on the plant's state, never on what the controller believes.
//
// Without --config the controller is computed torque on the paper's nominal model; pass a file
// written by flexspace.flight_config.write_controller_config (or save_controller_config), e.g.
// examples/flight_n2.cfg (the flight design of `flexspace design bundled:flight`) or
// examples/hybrid_rbf_n2.cfg (the paper's hybrid + RBF scheme, which does not hold at 1 kHz).
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>

#include "flexspace/control/config_io.hpp"
#include "flexspace/control/controller.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"
#include "flexspace/sim/plant.hpp"
#include "flexspace/sim/sensors.hpp"

namespace {

using flexspace::Status;

struct Options {
  double duration = 2.0;  //!< [s]
  double late_from = 4.0;  //!< [s] start of the late window
  double max_late_error = 1e-3;  //!< [rad]
  double max_torque = 1e3;       //!< [N m] torque_absurd above (Python's [status] torque)
  double max_tip_deflection = 0.5;  //!< [m] deflection_absurd above (Python's [status] tip_deflection)
  double rate = 1000.0;   //!< [Hz]
  bool rate_given = false;
  std::string config;     //!< controller configuration file; empty = computed torque defaults
  int substeps = 1;       //!< plant integration steps per control period
  int cpu = -1;           //!< pin to this CPU (sched_setaffinity); -1 = no pinning
  bool sleep = true;      //!< false: run back to back (no pacing, no misses counted)
  int plant_modes = 6;    //!< output-feedback files: modes of the simulated plant
  unsigned seed = 1;      //!< output-feedback files: sensor-noise seed
};

void usage(const char* argv0) {
  std::printf(
      "usage: %s [--duration S] [--rate HZ] [--config FILE] [--substeps N] [--cpu N] [--no-sleep]\n"
      "  --duration S   simulated and wall-clock run time (default 2)\n"
      "  --rate HZ      control rate (default 1000)\n"
      "  --config FILE  controller configuration file (docs/config-file.md); default: computed\n"
      "                 torque on the paper's nominal model\n"
      "  --substeps N   RK4 plant steps per control period (default 1)\n"
      "  --cpu N        pin the process to CPU N\n"
      "  --no-sleep     do not pace the loop (as fast as possible)\n"
      "  --late-from S  start of the late window of late_max_abs_error_rad (default 4)\n"
      "  --max-late-error RAD  status tracking_lost (exit 1) above this late error (default 1e-3)\n"
      "  --max-torque NM       status torque_absurd (exit 1) above this |tau| (default 1e3)\n"
      "  --max-tip-deflection M  status deflection_absurd (exit 1) above this |u(l2)| (default 0.5)\n"
      "  --plant-modes N  output-feedback files: modes of the simulated plant (default 6)\n"
      "  --seed N       output-feedback files: sensor-noise seed (default 1)\n"
      "exit 0 ok, 1 failure, 2 usage or configuration error, 3 unverified (no late window reached)\n",
      argv0);
}

bool parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", name);
        std::exit(2);
      }
      return argv[++i];
    };
    const auto number = [&](const char* name) {
      const char* v = value(name);
      char* end = nullptr;
      const double x = std::strtod(v, &end);
      if (end == v || *end != '\0' || !std::isfinite(x)) {
        std::fprintf(stderr, "%s: '%s' is not a number\n", name, v);
        std::exit(2);
      }
      return x;
    };
    const auto count = [&](const char* name, double lo, double hi) {
      const double x = number(name);
      if (!(x >= lo && x <= hi) || x != std::floor(x)) {
        std::fprintf(stderr, "%s: %g is not an integer in %g..%g\n", name, x, lo, hi);
        std::exit(2);
      }
      return static_cast<int>(x);
    };
    if (a == "--duration") {
      o.duration = number("--duration");
    } else if (a == "--rate") {
      o.rate = number("--rate");
      o.rate_given = true;
    } else if (a == "--config") {
      o.config = value("--config");
    } else if (a == "--substeps") {
      o.substeps = count("--substeps", 1, 1e6);
    } else if (a == "--cpu") {
      o.cpu = count("--cpu", 0, CPU_SETSIZE - 1);
    } else if (a == "--late-from") {
      o.late_from = number("--late-from");
    } else if (a == "--max-late-error") {
      o.max_late_error = number("--max-late-error");
    } else if (a == "--max-torque") {
      o.max_torque = number("--max-torque");
    } else if (a == "--max-tip-deflection") {
      o.max_tip_deflection = number("--max-tip-deflection");
    } else if (a == "--plant-modes") {
      o.plant_modes = static_cast<int>(number("--plant-modes"));
    } else if (a == "--seed") {
      o.seed = static_cast<unsigned>(number("--seed"));
    } else if (a == "--no-sleep") {
      o.sleep = false;
    } else if (a == "--help" || a == "-h") {
      usage(argv[0]);
      std::exit(0);
    } else {
      std::fprintf(stderr, "unknown option '%s'\n", a.c_str());
      usage(argv[0]);
      return false;
    }
  }
  if (!(o.duration > 0.0) || !(o.rate > 0.0) || o.rate > 1e6 || o.substeps < 1 || !(o.max_late_error > 0.0) ||
      !(o.max_torque > 0.0) || !(o.max_tip_deflection > 0.0)) {
    std::fprintf(stderr, "need --duration > 0, 0 < --rate <= 1e6, --substeps >= 1 and positive limits\n");
    return false;
  }
  return true;
}

inline std::int64_t to_ns(const timespec& t) { return std::int64_t(t.tv_sec) * 1000000000LL + t.tv_nsec; }
inline timespec from_ns(std::int64_t ns) {
  timespec t;
  t.tv_sec = static_cast<time_t>(ns / 1000000000LL);
  t.tv_nsec = static_cast<long>(ns % 1000000000LL);
  return t;
}
inline std::int64_t now_ns() noexcept {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return to_ns(t);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace flexspace;
  Options opt;
  if (!parse(argc, argv, opt)) return 2;

  if (opt.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(opt.cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
      std::fprintf(stderr, "sched_setaffinity(cpu %d): %s\n", opt.cpu, std::strerror(errno));
      return 2;
    }
  }

  // --- initialisation (may allocate; the controller's entry points return errors, never throw)
  ControllerConfig config;
  char message[1024];
  if (!opt.config.empty() && read_controller_config(opt.config, config, message, sizeof message) != Status::kOk) {
    std::fprintf(stderr, "%s\n", message);
    return 2;
  }
  if (config.structure == ControlStructure::kObserverLqr) {  // a fixed-period design: its period
    const double file_rate = 1.0 / config.observer_lqr.period;
    if (opt.rate_given && std::abs(opt.rate - file_rate) > 1e-9 * file_rate) {
      std::fprintf(stderr, "--rate %g: the configuration was designed for %g Hz (observer_lqr.period = %g s)\n",
                   opt.rate, file_rate, config.observer_lqr.period);
      return 2;
    }
    opt.rate = file_rate;
  }
  // A loop of more than 1e9 steps (11 days at 1 kHz) is a typing error, not a run.
  constexpr double kMaxSteps = 1e9;
  if (!(opt.duration * opt.rate <= kMaxSteps)) {
    std::fprintf(stderr, "--duration %g at %g Hz is %.3g steps: more than %g\n", opt.duration, opt.rate,
                 opt.duration * opt.rate, kMaxSteps);
    return 2;
  }
  const int n = config.nominal.params.n_modes;
  const bool output_feedback = config.structure == ControlStructure::kOutputFeedback;
  PlantParams plant_params = PlantParams::paper();  // the "true" plant: the paper's arm
  plant_params.n_modes = n;
  if (output_feedback) {  // the arm as built: the model's parameters, more modes
    if (opt.plant_modes < n || opt.plant_modes > kMaxModes) {
      std::fprintf(stderr, "--plant-modes %d must be in %d..%d (the model's n to the largest)\n", opt.plant_modes, n,
                   kMaxModes);
      return 2;
    }
    plant_params = config.nominal.params;
    plant_params.n_modes = opt.plant_modes;
    for (int i = n; i < opt.plant_modes; ++i) plant_params.damping_ratio[i] = plant_params.damping_ratio[n - 1];
    opt.rate = 1.0 / config.output_feedback.period;
  }
  Plant plant(plant_params);  // the simulated plant (the environment): model, workspaces, state
  std::optional<Controller> made;
  if (Controller::create(config, n, made, message, sizeof message) != Status::kOk) {
    std::fprintf(stderr, "%s\n", message);
    return 2;
  }
  Controller& controller = *made;
  controller.reset();
  std::array<double, kMaxModes> tip_shape{};  // phi_i(l2): u(l2) = sum phi_i(l2) eta_i
  for (int i = 0; i < plant_params.n_modes; ++i) {
    tip_shape[static_cast<std::size_t>(i)] = shape_function(plant_params.shapes, i + 1, plant_params.l2, plant_params.l2);
  }

  const int nd = plant.n_dof();
  SensorConfig sensor_config;
  sensor_config.encoder_quantum = Vector3::Constant(6e-6);
  sensor_config.rate_noise_std = Vector3::Constant(1e-4);
  sensor_config.strain_gauges = config.output_feedback.gauges;
  sensor_config.strain_noise_std = 2e-4;
  sensor_config.modal_oracle = false;
  sensor_config.seed = opt.seed;
  Sensors sensors(plant.model(), sensor_config, 1.0 / opt.rate);
  Measurement measurement;
  Vector3 tau_in_flight = Vector3::Zero(), tau_applied = Vector3::Zero();
  const VectorX no_acceleration = VectorX::Zero(nd);
  VectorX q0 = VectorX::Zero(nd);
  q0.head<3>() << 0.1, 1.5, -0.5;  // the paper's initial attitude/joints, at rest
  plant.set_state(q0, VectorX::Zero(nd));
  VectorX q_meas = plant.q(), qd_meas = plant.qd();  // what the sensors deliver
  Vector3 thd_prev = qd_meas.head<3>(), qdd_est = Vector3::Zero();
  ControllerOutput out;

  const double period = 1.0 / opt.rate;
  const double plant_dt = period / opt.substeps;
  const std::int64_t period_ns = std::llround(1e9 * period);
  const long long steps = std::max(1LL, std::llround(opt.duration * opt.rate));

  long long k = 0, misses = 0;
  std::int64_t max_step_ns = 0, total_step_ns = 0, max_late_ns = 0;
  Status status = Status::kOk;
  const char* failed_in = "";
  double max_abs_e = 0.0, late_max_abs_e = 0.0, peak_torque = 0.0, peak_tip = 0.0;
  bool late_window = false;

  // --- the loop (no allocation, no exception) ----------------------------------------------
  const std::int64_t start = now_ns();
  std::int64_t deadline = start + period_ns;
  for (; k < steps; ++k) {
    const std::int64_t t0 = now_ns();
    const double t = k * period;

    if (output_feedback) {
      // sense: what the hardware gives (encoders, gyros, strain gauges), never the modal state
      status = sensors.sample(t, plant.q(), plant.qd(), no_acceleration, measurement);
      if (status == Status::kOk) status = controller.step(measurement, period, out);
      if (status != Status::kOk) {
        failed_in = "control";
        break;
      }
      // actuate one period late: the torque computed from the samples of t_k acts from t_{k+1}
      tau_applied = tau_in_flight;
      tau_in_flight = out.tau;
    } else {
      // sense
      q_meas = plant.q();
      qd_meas = plant.qd();
      if (k > 0) qdd_est = (qd_meas.head<3>() - thd_prev) / period;
      thd_prev = qd_meas.head<3>();

      // control
      status = controller.step(t, q_meas, qd_meas, qdd_est, period, out);
      if (status != Status::kOk) {
        failed_in = "control";
        break;
      }
      tau_applied = out.tau;
    }

    // the error of the arm itself at t_k, not of what the controller believes
    const Vector3 e_true = plant.q().head<3>() - out.desired.position;

    // actuate (the simulated plant stands in for the actuators and the dynamics)
    for (int i = 0; i < opt.substeps && status == Status::kOk; ++i) {
      status = plant.step(tau_applied, plant_dt);
    }
    if (status != Status::kOk) {
      failed_in = "plant";
      break;
    }
    peak_torque = std::max(peak_torque, tau_applied.cwiseAbs().maxCoeff());
    double tip = 0.0;
    for (int i = 0; i < plant_params.n_modes; ++i) tip += tip_shape[static_cast<std::size_t>(i)] * plant.q()(kNumRigid + i);
    peak_tip = std::max(peak_tip, std::abs(tip));
    max_abs_e = std::max(max_abs_e, e_true.cwiseAbs().maxCoeff());
    if (t >= opt.late_from) {
      late_window = true;
      late_max_abs_e = std::max(late_max_abs_e, e_true.cwiseAbs().maxCoeff());
    }

    const std::int64_t t1 = now_ns();
    const std::int64_t work = t1 - t0;
    total_step_ns += work;
    max_step_ns = std::max(max_step_ns, work);
    if (!opt.sleep) continue;
    if (t1 > deadline) {
      ++misses;
      max_late_ns = std::max(max_late_ns, t1 - deadline);
      // Re-phase on the grid: the next deadline is the first one still in the future.
      const std::int64_t behind = (t1 - deadline) / period_ns + 1;
      deadline += behind * period_ns;
    }
    const timespec wake = from_ns(deadline);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &wake, nullptr) == EINTR) {
    }
    deadline += period_ns;
  }
  const double wall = 1e-9 * (now_ns() - start);

  // Tracking error at the final state: th - th_d(t_end).
  TrajectorySample desired;
  config.trajectory.evaluate(k * period, desired);
  const Vector3 e_final = plant.q().head<3>() - desired.position;
  // The control status, with the Python statuses' meaning: ok only when the numerics held, no
  // limit was passed AND a late window was reached with its error within the target.
  char control[160];
  int exit_code = 1;
  if (status != Status::kOk) {
    std::snprintf(control, sizeof control, "%s", status == Status::kTrackingLost ? "tracking_lost (controller monitor)"
                                                                                  : to_string(status));
  } else if (peak_torque > opt.max_torque) {
    std::snprintf(control, sizeof control, "torque_absurd: peak |tau| = %.4g N m > %g N m", peak_torque,
                  opt.max_torque);
  } else if (peak_tip > opt.max_tip_deflection) {
    std::snprintf(control, sizeof control, "deflection_absurd: peak tip deflection = %.4g m > %g m", peak_tip,
                  opt.max_tip_deflection);
  } else if (!late_window) {
    std::snprintf(control, sizeof control,
                  "unverified: the run ends at %.4g s (%lld step%s), before the late window at %g s", k * period, k,
                  k == 1 ? "" : "s", opt.late_from);
    exit_code = 3;
  } else if (!(late_max_abs_e <= opt.max_late_error)) {
    std::snprintf(control, sizeof control, "tracking_lost");
  } else {
    std::snprintf(control, sizeof control, "ok");
    exit_code = 0;
  }
  char late[64];
  if (late_window) std::snprintf(late, sizeof late, "%.3e", late_max_abs_e);
  else std::snprintf(late, sizeof late, "nan");
  std::printf(
      "flight_loop: status=%s%s%s steps=%lld rate_hz=%g wall_s=%.3f misses=%lld max_late_us=%.1f "
      "max_step_us=%.2f mean_step_us=%.2f final_tracking_error_rad=(%.3e,%.3e,%.3e) max_abs_error_rad=%.3e "
      "late_max_abs_error_rad=%s late_from_s=%g max_late_error_rad=%g peak_torque_nm=%.4g "
      "peak_tip_deflection_m=%.4g controller=\"%s\"\n",
      control, *failed_in ? " in " : "", failed_in, k, opt.rate, wall, misses, 1e-3 * max_late_ns,
      1e-3 * max_step_ns, k > 0 ? 1e-3 * total_step_ns / k : 0.0, e_final(0), e_final(1), e_final(2), max_abs_e,
      late, opt.late_from, opt.max_late_error, peak_torque, peak_tip, summarize_controller_config(config).c_str());
  return exit_code;
}
