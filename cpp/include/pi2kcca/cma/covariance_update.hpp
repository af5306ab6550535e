#pragma once
// Covariance matrix adaptation inside each joint, Section 3, Eqs. (6)-(7):
//   Eq. (6)  Sigma_{d,i} = sum_e P_{e,i} eps_{e,d,i} eps_{e,d,i}^T     (over the K_e elites)
//   Eq. (7)  Sigma_d     = sum_i (N - i) Sigma_{d,i} / sum_l (N - l)
// The exploration eps enters unprojected, as in Stulp and Sigaud's PI^2-CMA, of which the paper's
// Eq. (6) is the per-joint form (its "dw_{d,i} dw_{d,i}^T" read as the k-th roll-out's
// deviation from the mean). Eigenvalues below a floor are raised to it, so that the result is
// symmetric positive definite by construction and exploration never collapses. The optimiser
// also keeps the blended covariance's eigenvalues at most a ceiling, so that exploration
// cannot run away either: by clamping the blend's (limit_eigenvalues), or, with fewer elites
// than basis functions, by capping Eq. (7)'s covariance before blending (cap_last,
// docs/algorithms.md, "The capped update").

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

  /// Sigma_d of the last compute() with its eigenvalues also lowered to at most `cap`
  /// (>= that compute()'s floor): V min(max(L, floor), cap) V^T of Eqs. (6)-(7), exactly (to
  /// rounding) and in O(M^2 K_e), from the low-rank factor that compute() kept. Returns false,
  /// leaving `covariance` alone, if the last compute() did not take the low-rank path
  /// (K_e < M, noise constant over a roll-out, CovarianceSamples::kExploration). With `cap` at
  /// or above the matrix's largest eigenvalue the result is compute()'s bit for bit.
  /// Allocates nothing.
  bool cap_last(double cap, Eigen::MatrixXd& covariance);

  /// Whether the symmetric `sigma` has an eigenvalue above `ceiling` (finite), as
  /// limit_eigenvalues() decides it: false when Gershgorin's bound or a Cholesky factorisation
  /// of ceiling I - Sigma shows that none does. Allocates nothing.
  bool exceeds(const Eigen::MatrixXd& sigma, double ceiling);

  /// Whether blend = (1 - c) Sigma + c Sigma_new / scale (0 < c <= 1), with Sigma_new the last
  /// compute()'s on the low-rank path (found with floor `scale` floor), has an eigenvalue above
  /// `ceiling` (finite): exceeds(blend, ceiling)'s answer, in O(M^2) where the low-rank factor
  /// settles it with a margin of 1e-7 ceiling, far above rounding. With `sigma_within` (Sigma's
  /// eigenvalues at most the ceiling) and Sigma_new / scale's largest eigenvalue below the
  /// ceiling the blend's are too (convexity); a Rayleigh quotient of the blend above the
  /// ceiling, along Sigma_new's leading eigenvector, shows that it has one. Otherwise, or off
  /// the low-rank path, exceeds(). Allocates nothing.
  bool blend_exceeds(const Eigen::MatrixXd& blend, double ceiling, double scale,
                     bool sigma_within);

  /// What the caller knows of `sigma` before limit_eigenvalues().
  enum Knowledge {
    kNothing,     ///< either bound may bind
    kFloorHolds,  ///< its eigenvalues are known to be >= floor (e.g. a convex combination of
                  ///< matrices that satisfy the floor): only the ceiling is checked
    kCeilingBinds,  ///< the floor holds, and exceeds(sigma, ceiling) was true: no check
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
  // Whether the last compute() took the low-rank path, and its floor (for cap_last()).
  bool last_low_rank_ = false;
  double last_floor_ = 0.0;
  Eigen::VectorXd direction_;  // M: the blend times Sigma_new's leading eigenvector

  // covariance = floor I + factor_ projected_^T from coefficients_, exactly symmetric.
  void assemble_low_rank(double floor, Eigen::MatrixXd& covariance);

  void floored_low_rank(const Pi2Update& update, const Eigen::Ref<const Eigen::MatrixXd>& noise,
                        int d, double floor, Eigen::MatrixXd& covariance);
};

/// Raises the eigenvalues of a symmetric matrix to at least `floor` (> 0); symmetrises the
/// result. Used by CovarianceUpdate and available to callers who set a covariance by hand.
Eigen::MatrixXd floor_eigenvalues(const Eigen::MatrixXd& symmetric, double floor);

}  // namespace pi2kcca
