#include "pi2kcca/cma/covariance_update.hpp"

#include "pi2kcca/common/checks.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pi2kcca {

namespace {

// The number of elites the low-rank path's workspace is for: K_e if 0 < K_e < M, else none.
int low_rank_size(int n_basis, int n_elites) {
  return n_elites > 0 && n_elites < n_basis ? n_elites : 0;
}

}  // namespace

// The solvers are sized in place: Eigen's SelfAdjointEigenSolver(size) leaves its status
// unset, and assigning such a solver reads it (UBSan: "not a valid value for ComputationInfo").
CovarianceUpdate::CovarianceUpdate(int n_basis, int n_steps, int n_elites)
    : step_weight_(n_steps), shifted_(n_basis, n_basis),
      bounds_check_(n_basis), eigen_(n_basis), eigenvalues_(n_basis),
      scaled_vectors_(n_basis, n_basis),
      factor_(n_basis, low_rank_size(n_basis, n_elites)),
      gram_(low_rank_size(n_basis, n_elites), low_rank_size(n_basis, n_elites)),
      projected_(n_basis, low_rank_size(n_basis, n_elites)),
      small_eigen_(low_rank_size(n_basis, n_elites)),
      coefficients_(low_rank_size(n_basis, n_elites)), direction_(n_basis) {}

// Sigma_new = sum_e a_e eps_e eps_e^T = B B^T with B = [sqrt(a_e) eps_e] (M x K_e) has rank at
// most K_e < M, so the floor always binds, and limit_eigenvalues would decompose the whole
// M x M matrix every iteration (O(M^3): at M = 100 a PI^2-CMA step cost 11x PI^2's). Its
// eigenvalues are instead those of B^T B = V diag(s) V^T (K_e x K_e) on the unit vectors
// B v_j / sqrt(s_j), and 0 on their complement. Flooring them gives, exactly,
//   floor I + sum_j max(s_j - floor, 0) / s_j (B v_j) (B v_j)^T,
// O(M^2 K_e), with no division by a vanishing s_j (its coefficient is 0).
void CovarianceUpdate::floored_low_rank(const Pi2Update& update,
                                        const Eigen::Ref<const Eigen::MatrixXd>& noise, int d,
                                        double floor, Eigen::MatrixXd& covariance) {
  const int D = update.n_dofs(), elites = update.n_elites();
  for (int e = 0; e < elites; ++e)
    factor_.col(e) = std::sqrt(update.averaged_probabilities()[e]) *
                     noise.col(update.elites()[e] * D + d);
  gram_.noalias() = factor_.transpose() * factor_;
  small_eigen_.compute(gram_);
  const Eigen::VectorXd& s = small_eigen_.eigenvalues();
  for (int j = 0; j < elites; ++j) coefficients_[j] = s[j] > floor ? (s[j] - floor) / s[j] : 0.0;
  projected_.noalias() = factor_ * small_eigen_.eigenvectors();
  assemble_low_rank(floor, covariance);
  last_low_rank_ = true;
  last_floor_ = floor;
}

void CovarianceUpdate::assemble_low_rank(double floor, Eigen::MatrixXd& covariance) {
  factor_.noalias() = projected_ * coefficients_.asDiagonal();
  covariance.noalias() = factor_ * projected_.transpose();
  covariance.diagonal().array() += floor;
  for (Eigen::Index c = 0; c < covariance.cols(); ++c)  // exact symmetry, without a temporary
    for (Eigen::Index r = c + 1; r < covariance.rows(); ++r)
      covariance(r, c) = covariance(c, r) = 0.5 * (covariance(r, c) + covariance(c, r));
}

// The eigenvalue s_j of B^T B on the unit vector B v_j / sqrt(s_j) becomes
// min(max(s_j, floor), cap): its coefficient in floor I + sum_j a_j (B v_j) (B v_j)^T is
// (min(s_j, cap) - floor) / s_j. An s_j at or below the cap keeps floored_low_rank's
// coefficient, the same double, so that nothing changes where the cap does not bind.
bool CovarianceUpdate::cap_last(double cap, Eigen::MatrixXd& covariance) {
  if (!last_low_rank_) return false;
  require(cap >= last_floor_, "the cap (", cap, ") must be >= the floor (", last_floor_, ")");
  const Eigen::VectorXd& s = small_eigen_.eigenvalues();
  const double floor = last_floor_;
  for (Eigen::Index j = 0; j < s.size(); ++j)
    coefficients_[j] = s[j] > floor ? (std::min(s[j], cap) - floor) / s[j] : 0.0;
  assemble_low_rank(floor, covariance);
  return true;
}

void CovarianceUpdate::compute(const Pi2Update& update,
                               const Eigen::Ref<const Eigen::MatrixXd>& noise, bool time_varying,
                               int d, double min_eigenvalue, CovarianceSamples samples,
                               Eigen::MatrixXd& covariance) {
  const int steps = update.n_steps(), D = update.n_dofs(), elites = update.n_elites();
  const RowMatrixXd& P = update.probabilities();
  const Eigen::VectorXd& w = update.time_weights();  // (N - i) / sum_l (N - l), Eq. (7)
  last_low_rank_ = false;
  covariance.setZero();
  auto column = [&](int e, int i) {
    return time_varying ? (update.elites()[e] * steps + i) * D + d : update.elites()[e] * D + d;
  };
  if (samples == CovarianceSamples::kCorrections) {
    // M_i eps = p_i (b_i^T eps): Eq. (7) of Eq. (6) is sum_i c_i p_i p_i^T with
    // c_i = w_i sum_e P_{e,i} (b_i^T eps_e)^2.
    for (int i = 0; i < steps; ++i) {
      double c = 0.0;
      for (int e = 0; e < elites; ++e) {
        const double s = update.basis().row(i).dot(noise.col(column(e, i)));
        c += P(e, i) * s * s;
      }
      step_weight_[i] = w[i] * c;
    }
    for (int i = 0; i < steps; ++i)
      covariance.selfadjointView<Eigen::Lower>().rankUpdate(update.projector().row(i).transpose(),
                                                            step_weight_[i]);
  } else if (!time_varying) {
    // eps does not depend on i, so Eq. (7) of Eq. (6) is sum_e (sum_i w_i P_{e,i}) eps eps^T,
    // lower triangle; a plain loop, as Eigen's rankUpdate computes it ((a eps_c) eps_r), at a
    // fraction of its call overhead for M = 10. With fewer elites than basis functions, the
    // floored matrix comes from its low-rank factor instead (floored_low_rank).
    const int M = static_cast<int>(covariance.rows());
    if (elites == factor_.cols() && elites < M) {
      floored_low_rank(update, noise, d, min_eigenvalue, covariance);
      return;
    }
    for (int e = 0; e < elites; ++e) {
      const double* eps = noise.col(update.elites()[e] * D + d).data();
      const double a = update.averaged_probabilities()[e];
      for (int c = 0; c < M; ++c) {
        const double scaled = a * eps[c];
        double* column = covariance.col(c).data();
        for (int r = c; r < M; ++r) column[r] += scaled * eps[r];
      }
    }
  } else {
    for (int i = 0; i < steps; ++i)
      for (int e = 0; e < elites; ++e) {
        const auto eps = noise.col((update.elites()[e] * steps + i) * D + d);
        covariance.selfadjointView<Eigen::Lower>().rankUpdate(eps, w[i] * P(e, i));
      }
  }
  covariance.triangularView<Eigen::StrictlyUpper>() = covariance.transpose();
  limit_eigenvalues(covariance, min_eigenvalue, std::numeric_limits<double>::infinity());
}

void CovarianceUpdate::limit_eigenvalues(Eigen::MatrixXd& sigma, double floor, double ceiling,
                                         Knowledge known) {
  // Nothing to change when Sigma - floor I and ceiling I - Sigma are positive definite, which
  // Cholesky factorisations tell at a fraction of the cost of the eigendecomposition
  // Sigma = V diag(min(max(l, floor), ceiling)) V^T that changes it otherwise. Before the
  // ceiling's factorisation, Gershgorin's bound l_max <= max_r sum_c |Sigma_rc| often settles
  // it in O(M^2).
  if (known != kCeilingBinds) {
    bool within = true;
    if (known != kFloorHolds) {
      shifted_ = sigma;
      shifted_.diagonal().array() -= floor;
      bounds_check_.compute(shifted_);
      within = bounds_check_.info() == Eigen::Success;
    }
    if (within && (!std::isfinite(ceiling) || !exceeds(sigma, ceiling))) return;
  }
  eigen_.compute(sigma);
  eigenvalues_ = eigen_.eigenvalues().cwiseMax(floor).cwiseMin(ceiling);
  scaled_vectors_.noalias() = eigen_.eigenvectors() * eigenvalues_.asDiagonal();
  sigma.noalias() = scaled_vectors_ * eigen_.eigenvectors().transpose();
  for (Eigen::Index c = 0; c < sigma.cols(); ++c)  // exact symmetry, without a temporary
    for (Eigen::Index r = c + 1; r < sigma.rows(); ++r)
      sigma(r, c) = sigma(c, r) = 0.5 * (sigma(r, c) + sigma(c, r));
}

bool CovarianceUpdate::exceeds(const Eigen::MatrixXd& sigma, double ceiling) {
  if (sigma.cwiseAbs().colwise().sum().maxCoeff() < ceiling) return false;
  shifted_ = -sigma;
  shifted_.diagonal().array() += ceiling;
  bounds_check_.compute(shifted_);
  return bounds_check_.info() != Eigen::Success;
}

bool CovarianceUpdate::blend_exceeds(const Eigen::MatrixXd& blend, double ceiling, double scale,
                                     bool sigma_within) {
  if (last_low_rank_) {
    // Sigma_new's eigenvalues are max(s_j, floor) (floored_low_rank), on B v_j for s_j; Eigen
    // sorts s ascending.
    const Eigen::Index top = small_eigen_.eigenvalues().size() - 1;
    const double largest = std::max(small_eigen_.eigenvalues()[top], last_floor_) / scale;
    constexpr double kMargin = 1e-7;
    if (sigma_within && largest < (1.0 - kMargin) * ceiling) return false;
    const auto v = projected_.col(top);
    const double length = v.squaredNorm();
    if (length > 0.0) {
      direction_.noalias() = blend * v;
      if (v.dot(direction_) > (1.0 + kMargin) * ceiling * length) return true;
    }
  }
  return exceeds(blend, ceiling);
}

Eigen::MatrixXd floor_eigenvalues(const Eigen::MatrixXd& symmetric, double floor) {
  require(symmetric.rows() == symmetric.cols(), "the matrix must be square");
  require_finite(symmetric, "covariance");
  // The eigensolver reads one triangle only: a non-symmetric input would be silently replaced.
  // The tolerance is relative, as for the Optimizer's initial covariances.
  const double asymmetry = (symmetric - symmetric.transpose()).cwiseAbs().maxCoeff();
  require(asymmetry <= 1e-12 * symmetric.cwiseAbs().maxCoeff(),
          "the covariance must be symmetric, but entries differ from their transposes by up to ",
          asymmetry);
  require(floor > 0.0, "the eigenvalue floor must be > 0, got ", floor);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(symmetric);
  const Eigen::MatrixXd v = eigen.eigenvectors();
  Eigen::MatrixXd out = v * eigen.eigenvalues().cwiseMax(floor).asDiagonal() * v.transpose();
  return 0.5 * (out + out.transpose());
}

}  // namespace pi2kcca
