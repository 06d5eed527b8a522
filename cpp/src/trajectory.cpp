#include "flexspace/control/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "format.hpp"
#include "refuse.hpp"

namespace flexspace {

namespace {

constexpr double kPi = 3.14159265358979323846;


std::string vec_str(const Vector3& v) { return "(" + detail::format_number(v(0)) + ", " + detail::format_number(v(1)) + ", " + detail::format_number(v(2)) + ")"; }

std::string finite_error(const Vector3& v, const std::string& field) {
  return v.allFinite() ? std::string() : field + " = " + vec_str(v) + " must be finite";
}

}  // namespace

std::string validation_error(const SinusoidSpec& spec) {
  for (const auto& [v, field] : {std::pair<const Vector3&, const char*>{spec.offset, "SinusoidSpec.offset"},
                                 {spec.amplitude, "SinusoidSpec.amplitude"},
                                 {spec.angular_frequency, "SinusoidSpec.angular_frequency"},
                                 {spec.phase, "SinusoidSpec.phase"}}) {
    if (std::string e = finite_error(v, field); !e.empty()) return e;
  }
  return {};
}

std::string validation_error(const QuinticSpec& spec) {
  if (std::string e = finite_error(spec.start, "QuinticSpec.start"); !e.empty()) return e;
  if (std::string e = finite_error(spec.goal, "QuinticSpec.goal"); !e.empty()) return e;
  if (!std::isfinite(spec.t_start)) {
    return "QuinticSpec.t_start = " + detail::format_number(spec.t_start) + " must be finite";
  }
  if (!(spec.duration > 0.0) || !std::isfinite(spec.duration)) {
    return "QuinticSpec.duration = " + detail::format_number(spec.duration) + " must be positive and finite";
  }
  return {};
}

std::string validation_error(const TableSpec& spec) {
  const std::size_t n = spec.time.size();
  if (n < 2) return "TableSpec.time has " + std::to_string(n) + " knots, at least 2 are needed";
  const std::pair<std::size_t, const char*> sizes[] = {
      {spec.position.size(), "position"}, {spec.velocity.size(), "velocity"}, {spec.acceleration.size(), "acceleration"}};
  for (const auto& [size, field] : sizes) {
    if (size != n) {
      return std::string("TableSpec.") + field + " has " + std::to_string(size) + " rows, expected len(time) = " +
             std::to_string(n);
    }
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (!std::isfinite(spec.time[k])) {
      return "TableSpec.time[" + std::to_string(k) + "] = " + detail::format_number(spec.time[k]) + " is not finite";
    }
    if (k > 0 && !(spec.time[k] > spec.time[k - 1])) {
      return "TableSpec.time must be strictly increasing: time[" + std::to_string(k) + "] = " +
             detail::format_number(spec.time[k]) + " <= time[" + std::to_string(k - 1) +
             "] = " + detail::format_number(spec.time[k - 1]);
    }
    const std::string idx = "[" + std::to_string(k) + "]";
    if (std::string e = finite_error(spec.position[k], "TableSpec.position" + idx); !e.empty()) return e;
    if (std::string e = finite_error(spec.velocity[k], "TableSpec.velocity" + idx); !e.empty()) return e;
    if (std::string e = finite_error(spec.acceleration[k], "TableSpec.acceleration" + idx); !e.empty()) return e;
  }
  return {};
}

DesiredTrajectory::DesiredTrajectory() { *this = paper(); }

DesiredTrajectory DesiredTrajectory::paper() {
  SinusoidSpec s;
  s.offset = Vector3(0.0, kPi / 3.0, -kPi / 3.0);
  s.amplitude = Vector3(0.0, 1.0, 1.0);
  s.angular_frequency = Vector3(0.0, kPi / 3.0, kPi / 3.0);
  s.phase = Vector3(0.0, kPi / 2.0, 0.0);
  return sinusoid(s);
}

DesiredTrajectory DesiredTrajectory::sinusoid(const SinusoidSpec& spec) {
  if (std::string e = validation_error(spec); !e.empty()) detail::refuse(e);
  DesiredTrajectory d(Tag{});
  d.kind_ = TrajectoryKind::kSinusoid;
  d.sinusoid_ = spec;
  for (int i = 0; i < 3; ++i) {
    d.cos_phase_(i) = std::cos(spec.phase(i));
    d.sin_phase_(i) = std::sin(spec.phase(i));
  }
  return d;
}

DesiredTrajectory DesiredTrajectory::constant(const Vector3& position) {
  if (std::string e = finite_error(position, "constant position"); !e.empty()) detail::refuse(e);
  DesiredTrajectory d(Tag{});
  d.kind_ = TrajectoryKind::kConstant;
  d.constant_ = position;
  return d;
}

DesiredTrajectory DesiredTrajectory::quintic(const QuinticSpec& spec) {
  if (std::string e = validation_error(spec); !e.empty()) detail::refuse(e);
  DesiredTrajectory d(Tag{});
  d.kind_ = TrajectoryKind::kQuintic;
  d.quintic_ = spec;
  return d;
}

DesiredTrajectory DesiredTrajectory::table(const TableSpec& spec) {
  if (std::string e = validation_error(spec); !e.empty()) detail::refuse(e);
  DesiredTrajectory d(Tag{});
  d.kind_ = TrajectoryKind::kTable;
  d.table_ = spec;
  return d;
}

const char* DesiredTrajectory::kind_name() const noexcept { return to_string(kind_); }

const char* to_string(TrajectoryKind kind) noexcept {
  switch (kind) {
    case TrajectoryKind::kSinusoid: return "sinusoid";
    case TrajectoryKind::kConstant: return "constant";
    case TrajectoryKind::kQuintic: return "quintic";
    case TrajectoryKind::kTable: return "table";
  }
  return "unknown";
}

void DesiredTrajectory::evaluate(double t, TrajectorySample& out) const noexcept {
  switch (kind_) {
    case TrajectoryKind::kSinusoid: {
      // sin(w t + phi) = sin(w t) cos(phi) + cos(w t) sin(phi): one sin/cos pair per distinct
      // frequency (the paper's joints share one), the phases' pairs computed at construction.
      const SinusoidSpec& s = sinusoid_;
      double w_done = std::numeric_limits<double>::quiet_NaN(), sw = 0.0, cw = 1.0;
      for (int i = 0; i < 3; ++i) {
        if (s.amplitude(i) == 0.0) {  // a fixed axis (the paper's base): nothing to evaluate
          out.position(i) = s.offset(i);
          out.velocity(i) = 0.0;
          out.acceleration(i) = 0.0;
          continue;
        }
        const double w = s.angular_frequency(i);
        if (!(w == w_done)) {
          sw = std::sin(w * t);
          cw = std::cos(w * t);
          w_done = w;
        }
        const double sn = sw * cos_phase_(i) + cw * sin_phase_(i), cs = cw * cos_phase_(i) - sw * sin_phase_(i);
        out.position(i) = s.offset(i) + s.amplitude(i) * sn;
        out.velocity(i) = s.amplitude(i) * w * cs;
        out.acceleration(i) = -s.amplitude(i) * w * w * sn;
      }
      return;
    }
    case TrajectoryKind::kConstant:
      out.position = constant_;
      out.velocity.setZero();
      out.acceleration.setZero();
      return;
    case TrajectoryKind::kQuintic: {
      const QuinticSpec& s = quintic_;
      const double T = s.duration;
      const Vector3 delta = s.goal - s.start;
      if (!(t > s.t_start)) {  // also catches NaN t: hold the start
        out.position = s.start;
        out.velocity.setZero();
        out.acceleration.setZero();
        return;
      }
      if (t >= s.t_start + T) {
        out.position = s.goal;
        out.velocity.setZero();
        out.acceleration.setZero();
        return;
      }
      const double u = (t - s.t_start) / T, u2 = u * u, u3 = u2 * u;
      const double p = u3 * (10.0 - 15.0 * u + 6.0 * u2);
      const double v = 30.0 * u2 * (1.0 - 2.0 * u + u2) / T;
      const double a = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (T * T);
      out.position = s.start + p * delta;
      out.velocity = v * delta;
      out.acceleration = a * delta;
      return;
    }
    case TrajectoryKind::kTable: {
      const TableSpec& s = table_;
      const std::size_t n = s.time.size();
      if (!(t >= s.time.front())) {  // before the table (or NaN t)
        out.position = s.position.front();
        out.velocity.setZero();
        out.acceleration.setZero();
        return;
      }
      if (t > s.time.back()) {
        out.position = s.position.back();
        out.velocity.setZero();
        out.acceleration.setZero();
        return;
      }
      // Segment k with time[k] < t <= time[k+1] (binary search, no allocation).
      const auto it = std::lower_bound(s.time.begin(), s.time.end(), t);
      const std::size_t k1 = static_cast<std::size_t>(it - s.time.begin());
      const std::size_t k = (k1 == 0 ? 0 : k1 - 1);
      const std::size_t j = std::min(k + 1, n - 1);
      const double h = s.time[j] - s.time[k];
      const double u = (t - s.time[k]) / h;
      // Quintic Hermite in the local parameter u in [0, 1]:
      // p(u) = c0 + c1 u + ... + c5 u^5 matching p, h v, h^2 a at both ends.
      const Vector3& p0 = s.position[k];
      const Vector3& p1 = s.position[j];
      const Vector3 v0 = h * s.velocity[k], v1 = h * s.velocity[j];
      const Vector3 a0 = (h * h) * s.acceleration[k], a1 = (h * h) * s.acceleration[j];
      const Vector3 d = p1 - p0;
      const Vector3 c2 = 0.5 * a0;
      const Vector3 c3 = 10.0 * d - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1;
      const Vector3 c4 = -15.0 * d + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1;
      const Vector3 c5 = 6.0 * d - 3.0 * v0 - 3.0 * v1 - 0.5 * a0 + 0.5 * a1;
      out.position = p0 + u * (v0 + u * (c2 + u * (c3 + u * (c4 + u * c5))));
      out.velocity = (v0 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))) / h;
      out.acceleration = (2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))) / (h * h);
      return;
    }
  }
}

}  // namespace flexspace
