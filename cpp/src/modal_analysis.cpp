#include "flexspace/dynamics/modal_analysis.hpp"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <stdexcept>
#include <string>
#include <vector>

#include "flexspace/dynamics/dynamics.hpp"

namespace flexspace {

ModalAnalysis modal_analysis(const Model& model, const Eigen::VectorXd& q, JointCondition joints) {
  const int nd = model.n_dof(), n = model.n_modes();
  if (q.size() != nd) {
    throw std::invalid_argument("modal_analysis: q has " + std::to_string(q.size()) +
                                " entries, expected " + std::to_string(nd));
  }
  if (!q.allFinite()) throw std::invalid_argument("modal_analysis: q contains NaN or inf");
  Data data(model);
  const Eigen::MatrixXd D = mass_matrix(model, data, q);
  // Rigid coordinates left free move with the vibration; eliminate them (D q'' + K q = 0 with the
  // free rigid rows torque-free gives the Schur complement on the flexible block).
  std::vector<int> free_rigid;
  if (joints == JointCondition::kFree) free_rigid = {0, 1, 2};
  if (joints == JointCondition::kLocked) free_rigid = {0};
  const Eigen::MatrixXd Dff = D.bottomRightCorner(n, n);
  Eigen::MatrixXd Deff = Dff;
  if (!free_rigid.empty()) {
    const int r = static_cast<int>(free_rigid.size());
    Eigen::MatrixXd Drr(r, r), Dfr(n, r);
    for (int a = 0; a < r; ++a) {
      for (int b = 0; b < r; ++b) Drr(a, b) = D(free_rigid[a], free_rigid[b]);
      Dfr.col(a) = D.block(kNumRigid, free_rigid[a], n, 1);
    }
    Deff -= Dfr * Drr.ldlt().solve(Dfr.transpose());
  }
  const Eigen::MatrixXd K = model.stiffness();
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(K, Deff);
  ModalAnalysis out;
  out.frequencies_rad_s = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  out.mode_shapes = es.eigenvectors();  // normalised so that V^T Deff V = I
  return out;
}

}  // namespace flexspace
