#include "flexspace/control/nominal_model.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

#include "format.hpp"

namespace flexspace {

namespace {


const NominalModelConfig& validated(const NominalModelConfig& c) {
  const std::string err = validation_error(c.params);
  if (!err.empty()) throw std::invalid_argument("NominalModelConfig.params: " + err);
  const auto check = [](double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("NominalModelConfig.") + field + " = " + detail::format_number(v) +
                                  " must be positive and finite");
    }
  };
  check(c.mass_scale, "mass_scale");
  check(c.bias_scale, "bias_scale");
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
