#pragma once
// Covariance matrix adaptation inside each joint, Section 3, Eqs. (6)-(7):
//   Eq. (6)  Sigma_{d,i} = sum_e P_{e,i} eps_{e,d,i} eps_{e,d,i}^T     (over the K_e elites)
//   Eq. (7)  Sigma_d     = sum_i (N - i) Sigma_{d,i} / sum_l (N - l)
// The exploration eps enters unprojected, as in Stulp and Sigaud's PI^2-CMA, of which the paper's
// Eq. (6) is the per-joint form (its "dw_{d,i} dw_{d,i}^T" read as the k-th roll-out's
// deviation from the mean). Eigenvalues below a floor are raised to it, so that the result is
// symmetric positive definite by construction and exploration never collapses. The optimiser
// also lowers eigenvalues of the blended covariance above a ceiling, so that exploration
// cannot run away either.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "pi2kcca/pi2/pi2_update.hpp"

namespace pi2kcca {

/// What Eq. (6) takes the outer products of.
enum class CovarianceSamples {
  kExploration,  ///< the roll-outs' exploration eps (Stulp and Sigaud's PI^2-CMA)
  kCorrections,  ///< the projected corrections M_i eps of Eq. (4), as the paper's notation reads
};

class CovarianceUpdate {
 public:
  /// n_elites (K_e, optional): with 0 < K_e < n_basis, the workspace of the low-rank path of
  /// compute(), used when the update has that many elites.
  CovarianceUpdate(int n_basis, int n_steps, int n_elites = 0);

  /// Sigma_d of Eqs. (6)-(7) for joint d from the last PI^2 update's probabilities and the same
  /// noise columns it used; eigenvalues floored at min_eigenvalue (> 0). Allocates nothing.
  void compute(const Pi2Update& update, const Eigen::Ref<const Eigen::MatrixXd>& noise,
               bool time_varying, int d, double min_eigenvalue, CovarianceSamples samples,
               Eigen::MatrixXd& covariance);

  /// What the caller knows of `sigma` before limit_eigenvalues().
  enum Knowledge {
    kNothing,     ///< either bound may bind
    kFloorHolds,  ///< its eigenvalues are known to be >= floor (e.g. a convex combination of
                  ///< matrices that satisfy the floor): only the ceiling is checked
  };

  /// Keeps the eigenvalues of the symmetric `sigma` in [floor, ceiling] (0 < floor < ceiling;
  /// ceiling may be infinite); exactly symmetric afterwards. Allocates nothing.
  void limit_eigenvalues(Eigen::MatrixXd& sigma, double floor, double ceiling,
                         Knowledge known = kNothing);

 private:
  Eigen::VectorXd step_weight_;       // N: w_i sum_e P_{e,i} (p_i^T eps_e)^2
  Eigen::MatrixXd shifted_;           // Sigma - floor I, then ceiling I - Sigma
  Eigen::LLT<Eigen::MatrixXd> bounds_check_;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen_;
  Eigen::VectorXd eigenvalues_;
  Eigen::MatrixXd scaled_vectors_;
  // The low-rank path (K_e < M, noise constant over a roll-out): B (M x K_e), B^T B and its
  // eigendecomposition, B V, and the coefficients of B V's columns.
  Eigen::MatrixXd factor_, gram_, projected_;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> small_eigen_;
  Eigen::VectorXd coefficients_;

  void floored_low_rank(const Pi2Update& update, const Eigen::Ref<const Eigen::MatrixXd>& noise,
                        int d, double floor, Eigen::MatrixXd& covariance);
};

/// Raises the eigenvalues of a symmetric matrix to at least `floor` (> 0); symmetrises the
/// result. Used by CovarianceUpdate and available to callers who set a covariance by hand.
Eigen::MatrixXd floor_eigenvalues(const Eigen::MatrixXd& symmetric, double floor);

}  // namespace pi2kcca
