// Tests of the KCCA module (Section 4.2, Eqs. (11)-(16)). Each compares against something
// independent: linear CCA from the textbook covariance formula, the regularised Eq. (14)
// evaluated on kernel matrices built here, hand-computed medians, or a known relation y = f(x).

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <cmath>
#include <optional>
#include <random>
#include <string>
#include <tuple>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::Kcca;
using pi2kcca::KccaOptions;
using pi2kcca::KernelType;
using pi2kcca::RowMatrixXd;

namespace {

RowMatrixXd normal(int rows, int cols, std::mt19937& rng, double sd = 1.0) {
  std::normal_distribution<double> draw(0.0, sd);
  RowMatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m(r, c) = draw(rng);
  return m;
}

RowMatrixXd uniform(int rows, int cols, std::mt19937& rng) {
  std::uniform_real_distribution<double> draw(-1.0, 1.0);
  RowMatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) m(r, c) = draw(rng);
  return m;
}

KccaOptions options(KernelType type, double regularisation, int n_components = 0) {
  KccaOptions o;
  o.kernel.type = type;
  o.regularisation = regularisation;
  o.n_components = n_components;
  return o;
}

// Textbook linear CCA: the singular values of Lx^{-1} Sxy Ly^{-T}, where Sxx = Lx Lx^T and
// Syy = Ly Ly^T are the sample covariance matrices.
Eigen::VectorXd linear_cca(const RowMatrixXd& x, const RowMatrixXd& y) {
  const Eigen::MatrixXd xc = x.rowwise() - x.colwise().mean();
  const Eigen::MatrixXd yc = y.rowwise() - y.colwise().mean();
  const double n1 = static_cast<double>(x.rows() - 1);
  const Eigen::MatrixXd sxx = xc.transpose() * xc / n1, syy = yc.transpose() * yc / n1;
  const Eigen::MatrixXd sxy = xc.transpose() * yc / n1;
  const Eigen::LLT<Eigen::MatrixXd> lx(sxx), ly(syy);
  const Eigen::MatrixXd whitened =
      lx.matrixL().solve(ly.matrixL().solve(sxy.transpose()).transpose());
  return Eigen::JacobiSVD<Eigen::MatrixXd>(whitened).singularValues();
}

// The centred RBF kernel matrix H K H, built independently of the library.
Eigen::MatrixXd centred_rbf(const RowMatrixXd& s, double width) {
  const Eigen::Index n = s.rows();
  Eigen::MatrixXd k(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      k(i, j) = std::exp(-(s.row(i) - s.row(j)).squaredNorm() / (2.0 * width * width));
  const Eigen::MatrixXd h =
      Eigen::MatrixXd::Identity(n, n) - Eigen::MatrixXd::Constant(n, n, 1.0 / n);
  return h * k * h;
}

// The regularised Eq. (14) at (a, b).
double regularised_rho(const Eigen::MatrixXd& kx, const Eigen::MatrixXd& ky, double kappa_x,
                       double kappa_y, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::Index n = kx.rows();
  const Eigen::MatrixXd rx = kx + kappa_x * Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd ry = ky + kappa_y * Eigen::MatrixXd::Identity(n, n);
  return a.dot(kx * ky * b) / std::sqrt((rx * a).squaredNorm() * (ry * b).squaredNorm());
}

double mean_squared_error(const RowMatrixXd& a, const RowMatrixXd& b) {
  return (a - b).squaredNorm() / static_cast<double>(a.size());
}

template <typename Exception, typename Call>
void expect_error(const Call& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "no exception; expected one mentioning '" << fragment << "'";
  } catch (const Exception& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos)
        << "message '" << e.what() << "' does not mention '" << fragment << "'";
  }
}

}  // namespace

TEST(KccaKernels, MedianHeuristicMatchesHandComputedCases) {
  RowMatrixXd odd(3, 1);
  odd << 0.0, 1.0, 3.0;  // distances 1, 3, 2
  EXPECT_DOUBLE_EQ(pi2kcca::median_pairwise_distance(odd), 2.0);
  RowMatrixXd even(4, 1);
  even << 0.0, 1.0, 3.0, 7.0;  // distances 1, 2, 3, 4, 6, 7
  EXPECT_DOUBLE_EQ(pi2kcca::median_pairwise_distance(even), 3.5);
  RowMatrixXd repeated(3, 2);
  repeated << 0.0, 0.0, 0.0, 0.0, 3.0, 4.0;  // the zero distance is left out: 5, 5
  EXPECT_DOUBLE_EQ(pi2kcca::median_pairwise_distance(repeated), 5.0);
  EXPECT_THROW(pi2kcca::median_pairwise_distance(RowMatrixXd::Ones(4, 2)), std::invalid_argument);
}

TEST(KccaKernels, EvaluateTheirFormulas) {
  Eigen::RowVectorXd a(2), b(2);
  a << 1.0, 2.0;
  b << -0.5, 0.25;  // a.b = 0, |a - b|^2 = 2.25 + 3.0625
  EXPECT_DOUBLE_EQ(pi2kcca::Kernel(KernelType::kLinear, 0.0, 2, 1.0)(a, b), 0.0);
  EXPECT_DOUBLE_EQ(pi2kcca::Kernel(KernelType::kPolynomial, 0.0, 3, 2.0)(a, b), 8.0);
  EXPECT_NEAR(pi2kcca::Kernel(KernelType::kRbf, 1.5, 2, 1.0)(a, b),
              std::exp(-5.3125 / (2.0 * 2.25)), 1e-15);
  EXPECT_EQ(pi2kcca::parse_kernel_type("polynomial"), KernelType::kPolynomial);
  EXPECT_THROW(pi2kcca::parse_kernel_type("gaussian"), std::invalid_argument);
}

// Kcca::fit takes its kernels and training matrices from resolve_with_matrix, which shares the
// pairwise distances between the median heuristic and the RBF matrix: its results must be
// resolve() and matrix() to the bit (EXPECT_EQ, no tolerance), for every kernel, with and
// without repeated samples (zero distances, left out of the median) and an explicit width.
TEST(KccaKernels, ResolveWithMatrixIsResolveAndMatrixToTheBit) {
  std::mt19937 rng(17);
  for (const int n : {2, 5, 10, 21, 50}) {
    for (const bool repeated : {false, true}) {
      RowMatrixXd samples = normal(n, 10, rng, 1.7);
      if (repeated && n > 2) samples.row(n - 1) = samples.row(0);
      for (const KernelType type : {KernelType::kRbf, KernelType::kLinear,
                                    KernelType::kPolynomial}) {
        for (const std::optional<double> width : {std::optional<double>(), std::optional(0.8)}) {
          pi2kcca::KernelSpec spec;
          spec.type = type;
          spec.width = width;
          const pi2kcca::Kernel kernel = pi2kcca::Kernel::resolve(spec, samples);
          const auto [resolved, matrix] = pi2kcca::Kernel::resolve_with_matrix(spec, samples);
          EXPECT_EQ(resolved.width(), kernel.width()) << "n = " << n;
          ASSERT_EQ(matrix.rows(), n);
          ASSERT_EQ(matrix.cols(), n);
          const RowMatrixXd expected = kernel.matrix(samples, samples);
          for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j)
              EXPECT_EQ(matrix(i, j), expected(i, j)) << "n = " << n << ", (" << i << ", " << j
                                                      << ")";
        }
      }
    }
  }
  EXPECT_THROW(pi2kcca::Kernel::resolve_with_matrix({}, RowMatrixXd::Ones(4, 2)),
               std::invalid_argument);
}

TEST(Kcca, LinearKernelWithTinyRegularisationIsLinearCca) {
  std::mt19937 rng(11);
  const int n = 200;
  const RowMatrixXd x = normal(n, 3, rng);
  RowMatrixXd y = normal(n, 2, rng);
  y.col(0) += 0.8 * x.col(0) - 0.3 * x.col(2);
  y.col(1) += 0.4 * x.col(1);
  const Eigen::VectorXd expected = linear_cca(x, y);

  Kcca kcca(options(KernelType::kLinear, 1e-10));
  kcca.fit(x, y);
  // The linear kernel's centred matrices have rank 3 and 2: two components are supported.
  ASSERT_EQ(kcca.n_components(), 2);
  // The ridge shifts each correlation by O(r trace / lambda_min) ~ 1e-9 here; tolerance 1e-7.
  for (int j = 0; j < 2; ++j) EXPECT_NEAR(kcca.correlations()[j], expected[j], 1e-7) << j;
  EXPECT_GT(expected[0], 0.5);  // the case is not trivial

  // The canonical variates are linear in x: u_1 is, up to scale, x_c w_1 of linear CCA, so its
  // correlation with the best linear combination of x's columns is 1 (tolerance 1e-9).
  const Eigen::MatrixXd xc = x.rowwise() - x.colwise().mean();
  const Eigen::VectorXd u = kcca.training_coordinates_x().col(0);
  const Eigen::VectorXd fit = xc * xc.colPivHouseholderQr().solve(u);
  EXPECT_NEAR(fit.dot(u) / (fit.norm() * u.norm()), 1.0, 1e-9);
}

TEST(Kcca, SolvesTheRegularisedEquationFourteen) {
  std::mt19937 rng(3);
  const int n = 40;
  const RowMatrixXd x = uniform(n, 2, rng);
  const RowMatrixXd y = x.array().sin().matrix() + normal(n, 2, rng, 0.2);
  const double r = 0.05;
  Kcca kcca(options(KernelType::kRbf, r));
  kcca.fit(x, y);

  const Eigen::MatrixXd kx = centred_rbf(x, kcca.kernel_x().width());
  const Eigen::MatrixXd ky = centred_rbf(y, kcca.kernel_y().width());
  EXPECT_NEAR(kcca.kernel_x().width(), pi2kcca::median_pairwise_distance(x), 1e-15);
  using Eigen::SelfAdjointEigenSolver;
  EXPECT_NEAR(kcca.kappa_x(),
              r * SelfAdjointEigenSolver<Eigen::MatrixXd>(kx).eigenvalues().maxCoeff(), 1e-12);
  EXPECT_NEAR(kcca.kappa_y(),
              r * SelfAdjointEigenSolver<Eigen::MatrixXd>(ky).eigenvalues().maxCoeff(), 1e-12);

  const Eigen::VectorXd& rho = kcca.correlations();
  // At most n - 1 (the rank after centring); fewer when the RBF spectrum falls below 1e-10 of
  // its largest eigenvalue or a correlation below 1e-5.
  ASSERT_GE(rho.size(), 10);
  ASSERT_LE(rho.size(), n - 1);
  EXPECT_GT(rho[rho.size() - 1], 1e-5);
  for (int j = 0; j < rho.size(); ++j) {
    EXPECT_GE(rho[j], 0.0);
    EXPECT_LT(rho[j], 1.0);
    if (j > 0) EXPECT_LE(rho[j], rho[j - 1]);
  }
  // Each reported correlation is Eq. (14)'s regularised quotient at the returned coefficients.
  for (int j = 0; j < 5; ++j)
    EXPECT_NEAR(regularised_rho(kx, ky, kcca.kappa_x(), kcca.kappa_y(), kcca.alpha_x().col(j),
                                kcca.alpha_y().col(j)),
                rho[j], 1e-10)
        << j;
  // ... and the first is its maximum: no random pair of coefficient vectors does better.
  for (int t = 0; t < 200; ++t) {
    const Eigen::VectorXd a = normal(n, 1, rng), b = normal(n, 1, rng);
    EXPECT_LE(regularised_rho(kx, ky, kcca.kappa_x(), kcca.kappa_y(), a, b), rho[0] + 1e-12);
  }
  // The regularised stationarity condition Eq. (16): Kx Ky alpha_y || (Kx + kx I)^2 alpha_x.
  const Eigen::MatrixXd rx = kx + kcca.kappa_x() * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd lhs = kx * ky * kcca.alpha_y().col(0);
  const Eigen::VectorXd rhs = rx * rx * kcca.alpha_x().col(0);
  EXPECT_NEAR(lhs.dot(rhs) / (lhs.norm() * rhs.norm()), 1.0, 1e-10);

  // The training coordinates have unit sample variance, are what transform gives on the
  // training samples, and their empirical correlation is at least the regularised one.
  const Eigen::MatrixXd& u = kcca.training_coordinates_x();
  const Eigen::MatrixXd& v = kcca.training_coordinates_y();
  const auto [tu, tv] = kcca.transform(x, y);
  EXPECT_LT((tu - u).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((tv - v).cwiseAbs().maxCoeff(), 1e-9);
  for (int j = 0; j < 5; ++j) {
    // The sign convention: the training sample with the largest |u_j| has u_j > 0.
    Eigen::Index largest = 0;
    u.col(j).cwiseAbs().maxCoeff(&largest);
    EXPECT_GT(u(largest, j), 0.0);
    EXPECT_NEAR(u.col(j).squaredNorm() / (n - 1), 1.0, 1e-12);
    EXPECT_NEAR(u.col(j).sum(), 0.0, 1e-9);
    EXPECT_GE(u.col(j).dot(v.col(j)) / (n - 1), rho[j] - 1e-12);
  }
}

TEST(Kcca, RbfKernelFindsANonlinearRelationThatLinearCcaMisses) {
  std::mt19937 rng(5);
  const int n = 100;
  const RowMatrixXd x = uniform(n, 1, rng);
  const RowMatrixXd square = x.array().square().matrix() + normal(n, 1, rng, 0.02);
  const RowMatrixXd wave = (3.0 * x.array()).sin().matrix() + normal(n, 1, rng, 0.02);
  for (const RowMatrixXd* y : {&square, &wave}) {
    Kcca kcca(options(KernelType::kRbf, 1e-3));
    kcca.fit(x, *y);
    EXPECT_GT(kcca.correlations()[0], 0.95);
    Kcca linear(options(KernelType::kLinear, 1e-3));
    linear.fit(x, *y);
    EXPECT_LT(linear.correlations()[0], kcca.correlations()[0] - 0.1);
  }
  // y = x^2 on a symmetric interval has almost no linear correlation with x.
  EXPECT_LT(linear_cca(x, square)[0], 0.3);
}

TEST(Kcca, IdenticalSidesReachTheCeilingOfTheRegularisation) {
  // Y = X gives C = Dx^2, whose largest entry is (1 / (1 + r))^2 in closed form.
  std::mt19937 rng(12);
  const RowMatrixXd x = normal(30, 4, rng);
  for (double r : {1e-3, 0.1, 1.0}) {
    Kcca kcca(options(KernelType::kRbf, r));
    kcca.fit(x, x);
    EXPECT_NEAR(kcca.correlations()[0], 1.0 / ((1.0 + r) * (1.0 + r)), 1e-12) << r;
  }
}

TEST(Kcca, IndependentSamplesHaveALowCorrelation) {
  // 1-D at the default r = 0.1 (n = 100); 10-D needs more samples or more regularisation: n =
  // 200 at r = 0.3. "Low": below 0.3 and below half of a dependent control with the same x,
  // y = tanh(x) + noise, which shows that the test could fail.
  std::mt19937 rng(8);
  for (const auto& [dims, n, r] : {std::tuple{1, 100, 0.1}, std::tuple{10, 200, 0.3}}) {
    const RowMatrixXd x = normal(n, dims, rng);
    Kcca kcca(options(KernelType::kRbf, r));
    kcca.fit(x, normal(n, dims, rng));
    EXPECT_LT(kcca.correlations()[0], 0.3) << dims;
    Kcca control(options(KernelType::kRbf, r));
    control.fit(x, x.array().tanh().matrix() + normal(n, dims, rng, 0.05));
    EXPECT_GT(control.correlations()[0], 2.0 * kcca.correlations()[0]) << dims;
  }
}

TEST(Kcca, PredictionBeatsTheMeanOnANonlinearRelation) {
  std::mt19937 rng(21);
  const int n = 100, m = 200;
  // 1-D: y = sin(3 x) + noise (sd 0.05). Scored against the noise-free truth on new x.
  {
    const RowMatrixXd x = uniform(n, 1, rng), x_new = uniform(m, 1, rng);
    const RowMatrixXd y = (3.0 * x.array()).sin().matrix() + normal(n, 1, rng, 0.05);
    const RowMatrixXd truth = (3.0 * x_new.array()).sin().matrix();
    Kcca kcca(options(KernelType::kRbf, 1e-2));
    kcca.fit(x, y);
    const RowMatrixXd mean = y.colwise().mean().replicate(m, 1);
    // Margin: at most 10% of the constant predictor's mean squared error.
    EXPECT_LT(mean_squared_error(kcca.predict(x_new), truth),
              0.1 * mean_squared_error(mean, truth));
  }
  // 10-D, the shape of the outer loop (M = 10 weights per joint): y = tanh(x G) + noise.
  {
    const RowMatrixXd g = normal(10, 10, rng, 1.0 / std::sqrt(10.0));
    const RowMatrixXd x = normal(n, 10, rng), x_new = normal(m, 10, rng);
    const RowMatrixXd y = (x * g).array().tanh().matrix() + normal(n, 10, rng, 0.05);
    const RowMatrixXd truth = (x_new * g).array().tanh().matrix();
    Kcca kcca(options(KernelType::kRbf, 1e-2));
    kcca.fit(x, y);
    const RowMatrixXd mean = y.colwise().mean().replicate(m, 1);
    // Margin: at most half the constant predictor's mean squared error.
    EXPECT_LT(mean_squared_error(kcca.predict(x_new), truth),
              0.5 * mean_squared_error(mean, truth));
  }
}

TEST(Kcca, IsDeterministicAndCopiesKeepTheirFit) {
  std::mt19937 rng(2);
  const RowMatrixXd x = normal(30, 10, rng), y = normal(30, 10, rng) + x;
  const RowMatrixXd x_new = normal(5, 10, rng);
  Kcca a, b;
  a.fit(x, y);
  b.fit(x, y);
  EXPECT_EQ(a.correlations(), b.correlations());  // bitwise
  EXPECT_EQ(a.alpha_x(), b.alpha_x());
  EXPECT_EQ(a.alpha_y(), b.alpha_y());
  EXPECT_EQ(a.predict(x_new), b.predict(x_new));
  // A copy keeps the old patterns when the original is refitted (the outer loop keeps one
  // fit per joint).
  const Kcca kept = a;
  a.fit(normal(30, 10, rng), normal(30, 10, rng));
  EXPECT_EQ(kept.correlations(), b.correlations());
  EXPECT_EQ(kept.predict(x_new), b.predict(x_new));
}

TEST(Kcca, SingleSamplePredictionMatchesBatchAndAllocatesNothing) {
  std::mt19937 rng(4);
  const RowMatrixXd x = normal(50, 10, rng), y = x.array().sin().matrix() + normal(50, 10, rng);
  const RowMatrixXd x_new = normal(3, 10, rng);
  Kcca kcca;
  kcca.fit(x, y);
  const RowMatrixXd batch = kcca.predict(x_new);
  pi2kcca::KccaWorkspace workspace = kcca.make_workspace();
  RowMatrixXd single(3, 10);
  Eigen::internal::set_is_malloc_allowed(false);
  for (int i = 0; i < 3; ++i) kcca.predict(x_new.row(i), single.row(i), workspace);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(single, batch);
  // project_x gives the same coordinates as transform (tolerance: rounding, 1e-12).
  kcca.project_x(x_new.row(1), workspace);
  EXPECT_LT((kcca.transform(x_new).row(1).transpose() - workspace.coordinates).norm(), 1e-12);
}

namespace {
// A replacement strategy: always the training mean of Y.
class MeanPredictor : public pi2kcca::KccaPredictor {
 public:
  std::unique_ptr<pi2kcca::KccaPredictor> clone() const override {
    return std::make_unique<MeanPredictor>(*this);
  }
  void fit(const Kcca& kcca) override { mean_ = kcca.y_train().colwise().mean(); }
  void predict(const Kcca&, const pi2kcca::KccaWorkspace&,
               Eigen::Ref<Eigen::RowVectorXd> y) const override {
    y = mean_;
  }

 private:
  Eigen::RowVectorXd mean_;
};
}  // namespace

TEST(Kcca, ThePredictorIsReplaceable) {
  std::mt19937 rng(6);
  const RowMatrixXd x = normal(20, 2, rng), y = normal(20, 3, rng);
  Kcca kcca(KccaOptions{}, std::make_unique<MeanPredictor>());
  kcca.fit(x, y);
  const RowMatrixXd out = kcca.predict(normal(4, 2, rng));
  for (int i = 0; i < 4; ++i) EXPECT_LT((out.row(i) - y.colwise().mean()).norm(), 1e-15);
  kcca.set_predictor(std::make_unique<pi2kcca::CanonicalRidgePredictor>(1e-2));
  EXPECT_NE(kcca.predict(x.topRows(1)), y.colwise().mean());
}

TEST(Kcca, RejectsBadInputNamingTheValue) {
  std::mt19937 rng(9);
  const RowMatrixXd x = normal(10, 3, rng), y = normal(10, 2, rng);
  using std::invalid_argument;
  expect_error<invalid_argument>([&] { Kcca(options(KernelType::kRbf, 0.1, 10)).fit(x, y); },
                                 "n_components = 10 needs at least 11 samples");
  expect_error<invalid_argument>([&] { Kcca().fit(RowMatrixXd::Constant(10, 3, 0.5), y); },
                                 "all 10 rows of X are identical");
  expect_error<invalid_argument>([&] { Kcca().fit(x, RowMatrixXd::Zero(10, 2)); },
                                 "all 10 rows of Y are identical");
  RowMatrixXd bad = x;
  bad(4, 1) = std::nan("");
  expect_error<invalid_argument>([&] { Kcca().fit(bad, y); }, "X must be finite");
  bad(4, 1) = INFINITY;
  expect_error<invalid_argument>([&] { Kcca().fit(x.leftCols(2), bad); }, "Y must be finite");
  expect_error<invalid_argument>([&] { Kcca().fit(x, y.topRows(9)); }, "got 10 and 9");
  expect_error<invalid_argument>([&] { Kcca().fit(x.topRows(1), y.topRows(1)); },
                                 "at least 2 samples");
  KccaOptions o;
  o.kernel.width = 0.0;
  expect_error<invalid_argument>([&] { Kcca{o}; }, "width must be finite and > 0, got 0");
  o.kernel.width = -1.0;
  expect_error<invalid_argument>([&] { Kcca{o}; }, "got -1");
  for (double r : {0.0, -0.1, static_cast<double>(NAN)})
    expect_error<invalid_argument>([&] { Kcca{options(KernelType::kRbf, r)}; },
                                   "regularisation must be finite and > 0");
  expect_error<invalid_argument>([&] { pi2kcca::CanonicalRidgePredictor(0.0); }, "ridge");
  o = KccaOptions{};
  o.kernel.type = KernelType::kPolynomial;
  o.kernel.degree = 0;
  expect_error<invalid_argument>([&] { Kcca{o}; }, "degree must be >= 1, got 0");

  Kcca fitted;
  fitted.fit(x, y);
  expect_error<invalid_argument>([&] { fitted.transform(y); }, "X must have 3 columns");
  expect_error<invalid_argument>([&] { fitted.predict(y); }, "X must have 3 columns");
  expect_error<std::logic_error>([&] { Kcca().predict(x); }, "call fit(X, Y) first");
}

TEST(Kcca, ANumericalFailureIsADistinctErrorAndKeepsThePreviousFit) {
  std::mt19937 rng(10);
  const RowMatrixXd x = normal(20, 3, rng), y = normal(20, 3, rng);
  KccaOptions o;
  o.kernel.type = KernelType::kPolynomial;
  o.kernel.degree = 8;
  Kcca kcca(o);
  kcca.fit(x, y);
  const Eigen::VectorXd before = kcca.correlations();
  // Finite input whose polynomial kernel overflows: (1e60^2)^8 = inf.
  const RowMatrixXd huge = x * 1e60;
  expect_error<pi2kcca::NumericalError>([&] { kcca.fit(huge, y); }, "non-finite");
  EXPECT_THROW(kcca.fit(huge, y), std::runtime_error);  // NumericalError is a runtime_error
  EXPECT_TRUE(kcca.is_fitted());
  EXPECT_EQ(kcca.correlations(), before);
  EXPECT_EQ(kcca.x_train(), x);
}

// Near-duplicate samples, as when the exploration has collapsed or one roll-out was kept
// several times, end in a fit with finite correlations in [0, 1] and finite predictions, or in
// a NumericalError; never in NaN, another exception or a crash.
TEST(Kcca, NearDuplicateSamplesGiveAFitOrANumericalError) {
  std::mt19937 rng(11);
  int fits = 0, numerical_errors = 0, identical = 0;
  for (KernelType type : {KernelType::kLinear, KernelType::kRbf, KernelType::kPolynomial}) {
    for (double spread : {0.0, 1e-300, 1e-15, 1e-8}) {
      for (bool half : {false, true}) {
        // All rows near one sample, or rows 10..19 near copies of rows 0..9.
        RowMatrixXd x(20, 3);
        const RowMatrixXd distinct = normal(half ? 10 : 1, 3, rng);
        for (int i = 0; i < 20; ++i) x.row(i) = distinct.row(i % distinct.rows());
        x += spread * normal(20, 3, rng);
        const RowMatrixXd y = x.array().tanh().matrix() + spread * normal(20, 3, rng);
        Kcca kcca(options(type, 0.1));
        try {
          kcca.fit(x, y);
          ++fits;
          const Eigen::VectorXd& c = kcca.correlations();
          EXPECT_TRUE(c.allFinite()) << spread;
          EXPECT_GE(c.minCoeff(), -1e-9) << spread;
          EXPECT_LE(c.maxCoeff(), 1.0 + 1e-9) << spread;
          EXPECT_TRUE(kcca.predict(x).allFinite()) << spread;
        } catch (const pi2kcca::NumericalError&) {
          ++numerical_errors;
        } catch (const std::invalid_argument& e) {  // only for rows that are exactly equal
          ++identical;
          const bool all_equal = (x.rowwise() - x.row(0)).cwiseAbs().maxCoeff() == 0.0;
          EXPECT_TRUE(all_equal) << spread << ": " << e.what();
          EXPECT_NE(std::string(e.what()).find("identical"), std::string::npos) << e.what();
        }
      }
    }
  }
  // Near-duplicates fit; rows equal in double precision are refused as such.
  EXPECT_GT(fits, 0);
  EXPECT_GT(identical, 0);
  EXPECT_EQ(fits + numerical_errors + identical, 3 * 4 * 2);
}

// The outer loop on collapsed exploration (all samples equal to the mean in double precision)
// falls back to independent exploration instead of failing the run.
TEST(KccaOuterLoop, CollapsedExplorationFallsBackInsteadOfFailing) {
  const pi2kcca::TimeGrid grid(2.0, 0.01);
  Eigen::VectorXd start = Eigen::VectorXd::Zero(2), goal(2), via(2);
  goal << 1.0, 0.5;
  via << 0.2, 0.6;
  const pi2kcca::Dmp dmp = pi2kcca::fit_dmp(pi2kcca::minimum_jerk(start, goal, grid));
  const pi2kcca::ViaPointCost cost(grid, goal, {{0.8, via}});
  for (auto algorithm : {pi2kcca::Algorithm::kPi2Kcca, pi2kcca::Algorithm::kPi2CmaKcca}) {
    pi2kcca::OptimizerConfig c;
    c.algorithm = algorithm;
    c.exploration = 1e-200;  // eps ~ 1e-100: mean + eps == mean
    pi2kcca::Optimizer o(dmp, cost, c);
    for (int i = 0; i < 30; ++i) ASSERT_NO_THROW(o.step()) << i;
    EXPECT_TRUE(o.mean().allFinite());
  }
}

// A 1,000,000-step task's 40,000 time-indexed samples would need ~100 GB per KCCA fit (and
// PI^2-CMA-KCCA did not finish one iteration in 120 s): refused when the optimiser is made,
// naming the samples and the remedy. A stride that leaves few samples is accepted.
TEST(KccaOuterLoop, FitsTooLargeForMemoryAreRefusedUpFront) {
  pi2kcca::OuterLoopSettings settings;
  settings.samples = pi2kcca::KccaSamples::kTimeIndexed;
  try {
    pi2kcca::KccaOuterLoop loop(3, 10, 10, 1000000, settings);
    ADD_FAILURE() << "a KCCA fit on 40000 samples was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("a KCCA fit on 40000 samples (every 25th of 1000000 steps"),
              std::string::npos) << what;
    EXPECT_NE(what.find("a larger kcca_time_stride gives fewer) needs 102 GB of buffers"),
              std::string::npos) << what;
  }
  settings.time_stride = 25000;  // 40 samples
  pi2kcca::KccaOuterLoop fine(3, 10, 10, 1000000, settings);
}

// More components than a fit's samples can support would make every fit fail and the run
// explore independently throughout, with only a note per iteration: refused up front, naming
// the most each sample source allows. N = 201 steps, K_e = 10 elites.
TEST(KccaOuterLoop, ComponentsBeyondTheSampleSetsAreRefused) {
  const pi2kcca::TimeGrid grid(2.0, 0.01);
  Eigen::VectorXd start = Eigen::VectorXd::Zero(2), goal(2);
  goal << 1.0, 0.5;
  const pi2kcca::Dmp dmp = pi2kcca::fit_dmp(pi2kcca::minimum_jerk(start, goal, grid));
  const pi2kcca::ViaPointCost cost(grid, goal, {});
  ASSERT_EQ(cost.n_steps(), 201);
  struct Case { pi2kcca::KccaSamples samples; int most; const char* source; };
  // time_indexed: steps 0, 25, ..., 200 (9 rows); elites: the best 3 of 10 (kcca best);
  // buffer: 10 iterations x 3.
  for (const Case& c : {Case{pi2kcca::KccaSamples::kTimeIndexed, 9, "every 25th of 201 steps"},
                        Case{pi2kcca::KccaSamples::kElites, 3, "3 elites"},
                        Case{pi2kcca::KccaSamples::kBuffer, 30, "10 iterations x 3 elites"}}) {
    pi2kcca::OptimizerConfig config;
    config.algorithm = pi2kcca::Algorithm::kPi2Kcca;
    config.kcca.samples = c.samples;
    config.kcca.kcca.n_components = c.most - 1;  // the largest that can be fitted
    pi2kcca::Optimizer fits(dmp, cost, config);
    for (int i = 0; i < 5; ++i) fits.step();
    config.kcca.kcca.n_components = c.most;
    try {
      pi2kcca::Optimizer refused(dmp, cost, config);
      ADD_FAILURE() << c.source << ": kcca_components = " << c.most << " was accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("kcca_components = " + std::to_string(c.most)), std::string::npos)
          << what;
      EXPECT_NE(what.find(c.source), std::string::npos) << what;
      EXPECT_NE(what.find("use at most " + std::to_string(c.most - 1)), std::string::npos)
          << what;
    }
  }
}
