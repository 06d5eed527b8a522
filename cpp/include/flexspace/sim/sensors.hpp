// Sensors: what flight hardware gives the controller of the arm at one sample instant, computed
// from the plant's state (which the controller never sees itself).
//
// Per sample k at t_k, with w a fresh N(0, 1) draw from the seeded generator for every entry:
//   angle_i  = round((th_i + angle_noise_std_i w) / encoder_quantum_i) encoder_quantum_i   (no
//              rounding where the quantum is 0)
//   rate_i   = th'_i + rate_noise_std_i w                                  (RateSource::kGyro)
//            = (angle_i,k - angle_i,k-1) / period, 0 at the first sample   (kEncoderDifference)
//   curvature_j = sum over ALL plant modes of phi_i''(x_j) eta_i + strain_noise_std w   [1/m]
//   tip_acceleration = the tip's inertial acceleration along n(phi2) + its noise [m/s^2]
//   eta, eta_rate    = the plant's modal coordinates, only with modal_oracle (idealised studies)
// The draws are taken in a fixed order (3 angles, 3 rates, the gauges, the accelerometer), each
// whether or not its std is 0, so the noise of one channel does not depend on the others'
// settings and the same seed gives the same bytes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "flexspace/control/measurement.hpp"
#include "flexspace/dynamics/model.hpp"

namespace flexspace {

enum class RateSource : int {
  kGyro = 0,               //!< the true rate plus white noise
  kEncoderDifference = 1,  //!< backward difference of the quantised angles over the sample period
};

struct SensorConfig {
  Vector3 encoder_quantum = Vector3::Zero();  //!< [rad] per axis (th0, th1, th2); 0 = not quantised
  Vector3 angle_noise_std = Vector3::Zero();  //!< [rad] per axis, added before the quantisation
  RateSource rate_source = RateSource::kGyro;
  Vector3 rate_noise_std = Vector3::Zero();  //!< [rad/s] per axis (gyro only)
  //! [m from joint 2, along the undeformed link] gauge stations in [0, l2], at most kMaxStrainGauges
  std::vector<double> strain_gauges;
  double strain_noise_std = 0.0;  //!< [1/m] on every gauge
  bool tip_accelerometer = false;
  double tip_acceleration_noise_std = 0.0;  //!< [m/s^2]
  //! Idealised studies only: the plant's eta, eta' are handed to the controller as they are.
  bool modal_oracle = true;
  std::uint64_t seed = 1;

  //! No noise, no quantisation, gyro rates, no gauge, no accelerometer, the modal oracle: the
  //! controller gets the plant's state exactly (what every run did before sensors existed).
  bool ideal() const noexcept;
};

//! Empty when `c` is valid for a plant link of length l2 sampled every `period` seconds;
//! otherwise a message naming the field and its value ("SensorConfig.strain_gauges[1] = 1.2 ...").
std::string validation_error(const SensorConfig& c, double l2, double period);

class Sensors {
 public:
  //! Everything a sample needs is computed here: the gauges' phi_i''(x_j) for every plant mode and
  //! the tip's kinematic coefficients. Throws std::invalid_argument (validation_error) on a bad
  //! config. `period` [s] is the interval between samples (the encoder difference divides by it).
  Sensors(const Model& plant, const SensorConfig& config, double period);

  const SensorConfig& config() const noexcept { return config_; }
  int n_modes() const noexcept { return n_modes_; }  //!< of the plant

  //! Back to the seed, no previous sample (the next encoder difference is 0).
  void reset() noexcept;

  //! The measurement at time t of the plant state (q, qd) with acceleration qdd (used by the tip
  //! accelerometer only; any vector of n_dof entries otherwise). noexcept, allocation-free.
  //! Returns kBadSize for vectors of the wrong length and kNonFiniteInput for NaN/inf (m is then
  //! left as it was and the generator not advanced).
  Status sample(double t, const ConstVectorRef& q, const ConstVectorRef& qd, const ConstVectorRef& qdd,
                Measurement& m) noexcept;

  //! [1/m] the plant's curvature at the gauges, without noise: sum_i phi_i''(x_j) eta_i.
  void curvature(const ConstVectorRef& q, GaugeVector& out) const noexcept;
  //! [m/s^2] the tip's inertial acceleration along n(phi2), without noise.
  double tip_acceleration(const ConstVectorRef& q, const ConstVectorRef& qd, const ConstVectorRef& qdd) const noexcept;

 private:
  using GaugeShapes = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxStrainGauges, kMaxModes>;
  SensorConfig config_;
  double period_;
  int n_modes_;
  GaugeShapes gauge_curvature_;  // (gauges, n_modes): phi_i''(x_j)
  // Tip position relative to the system's centre of mass:
  //   r_tip = sum_k tip_axis_[k] e(phi_k) + (sum_i tip_modal_[i] eta_i) n(phi2).
  Vector3 tip_axis_ = Vector3::Zero();
  ModalVector tip_modal_;
  std::uint64_t rng_ = 1;
  bool has_previous_ = false;
  Vector3 previous_angle_ = Vector3::Zero();
};

}  // namespace flexspace
