// flexspace_latency: the distribution of one closed-loop step's wall time.
//
// Runs N (default 10^6) ClosedLoop::step() calls -- hybrid + RBF controller, RK4 plant,
// continuous mode, dt = 1 ms, the paper's 8 s scenario restarted (untimed) every 8000 steps --
// timing every step with std::chrono::steady_clock into a preallocated array, then prints the
// order statistics. Output format (bench/README.md):
//
//   flexspace_latency: steps=1000000 n_modes=2 rbf_nodes=7 config=<builtin|FILE> cpu=<N|any> clock_overhead_ns=20
//   latency_ns: min=... median=... p90=... p99=... p99.9=... max=... mean=...
//   ratios: p99/median=... max/median=...
//   allocations_in_timed_steps=0
//
//   flexspace_latency [--steps N] [--n MODES] [--nodes K] [--config FILE] [--cpu N] [--warmup N]
//
// A flight file (structure observer_lqr or output_feedback) runs at its own period, so the
// closed-loop step above does not apply: what is timed is then the controller's step alone, at
// the file's period, on measurements along its trajectory (a small offset, gauges slightly bent),
// and the first line says timed=controller_step.
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "flexspace/control/config_io.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "support/alloc_counter.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;
using Clock = std::chrono::steady_clock;

namespace {

struct Options {
  long long steps = 1000000;
  long long warmup = 20000;
  int n_modes = 2;
  int nodes = 7;
  int cpu = -1;
  std::string config;
};

[[noreturn]] void usage(const char* argv0, int code) {
  std::fprintf(code ? stderr : stdout,
               "usage: %s [--steps N] [--n MODES] [--nodes K] [--config FILE] [--cpu N] [--warmup N]\n"
               "  --steps N    timed closed-loop steps (default 1000000)\n"
               "  --n MODES    assumed modes, 1..6 (default 2; ignored with --config)\n"
               "  --nodes K    RBF nodes of the built-in configuration (default 7, the paper scenario's)\n"
               "  --config F   controller configuration file instead of the built-in one\n"
               "  --cpu N      pin to CPU N (sched_setaffinity)\n"
               "  --warmup N   untimed steps first (default 20000)\n",
               argv0);
  std::exit(code);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&]() -> const char* {
      if (i + 1 >= argc) usage(argv[0], 2);
      return argv[++i];
    };
    const auto integer = [&]() {
      const char* v = next();
      char* end = nullptr;
      const long long x = std::strtoll(v, &end, 10);
      if (end == v || *end != '\0') usage(argv[0], 2);
      return x;
    };
    if (a == "--steps") o.steps = integer();
    else if (a == "--warmup") o.warmup = integer();
    else if (a == "--n") o.n_modes = static_cast<int>(integer());
    else if (a == "--nodes") o.nodes = static_cast<int>(integer());
    else if (a == "--cpu") o.cpu = static_cast<int>(integer());
    else if (a == "--config") o.config = next();
    else if (a == "--help" || a == "-h") usage(argv[0], 0);
    else usage(argv[0], 2);
  }
  if (o.steps < 1 || o.warmup < 0 || o.n_modes < 1 || o.n_modes > fs::kMaxModes || o.nodes < 1) usage(argv[0], 2);
  return o;
}

double quantile(const std::vector<std::int64_t>& sorted, double p) {
  // Nearest-rank quantile: the smallest sample with at least p of the samples at or below it.
  const std::size_t n = sorted.size();
  std::size_t rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(n)));
  rank = std::min(std::max<std::size_t>(rank, 1), n);
  return static_cast<double>(sorted[rank - 1]);
}

void print_order_statistics(std::vector<std::int64_t>& ns) {
  double mean = 0.0;
  for (const auto v : ns) mean += static_cast<double>(v);
  mean /= static_cast<double>(ns.size());
  std::sort(ns.begin(), ns.end());
  const double median = quantile(ns, 0.5), p90 = quantile(ns, 0.9), p99 = quantile(ns, 0.99),
               p999 = quantile(ns, 0.999), mx = static_cast<double>(ns.back());
  std::printf("latency_ns: min=%.0f median=%.0f p90=%.0f p99=%.0f p99.9=%.0f max=%.0f mean=%.1f\n",
              static_cast<double>(ns.front()), median, p90, p99, p999, mx, mean);
  std::printf("ratios: p99/median=%.3f max/median=%.3f\n", p99 / median, mx / median);
}

// The flight structures' step on its own: a measurement along the file's trajectory per sample.
int time_flight_step(const fs::ControllerConfig& cfg, const Options& opt) {
  const int n = cfg.nominal.params.n_modes;
  fs::Controller ctl(cfg, n);
  const bool of = cfg.structure == fs::ControlStructure::kOutputFeedback;
  const double T = of ? cfg.output_feedback.period : cfg.observer_lqr.period;
  fs::Measurement m;
  m.curvature = fs::GaugeVector::Constant(of ? static_cast<Eigen::Index>(cfg.output_feedback.gauges.size()) : 0, 1e-4);
  fs::VectorX q = fs::VectorX::Zero(fs::kNumRigid + n), qd = q;
  fs::ControllerOutput out;
  fs::TrajectorySample d;
  constexpr long long kRestart = 8000;  // an 8 s run at 1 kHz, then the controller is reset (untimed)
  const auto one = [&](long long k) {
    const double t = static_cast<double>(k % kRestart) * T;
    cfg.trajectory.evaluate(t, d);
    m.t = t;
    m.angle = d.position + fs::Vector3::Constant(1e-4 * std::sin(30.0 * t));
    m.rate = d.velocity;
    if (of) return ctl.step(m, T, out);
    q.head<fs::kNumRigid>() = m.angle;
    qd.head<fs::kNumRigid>() = m.rate;
    return ctl.step(t, q, qd, fs::Vector3::Zero(), T, out);
  };
  for (long long k = 0; k < opt.warmup; ++k) {
    if (k % kRestart == 0) ctl.reset();
    const fs::Status s = one(k);
    if (s != fs::Status::kOk) {
      std::fprintf(stderr, "controller step failed during warm-up: %s\n", fs::to_string(s));
      return 1;
    }
  }
  std::vector<std::int64_t> ns(static_cast<std::size_t>(opt.steps));
  std::int64_t allocations = 0;
  ctl.reset();
  for (long long k = 0; k < opt.steps; ++k) {
    if (k > 0 && k % kRestart == 0) ctl.reset();  // untimed
    const fs::testing::AllocationScope scope;
    const auto t0 = Clock::now();
    const fs::Status s = one(k);
    const auto t1 = Clock::now();
    allocations += scope.total();
    ns[static_cast<std::size_t>(k)] = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
    if (s != fs::Status::kOk) {
      std::fprintf(stderr, "controller step failed at timed step %lld: %s\n", k, fs::to_string(s));
      return 1;
    }
  }
  std::printf("flexspace_latency: steps=%lld n_modes=%d structure=%s timed=controller_step period=%g config=%s cpu=%s\n",
              opt.steps, n, of ? "output_feedback" : "observer_lqr", T, opt.config.c_str(),
              opt.cpu >= 0 ? std::to_string(opt.cpu).c_str() : "any");
  print_order_statistics(ns);
  std::printf("allocations_in_timed_steps=%lld\n", static_cast<long long>(allocations));
  return allocations == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const Options opt = parse(argc, argv);
  if (opt.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(opt.cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0) {
      std::fprintf(stderr, "sched_setaffinity(cpu %d): %s\n", opt.cpu, std::strerror(errno));
      return 2;
    }
  }

  fs::ControllerConfig cfg;
  try {
    cfg = opt.config.empty() ? fs::testing::hybrid_rbf_config(opt.n_modes, opt.nodes)
                             : fs::load_controller_config(opt.config);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  const int n = cfg.nominal.params.n_modes;
  if (cfg.structure != fs::ControlStructure::kPaper) return time_flight_step(cfg, opt);
  fs::ClosedLoop loop(fs::testing::plant_params(n), cfg, fs::testing::short_simulation(8000));
  const fs::VectorX q0 = fs::testing::initial_q(n), qd0 = fs::VectorX::Zero(fs::kNumRigid + n);
  loop.reset(q0, qd0);

  std::vector<std::int64_t> ns(static_cast<std::size_t>(opt.steps));
  const auto restart_if_done = [&]() {
    if (loop.steps() == loop.total_steps()) loop.reset(q0, qd0);
  };
  for (long long k = 0; k < opt.warmup; ++k) {
    if (loop.step() != fs::Status::kOk) {
      std::fprintf(stderr, "closed loop failed during warm-up: %s\n", fs::to_string(loop.status()));
      return 1;
    }
    restart_if_done();
  }

  // Cost of reading the clock twice, to interpret the smallest figures.
  std::int64_t overhead = INT64_MAX;
  for (int k = 0; k < 1000; ++k) {
    const auto a = Clock::now();
    const auto b = Clock::now();
    overhead = std::min<std::int64_t>(overhead, std::chrono::duration_cast<std::chrono::nanoseconds>(b - a).count());
  }

  std::int64_t allocations = 0;
  for (long long k = 0; k < opt.steps; ++k) {
    const fs::testing::AllocationScope scope;
    const auto t0 = Clock::now();
    const fs::Status s = loop.step();
    const auto t1 = Clock::now();
    allocations += scope.total();
    ns[static_cast<std::size_t>(k)] = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
    if (s != fs::Status::kOk) {
      std::fprintf(stderr, "closed loop failed at timed step %lld: %s\n", k, fs::to_string(s));
      return 1;
    }
    restart_if_done();  // untimed (reset() may allocate)
  }

  std::printf("flexspace_latency: steps=%lld n_modes=%d rbf_nodes=%d config=%s cpu=%s clock_overhead_ns=%lld\n",
              opt.steps, n, cfg.use_rbf ? cfg.rbf.n_nodes : 0, opt.config.empty() ? "builtin" : opt.config.c_str(),
              opt.cpu >= 0 ? std::to_string(opt.cpu).c_str() : "any", static_cast<long long>(overhead));
  print_order_statistics(ns);
  std::printf("allocations_in_timed_steps=%lld\n", static_cast<long long>(allocations));
  return allocations == 0 ? 0 : 1;
}
