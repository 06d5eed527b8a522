// Seeded noise shared by the closed loop's sensor models: a tiny portable generator, so that a
// seed gives the same samples on every platform and a noisy run is reproducible bit for bit.
#pragma once

#include <cmath>
#include <cstdint>

namespace flexspace::detail {

// splitmix64.
inline std::uint64_t next_random(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Standard normal by Box-Muller from two uniforms in (0, 1].
inline double standard_normal(std::uint64_t& state) noexcept {
  const double u1 = (static_cast<double>(next_random(state) >> 11) + 1.0) * 0x1.0p-53;
  const double u2 = static_cast<double>(next_random(state) >> 11) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

inline double quantize(double x, double step) noexcept { return step > 0.0 ? step * std::round(x / step) : x; }

}  // namespace flexspace::detail
