// Heap-allocation counter for the allocation-free tests and the benchmarks.
//
// Linking alloc_counter.cpp into an executable replaces the global operator new/delete (every
// form) and counts at two levels:
//   * new_count():    calls of any replaced operator new (std::vector, std::string, ...);
//   * malloc_count(): every malloc-family call in the process, which is what Eigen uses
//     (Eigen::internal::aligned_malloc calls std::malloc, never operator new). On glibc this is
//     an interposed malloc/calloc/realloc/memalign/posix_memalign/aligned_alloc forwarding to
//     __libc_*; under AddressSanitizer it is the sanitizer's malloc hook instead (ASan must keep
//     its own malloc). Where neither is available malloc_counted() is false and malloc_count()
//     stays 0: the tests then rely on new_count() and Eigen's EIGEN_RUNTIME_NO_MALLOC check.
// The replaced operator new allocates with std::malloc, so it is seen by both counters.
#pragma once

#include <cstdint>

namespace flexspace::testing {

std::int64_t new_count() noexcept;
std::int64_t malloc_count() noexcept;
bool malloc_counted() noexcept;  //!< true when malloc_count() sees malloc-family calls

//! Allocations (operator new + malloc-family, without double counting) since construction.
class AllocationScope {
 public:
  AllocationScope() noexcept : new0_(new_count()), malloc0_(malloc_count()) {}
  std::int64_t news() const noexcept { return new_count() - new0_; }
  std::int64_t mallocs() const noexcept { return malloc_count() - malloc0_; }
  //! Everything that reached the heap: malloc-level when counted (it includes operator new).
  std::int64_t total() const noexcept { return malloc_counted() ? mallocs() : news(); }

 private:
  std::int64_t new0_, malloc0_;
};

}  // namespace flexspace::testing
