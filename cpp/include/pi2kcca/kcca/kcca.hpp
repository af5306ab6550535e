#pragma once
// Regularised kernel canonical correlation analysis, Section 4.2, Eqs. (11)-(16).
//
// Between samples X (n x p, joint 1's weights) and Y (n x q, joint d's weights), with centred
// kernel matrices Kx, Ky (n x n), find coefficient vectors alpha_x, alpha_y (n) (the paper's
// alpha_1, alpha_d of Eq. (13)) maximising the regularised form of Eq. (14):
//
//   rho = alpha_x^T Kx Ky alpha_y / sqrt(alpha_x^T (Kx + kx I)^2 alpha_x
//                                        * alpha_y^T (Ky + ky I)^2 alpha_y)
//
// with ridges kx = r lambda_max(Kx), ky = r lambda_max(Ky), r = regularisation. kx = ky = 0 is
// Eq. (14) itself. Its stationarity conditions (the regularised Eqs. (15)-(16)) are solved as
// the singular value decomposition of  C = Dx Ux^T Uy Dy,  Kx = Ux Lx Ux^T,
// Dx = Lx (Lx + kx I)^{-1} (same for y), through the symmetric eigenproblem of C C^T; the
// derivation is in docs/algorithms.md, "KCCA (Section 4.2)".
//
// Kcca is the fitted model; KccaWorkspace holds the buffers of the allocation-free predict.

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <utility>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/numerical_error.hpp"
#include "pi2kcca/kcca/kernels.hpp"
#include "pi2kcca/kcca/prediction.hpp"

namespace pi2kcca {

struct KccaOptions {
  /// The kernel of both sides; an unset RBF width is resolved per side (median heuristic).
  KernelSpec kernel;
  /// r > 0: the ridge added to each centred kernel matrix is r lambda_max(K), so that r does not
  /// depend on the number of samples or the scale of the data. It caps every correlation at
  /// 1 / (1 + r)^2 (reached by Y = X); few samples in many dimensions need a larger r, or
  /// independent sample sets look correlated (docs/algorithms.md).
  double regularisation = 0.1;
  /// The number of canonical components kept: 0 keeps all the data support (at most the smaller
  /// numerical rank of the two centred kernel matrices, and only those with a correlation above
  /// 1e-5); a positive c keeps at most c of those and needs n >= c + 1 samples.
  int n_components = 0;
};

/// Buffers of one prediction; make one per Kcca fit (and per thread) with Kcca::make_workspace.
struct KccaWorkspace {
  Eigen::VectorXd kernel;       ///< centred test kernel vector of x against the training X (n)
  Eigen::VectorXd coordinates;  ///< canonical coordinates u(x) (c)
};

class Kcca {
 public:
  /// Validates the options; the predictor defaults to CanonicalRidgePredictor().
  /// Copies share the fitted predictor, which is immutable once fitted: every fit and
  /// set_predictor installs a fresh one.
  explicit Kcca(const KccaOptions& options = {},
                std::unique_ptr<KccaPredictor> predictor = nullptr);

  /// Fits between X (n x p) and Y (n x q), rows are paired samples. Bad input throws
  /// std::invalid_argument, a numerical failure NumericalError; either way the previous fit,
  /// if any, is kept unchanged.
  void fit(const Eigen::Ref<const RowMatrixXd>& x, const Eigen::Ref<const RowMatrixXd>& y);

  /// Canonical coordinates of new X samples (m x p): (m x c). On the training X this gives
  /// training_coordinates_x().
  RowMatrixXd transform(const Eigen::Ref<const RowMatrixXd>& x) const;
  /// Canonical coordinates of new Y samples (m x q): (m x c).
  RowMatrixXd transform_y(const Eigen::Ref<const RowMatrixXd>& y) const;
  /// Both at once: (transform(x), transform_y(y)).
  std::pair<RowMatrixXd, RowMatrixXd> transform(const Eigen::Ref<const RowMatrixXd>& x,
                                                const Eigen::Ref<const RowMatrixXd>& y) const;

  /// Predicted Y samples (m x q) for new X samples (m x p). Allocates its result.
  RowMatrixXd predict(const Eigen::Ref<const RowMatrixXd>& x) const;
  /// The Y sample (q) for one X sample (p); allocates nothing (the workspace holds the buffers).
  void predict(const Eigen::Ref<const Eigen::RowVectorXd>& x, Eigen::Ref<Eigen::RowVectorXd> y,
               KccaWorkspace& workspace) const;
  /// Buffers sized for this fit.
  KccaWorkspace make_workspace() const;
  /// Fills workspace.kernel and workspace.coordinates for one X sample (p); allocates nothing.
  void project_x(const Eigen::Ref<const Eigen::RowVectorXd>& x, KccaWorkspace& workspace) const;

  const KccaOptions& options() const { return options_; }
  const KccaPredictor& predictor() const { return *predictor_; }
  /// Replaces the prediction strategy; refits it at once if the model is fitted.
  void set_predictor(std::unique_ptr<KccaPredictor> predictor);

  bool is_fitted() const { return fitted_; }
  /// Fitted dimensions: n samples, p and q columns, c components (0 before a fit).
  int n_samples() const { return static_cast<int>(x_.rows()); }
  int x_dim() const { return static_cast<int>(x_.cols()); }
  int y_dim() const { return static_cast<int>(y_.cols()); }
  int n_components() const { return static_cast<int>(correlations_.size()); }
  /// Canonical correlations (c), descending, in [0, 1): the maximised regularised rho.
  const Eigen::VectorXd& correlations() const { return correlations_; }
  /// Coefficients alpha_x, alpha_y (n x c), one column per component (Eq. (13)), scaled so that
  /// the training coordinates have unit sample variance (1 / (n - 1), as in Eq. (12)).
  const Eigen::MatrixXd& alpha_x() const { return alpha_x_; }
  const Eigen::MatrixXd& alpha_y() const { return alpha_y_; }
  /// Canonical coordinates of the training samples, Kx alpha_x and Ky alpha_y (n x c).
  const Eigen::MatrixXd& training_coordinates_x() const { return u_; }
  const Eigen::MatrixXd& training_coordinates_y() const { return v_; }
  /// The resolved kernels of each side (the RBF width fixed); throws before a fit.
  const Kernel& kernel_x() const;
  const Kernel& kernel_y() const;
  /// The ridges kx = r lambda_max(Kx), ky = r lambda_max(Ky) of the fit.
  double kappa_x() const { return kappa_x_; }
  double kappa_y() const { return kappa_y_; }
  /// The training samples (n x p), (n x q).
  const RowMatrixXd& x_train() const { return x_; }
  const RowMatrixXd& y_train() const { return y_; }

 private:
  struct Unfitted {};
  // `model`'s options and predictor, nothing fitted: what fit builds the new model from.
  Kcca(Unfitted, const Kcca& model) : options_(model.options_), predictor_(model.predictor_) {}

  void require_fitted(const char* what) const;
  RowMatrixXd coordinates(const Eigen::Ref<const RowMatrixXd>& samples, const RowMatrixXd& train,
                          const Kernel& kernel, const Eigen::RowVectorXd& column_means,
                          double mean, const Eigen::MatrixXd& alpha, const char* name) const;

  KccaOptions options_;
  std::shared_ptr<const KccaPredictor> predictor_;
  bool fitted_ = false;
  RowMatrixXd x_, y_;
  std::optional<Kernel> kernel_x_, kernel_y_;
  // Column means and grand mean of the uncentred training kernel matrices, for centring the
  // kernel vectors of new samples.
  Eigen::RowVectorXd kx_column_means_, ky_column_means_;
  double kx_mean_ = 0.0, ky_mean_ = 0.0;
  double kappa_x_ = 0.0, kappa_y_ = 0.0;
  Eigen::VectorXd correlations_;
  Eigen::MatrixXd alpha_x_, alpha_y_, u_, v_;
};

}  // namespace pi2kcca
