// Fixed-maximum-size Eigen types shared by every layer.
//
// Every buffer in the hot loop has a compile-time upper bound (kMaxDof), so Eigen keeps it on the
// stack or inside the owning object and never touches the heap, whatever n_modes is at run time.
#pragma once

#include <Eigen/Core>

namespace flexspace {

inline constexpr int kMaxModes = 12;              // largest supported number of assumed modes
inline constexpr int kNumRigid = 3;              // th0 (base attitude), th1, th2 (joints)
inline constexpr int kMaxDof = kNumRigid + kMaxModes;
inline constexpr int kMaxBasis = kMaxModes + 2;  // beam basis functions (1, x, phi_1..phi_n)

using VectorX = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>;
using MatrixX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;
using ModalVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxModes, 1>;
using ModalMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxModes, kMaxModes>;
using RigidToModal = Eigen::Matrix<double, Eigen::Dynamic, kNumRigid, 0, kMaxModes, kNumRigid>;
using Vector2 = Eigen::Vector2d;
using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;

// Read-only views accepted by every free function: they bind without a copy to Eigen vectors of
// any of the types above and to numpy arrays mapped by pybind11.
using ConstVectorRef = Eigen::Ref<const Eigen::VectorXd>;
using VectorRef = Eigen::Ref<Eigen::VectorXd>;

// Outcome of a step: hot-path functions are noexcept and report failure through this value.
enum class Status : int {
  kOk = 0,
  kNonFiniteInput = 1,     // NaN or inf in q, q', tau or a measured signal
  kSingularMassMatrix = 2, // LDLT of D failed (should never happen for valid parameters)
  kNonFiniteState = 3,     // the integrated state became NaN or inf
  kDiverged = 4,           // a configured limit (energy, state norm, torque) was exceeded
  kBadSize = 5,            // an input's length does not match the model
  kBadPeriod = 6,          // step() called with a period the controller was not designed for
  kInterrupted = 7,        // a stop request (Ctrl-C) ended the run; what was computed is kept
  kNotConverged = 8,       // the implicit integrator's Newton iteration missed its tolerance
  // Controller::step's safety layer (docs/flight.md, "What the step checks"):
  kBadTime = 9,                  // sample time went backwards, or is off the sample grid t0 + k T
  kImplausibleMeasurement = 10,  // a measured value outside the configuration's plausibility bounds
  kTrackingLost = 11,            // |th - th_d| above safety.tracking_error after safety.t_settle
  kBadConfig = 12,               // a controller configuration was refused (the message names the field)
  kControllerError = 13,         // a controller of the caller's own failed, or commanded a non-finite torque
};

//! The monitor's verdicts (kTrackingLost, kDiverged from Controller::step): the step ran, its
//! torque is valid and the state advanced; the caller decides what to do with a lost arm.
//! Every other non-ok status of a step means nothing was computed (zero torque, state unchanged).
constexpr bool is_monitor_status(Status s) noexcept { return s == Status::kTrackingLost || s == Status::kDiverged; }

const char* to_string(Status status) noexcept;

}  // namespace flexspace
