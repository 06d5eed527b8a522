// A gain matrix scheduled over the measured joint angles (th1, th2): one gain per node of a
// rectangular grid, bilinear interpolation between nodes, clamped to the grid. Python designs one
// gain per node (an LQR or a discrete Riccati solution); the controller only interpolates, so no
// Riccati equation is ever solved in the control loop.
#pragma once

#include <cstddef>
#include <vector>

#include "flexspace/types.hpp"

namespace flexspace {

//! Cell and weight of x on an increasing axis, clamped: x ~ (1 - w) axis[i] + w axis[i + 1].
void locate_on_axis(const std::vector<double>& axis, double x, std::size_t& i, double& w) noexcept;

template <class Gain>
class GainSchedule {
 public:
  GainSchedule() = default;
  //! `gains` holds axis1.size() * axis2.size() gains, node (i, j) at i * axis2.size() + j; with
  //! empty axes it holds exactly one gain, used everywhere. Validated by the caller.
  GainSchedule(std::vector<double> axis1, std::vector<double> axis2, std::vector<Gain> gains)
      : axis1_(std::move(axis1)), axis2_(std::move(axis2)), gains_(std::move(gains)) {}

  bool scheduled() const noexcept { return !axis1_.empty(); }
  std::size_t nodes() const noexcept { return gains_.size(); }
  const Gain& node(std::size_t k) const noexcept { return gains_[k]; }

  //! The gain at (th1, th2) into `out` (same shape as the nodes). noexcept, allocation-free.
  void interpolate(double th1, double th2, Gain& out) const noexcept {
    if (!scheduled()) {
      out = gains_.front();
      return;
    }
    std::size_t i = 0, j = 0;
    double u = 0.0, v = 0.0;
    locate_on_axis(axis1_, th1, i, u);
    locate_on_axis(axis2_, th2, j, v);
    const std::size_t n2 = axis2_.size();
    const std::size_t i1 = i + 1 < axis1_.size() ? i + 1 : i, j1 = j + 1 < n2 ? j + 1 : j;
    out = (1.0 - u) * (1.0 - v) * gains_[i * n2 + j] + (1.0 - u) * v * gains_[i * n2 + j1] +
          u * (1.0 - v) * gains_[i1 * n2 + j] + u * v * gains_[i1 * n2 + j1];
  }

 private:
  std::vector<double> axis1_, axis2_;  //!< [rad] strictly increasing
  std::vector<Gain> gains_;
};

}  // namespace flexspace
