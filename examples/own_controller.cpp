// own_controller: a controller of your own (pd_feedforward.hpp) on the test bench, through the same
// sampled-data loop and batch runner as the built-in controllers.
//
// The bench is the paper's arm as built (bundled:flight_realistic in Python): a 6-mode plant with
// 0.5 % modal damping and the joint motors' rotors; 20-bit encoders, gyros with 1e-4 rad/s of
// noise, three strain gauges, no modal coordinates; drives limited to 30 N m and 1e4 N m/s that
// apply the torque one period (1 ms) after the sample. The trajectory is the paper's, from the
// paper's initial pose.
//
//   own_controller [--duration S] [--wn RAD_PER_S]
//
// Prints one line for the run (status, late tracking error for t >= 4 s, peak torques, the share
// of plant steps at a drive limit, the law's sample count) and one per item of a small batch that
// runs the same law at three bandwidths on two threads. The status means what the Python statuses
// mean for the tracking part: ok when the run reached its duration, a late window existed and its
// error is within 1e-3 rad; tracking_lost otherwise (exit 1); unverified when the run ends before
// t = 4 s (exit 3).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "flexspace/sim/batch.hpp"
#include "pd_feedforward.hpp"

namespace fs = flexspace;
using flexspace_example::PdFeedForward;

namespace {

constexpr double kLateFrom = 4.0;       // [s]
constexpr double kMaxLateError = 1e-3;  // [rad]

fs::PlantParams arm_as_built() {
  fs::PlantParams p = fs::PlantParams::paper();
  p.n_modes = 6;
  p.damping_ratio.fill(0.005);
  p.rotor_inertia = {1e-5, 2e-6};
  p.gear_ratio = {100.0, 100.0};
  return p;
}

fs::SimulationConfig bench(double duration) {
  fs::SimulationConfig s;
  s.duration = duration;
  s.dt = 2.5e-4;  // the plant step the 6-mode arm needs under RK4 (what Python's dt = "auto" picks)
  s.mode = fs::ControlMode::kSampled;
  s.control_period = 1e-3;
  s.sensors.encoder_quantum = fs::Vector3::Constant(6e-6);
  s.sensors.rate_noise_std = fs::Vector3::Constant(1e-4);
  s.sensors.strain_gauges = {0.05, 0.35, 0.65};
  s.sensors.strain_noise_std = 2e-4;
  s.sensors.modal_oracle = false;
  s.actuators.torque_limit = fs::Vector3::Constant(30.0);
  s.actuators.torque_rate_limit = fs::Vector3::Constant(1e4);
  s.actuators.delay = fs::Vector3::Constant(1e-3);
  return s;
}

// The trajectory the record's and the metrics' errors are measured against: the built-in
// controller's configuration carries it (the law itself is never asked for anything else).
fs::ControllerConfig reference(const fs::PlantParams& plant) {
  fs::ControllerConfig c;
  c.trajectory = fs::DesiredTrajectory::paper();
  c.nominal.params = plant;
  c.nominal.params.n_modes = 2;
  return c;
}

double parse(const char* text, const char* flag) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v) || !(v > 0.0)) {
    std::fprintf(stderr, "own_controller: %s %s: expected a positive number\n", flag, text);
    std::exit(2);
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 8.0, wn = 20.0;
  for (int i = 1; i < argc; ++i) {
    if (i + 1 < argc && std::strcmp(argv[i], "--duration") == 0) {
      duration = parse(argv[++i], "--duration");
    } else if (i + 1 < argc && std::strcmp(argv[i], "--wn") == 0) {
      wn = parse(argv[++i], "--wn");
    } else {
      std::fprintf(stderr, "usage: %s [--duration S] [--wn RAD_PER_S]\n", argv[0]);
      return 2;
    }
  }
  const fs::PlantParams plant = arm_as_built();
  const fs::Vector3 theta0(0.1, 1.5, -0.5);
  const fs::Matrix3 inertia = flexspace_example::rigid_inertia(plant, theta0);
  const fs::DesiredTrajectory trajectory = fs::DesiredTrajectory::paper();
  fs::VectorX q0 = fs::VectorX::Zero(fs::kNumRigid + plant.n_modes), qd0 = q0;
  q0.head<3>() = theta0;

  // One run: ClosedLoop with the law passed to reset and run (the loop never copies it).
  fs::ClosedLoop loop(plant, reference(plant), bench(duration));
  PdFeedForward law = PdFeedForward::critically_damped(trajectory, inertia, wn, 30.0);
  loop.reset(q0, qd0, law);
  const fs::RunResult r = loop.run(law);
  const fs::SimulationRecord& rec = loop.record();
  double late_error = -1.0;
  fs::Vector3 peak = fs::Vector3::Zero();
  for (int k = 0; k < rec.rows; ++k) {
    for (int i = 0; i < 3; ++i) {
      peak(i) = std::max(peak(i), std::abs(rec.tau[3 * k + i]));
      if (rec.t[k] >= kLateFrom - 1e-12) late_error = std::max(late_error, std::abs(rec.e[3 * k + i]));
    }
  }
  std::string status;
  int exit_code = 0;
  if (r.status != fs::Status::kOk) {
    status = std::string("failed: ") + fs::to_string(r.status);
    exit_code = 1;
  } else if (late_error < 0.0) {
    status = "unverified: the run ends at " + std::to_string(r.t_stop) + " s, before the late window";
    exit_code = 3;
  } else if (late_error > kMaxLateError) {
    status = "tracking_lost";
    exit_code = 1;
  } else {
    status = "ok";
  }
  std::printf(
      "own_controller: status=%s wn=%g late_max_abs_error_rad=%.3g peak_torque_Nm=(%.3g, %.3g, %.3g) "
      "saturated_steps=%.1f%% samples=%ld wall_s=%.3f\n",
      status.c_str(), wn, late_error, peak(0), peak(1), peak(2),
      100.0 * r.saturated_steps / std::max(1, r.steps_completed),
      law.samples(), r.wall_time_s);

  // A batch: the same law at three bandwidths, each run's law made in its worker thread.
  std::vector<fs::BatchItem> items;
  const double bandwidths[] = {0.5 * wn, wn, 2.0 * wn};
  for (double w : bandwidths) {
    (void)w;
    items.push_back({plant, reference(plant), bench(duration), q0, qd0});
  }
  fs::BatchOptions options;
  options.threads = 2;
  options.t_settle = kLateFrom;
  const auto results = fs::run_batch(items, options, [&](const fs::BatchItem& item) {
    const std::size_t i = static_cast<std::size_t>(&item - items.data());
    return PdFeedForward::critically_damped(trajectory, inertia, bandwidths[i], 30.0);
  });
  for (std::size_t i = 0; i < results.size(); ++i) {
    const fs::BatchMetrics& m = results[i];
    std::printf("own_controller: batch wn=%g status=%s late_max_abs_error_rad=%.3g peak_torque_Nm=%.3g\n",
                bandwidths[i],
                m.error.empty() ? (m.status == fs::Status::kOk ? "completed" : fs::to_string(m.status)) : m.error.c_str(),
                m.tracking_error_after.maxCoeff(), m.peak_torque.maxCoeff());
  }
  return exit_code;
}
