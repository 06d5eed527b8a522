#include "flexspace/sim/batch.hpp"

#include <algorithm>
#include <atomic>
#include <thread>

namespace flexspace {

void detail::for_each_index_in_parallel(std::size_t count, int threads, const std::function<void(std::size_t)>& run) {
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (std::size_t i = next++; i < count; i = next++) run(i);
  };
  const int n_threads = std::max(1, std::min<int>(threads, static_cast<int>(count)));
  std::vector<std::thread> pool;
  for (int t = 1; t < n_threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
}

std::vector<BatchMetrics> run_batch(const std::vector<BatchItem>& items, const BatchOptions& options) {
  return run_batch(items, options, detail::BuiltInLaw{});
}

}  // namespace flexspace
