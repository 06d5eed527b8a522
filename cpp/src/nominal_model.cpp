#include "flexspace/control/nominal_model.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <utility>
#include <string>

#include "format.hpp"
#include "refuse.hpp"

namespace flexspace {

std::string validation_error(const NominalModelConfig& c) {
  const std::string err = validation_error(c.params);
  if (!err.empty()) return "NominalModelConfig.params: " + err;
  const std::pair<double, const char*> scales[] = {{c.mass_scale, "mass_scale"}, {c.bias_scale, "bias_scale"}};
  for (const auto& [v, field] : scales) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      return std::string("NominalModelConfig.") + field + " = " + detail::format_number(v) +
             " must be positive and finite";
    }
  }
  return {};
}

namespace {

const NominalModelConfig& validated(const NominalModelConfig& c) {
  if (const std::string err = validation_error(c); !err.empty()) detail::refuse(err);
  return c;
}

}  // namespace

NominalModel::NominalModel(const NominalModelConfig& config)
    : config_(validated(config)), model_(config_.params), data_(model_) {}

void NominalModel::evaluate(const ConstVectorRef& q, const ConstVectorRef& qd) noexcept {
  reduced_dynamics(model_, data_, q, qd);
  D0_ = config_.mass_scale * data_.reduced_mass.topLeftCorner<kNumRigid, kNumRigid>();
  C0_ = config_.bias_scale * data_.reduced_bias.head<kNumRigid>();
}

}  // namespace flexspace
