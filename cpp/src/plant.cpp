#include "flexspace/sim/plant.hpp"

#include <cmath>

namespace flexspace {

Plant::Plant(const PlantParams& params, Integrator method)
    : model_(params),
      data_(model_),
      workspace_(model_),
      method_(method),
      q_(VectorX::Zero(model_.n_dof())),
      qd_(VectorX::Zero(model_.n_dof())) {}

Status Plant::set_state(const ConstVectorRef& q, const ConstVectorRef& qd) noexcept {
  if (q.size() != q_.size() || qd.size() != qd_.size()) return Status::kBadSize;
  if (!q.allFinite() || !qd.allFinite()) return Status::kNonFiniteInput;
  q_ = q;
  qd_ = qd;
  t_ = 0.0;
  return Status::kOk;
}

Status Plant::step(const Vector3& tau, double dt) noexcept {
  if (!(dt > 0.0) || !std::isfinite(dt)) return Status::kNonFiniteInput;
  const Status s = integrator_step(model_, data_, workspace_, method_, q_, qd_, tau, dt);
  if (s == Status::kOk) t_ += dt;
  return s;
}

}  // namespace flexspace
