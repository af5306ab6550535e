#include "pi2kcca/kcca/kcca.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace pi2kcca {

namespace {

// Eigenvalues below this fraction of the largest are rounding noise of a rank-deficient
// centred kernel matrix (rank <= min(n - 1, p) for the linear kernel): dropping them fixes
// the number of components the data support. Their weight Lx / (Lx + kx) in Eq. (14)'s
// regularised form would be below 1e-10 / r anyway.
constexpr double kRankTolerance = 1e-10;
// Components whose correlation is below this are not kept (except the first): their
// coefficient vectors grow without bound as the correlation goes to zero, and rho^2, which we
// compute, is then within a few hundred rounding errors of zero.
constexpr double kNegligibleCorrelation = 1e-5;

void require_varied_rows(const Eigen::Ref<const RowMatrixXd>& samples, const char* name) {
  require((samples.rowwise() - samples.row(0)).cwiseAbs().maxCoeff() > 0.0, "all ",
          samples.rows(), " rows of ", name,
          " are identical: KCCA needs samples that differ (there is no variance to correlate)");
}

// Centres a training kernel matrix in feature space, K <- H K H with H = I - 1 1^T / n,
// and keeps what centring a new sample's kernel vector needs (K is symmetric, so its row
// means are its column means).
Eigen::MatrixXd centred(const RowMatrixXd& k, Eigen::RowVectorXd& column_means, double& mean) {
  column_means = k.colwise().mean();
  mean = column_means.mean();
  // One pass: c_ij = ((k_ij - m_j) - m_i) + mean, the operations (and their order) of
  // c = k; c.rowwise() -= m; c.colwise() -= m^T; c.array() += mean, each rounded as there.
  const Eigen::Index n = k.rows();
  Eigen::MatrixXd c(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i)
      c(i, j) = ((k(i, j) - column_means[j]) - column_means[i]) + mean;
  return c;
}

// The eigenpairs of a centred kernel matrix above the rank tolerance, largest first.
struct Spectrum {
  Eigen::VectorXd values;   // (r)
  Eigen::MatrixXd vectors;  // (n x r), orthonormal columns
};

Spectrum spectrum(const Eigen::MatrixXd& k, const char* name) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(k);
  if (eigen.info() != Eigen::Success)
    numerical_failure("the eigendecomposition of the centred kernel matrix of ", name,
                      " did not converge");
  const Eigen::Index n = k.rows();
  const double largest = eigen.eigenvalues()[n - 1];  // ascending order
  if (!std::isfinite(largest) || !(largest > 0.0))
    numerical_failure("the centred kernel matrix of ", name, " is zero or not finite (largest ",
                      "eigenvalue ", largest, "): the kernel maps every sample to one point");
  Eigen::Index rank = 0;
  while (rank < n && eigen.eigenvalues()[n - 1 - rank] > kRankTolerance * largest) ++rank;
  Spectrum s{Eigen::VectorXd(rank), Eigen::MatrixXd(n, rank)};
  for (Eigen::Index i = 0; i < rank; ++i) {
    s.values[i] = eigen.eigenvalues()[n - 1 - i];
    s.vectors.col(i) = eigen.eigenvectors().col(n - 1 - i);
  }
  return s;
}

// The leading singular triplets of C (r_x x r_y): C q_j = rho_j p_j, C^T p_j = rho_j q_j, rho
// descending, those above kNegligibleCorrelation (at least one). They come from the symmetric
// eigenproblem of the smaller of C C^T and C^T C, which is several times cheaper than an SVD
// (BDCSVD) at every n we use; squaring costs accuracy only near the cut: the absolute error of
// rho_j is about n eps / rho_j, as ||C|| < 1.
struct Triplets {
  Eigen::VectorXd rho;      // (k)
  Eigen::MatrixXd p, q;     // (r_x x k), (r_y x k), orthonormal columns
};

Triplets singular_triplets(const Eigen::MatrixXd& c) {
  const bool tall = c.rows() > c.cols();
  const Eigen::MatrixXd wide = tall ? Eigen::MatrixXd(c.transpose()) : c;  // rows <= cols
  Eigen::MatrixXd gram(wide.rows(), wide.rows());
  gram.noalias() = wide * wide.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
  if (eigen.info() != Eigen::Success)
    numerical_failure("the eigendecomposition of the KCCA problem did not converge");
  const Eigen::Index m = gram.rows();
  const auto rho_of = [&](Eigen::Index j) {  // descending; eigenvalues come ascending
    return std::sqrt(std::max(eigen.eigenvalues()[m - 1 - j], 0.0));
  };
  Eigen::Index k = 1;
  while (k < m && rho_of(k) > kNegligibleCorrelation) ++k;
  Triplets t{Eigen::VectorXd(k), Eigen::MatrixXd(m, k), Eigen::MatrixXd(wide.cols(), k)};
  for (Eigen::Index j = 0; j < k; ++j) {
    t.rho[j] = rho_of(j);
    t.p.col(j) = eigen.eigenvectors().col(m - 1 - j);
    t.q.col(j).noalias() = wide.transpose() * t.p.col(j);  // = rho_j q_j
    const double norm = t.q.col(j).norm();
    if (norm > 0.0) {
      t.q.col(j) /= norm;
    } else {  // C = 0: every direction has correlation 0; take Y's leading kernel component
      t.q.col(j).setZero();
      t.q(0, j) = 1.0;
    }
  }
  if (tall) std::swap(t.p, t.q);
  return t;
}

template <typename Derived>
void require_finite_result(const Eigen::DenseBase<Derived>& m, const char* what) {
  if (!m.allFinite()) numerical_failure("KCCA fit produced non-finite ", what);
}

}  // namespace

Kcca::Kcca(const KccaOptions& options, std::unique_ptr<KccaPredictor> predictor)
    : options_(options) {
  require(std::isfinite(options.regularisation) && options.regularisation > 0.0,
          "regularisation must be finite and > 0, got ", options.regularisation);
  require(options.n_components >= 0, "n_components must be >= 0 (0 keeps all), got ",
          options.n_components);
  if (options.kernel.width)
    require(std::isfinite(*options.kernel.width) && *options.kernel.width > 0.0,
            "kernel width must be finite and > 0, got ", *options.kernel.width);
  Kernel(options.kernel.type, 1.0, options.kernel.degree, options.kernel.offset);  // validates
  if (predictor)
    predictor_ = std::move(predictor);
  else
    predictor_ = std::make_shared<CanonicalRidgePredictor>();
}

void Kcca::fit(const Eigen::Ref<const RowMatrixXd>& x, const Eigen::Ref<const RowMatrixXd>& y) {
  const Eigen::Index n = x.rows();
  require(y.rows() == n, "X and Y must have the same number of rows (paired samples), got ", n,
          " and ", y.rows());
  require(n >= 2, "KCCA needs at least 2 samples, got ", n);
  require(x.cols() >= 1 && y.cols() >= 1, "X and Y need at least one column, got ", x.cols(),
          " and ", y.cols());
  if (options_.n_components > 0)
    require(n >= options_.n_components + 1, "n_components = ", options_.n_components,
            " needs at least ", options_.n_components + 1,
            " samples (a centred kernel matrix has rank at most n - 1), got n = ", n);
  require_finite(x, "X");
  require_finite(y, "Y");
  require_varied_rows(x, "X");
  require_varied_rows(y, "Y");

  // Build the new model aside, so that a failure leaves this one as it was. It starts from
  // this one's options and predictor only: fit sets every other member, so copying this
  // model's fitted matrices (a refit in the outer loop has them) would be work thrown away.
  Kcca next(Unfitted{}, *this);
  next.x_ = x;
  next.y_ = y;
  // The kernels with their training matrices, matrix(x, x) and matrix(y, y) to the bit.
  auto [kernel_x, kx_raw] = Kernel::resolve_with_matrix(options_.kernel, x);
  auto [kernel_y, ky_raw] = Kernel::resolve_with_matrix(options_.kernel, y);
  next.kernel_x_ = kernel_x;
  next.kernel_y_ = kernel_y;
  if (!kx_raw.allFinite() || !ky_raw.allFinite())
    numerical_failure("a kernel matrix has non-finite entries (kernel ",
                      to_string(options_.kernel.type), "; a polynomial kernel may overflow)");
  const Eigen::MatrixXd kx = centred(kx_raw, next.kx_column_means_, next.kx_mean_);
  const Eigen::MatrixXd ky = centred(ky_raw, next.ky_column_means_, next.ky_mean_);

  const Spectrum sx = spectrum(kx, "X");
  const Spectrum sy = spectrum(ky, "Y");
  // kx = r lambda_max(Kx): relative to the variance of the leading kernel principal component,
  // so that the weight of that component, Dx_1 = 1 / (1 + r), is the same for any data.
  next.kappa_x_ = options_.regularisation * sx.values[0];
  next.kappa_y_ = options_.regularisation * sy.values[0];
  const Eigen::VectorXd dx = sx.values.array() / (sx.values.array() + next.kappa_x_);
  const Eigen::VectorXd dy = sy.values.array() / (sy.values.array() + next.kappa_y_);

  // Regularised Eq. (16): with a = (Kx + kx I) alpha_x and b = (Ky + ky I) alpha_y it reads
  // M b = rho a, M^T a = rho b, M = Kx (Kx + kx I)^{-1} Ky (Ky + ky I)^{-1} = Ux Dx Ux^T Uy Dy
  // Uy^T: the singular values of M, which are those of C = Dx Ux^T Uy Dy, are the correlations.
  const Eigen::MatrixXd c =
      dx.asDiagonal() * (sx.vectors.transpose() * sy.vectors) * dy.asDiagonal();
  const Triplets triplets = singular_triplets(c);
  require_finite_result(triplets.rho, "canonical correlations");

  const Eigen::Index supported = triplets.rho.size();
  const Eigen::Index k = options_.n_components > 0
                             ? std::min<Eigen::Index>(options_.n_components, supported)
                             : supported;
  next.correlations_ = triplets.rho.head(k).cwiseMin(1.0);
  // alpha = (K + k I)^{-1} a = U (L + k I)^{-1} P. The training coordinates are K alpha
  // (= U D P in exact arithmetic), computed as transform() computes them, so that both agree.
  next.alpha_x_ =
      sx.vectors * (sx.values.array() + next.kappa_x_).inverse().matrix().asDiagonal() *
      triplets.p.leftCols(k);
  next.alpha_y_ =
      sy.vectors * (sy.values.array() + next.kappa_y_).inverse().matrix().asDiagonal() *
      triplets.q.leftCols(k);
  next.u_.noalias() = kx * next.alpha_x_;
  next.v_.noalias() = ky * next.alpha_y_;

  // Scale each component to unit sample variance on the training set (the coordinates have
  // zero mean, as Kx is centred), and fix the sign of each pair (u_j, v_j) so that the largest
  // |u_j| over the training samples is positive: the eigensolver leaves it arbitrary.
  for (Eigen::Index j = 0; j < k; ++j) {
    const double norm_u = next.u_.col(j).norm(), norm_v = next.v_.col(j).norm();
    if (!(norm_u > 0.0) || !(norm_v > 0.0))
      numerical_failure("KCCA component ", j, " has zero variance on the training samples");
    Eigen::Index largest = 0;
    next.u_.col(j).cwiseAbs().maxCoeff(&largest);
    const double sign = next.u_(largest, j) < 0.0 ? -1.0 : 1.0;
    const double root = std::sqrt(static_cast<double>(n - 1));
    next.alpha_x_.col(j) *= sign * root / norm_u;
    next.u_.col(j) *= sign * root / norm_u;
    next.alpha_y_.col(j) *= sign * root / norm_v;
    next.v_.col(j) *= sign * root / norm_v;
  }
  require_finite_result(next.alpha_x_, "coefficients alpha_x");
  require_finite_result(next.alpha_y_, "coefficients alpha_y");
  require_finite_result(next.u_, "canonical coordinates");
  require_finite_result(next.v_, "canonical coordinates");
  next.fitted_ = true;

  std::unique_ptr<KccaPredictor> predictor = predictor_->clone();
  predictor->fit(next);
  next.predictor_ = std::move(predictor);
  *this = std::move(next);
}

void Kcca::require_fitted(const char* what) const {
  if (!fitted_) throw std::logic_error(std::string("Kcca::") + what + ": call fit(X, Y) first");
}

const Kernel& Kcca::kernel_x() const {
  require_fitted("kernel_x");
  return *kernel_x_;
}

const Kernel& Kcca::kernel_y() const {
  require_fitted("kernel_y");
  return *kernel_y_;
}

RowMatrixXd Kcca::coordinates(const Eigen::Ref<const RowMatrixXd>& samples,
                              const RowMatrixXd& train, const Kernel& kernel,
                              const Eigen::RowVectorXd& column_means, double mean,
                              const Eigen::MatrixXd& alpha, const char* name) const {
  require(samples.cols() == train.cols(), name, " must have ", train.cols(),
          " columns (as in fit), got ", samples.cols());
  require_finite(samples, name);
  // The centred test kernel: k~_i = k(s, t_i) - mean_j k(s, t_j) - mean_j K_ji + mean K.
  RowMatrixXd k = kernel.matrix(samples, train);
  const Eigen::VectorXd row_means = k.rowwise().mean();
  k.colwise() -= row_means;
  k.rowwise() -= column_means;
  k.array() += mean;
  RowMatrixXd result = k * alpha;
  // Finite samples whose kernel values overflow (a linear or polynomial kernel near 1e308).
  if (!result.allFinite())
    numerical_failure("KCCA gave non-finite canonical coordinates: the samples of ", name,
                      " are too large for the kernel (largest |value| ",
                      samples.cwiseAbs().maxCoeff(), ")");
  return result;
}

RowMatrixXd Kcca::transform(const Eigen::Ref<const RowMatrixXd>& x) const {
  require_fitted("transform");
  return coordinates(x, x_, *kernel_x_, kx_column_means_, kx_mean_, alpha_x_, "X");
}

RowMatrixXd Kcca::transform_y(const Eigen::Ref<const RowMatrixXd>& y) const {
  require_fitted("transform_y");
  return coordinates(y, y_, *kernel_y_, ky_column_means_, ky_mean_, alpha_y_, "Y");
}

std::pair<RowMatrixXd, RowMatrixXd> Kcca::transform(const Eigen::Ref<const RowMatrixXd>& x,
                                                    const Eigen::Ref<const RowMatrixXd>& y) const {
  return {transform(x), transform_y(y)};
}

KccaWorkspace Kcca::make_workspace() const {
  require_fitted("make_workspace");
  return {Eigen::VectorXd::Zero(n_samples()), Eigen::VectorXd::Zero(n_components())};
}

void Kcca::project_x(const Eigen::Ref<const Eigen::RowVectorXd>& x,
                     KccaWorkspace& workspace) const {
  require_fitted("project_x");
  require_size(x, x_dim(), "x");
  require_finite(x, "x");
  require(workspace.kernel.size() == n_samples() && workspace.coordinates.size() == n_components(),
          "the workspace was not made for this fit (make it with make_workspace())");
  Eigen::VectorXd& k = workspace.kernel;
  for (Eigen::Index i = 0; i < k.size(); ++i) k[i] = (*kernel_x_)(x, x_.row(i));
  const double row_mean = k.mean();
  k.array() -= row_mean - kx_mean_;
  k -= kx_column_means_.transpose();
  workspace.coordinates.noalias() = alpha_x_.transpose() * k;
}

void Kcca::predict(const Eigen::Ref<const Eigen::RowVectorXd>& x,
                   Eigen::Ref<Eigen::RowVectorXd> y, KccaWorkspace& workspace) const {
  project_x(x, workspace);
  require_size(y, y_dim(), "y");
  predictor_->predict(*this, workspace, y);
}

RowMatrixXd Kcca::predict(const Eigen::Ref<const RowMatrixXd>& x) const {
  require_fitted("predict");
  require(x.cols() == x_dim(), "X must have ", x_dim(), " columns (as in fit), got ", x.cols());
  require_finite(x, "X");
  KccaWorkspace workspace = make_workspace();
  RowMatrixXd y(x.rows(), y_dim());
  for (Eigen::Index i = 0; i < x.rows(); ++i) predict(x.row(i), y.row(i), workspace);
  if (!y.allFinite())
    numerical_failure("KCCA predict gave non-finite values: the samples of X are too large for "
                      "the kernel (largest |value| ", x.cwiseAbs().maxCoeff(), ")");
  return y;
}

void Kcca::set_predictor(std::unique_ptr<KccaPredictor> predictor) {
  require(predictor != nullptr, "set_predictor needs a predictor, got a null pointer");
  if (fitted_) predictor->fit(*this);
  predictor_ = std::move(predictor);
}

}  // namespace pi2kcca
