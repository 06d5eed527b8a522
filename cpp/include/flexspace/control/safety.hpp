// The safety layer every Controller::step runs around the control law, whatever the structure:
//
//   before the law  time:          the first sample fixes t0; sample k must come at t0 + (sum of
//                                  the periods so far) within time_tolerance periods, else kBadTime
//                                  (a clock that went backwards, a skipped or repeated sample);
//                   plausibility:  |th_i|, |th'_i|, |eta_j|, |eta'_j| within their bounds, else
//                                  kImplausibleMeasurement (a sensor that lies: the law never sees it);
//   after the law   clip:          the commanded torque clipped to +-torque_limit (the design's
//                                  actuator limits), the demand and the clipped axes reported in
//                                  ControllerOutput; structures that keep the torque they commanded
//                                  (the observer) keep the clipped one, so a clip winds nothing up;
//                   monitor:       kDiverged when |tau demanded| > diverged_torque or |e_i| >
//                                  diverged_error, kTrackingLost when |e_i| > tracking_error once
//                                  t - t0 >= t_settle: the meaning of the Python run statuses
//                                  (python/flexspace/status.py) measured by the controller itself.
//                                  Latched until reset(): a lost arm stays reported lost.
//
// Before-the-law failures compute nothing (zero torque, state unchanged). Monitor verdicts come
// with the step done: the torque is the clipped command and the state advanced
// (is_monitor_status()). Every bound defaults to "none" (infinity) except the time check, so a
// configuration without a [safety] part behaves as before.
#pragma once

#include <limits>

#include "flexspace/types.hpp"

namespace flexspace {

struct SafetyConfig {
  static constexpr double kNone = std::numeric_limits<double>::infinity();

  //! [periods] in (0, 0.5]: how far a sample time may sit from its slot on the sample grid.
  double time_tolerance = 0.25;
  Vector3 angle_bound = Vector3::Constant(kNone);  //!< [rad] |th0|, |th1|, |th2|
  Vector3 rate_bound = Vector3::Constant(kNone);   //!< [rad/s] |th0'|, |th1'|, |th2'|
  double modal_bound = kNone;                      //!< [m] |eta_j|, every j
  double modal_rate_bound = kNone;                 //!< [m/s] |eta_j'|, every j
  Vector3 torque_limit = Vector3::Constant(kNone); //!< [N m] the commanded torque is clipped to +-this
  double tracking_error = kNone;                   //!< [rad] kTrackingLost above it (after t_settle)
  double t_settle = 0.0;                           //!< [s] from the first sample
  double diverged_error = kNone;                   //!< [rad] kDiverged above it (any time)
  double diverged_torque = kNone;                  //!< [N m] kDiverged when the demand exceeds it

  //! Whether any measurement bound is finite (the check is skipped otherwise).
  bool bounds_measurements() const noexcept {
    return angle_bound.minCoeff() < kNone || rate_bound.minCoeff() < kNone || modal_bound < kNone ||
           modal_rate_bound < kNone;
  }
};

}  // namespace flexspace
