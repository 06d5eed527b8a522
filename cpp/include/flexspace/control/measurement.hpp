// What a flight controller is given at one sample instant: sensor outputs, never the plant state.
//
// Frames and units. Angles are the generalized coordinates of docs/conventions.md: th0 the base
// attitude (inertial), th1 joint 1 (link 1 relative to the base), th2 joint 2 (link 2 relative to
// link 1), in rad; rates their time derivatives in rad/s. Curvatures are u''(x_j) of the flexible
// link at the gauge stations x_j (m from joint 2, along the undeformed link), in 1/m, positive when
// the link bends towards +y2. The tip acceleration is the inertial acceleration of the tip point
// along the link's normal n(phi2), in m/s^2.
//
// A Measurement is a plain value of fixed size: filling it and passing it costs no allocation.
#pragma once

#include "flexspace/types.hpp"

namespace flexspace {

inline constexpr int kMaxStrainGauges = 8;
using GaugeVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxStrainGauges, 1>;

struct Measurement {
  double t = 0.0;                    //!< [s] the sample instant
  Vector3 angle = Vector3::Zero();   //!< [rad] (th0, th1, th2): base attitude and joint encoders
  Vector3 rate = Vector3::Zero();    //!< [rad/s] gyro, or the encoders' backward difference
  GaugeVector curvature;             //!< [1/m] one entry per strain gauge (size 0: no gauges)
  bool has_tip_acceleration = false;
  double tip_acceleration = 0.0;     //!< [m/s^2] along n(phi2), when has_tip_acceleration
  //! Idealised studies only ("oracle" modal sensing): the plant's first modal coordinates [m] and
  //! their rates [m/s]. A flight structure must not need them; size 0 when not given.
  ModalVector eta, eta_rate;
};

}  // namespace flexspace
