#include "flexspace/dynamics/params.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <cstdlib>
#include <sstream>

#include "format.hpp"
#include "refuse.hpp"

namespace flexspace {

const char* to_string(Status status) noexcept {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kNonFiniteInput: return "non-finite input (NaN or inf in q, q', tau or a measurement)";
    case Status::kSingularMassMatrix: return "mass matrix is not positive definite";
    case Status::kNonFiniteState: return "state became non-finite (NaN or inf)";
    case Status::kDiverged: return "diverged (a configured limit was exceeded)";
    case Status::kBadSize: return "input has the wrong size for this model";
    case Status::kBadPeriod: return "control period differs from the period the controller was designed for";
    case Status::kInterrupted: return "interrupted (stop request, e.g. Ctrl-C)";
    case Status::kNotConverged: return "implicit integrator: Newton iteration did not converge (step too large?)";
    case Status::kBadTime: return "sample time went backwards or left the controller's sample grid";
    case Status::kImplausibleMeasurement: return "a measurement is outside the configuration's plausibility bounds";
    case Status::kTrackingLost: return "tracking lost (error above the configured limit after settling)";
    case Status::kBadConfig: return "controller configuration refused";
    case Status::kControllerError: return "controller error (the controller's step failed or commanded a non-finite torque)";
  }
  return "unknown status";
}

void detail::refuse(const std::string& message) {
#if FLEXSPACE_HAS_EXCEPTIONS
  throw std::invalid_argument(message);
#else
  std::fprintf(stderr, "flexspace: %s (a build without exceptions must use the error-code entry points)\n",
               message.c_str());
  std::abort();
#endif
}

void detail::copy_message(std::string_view message, char* buf, std::size_t capacity) noexcept {
  if (buf == nullptr || capacity == 0) return;
  const std::size_t n = message.size() < capacity - 1 ? message.size() : capacity - 1;
  std::memcpy(buf, message.data(), n);
  buf[n] = '\0';
}

std::string detail::format_number(double v) {
  std::string s;
  for (int digits = 15; digits <= 17; ++digits) {
    std::ostringstream os;
    os.precision(digits);
    os << v;
    s = os.str();
    if (!std::isfinite(v) || std::strtod(s.c_str(), nullptr) == v) break;
  }
  return s;
}

namespace {
std::string describe(const char* field, double value, const char* requirement) {
  return std::string("PlantParams.") + field + " = " + detail::format_number(value) + " is invalid: " + requirement;
}
}  // namespace

bool same_plant(const PlantParams& a, const PlantParams& b) noexcept {
  if (a.m0 != b.m0 || a.l0 != b.l0 || a.J0 != b.J0 || a.m1 != b.m1 || a.l1 != b.l1 || a.a1 != b.a1 || a.J1 != b.J1 ||
      a.l2 != b.l2 || a.rho != b.rho || a.EI != b.EI || a.n_modes != b.n_modes || a.shapes != b.shapes ||
      a.rotor_inertia != b.rotor_inertia || a.gear_ratio != b.gear_ratio || a.tip_mass != b.tip_mass ||
      a.tip_inertia != b.tip_inertia) {
    return false;
  }
  for (int i = 0; i < a.n_modes && i < kMaxModes; ++i) {
    if (a.damping_ratio[static_cast<std::size_t>(i)] != b.damping_ratio[static_cast<std::size_t>(i)]) return false;
  }
  return true;
}

std::string validation_error(const PlantParams& p) {
  const struct {
    const char* name;
    double value;
  } positive[] = {{"m0", p.m0}, {"l0", p.l0}, {"J0", p.J0},   {"m1", p.m1}, {"l1", p.l1},
                  {"J1", p.J1}, {"l2", p.l2}, {"rho", p.rho}, {"EI", p.EI}};
  for (const auto& f : positive) {
    if (!std::isfinite(f.value) || !(f.value > 0.0)) {
      return describe(f.name, f.value, "must be positive and finite");
    }
  }
  if (!std::isfinite(p.a1) || p.a1 < 0.0 || p.a1 > p.l1) {
    return "PlantParams.a1 = " + detail::format_number(p.a1) +
           " is invalid: the centroid must lie on the link, 0 <= a1 <= l1 = " + detail::format_number(p.l1);
  }
  if (p.n_modes < 1 || p.n_modes > kMaxModes) {
    std::ostringstream os;
    os << "PlantParams.n_modes = " << p.n_modes << " is invalid: must be between 1 and " << kMaxModes;
    return os.str();
  }
  if (p.shapes != ShapeFamily::kCantilever && p.shapes != ShapeFamily::kPolynomial) {
    std::ostringstream os;
    os << "PlantParams.shapes = " << static_cast<int>(p.shapes)
       << " is invalid: must be cantilever (0) or polynomial (1)";
    return os.str();
  }
  for (int i = 0; i < p.n_modes; ++i) {
    const double z = p.damping_ratio[static_cast<std::size_t>(i)];
    if (!std::isfinite(z) || z < 0.0) {
      return "PlantParams.damping_ratio[" + std::to_string(i) + "] = " + detail::format_number(z) +
             " is invalid: must be finite and >= 0";
    }
  }
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string joint = "[" + std::to_string(i) + "]";
    if (!std::isfinite(p.rotor_inertia[i]) || p.rotor_inertia[i] < 0.0) {
      return "PlantParams.rotor_inertia" + joint + " = " + detail::format_number(p.rotor_inertia[i]) +
             " is invalid: must be finite and >= 0";
    }
    if (!std::isfinite(p.gear_ratio[i]) || !(p.gear_ratio[i] > 0.0)) {
      return "PlantParams.gear_ratio" + joint + " = " + detail::format_number(p.gear_ratio[i]) +
             " is invalid: must be positive and finite";
    }
  }
  if (!std::isfinite(p.tip_mass) || p.tip_mass < 0.0) return describe("tip_mass", p.tip_mass, "must be finite and >= 0");
  if (!std::isfinite(p.tip_inertia) || p.tip_inertia < 0.0) {
    return describe("tip_inertia", p.tip_inertia, "must be finite and >= 0");
  }
  return {};
}

}  // namespace flexspace
