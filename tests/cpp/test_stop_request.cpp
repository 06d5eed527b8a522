// A stop request (what Ctrl-C becomes in the Python binding) ends the long loops at their next
// poll with Status::kInterrupted, keeping what was computed.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "flexspace/sim/batch.hpp"
#include "flexspace/sim/closed_loop.hpp"
#include "flexspace/sim/stop.hpp"
#include "support/scenarios.hpp"

namespace fs = flexspace;

namespace {

struct ClearStop {
  ~ClearStop() { fs::clear_stop_request(); }
};

TEST(StopRequest, ClosedLoopRunStopsAtTheNextPollAndKeepsItsRows) {
  const ClearStop clear;
  fs::SimulationConfig sim = fs::testing::short_simulation(10000);
  sim.record_every = 10;
  fs::ClosedLoop loop(fs::testing::plant_params(2), fs::testing::hybrid_rbf_config(2), sim);
  loop.reset(fs::testing::initial_q(2), fs::VectorX::Zero(5));
  for (int k = 0; k < 1000; ++k) ASSERT_EQ(loop.step(), fs::Status::kOk);
  fs::request_stop();
  const fs::RunResult r = loop.run();
  EXPECT_EQ(r.status, fs::Status::kInterrupted);
  EXPECT_EQ(r.steps_completed, 1000 + fs::kStopPollSteps - 1000 % fs::kStopPollSteps);
  const fs::SimulationRecord& rec = loop.record();
  EXPECT_DOUBLE_EQ(rec.t[static_cast<std::size_t>(rec.rows - 1)], r.t_stop);  // the state reached is the last row
  EXPECT_EQ(loop.step(), fs::Status::kInterrupted);                          // stays stopped until reset()
  fs::clear_stop_request();
  loop.reset(fs::testing::initial_q(2), fs::VectorX::Zero(5));
  EXPECT_EQ(loop.run().status, fs::Status::kOk);
}

TEST(StopRequest, BatchMarksUnfinishedRunsInterrupted) {
  const ClearStop clear;
  std::vector<fs::BatchItem> items(6);
  for (auto& it : items) {
    it.plant = fs::testing::plant_params(2);
    it.controller = fs::testing::hybrid_rbf_config(2);
    it.sim = fs::testing::short_simulation(200000);  // 200 s each: far longer than the test
    it.q0 = fs::testing::initial_q(2);
    it.qd0 = fs::VectorX::Zero(5);
  }
  fs::BatchOptions opt;
  opt.threads = 2;
  std::thread stopper([] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    fs::request_stop();
  });
  const auto results = fs::run_batch(items, opt);
  stopper.join();
  for (const auto& m : results) {
    EXPECT_EQ(m.status, fs::Status::kInterrupted);
    EXPECT_LT(m.t_stop, 200.0);
  }
}

}  // namespace
