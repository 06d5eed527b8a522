// The controller's belief about the plant: D0 = mass_scale * D_req(nominal params),
// C0 = bias_scale * C_req(nominal params), evaluated at the measured (q, q').
// The paper's uncertainty is nominal params = plant params, scales 0.9 (docs/conventions.md);
// a different parameter set (e.g. an unmodelled payload) models real parametric uncertainty.
#pragma once

#include <string>

#include "flexspace/dynamics/dynamics.hpp"

namespace flexspace {

struct NominalModelConfig {
  PlantParams params = PlantParams::paper();
  double mass_scale = 0.9;  //!< s in D0 = s D_req
  double bias_scale = 0.9;  //!< s in C0 = s C_req
};

//! Empty, or the first problem of `config` named by field (the constructor's check, without
//! throwing): invalid params, non-positive or non-finite scales.
std::string validation_error(const NominalModelConfig& config);

class NominalModel {
 public:
  //! Throws std::invalid_argument on invalid params or non-positive/non-finite scales.
  explicit NominalModel(const NominalModelConfig& config);
  const Model& model() const noexcept { return model_; }
  //! Evaluates D0, C0 at (q, qd) (full plant coordinates). noexcept, allocation-free.
  void evaluate(const ConstVectorRef& q, const ConstVectorRef& qd) noexcept;
  const Matrix3& D0() const noexcept { return D0_; }
  const Vector3& C0() const noexcept { return C0_; }
  //! The full D(q) and h(q, q') of the nominal parameters at the last evaluate().
  const Data& data() const noexcept { return data_; }

 private:
  NominalModelConfig config_;
  Model model_;
  Data data_;
  Matrix3 D0_ = Matrix3::Identity();
  Vector3 C0_ = Vector3::Zero();
};

}  // namespace flexspace
