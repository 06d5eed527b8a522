#include "flexspace/control/rbf_network.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>

#include "format.hpp"
#include "refuse.hpp"

namespace flexspace {

namespace {

std::string fail(const std::string& msg) { return "RbfConfig." + msg; }


std::string check_count(std::size_t got, std::size_t expected, const char* field, const char* expected_text) {
  if (got != expected) {
    return fail(std::string(field) + " has " + std::to_string(got) + " entries, expected " + expected_text + " = " +
         std::to_string(expected));
  }
  return {};
}

std::string check_finite(const std::vector<double>& v, const char* field) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) return fail(std::string(field) + "[" + std::to_string(i) + "] = " + detail::format_number(v[i]) + " is not finite");
  }
  return {};
}

}  // namespace

std::string RbfNetwork::build(const RbfConfig& c, int n_modes) {
  if (n_modes < 1 || n_modes > kMaxModes) {
    return std::string("RbfNetwork: n_modes = " + std::to_string(n_modes) + " must be in 1.." +
                                std::to_string(kMaxModes));
  }
  n_features_ = rbf_feature_count(n_modes);
  if (c.n_nodes < 1 || c.n_nodes > kMaxRbfNodes) {
    return fail("n_nodes = " + std::to_string(c.n_nodes) + " must be in 1.." + std::to_string(kMaxRbfNodes));
  }
  n_nodes_ = c.n_nodes;
  const std::size_t n_in = c.input_indices.size();
  if (n_in == 0) return fail("input_indices is empty: select at least one of the 15 + 2n features");
  if (n_in > static_cast<std::size_t>(kMaxRbfFeatures)) {
    return fail("input_indices has " + std::to_string(n_in) + " entries, at most " + std::to_string(kMaxRbfFeatures));
  }
  for (std::size_t i = 0; i < n_in; ++i) {
    const int k = c.input_indices[i];
    if (k < 0 || k >= n_features_) {
      return fail("input_indices[" + std::to_string(i) + "] = " + std::to_string(k) + " is out of range 0.." +
           std::to_string(n_features_ - 1) + " (features X = (th, th', th'', eta, eta', e_r, e_r'), length 15 + 2n = " +
           std::to_string(n_features_) + ")");
    }
  }
  input_indices_ = c.input_indices;
  const int ni = static_cast<int>(n_in);

  // Per-input affine scaling; empty vectors mean offset 0 and scale 1.
  offset_ = RbfInput::Zero(ni);
  inv_scale_ = RbfInput::Ones(ni);
  if (!c.input_offset.empty()) {
    if (std::string e = check_count(c.input_offset.size(), n_in, "input_offset", "len(input_indices)"); !e.empty()) return e;
    if (std::string e = check_finite(c.input_offset, "input_offset"); !e.empty()) return e;
    for (int i = 0; i < ni; ++i) offset_(i) = c.input_offset[i];
  }
  if (!c.input_scale.empty()) {
    if (std::string e = check_count(c.input_scale.size(), n_in, "input_scale", "len(input_indices)"); !e.empty()) return e;
    for (int i = 0; i < ni; ++i) {
      const double s = c.input_scale[i];
      if (!(s > 0.0) || !std::isfinite(s)) {
        return fail("input_scale[" + std::to_string(i) + "] = " + detail::format_number(s) + " must be positive and finite");
      }
      inv_scale_(i) = 1.0 / s;
    }
  }

  if (std::string e = check_count(c.centres.size(), static_cast<std::size_t>(n_nodes_) * n_in, "centres", "n_nodes*n_inputs"); !e.empty()) return e;
  if (std::string e = check_finite(c.centres, "centres"); !e.empty()) return e;
  padded_nodes_ = (n_nodes_ + kNodeBlock - 1) / kNodeBlock * kNodeBlock;
  centres_ = Eigen::MatrixXd::Zero(padded_nodes_, ni);
  for (int j = 0; j < n_nodes_; ++j)
    for (int i = 0; i < ni; ++i) centres_(j, i) = c.centres[static_cast<std::size_t>(j) * n_in + i];

  if (std::string e = check_count(c.widths.size(), static_cast<std::size_t>(n_nodes_), "widths", "n_nodes"); !e.empty()) return e;
  inv_width_sq_ = RbfActivations::Zero(padded_nodes_);  // the padding nodes: width infinite, never read
  for (int j = 0; j < n_nodes_; ++j) {
    const double w = c.widths[j];
    if (!(w > 0.0) || !std::isfinite(w)) return fail("widths[" + std::to_string(j) + "] = " + detail::format_number(w) + " must be positive and finite");
    inv_width_sq_(j) = 1.0 / (w * w);
  }

  if (!(c.gamma >= 0.0) || !std::isfinite(c.gamma)) return fail("gamma = " + detail::format_number(c.gamma) + " must be non-negative and finite");
  gamma_ = c.gamma;

  if (std::string e = check_count(c.P.size(), 36, "P", "6*6"); !e.empty()) return e;
  if (std::string e = check_finite(c.P, "P"); !e.empty()) return e;
  const Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> P(c.P.data());
  const double tol = 1e-8 * P.cwiseAbs().maxCoeff();
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; ++j) {
      if (std::abs(P(i, j) - P(j, i)) > tol) {
        return fail("P is not symmetric: P[" + std::to_string(i) + "][" + std::to_string(j) + "] = " + detail::format_number(P(i, j)) +
             " but P[" + std::to_string(j) + "][" + std::to_string(i) + "] = " + detail::format_number(P(j, i)));
      }
    }
  }
  const Matrix6 Ps = 0.5 * (P + P.transpose());
  Eigen::LLT<Matrix6> llt(Ps);
  if (llt.info() != Eigen::Success) return fail("P is not positive definite (solve P A + A^T P = -Q with Q > 0)");
  PB_ = Ps.rightCols<kNumRigid>();  // P B with B = [0; I3]

  bound_ = c.bound;
  switch (c.bound) {
    case WeightBound::kNone: break;
    case WeightBound::kProjection:
      if (!(c.max_weight_norm > 0.0) || !std::isfinite(c.max_weight_norm)) {
        return fail("max_weight_norm = " + detail::format_number(c.max_weight_norm) + " must be positive and finite with bound = projection");
      }
      break;
    case WeightBound::kSigma:
      if (!(c.sigma > 0.0) || !std::isfinite(c.sigma)) {
        return fail("sigma = " + detail::format_number(c.sigma) + " must be positive and finite with bound = sigma");
      }
      break;
    default: return fail("bound = " + std::to_string(static_cast<int>(c.bound)) + " is unknown");
  }
  max_weight_norm_ = c.max_weight_norm;
  sigma_ = c.sigma;

  initial_weights_ = RbfWeights::Zero(n_nodes_, kNumRigid);
  if (!c.initial_weights.empty()) {
    if (std::string e = check_count(c.initial_weights.size(), static_cast<std::size_t>(n_nodes_) * kNumRigid, "initial_weights",
                "n_nodes*3 (or empty for zero)"); !e.empty()) return e;
    if (std::string e = check_finite(c.initial_weights, "initial_weights"); !e.empty()) return e;
    for (int j = 0; j < n_nodes_; ++j)
      for (int i = 0; i < kNumRigid; ++i) initial_weights_(j, i) = c.initial_weights[j * kNumRigid + i];
  }

  activations_ = RbfActivations::Zero(n_nodes_);
  distance_sq_ = RbfActivations::Zero(padded_nodes_);
  scaled_ = RbfInput::Zero(ni);
  return {};
}

RbfNetwork::RbfNetwork(const RbfConfig& config, int n_modes) {
  if (std::string err = build(config, n_modes); !err.empty()) detail::refuse(err);
}

std::string RbfNetwork::validation_error(const RbfConfig& config, int n_modes) {
  RbfNetwork probe;
  return probe.build(config, n_modes);
}

void RbfNetwork::compute_activations(const RbfInput& features) noexcept {
  const int ni = n_inputs();
  for (int i = 0; i < ni; ++i) scaled_(i) = (features(input_indices_[i]) - offset_(i)) * inv_scale_(i);
  // -|X - c_j|^2 / sigma_j^2 for a block of kNodeBlock nodes at a time, accumulated input by input in
  // registers (the centres are stored column-major over the nodes, padded to whole blocks); then
  // one vectorised exp over the real nodes.
  using Block = Eigen::Array<double, kNodeBlock, 1>;
  const double* c = centres_.data();
  for (int j = 0; j < padded_nodes_; j += kNodeBlock) {
    Block d = Block::Zero();
    for (int i = 0; i < ni; ++i) {
      const Block u = Eigen::Map<const Block>(c + static_cast<std::ptrdiff_t>(i) * padded_nodes_ + j) - scaled_(i);
      d += u * u;
    }
    Eigen::Map<Block>(distance_sq_.data() + j) = -d * Eigen::Map<const Block>(inv_width_sq_.data() + j);
  }
  activations_.array() = distance_sq_.head(n_nodes_).array().exp();
}

Vector3 RbfNetwork::output(const RbfWeights& W) const noexcept {
  Vector3 y;
  y.noalias() = W.transpose() * activations_;
  return y;
}

void RbfNetwork::weight_derivative(const TrackingState& x, const RbfWeights& W, RbfWeights& dW) const noexcept {
  // W' = gamma alpha (x^T P B) = gamma alpha ((P B)^T x)^T, an n_nodes x 3 outer product.
  // By halves (e and e' are written as 3-vectors just before: a 6-vector load across them would
  // wait on the stores).
  Vector3 g = PB_.template topRows<kNumRigid>().transpose() * x.head<kNumRigid>();
  g.noalias() += PB_.template bottomRows<kNumRigid>().transpose() * x.tail<kNumRigid>();
  g *= gamma_;
  dW.resize(n_nodes_, kNumRigid);
  dW.noalias() = activations_ * g.transpose();
  if (bound_ == WeightBound::kSigma) {
    dW -= (gamma_ * sigma_) * W;
  } else if (bound_ == WeightBound::kProjection) {
    const double w2 = W.squaredNorm();
    const double inner = (W.array() * dW.array()).sum();
    // "On the sphere" within a relative 1e-9: after clamp_to_bound |W| equals the bound only to
    // round-off, and an exact comparison would switch the law on the last bit.
    const double on_sphere = (1.0 - 1e-9) * max_weight_norm_ * max_weight_norm_;
    if (w2 >= on_sphere && inner > 0.0) dW -= (inner / w2) * W;
  }
}

void RbfNetwork::clamp_to_bound(RbfWeights& W) const noexcept {
  if (bound_ != WeightBound::kProjection) return;
  const double norm = W.norm();
  if (norm > max_weight_norm_) W *= max_weight_norm_ / norm;
}

}  // namespace flexspace
