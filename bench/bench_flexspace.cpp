// Google Benchmark suite of the hot path (Pinocchio's benchmark layout): one fixture builds the
// model, the workspaces and the inputs once; each benchmark times a non-inlined wrapper around
// one library call. Every benchmark reports `allocs/iter`, the heap allocations (operator new +
// malloc family, tests/cpp/support/alloc_counter.hpp) per iteration inside the timed loop.
//
// Arguments: n = number of assumed modes (2 and 6); RBF size = the paper scenario's (7 nodes
// over all 9 + 2n features), see tests/cpp/support/scenarios.hpp.
#include <benchmark/benchmark.h>

#include <memory>

#include "flexspace/control/controller.hpp"
#include "flexspace/integrators/integrators.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "support/alloc_counter.hpp"
#include "support/scenarios.hpp"

#if defined(__GNUC__)
#define FLEXSPACE_NOINLINE __attribute__((noinline))
#else
#define FLEXSPACE_NOINLINE
#endif

namespace fs = flexspace;
using fs::testing::AllocationScope;

namespace {

// --- non-inlined wrappers: what is timed is the library call, not what the compiler folds.
FLEXSPACE_NOINLINE const fs::MatrixX& call_mass_matrix(const fs::Model& m, fs::Data& d, const fs::VectorX& q) {
  return fs::mass_matrix(m, d, q);
}
FLEXSPACE_NOINLINE const fs::VectorX& call_bias_forces(const fs::Model& m, fs::Data& d, const fs::VectorX& q,
                                                       const fs::VectorX& qd) {
  return fs::bias_forces(m, d, q, qd);
}
FLEXSPACE_NOINLINE void call_mass_matrix_and_bias(const fs::Model& m, fs::Data& d, const fs::VectorX& q,
                                                  const fs::VectorX& qd) {
  fs::mass_matrix_and_bias(m, d, q, qd);
}
FLEXSPACE_NOINLINE fs::Status call_forward_dynamics(const fs::Model& m, fs::Data& d, const fs::VectorX& q,
                                                    const fs::VectorX& qd, const fs::Vector3& tau) {
  return fs::forward_dynamics(m, d, q, qd, tau);
}
FLEXSPACE_NOINLINE const fs::VectorX& call_inverse_dynamics(const fs::Model& m, fs::Data& d, const fs::VectorX& q,
                                                             const fs::VectorX& qd, const fs::VectorX& qdd) {
  return fs::inverse_dynamics(m, d, q, qd, qdd);
}
FLEXSPACE_NOINLINE fs::Status call_rk4(const fs::Model& m, fs::Data& d, fs::IntegratorWorkspace& ws, fs::VectorX& q,
                                       fs::VectorX& qd, const fs::Vector3& tau, double dt) {
  return fs::integrator_step(m, d, ws, fs::Integrator::kRK4, q, qd, tau, dt);
}
FLEXSPACE_NOINLINE void call_rbf(fs::RbfNetwork& net, const fs::RbfInput& X, const fs::TrackingState& x,
                                 const fs::RbfWeights& W, fs::RbfWeights& dW, fs::Vector3& f) {
  net.compute_activations(X);
  f = net.output(W);
  net.weight_derivative(x, W, dW);
}
FLEXSPACE_NOINLINE fs::Status call_evaluate(fs::Controller& c, double t, const fs::VectorX& q, const fs::VectorX& qd,
                                            const fs::Vector3& qdd, const fs::ControllerState& s,
                                            fs::ControllerOutput& out, fs::ControllerState& ds) {
  return c.evaluate(t, q, qd, qdd, s, out, ds);
}
FLEXSPACE_NOINLINE fs::Status call_step(fs::Controller& c, double t, const fs::VectorX& q, const fs::VectorX& qd,
                                        const fs::Vector3& qdd, double dt, fs::ControllerOutput& out) {
  return c.step(t, q, qd, qdd, dt, out);
}
FLEXSPACE_NOINLINE fs::Status call_closed_loop_step(fs::ClosedLoop& loop) { return loop.step(); }

void report_allocations(benchmark::State& st, const AllocationScope& scope) {
  st.counters["allocs/iter"] =
      benchmark::Counter(static_cast<double>(scope.total()), benchmark::Counter::kAvgIterations);
}

// A state in the middle of the paper's motion: joints moving, small deflections.
void typical_state(int n, fs::VectorX& q, fs::VectorX& qd) {
  q = fs::testing::initial_q(n);
  qd = fs::VectorX::Zero(fs::kNumRigid + n);
  qd.head<3>() << 0.01, -0.3, 0.25;
  for (int i = 0; i < n; ++i) {
    q(3 + i) = 2e-3 / (1 + i);
    qd(3 + i) = -1e-2 / (1 + i);
  }
}

// States for the single-call benchmarks to cycle through: the dynamics keep the sines and cosines
// of the last joint angles they saw (the closed loop evaluates the nominal model and the plant at
// one state), so a benchmark that repeated one state would time that shortcut, not an evaluation.
constexpr int kPoolSize = 16;
struct StatePool {
  fs::VectorX q[kPoolSize], qd[kPoolSize];
  int next = 0;
  void fill(const fs::VectorX& q0, const fs::VectorX& qd0) {
    for (int k = 0; k < kPoolSize; ++k) {
      q[k] = q0;
      qd[k] = qd0;
      q[k](1) += 1e-3 * k;
      q[k](2) -= 7e-4 * k;
    }
  }
  int take() noexcept { return next = (next + 1) % kPoolSize; }
};

class Plant : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& st) override {
    n = static_cast<int>(st.range(0));
    model = std::make_unique<fs::Model>(fs::testing::plant_params(n));
    data = std::make_unique<fs::Data>(*model);
    ws = std::make_unique<fs::IntegratorWorkspace>(*model);
    typical_state(n, q, qd);
    pool.fill(q, qd);
    tau << 0.0, 0.1, -0.01;
  }
  void TearDown(const benchmark::State&) override {
    ws.reset();
    data.reset();
    model.reset();
  }
  int n = 2;
  std::unique_ptr<fs::Model> model;
  std::unique_ptr<fs::Data> data;
  std::unique_ptr<fs::IntegratorWorkspace> ws;
  fs::VectorX q, qd;
  StatePool pool;
  fs::Vector3 tau;
};

BENCHMARK_DEFINE_F(Plant, MassMatrix)(benchmark::State& st) {
  AllocationScope scope;
  for (auto _ : st) benchmark::DoNotOptimize(call_mass_matrix(*model, *data, pool.q[pool.take()]).data());
  report_allocations(st, scope);
}
BENCHMARK_DEFINE_F(Plant, BiasForces)(benchmark::State& st) {
  AllocationScope scope;
  for (auto _ : st) {
    const int k = pool.take();
    benchmark::DoNotOptimize(call_bias_forces(*model, *data, pool.q[k], pool.qd[k]).data());
  }
  report_allocations(st, scope);
}
BENCHMARK_DEFINE_F(Plant, MassMatrixAndBias)(benchmark::State& st) {
  AllocationScope scope;
  for (auto _ : st) {
    const int k = pool.take();
    call_mass_matrix_and_bias(*model, *data, pool.q[k], pool.qd[k]);
    benchmark::ClobberMemory();
  }
  report_allocations(st, scope);
}
BENCHMARK_DEFINE_F(Plant, ForwardDynamics)(benchmark::State& st) {
  AllocationScope scope;
  for (auto _ : st) {
    const int k = pool.take();
    benchmark::DoNotOptimize(call_forward_dynamics(*model, *data, pool.q[k], pool.qd[k], tau));
  }
  report_allocations(st, scope);
}
BENCHMARK_DEFINE_F(Plant, InverseDynamics)(benchmark::State& st) {
  const fs::VectorX qdd = fs::VectorX::LinSpaced(q.size(), -2.0, 3.0);
  AllocationScope scope;
  for (auto _ : st) {
    const int k = pool.take();
    benchmark::DoNotOptimize(call_inverse_dynamics(*model, *data, pool.q[k], pool.qd[k], qdd).data());
  }
  report_allocations(st, scope);
}
BENCHMARK_DEFINE_F(Plant, Rk4Step)(benchmark::State& st) {
  // Steps the same initial state each time (the copy is a few dozen doubles, not timed apart):
  // the cost does not depend on where the arm is, and the state cannot drift away.
  fs::VectorX qs = q, qds = qd;
  AllocationScope scope;
  for (auto _ : st) {
    qs = q;
    qds = qd;
    benchmark::DoNotOptimize(call_rk4(*model, *data, *ws, qs, qds, tau, 1e-4));
  }
  report_allocations(st, scope);
}
BENCHMARK_REGISTER_F(Plant, MassMatrix)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(Plant, BiasForces)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(Plant, MassMatrixAndBias)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(Plant, ForwardDynamics)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(Plant, InverseDynamics)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(Plant, Rk4Step)->ArgName("n")->Arg(2)->Arg(6);

// --- RBF network on its own: activations + output + weight law.
class Rbf : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& st) override {
    n = static_cast<int>(st.range(0));
    const int nodes = static_cast<int>(st.range(1));
    net = std::make_unique<fs::RbfNetwork>(fs::testing::line_rbf(n, nodes), n);
    X = fs::RbfInput::Zero(3 * fs::kNumRigid + 2 * n);
    for (int i = 0; i < X.size(); ++i) X(i) = 0.1 * (i % 5) - 0.2;
    x << 0.01, -0.02, 0.03, 0.1, -0.1, 0.05;
    W = fs::RbfWeights::Constant(nodes, fs::kNumRigid, 0.01);
    dW = W;
  }
  void TearDown(const benchmark::State&) override { net.reset(); }
  int n = 2;
  std::unique_ptr<fs::RbfNetwork> net;
  fs::RbfInput X;
  fs::TrackingState x;
  fs::RbfWeights W, dW;
  fs::Vector3 f;
};
BENCHMARK_DEFINE_F(Rbf, ForwardAndUpdate)(benchmark::State& st) {
  AllocationScope scope;
  for (auto _ : st) {
    call_rbf(*net, X, x, W, dW, f);
    benchmark::DoNotOptimize(f.data());
    benchmark::DoNotOptimize(dW.data());
  }
  report_allocations(st, scope);
}
BENCHMARK_REGISTER_F(Rbf, ForwardAndUpdate)->ArgNames({"n", "nodes"})->Args({2, 7})->Args({6, 7})->Args({2, 64});

// --- The controller on measured (q, qd), no plant: computed torque, + RBF, + hybrid.
enum Scheme : int { kComputedTorque = 0, kRbf = 1, kHybridRbf = 2 };

fs::ControllerConfig scheme_config(int scheme, int n) {
  switch (scheme) {
    case kComputedTorque: return fs::testing::computed_torque_config(n);
    case kRbf: return fs::testing::rbf_config(n);
    default: return fs::testing::hybrid_rbf_config(n);
  }
}

template <int kScheme>
class ControllerFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& st) override {
    n = static_cast<int>(st.range(0));
    controller = std::make_unique<fs::Controller>(scheme_config(kScheme, n), n);
    controller->reset();
    typical_state(n, q, qd);
    pool.fill(q, qd);
    s = controller->initial_state();
    ds = s;
    qdd << 0.0, 0.1, -0.1;
  }
  void TearDown(const benchmark::State&) override { controller.reset(); }

  void evaluate(benchmark::State& st) {
    AllocationScope scope;
    double t = 0.0;
    for (auto _ : st) {
      const int k = pool.take();
      benchmark::DoNotOptimize(call_evaluate(*controller, t, pool.q[k], pool.qd[k], qdd, s, out, ds));
      t += 1e-6;
    }
    report_allocations(st, scope);
  }
  void step(benchmark::State& st) {
    AllocationScope scope;
    double t = 0.0;
    int k = 0;
    for (auto _ : st) {
      const int j = pool.take();
      benchmark::DoNotOptimize(call_step(*controller, t, pool.q[j], pool.qd[j], qdd, 1e-3, out));
      t += 1e-3;
      if (++k == 8000) {  // keep the internal state (W, e_h) in the paper run's range
        st.PauseTiming();
        controller->reset();
        t = 0.0;
        k = 0;
        st.ResumeTiming();
      }
    }
    report_allocations(st, scope);
  }

  int n = 2;
  std::unique_ptr<fs::Controller> controller;
  fs::VectorX q, qd;
  StatePool pool;
  fs::Vector3 qdd;
  fs::ControllerState s, ds;
  fs::ControllerOutput out;
};

using ComputedTorque = ControllerFixture<kComputedTorque>;
using RbfCompensation = ControllerFixture<kRbf>;
using HybridRbf = ControllerFixture<kHybridRbf>;
BENCHMARK_DEFINE_F(ComputedTorque, Evaluate)(benchmark::State& st) { evaluate(st); }
BENCHMARK_DEFINE_F(ComputedTorque, Step)(benchmark::State& st) { step(st); }
BENCHMARK_DEFINE_F(RbfCompensation, Evaluate)(benchmark::State& st) { evaluate(st); }
BENCHMARK_DEFINE_F(RbfCompensation, Step)(benchmark::State& st) { step(st); }
BENCHMARK_DEFINE_F(HybridRbf, Evaluate)(benchmark::State& st) { evaluate(st); }
BENCHMARK_DEFINE_F(HybridRbf, Step)(benchmark::State& st) { step(st); }
BENCHMARK_REGISTER_F(ComputedTorque, Evaluate)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(ComputedTorque, Step)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(RbfCompensation, Evaluate)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(RbfCompensation, Step)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(HybridRbf, Evaluate)->ArgName("n")->Arg(2)->Arg(6);
BENCHMARK_REGISTER_F(HybridRbf, Step)->ArgName("n")->Arg(2)->Arg(6);

// --- The output-feedback flight step from a Measurement (filter + LQR + inverse-dynamics
// --- feed-forward), n_model = 2 and 4, three gauges: the figures of bench/README.md.
class OutputFeedbackFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& st) override {
    n = static_cast<int>(st.range(0));
    controller = std::make_unique<fs::Controller>(fs::testing::output_feedback_config(n), n);
    controller->reset();
    m.curvature = fs::GaugeVector::Constant(3, 1e-4);
  }
  void TearDown(const benchmark::State&) override { controller.reset(); }
  int n = 2;
  std::unique_ptr<fs::Controller> controller;
  fs::Measurement m;
  fs::ControllerOutput out;
};
BENCHMARK_DEFINE_F(OutputFeedbackFixture, Step)(benchmark::State& st) {
  AllocationScope scope;
  int k = 0;
  fs::TrajectorySample d;
  for (auto _ : st) {
    m.t = 1e-3 * k;
    controller->config().trajectory.evaluate(m.t, d);
    m.angle = d.position + fs::Vector3::Constant(1e-5 * (k % 7));
    m.rate = d.velocity;
    benchmark::DoNotOptimize(controller->step(m, 1e-3, out));
    if (++k == 8000) {
      st.PauseTiming();
      controller->reset();
      k = 0;
      st.ResumeTiming();
    }
  }
  report_allocations(st, scope);
}
BENCHMARK_REGISTER_F(OutputFeedbackFixture, Step)->ArgName("n")->Arg(2)->Arg(4);

// --- One full closed-loop step: hybrid + RBF controller, RK4 plant, continuous mode (the
// --- paper's: the control law at every RK4 stage, controller states integrated with the plant).
class ClosedLoopFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& st) override {
    n = static_cast<int>(st.range(0));
    loop = std::make_unique<fs::ClosedLoop>(fs::testing::plant_params(n), fs::testing::hybrid_rbf_config(n),
                                            fs::testing::short_simulation(8000));
    restart();
  }
  void TearDown(const benchmark::State&) override { loop.reset(); }
  void restart() { loop->reset(fs::testing::initial_q(n), fs::VectorX::Zero(fs::kNumRigid + n)); }
  int n = 2;
  std::unique_ptr<fs::ClosedLoop> loop;
};
BENCHMARK_DEFINE_F(ClosedLoopFixture, HybridRbfRk4Step)(benchmark::State& st) {
  std::int64_t allocations = 0;
  AllocationScope scope;
  for (auto _ : st) {
    if (call_closed_loop_step(*loop) != fs::Status::kOk) {
      st.SkipWithError("closed loop failed");
      break;
    }
    if (loop->steps() == loop->total_steps()) {  // 8 s done: start the paper run again
      st.PauseTiming();
      allocations += scope.total();
      restart();  // reset() re-assigns the record (same sizes: no allocation expected either)
      scope = AllocationScope();
      st.ResumeTiming();
    }
  }
  st.counters["allocs/iter"] =
      benchmark::Counter(static_cast<double>(allocations + scope.total()), benchmark::Counter::kAvgIterations);
}
BENCHMARK_REGISTER_F(ClosedLoopFixture, HybridRbfRk4Step)->ArgName("n")->Arg(2)->Arg(6);

}  // namespace

BENCHMARK_MAIN();
