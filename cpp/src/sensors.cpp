#include "flexspace/sim/sensors.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "flexspace/dynamics/dynamics.hpp"
#include "flexspace/dynamics/mode_shapes.hpp"
#include "format.hpp"
#include "random.hpp"

namespace flexspace {

bool SensorConfig::ideal() const noexcept {
  return encoder_quantum.isZero(0.0) && angle_noise_std.isZero(0.0) && rate_source == RateSource::kGyro &&
         rate_noise_std.isZero(0.0) && strain_gauges.empty() && !tip_accelerometer && modal_oracle;
}

std::string validation_error(const SensorConfig& c, double l2, double period) {
  const auto bad = [](const std::string& field, double v, const char* rule) {
    return "SensorConfig." + field + " = " + detail::format_number(v) + " " + rule;
  };
  const struct {
    const char* name;
    const Vector3& v;
  } axes[] = {{"encoder_quantum", c.encoder_quantum}, {"angle_noise_std", c.angle_noise_std},
              {"rate_noise_std", c.rate_noise_std}};
  for (const auto& a : axes) {
    for (int i = 0; i < kNumRigid; ++i) {
      if (!(a.v(i) >= 0.0) || !std::isfinite(a.v(i))) {
        return bad(std::string(a.name) + "[" + std::to_string(i) + "]", a.v(i), "must be >= 0 and finite");
      }
    }
  }
  if (c.rate_source != RateSource::kGyro && c.rate_source != RateSource::kEncoderDifference) {
    return "SensorConfig.rate_source = " + std::to_string(static_cast<int>(c.rate_source)) + " is unknown";
  }
  if (c.strain_gauges.size() > static_cast<std::size_t>(kMaxStrainGauges)) {
    return "SensorConfig.strain_gauges has " + std::to_string(c.strain_gauges.size()) + " stations, at most " +
           std::to_string(kMaxStrainGauges);
  }
  for (std::size_t j = 0; j < c.strain_gauges.size(); ++j) {
    const double x = c.strain_gauges[j];
    if (!(x >= 0.0 && x <= l2)) {
      return bad("strain_gauges[" + std::to_string(j) + "]", x,
                 ("[m] must lie on the flexible link, in [0, l2 = " + detail::format_number(l2) + "]").c_str());
    }
  }
  const struct {
    const char* name;
    double v;
  } scalars[] = {{"strain_noise_std", c.strain_noise_std}, {"tip_acceleration_noise_std", c.tip_acceleration_noise_std}};
  for (const auto& s : scalars) {
    if (!(s.v >= 0.0) || !std::isfinite(s.v)) return bad(s.name, s.v, "must be >= 0 and finite");
  }
  if (c.rate_source == RateSource::kEncoderDifference && !(period > 0.0 && std::isfinite(period))) {
    return bad("rate_source = encoder_difference: the sample period", period, "must be positive and finite");
  }
  return "";
}

namespace {
const SensorConfig& validated(const SensorConfig& c, const Model& plant, double period) {
  const std::string message = validation_error(c, plant.params().l2, period);
  if (!message.empty()) throw std::invalid_argument(message);
  return c;
}

}  // namespace

Sensors::Sensors(const Model& plant, const SensorConfig& config, double period)
    : config_(validated(config, plant, period)), period_(period), n_modes_(plant.n_modes()) {
  const PlantParams& p = plant.params();
  const int gauges = static_cast<int>(config_.strain_gauges.size());
  gauge_curvature_ = GaugeShapes::Zero(gauges, n_modes_);
  for (int j = 0; j < gauges; ++j) {
    for (int i = 0; i < n_modes_; ++i) {
      gauge_curvature_(j, i) = shape_function(p.shapes, i + 1, p.l2, config_.strain_gauges[j], 2);
    }
  }
  // The centre of mass offset from the base centroid is linear in e(phi0), e(phi1), e(phi2) and
  // eta_i n(phi2) with constant coefficients: read them off the model at four configurations, so
  // that the accelerometer follows every mass the model carries, then subtract them from the tip's
  // own l0 e(phi0) + l1 e(phi1) + l2 e(phi2) + u(l2) n(phi2).
  const double half_pi = 1.5707963267948966;
  VectorX q = VectorX::Zero(plant.n_dof());
  const double c_x = center_of_mass_offset(plant, q)(0);
  q(0) = half_pi;
  q(1) = -half_pi;
  const double c0 = center_of_mass_offset(plant, q)(1);
  q(0) = 0.0;
  q(1) = 0.0;
  q(2) = half_pi;
  const double c2 = center_of_mass_offset(plant, q)(1);
  q(2) = 0.0;
  tip_axis_ = Vector3(p.l0 - c0, p.l1 - (c_x - c0 - c2), p.l2 - c2);
  tip_modal_ = ModalVector::Zero(n_modes_);
  for (int i = 0; i < n_modes_; ++i) {
    q(kNumRigid + i) = 1.0;
    tip_modal_(i) = shape_function(p.shapes, i + 1, p.l2, p.l2, 0) - center_of_mass_offset(plant, q)(1);
    q(kNumRigid + i) = 0.0;
  }
  reset();
}

void Sensors::reset() noexcept {
  rng_ = config_.seed;
  has_previous_ = false;
  previous_angle_.setZero();
}

void Sensors::curvature(const ConstVectorRef& q, GaugeVector& out) const noexcept {
  out.noalias() = gauge_curvature_ * q.segment(kNumRigid, n_modes_);
}

double Sensors::tip_acceleration(const ConstVectorRef& q, const ConstVectorRef& qd,
                                 const ConstVectorRef& qdd) const noexcept {
  // r = sum_k A_k e(phi_k) + w n(phi2): the second derivative of A e(phi) is
  // A (phi'' n(phi) - phi'^2 e(phi)) and that of w n(phi2) is w'' n - 2 w' phi2' e - w (phi2'' e +
  // phi2'^2 n); along n(phi2), n . n(phi_k) = cos(phi2 - phi_k), n . e(phi_k) = -sin(phi2 - phi_k).
  double phi = 0.0, rate = 0.0, acc = 0.0;
  double angle[kNumRigid], angle_rate[kNumRigid], angle_acc[kNumRigid];
  for (int k = 0; k < kNumRigid; ++k) {
    phi += q(k);
    rate += qd(k);
    acc += qdd(k);
    angle[k] = phi;
    angle_rate[k] = rate;
    angle_acc[k] = acc;
  }
  double a = 0.0;
  for (int k = 0; k < kNumRigid; ++k) {
    const double d = angle[2] - angle[k];
    a += tip_axis_(k) * (angle_acc[k] * std::cos(d) + angle_rate[k] * angle_rate[k] * std::sin(d));
  }
  double w = 0.0, w_acc = 0.0;
  for (int i = 0; i < n_modes_; ++i) {
    w += tip_modal_(i) * q(kNumRigid + i);
    w_acc += tip_modal_(i) * qdd(kNumRigid + i);
  }
  return a + w_acc - w * angle_rate[2] * angle_rate[2];
}

Status Sensors::sample(double t, const ConstVectorRef& q, const ConstVectorRef& qd, const ConstVectorRef& qdd,
                       Measurement& m) noexcept {
  const int nd = kNumRigid + n_modes_;
  if (q.size() != nd || qd.size() != nd || qdd.size() != nd) return Status::kBadSize;
  if (!std::isfinite(t) || !q.allFinite() || !qd.allFinite() || (config_.tip_accelerometer && !qdd.allFinite())) {
    return Status::kNonFiniteInput;
  }
  using detail::quantize;
  using detail::standard_normal;
  m.t = t;
  for (int i = 0; i < kNumRigid; ++i) {
    m.angle(i) = quantize(q(i) + config_.angle_noise_std(i) * standard_normal(rng_), config_.encoder_quantum(i));
  }
  for (int i = 0; i < kNumRigid; ++i) {
    const double noise = config_.rate_noise_std(i) * standard_normal(rng_);
    if (config_.rate_source == RateSource::kGyro) {
      m.rate(i) = qd(i) + noise;
    } else {
      m.rate(i) = has_previous_ ? (m.angle(i) - previous_angle_(i)) / period_ : 0.0;
    }
  }
  previous_angle_ = m.angle;
  has_previous_ = true;
  const int gauges = static_cast<int>(gauge_curvature_.rows());
  m.curvature.resize(gauges);
  curvature(q, m.curvature);
  for (int j = 0; j < gauges; ++j) m.curvature(j) += config_.strain_noise_std * standard_normal(rng_);
  m.has_tip_acceleration = config_.tip_accelerometer;
  m.tip_acceleration = 0.0;
  if (config_.tip_accelerometer) {
    m.tip_acceleration = tip_acceleration(q, qd, qdd) + config_.tip_acceleration_noise_std * standard_normal(rng_);
  }
  if (config_.modal_oracle) {
    m.eta = q.segment(kNumRigid, n_modes_);
    m.eta_rate = qd.segment(kNumRigid, n_modes_);
  } else {
    m.eta.resize(0);
    m.eta_rate.resize(0);
  }
  return Status::kOk;
}

}  // namespace flexspace
