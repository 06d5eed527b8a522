// Desired joint-space trajectories th_d(t) with velocity and acceleration (no virtual dispatch:
// one class, a kind tag, evaluation is a switch; tables are stored at construction).
#pragma once

#include <string>
#include <vector>

#include "flexspace/types.hpp"

namespace flexspace {

struct TrajectorySample {
  Vector3 position = Vector3::Zero();      //!< [rad]
  Vector3 velocity = Vector3::Zero();      //!< [rad/s]
  Vector3 acceleration = Vector3::Zero();  //!< [rad/s^2]
};

//! th = offset + amplitude * sin(angular_frequency * t + phase), per axis.
struct SinusoidSpec {
  Vector3 offset = Vector3::Zero();
  Vector3 amplitude = Vector3::Zero();
  Vector3 angular_frequency = Vector3::Zero();  //!< [rad/s]
  Vector3 phase = Vector3::Zero();              //!< [rad]
};

//! Rest-to-rest quintic from `start` (held before t_start) to `goal` (held after t_start + duration).
struct QuinticSpec {
  Vector3 start = Vector3::Zero();
  Vector3 goal = Vector3::Zero();
  double t_start = 0.0;   //!< [s]
  double duration = 1.0;  //!< [s] > 0
};

//! Knots with position, velocity and acceleration; quintic Hermite interpolation per segment
//! (position, velocity and acceleration continuous at the knots), the first/last knot's position
//! held (velocity and acceleration zero) for t < time.front() and t > time.back().
struct TableSpec {
  std::vector<double> time;  //!< [s] strictly increasing, at least 2 knots
  std::vector<Vector3> position, velocity, acceleration;
};

//! Empty, or what the matching factory below refuses (without throwing).
std::string validation_error(const SinusoidSpec& spec);
std::string validation_error(const QuinticSpec& spec);
std::string validation_error(const TableSpec& spec);

enum class TrajectoryKind : int { kSinusoid = 0, kConstant = 1, kQuintic = 2, kTable = 3 };
const char* to_string(TrajectoryKind kind) noexcept;

class DesiredTrajectory {
 public:
  DesiredTrajectory();  //!< the paper's trajectory
  //! The paper's Section 4: th0d = 0, th1d = cos(pi t/3) + pi/3, th2d = sin(pi t/3) - pi/3.
  static DesiredTrajectory paper();
  static DesiredTrajectory sinusoid(const SinusoidSpec& spec);  //!< throws on non-finite values
  static DesiredTrajectory constant(const Vector3& position);
  static DesiredTrajectory quintic(const QuinticSpec& spec);  //!< throws on duration <= 0
  //! Throws std::invalid_argument naming the problem (sizes, non-monotonic time, non-finite).
  static DesiredTrajectory table(const TableSpec& spec);

  TrajectoryKind kind() const noexcept { return kind_; }
  const char* kind_name() const noexcept;  //!< "sinusoid", "constant", "quintic" or "table"
  //! th_d(t), th_d'(t), th_d''(t). noexcept, allocation-free (tables: binary search).
  void evaluate(double t, TrajectorySample& out) const noexcept;

  const SinusoidSpec& sinusoid_spec() const noexcept { return sinusoid_; }
  const Vector3& constant_position() const noexcept { return constant_; }
  const QuinticSpec& quintic_spec() const noexcept { return quintic_; }
  const TableSpec& table_spec() const noexcept { return table_; }

 private:
  struct Tag {};
  explicit DesiredTrajectory(Tag) noexcept {}  // uninitialised kind, used by the factories
  TrajectoryKind kind_ = TrajectoryKind::kSinusoid;
  SinusoidSpec sinusoid_;
  Vector3 cos_phase_ = Vector3::Ones(), sin_phase_ = Vector3::Zero();  //!< of sinusoid_.phase
  Vector3 constant_ = Vector3::Zero();
  QuinticSpec quintic_;
  TableSpec table_;
};

}  // namespace flexspace
