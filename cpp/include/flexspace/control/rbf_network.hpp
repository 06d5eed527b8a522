// Gaussian RBF network f_hat = W^T alpha(X) with the Lyapunov weight law W' = gamma alpha x^T P B
// (paper Eq. 13-16, 25; docs/controllers.md).
#pragma once

#include <string>
#include <vector>

#include "flexspace/types.hpp"

namespace flexspace {

inline constexpr int kMaxRbfNodes = 512;
//! The full feature vector X = (th[3], th'[3], th''[3], eta[n], eta'[n], e_r[3], e_r'[3]): the states,
//! then the tracking errors e_r = th - reference and their rates (the x of the weight law), the
//! input set of the error-driven RBF compensators.
inline constexpr int kRbfErrorFeatures = 2 * kNumRigid;
inline constexpr int kMaxRbfFeatures = 3 * kNumRigid + 2 * kMaxModes + kRbfErrorFeatures;
//! Length of X for n modes: 15 + 2n.
constexpr int rbf_feature_count(int n_modes) noexcept { return 3 * kNumRigid + 2 * n_modes + kRbfErrorFeatures; }

using RbfInput = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRbfFeatures, 1>;
using RbfActivations = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRbfNodes, 1>;
using RbfWeights = Eigen::Matrix<double, Eigen::Dynamic, kNumRigid, 0, kMaxRbfNodes, kNumRigid>;
using TrackingState = Eigen::Matrix<double, 6, 1>;  //!< x = (e, e')
using Matrix6 = Eigen::Matrix<double, 6, 6>;

enum class WeightBound : int {
  kNone = 0,        //!< the paper's law as printed
  kProjection = 1,  //!< W kept in |W|_F <= max_weight_norm by projecting the update
  kSigma = 2,       //!< sigma-modification: W' = gamma (alpha x^T P B - sigma W)
};

struct RbfConfig {
  int n_nodes = 0;
  //! Indices into the full feature vector X (length 15 + 2n) that the network sees, in order.
  std::vector<int> input_indices;
  //! Per selected input: X_scaled = (X_selected - input_offset) / input_scale. Either vector may
  //! be empty, meaning offset 0 / scale 1 for every input.
  std::vector<double> input_offset, input_scale;
  //! n_nodes x n_inputs centres (row-major, in scaled units) and n_nodes widths sigma_j.
  std::vector<double> centres, widths;
  double gamma = 20.0;  //!< adaptation gain
  //! 6x6 solution of P A + A^T P = -Q (row-major), A = [[0, I], [-kp, -kv]].
  std::vector<double> P;
  WeightBound bound = WeightBound::kNone;
  double max_weight_norm = 0.0;  //!< for kProjection, > 0
  double sigma = 0.0;            //!< for kSigma, > 0
  //! Optional n_nodes x 3 initial weights (row-major); empty = zero.
  std::vector<double> initial_weights;
  //! The weight update of Controller::step (the sampled-data entry): false, the paper's law by
  //! explicit Euler, W += T W'; true, normalized, W += T W' / (1 + T gamma |alpha|^2 |P B|),
  //! which bounds the per-sample gain of the adaptation whatever gamma |alpha|^2 is.
  bool normalized_update = false;
};

class RbfNetwork {
 public:
  RbfNetwork() = default;
  //! Throws std::invalid_argument naming the bad field. `n_modes` fixes the feature length.
  //! P must be symmetric (to 1e-8 relative) and positive definite.
  RbfNetwork(const RbfConfig& config, int n_modes);
  //! Empty, or the constructor's refusal of (config, n_modes) as a message, without throwing.
  static std::string validation_error(const RbfConfig& config, int n_modes);

  int n_nodes() const noexcept { return n_nodes_; }
  int n_inputs() const noexcept { return static_cast<int>(input_indices_.size()); }
  int n_features() const noexcept { return n_features_; }  //!< 15 + 2n
  double gamma() const noexcept { return gamma_; }
  const RbfWeights& initial_weights() const noexcept { return initial_weights_; }

  //! alpha(X) for the full feature vector X (length 15 + 2n), stored in activations().
  void compute_activations(const RbfInput& features) noexcept;
  const RbfActivations& activations() const noexcept { return activations_; }
  //! f_hat = W^T alpha (uses the last compute_activations).
  Vector3 output(const RbfWeights& W) const noexcept;
  //! W' from the weight law for tracking state x = (e, e') (uses the last compute_activations):
  //!   dW = gamma alpha x^T P B                      (kNone)
  //!   dW = gamma alpha x^T P B - gamma sigma W      (kSigma)
  //!   dW = gamma alpha x^T P B, minus its component along W when |W|_F >= max_weight_norm and
  //!        <W, dW> > 0 (kProjection: the norm cannot grow past the bound in continuous time).
  //! `dW` is resized to n_nodes x 3 (no allocation: fixed maximum size).
  void weight_derivative(const TrackingState& x, const RbfWeights& W, RbfWeights& dW) const noexcept;
  //! With kProjection: rescales W onto the ball |W|_F <= max_weight_norm if a discrete step left
  //! it outside (the continuous-time law alone lets a finite step overshoot the bound). Called
  //! by Controller::step and ClosedLoop after every step; a no-op for the other bounds.
  void clamp_to_bound(RbfWeights& W) const noexcept;
  WeightBound bound() const noexcept { return bound_; }

 private:
  std::string build(const RbfConfig& config, int n_modes);  // the constructor, refusals returned
  int n_nodes_ = 0, n_features_ = 0;
  std::vector<int> input_indices_;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRbfFeatures, 1> offset_, inv_scale_;
  static constexpr int kNodeBlock = 4;  //!< nodes evaluated together (kMaxRbfNodes is a multiple)
  int padded_nodes_ = 0;                //!< n_nodes rounded up to whole blocks
  //! padded_nodes x n_inputs, column-major (vectorised over nodes; padding rows zero), sized once
  Eigen::MatrixXd centres_;
  RbfActivations inv_width_sq_;
  double gamma_ = 0.0;
  Eigen::Matrix<double, 6, kNumRigid> PB_ = Eigen::Matrix<double, 6, kNumRigid>::Zero();
  WeightBound bound_ = WeightBound::kNone;
  double max_weight_norm_ = 0.0, sigma_ = 0.0;
  RbfWeights initial_weights_;
  RbfActivations activations_, distance_sq_;  //!< n_nodes; padded_nodes (-|X - c_j|^2 / sigma_j^2)
  RbfInput scaled_;
};

}  // namespace flexspace
