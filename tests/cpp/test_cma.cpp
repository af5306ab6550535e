// The eigenvalue ceiling of PI^2-CMA with many basis functions (K_e < M, issue 28): Eq. (7)'s
// covariance capped through its low-rank factor, the O(M^2) decision of whether the blend
// binds, and the optimiser's use of both (docs/algorithms.md, "Many basis functions").

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::Algorithm;
using pi2kcca::CovarianceSamples;
using pi2kcca::CovarianceUpdate;
using pi2kcca::Optimizer;
using pi2kcca::OptimizerConfig;
using pi2kcca::RowMatrixXd;

namespace {

constexpr int kM = 30, kN = 40, kD = 2, kK = 12;

RowMatrixXd random_basis(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  RowMatrixXd basis(kN, kM);
  for (int i = 0; i < basis.size(); ++i) basis.data()[i] = std::abs(normal(rng));
  return basis;
}

double largest_eigenvalue(const Eigen::MatrixXd& m) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .maxCoeff();
}

// An ask/tell run on a quadratic task: each roll-out's total is its squared distance from a
// fixed target (the costs are computed before tell(), which is what the tests watch).
struct QuadraticRun {
  Optimizer optimizer;
  Eigen::MatrixXd target;
  RowMatrixXd totals;  // tell()'s layout: a column-major matrix would be copied (allocated)
  QuadraticRun(const RowMatrixXd& basis, const OptimizerConfig& config)
      : optimizer(Eigen::MatrixXd::Zero(kD, kM), basis, config),
        target(Eigen::MatrixXd::Constant(kM, kD, 30.0)), totals(kK, 1) {}
  void ask() {
    const Eigen::MatrixXd& samples = optimizer.ask();  // M x (K D)
    for (int k = 0; k < kK; ++k)
      totals(k, 0) = (samples.middleCols(k * kD, kD) - target).squaredNorm();
  }
  void tell() { optimizer.tell(totals); }
};

OptimizerConfig wide_config(double ceiling) {
  OptimizerConfig c;
  c.algorithm = Algorithm::kPi2Cma;
  c.n_rollouts = kK;
  c.n_elites = 6;  // K_e < M: the low-rank path
  c.exploration = 2.0;
  c.covariance_ceiling = ceiling;
  c.seed = 4;
  // The paper's Eq. (4) for every mean: the roll-outs are told without J of the mean.
  c.mean_acceptance = pi2kcca::MeanAcceptance::kAlways;
  return c;
}

}  // namespace

// cap_last() is V min(max(L, floor), cap) V^T of Eq. (7)'s matrix, from an independent full
// eigendecomposition of the full-rank path's result; bit for bit compute()'s where the cap is
// above every eigenvalue; and refused off the low-rank path.
TEST(Cma, CapLastMatchesTheEigendecompositionClamp) {
  std::mt19937_64 rng(21);
  const RowMatrixXd basis = random_basis(rng);
  std::normal_distribution<double> normal;
  for (int elites : {1, 5, 9}) {
    OptimizerConfig c = wide_config(std::numeric_limits<double>::infinity());
    c.n_elites = elites;
    Optimizer o(Eigen::MatrixXd::Zero(kD, kM), basis, c);
    o.ask();
    RowMatrixXd costs(kK, kN);
    for (int i = 0; i < costs.size(); ++i) costs.data()[i] = std::abs(normal(rng));
    o.tell(costs);
    CovarianceUpdate low_rank(kM, kN, elites), full_rank(kM, kN);
    int binding = 0;
    for (int d = 0; d < kD; ++d) {
      const double floor = 1e-3;
      Eigen::MatrixXd uncapped(kM, kM), reference(kM, kM);
      full_rank.compute(o.last_update(), o.exploration(), false, d, floor,
                        CovarianceSamples::kExploration, reference);
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> spectrum(reference);
      const double top = spectrum.eigenvalues().maxCoeff();
      Eigen::MatrixXd placeholder = Eigen::MatrixXd::Constant(kM, kM, 7.0);
      EXPECT_FALSE(full_rank.cap_last(top, placeholder));  // no low-rank factor
      EXPECT_EQ(placeholder, Eigen::MatrixXd::Constant(kM, kM, 7.0));
      for (double cap : {2.0 * top, 0.5 * top, 0.01 * top, 2.0 * floor}) {
        low_rank.compute(o.last_update(), o.exploration(), false, d, floor,
                         CovarianceSamples::kExploration, uncapped);
        Eigen::MatrixXd capped(kM, kM);
        ASSERT_TRUE(low_rank.cap_last(cap, capped));
        const Eigen::MatrixXd expected =
            spectrum.eigenvectors() *
            spectrum.eigenvalues().cwiseMax(floor).cwiseMin(cap).asDiagonal() *
            spectrum.eigenvectors().transpose();
        EXPECT_LT((capped - expected).norm(), 1e-12 * reference.norm()) << elites << " " << cap;
        EXPECT_EQ(capped, capped.transpose());
        if (cap >= top) {
          EXPECT_EQ(capped, uncapped);  // the cap does not bind: compute()'s bits
        } else {
          ++binding;
          EXPECT_LE(largest_eigenvalue(capped), cap * (1.0 + 1e-12));
        }
      }
    }
    EXPECT_GT(binding, 0);
  }
}

// blend_exceeds() gives exceeds()'s answer (the Cholesky test that decided it before), and
// that answer is the eigenvalues', on blends around, below and above the ceiling.
TEST(Cma, BlendExceedsAgreesWithTheCholeskyTest) {
  std::mt19937_64 rng(8);
  const RowMatrixXd basis = random_basis(rng);
  QuadraticRun run(basis, wide_config(std::numeric_limits<double>::infinity()));
  run.ask();
  run.tell();
  run.ask();
  run.tell();
  CovarianceUpdate update(kM, kN, 6), check(kM, kN);
  Eigen::MatrixXd sigma_new(kM, kM), blend(kM, kM);
  int above = 0, below = 0;
  for (int d = 0; d < kD; ++d) {
    update.compute(run.optimizer.last_update(), run.optimizer.exploration(), false, d, 2e-3,
                   CovarianceSamples::kExploration, sigma_new);
    const Eigen::MatrixXd& sigma = run.optimizer.covariance(d);
    const double top_sigma = largest_eigenvalue(sigma);
    for (double scale : {1.0, 2.0}) {
      blend = 0.9 * sigma + 0.1 * sigma_new / scale;
      const double top = largest_eigenvalue(blend);
      for (double ceiling : {0.3 * top, 0.99 * top, 1.01 * top, 3.0 * top}) {
        const bool within = top_sigma <= ceiling;
        const bool got = update.blend_exceeds(blend, ceiling, scale, within);
        EXPECT_EQ(got, check.exceeds(blend, ceiling)) << d << " " << scale << " " << ceiling;
        EXPECT_EQ(got, top > ceiling) << d << " " << scale << " " << ceiling;
        (got ? above : below) += 1;
      }
    }
  }
  EXPECT_GT(above, 0);
  EXPECT_GT(below, 0);
}

// The optimiser with K_e < M: bit for bit the run without a ceiling until the blend first has
// an eigenvalue above it; then Eq. (7)'s covariance capped at the ceiling and blended, with no
// eigenvalue above the ceiling or below the floor afterwards. (Not allocation-free: at K_e < M
// the floor's K_e x K_e eigendecomposition, floored_low_rank, allocates Eigen's tridiagonal
// workspace; the sanitized build's EIGEN_RUNTIME_NO_MALLOC caught it; docs/hardening.md.)
TEST(Cma, TheCeilingBindsThroughTheCappedUpdateOnly) {
  std::mt19937_64 rng(3);
  const RowMatrixXd basis = random_basis(rng);
  const double inf = std::numeric_limits<double>::infinity();
  // The uncapped run: the largest eigenvalues of its (blended) covariances.
  QuadraticRun free_run(basis, wide_config(inf));
  std::vector<std::vector<Eigen::MatrixXd>> free_covariances;
  std::vector<double> largest;  // per iteration, over the joints
  const int iterations = 60;
  for (int t = 0; t < iterations; ++t) {
    free_run.ask();
    free_run.tell();
    free_covariances.push_back(
        {free_run.optimizer.covariance(0), free_run.optimizer.covariance(1)});
    largest.push_back(std::max(largest_eigenvalue(free_covariances.back()[0]),
                               largest_eigenvalue(free_covariances.back()[1])));
  }
  // A ceiling between the largest eigenvalue of iterations 0 to first - 1 and iteration
  // first's, for the first new record at or after iteration 5.
  int first = -1;
  double record = largest[0];
  for (int t = 1; t < iterations && first < 0; ++t) {
    if (t >= 5 && largest[t] > record * (1.0 + 1e-6)) first = t;
    record = std::max(record, largest[t]);
  }
  ASSERT_GT(first, 0) << "the uncapped run's largest eigenvalue never grew after iteration 5";
  const double early = *std::max_element(largest.begin(), largest.begin() + first);
  const double ceiling = 0.5 * (early + largest[first]), exploration = 2.0;
  QuadraticRun run(basis, wide_config(ceiling / exploration));
  CovarianceUpdate reference(kM, kN);
  Eigen::MatrixXd sigma_new(kM, kM);
  for (int t = 0; t < iterations; ++t) {
    run.ask();
    std::vector<Eigen::MatrixXd> before{run.optimizer.covariance(0), run.optimizer.covariance(1)};
    run.tell();
    for (int d = 0; d < kD; ++d) {
      const Eigen::MatrixXd& sigma = run.optimizer.covariance(d);
      if (t < first) {
        ASSERT_EQ(sigma, free_covariances[t][d]) << t << " " << d;
        continue;
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> spectrum(sigma);
      EXPECT_LE(spectrum.eigenvalues().maxCoeff(), ceiling * (1.0 + 1e-9)) << t << " " << d;
      EXPECT_GE(spectrum.eigenvalues().minCoeff(), 1e-4 * exploration * (1.0 - 1e-9));
      if (t != first) continue;
      // The first binding: (1 - c) Sigma + c Sigma_new where it binds, Sigma_new's eigenvalues
      // clamped to [floor, ceiling] by an independent eigendecomposition; the blend elsewhere.
      reference.compute(run.optimizer.last_update(), run.optimizer.exploration(), false, d,
                        1e-4 * exploration, CovarianceSamples::kExploration, sigma_new);
      const Eigen::MatrixXd blend = 0.9 * before[d] + 0.1 * sigma_new;
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> parts(sigma_new);
      const Eigen::MatrixXd capped =
          parts.eigenvectors() *
          parts.eigenvalues().cwiseMax(1e-4 * exploration).cwiseMin(ceiling).asDiagonal() *
          parts.eigenvectors().transpose();
      const bool binds = largest_eigenvalue(blend) > ceiling;
      const Eigen::MatrixXd expected = binds ? Eigen::MatrixXd(0.9 * before[d] + 0.1 * capped)
                                             : blend;
      EXPECT_LT((sigma - expected).norm(), 1e-12 * expected.norm()) << d;
      if (binds) EXPECT_NE(sigma, free_covariances[t][d]);
    }
  }
}

// With step-size control (exploration from s Sigma, s != 1) and per-joint credit, the capped
// update keeps every eigenvalue in [floor, ceiling] too: the cap is applied in Eq. (7)'s
// units (s ceiling) before the division by s: a cap at the ceiling itself, with s < 1, would
// leave eigenvalues up to ceiling / s.
TEST(Cma, TheCappedUpdateKeepsTheBoundsWithAStepSizeAndPerJointCredit) {
  std::mt19937_64 rng(9);
  const RowMatrixXd basis = random_basis(rng);
  for (double decay : {0.97, 1.0}) {
    for (bool per_joint : {false, true}) {
      OptimizerConfig c = wide_config(1.5);
      c.step_size_control = pi2kcca::StepSizeControl::kAnneal;
      c.step_size_decay = decay;
      c.credit = per_joint ? pi2kcca::Credit::kPerJoint : pi2kcca::Credit::kShared;
      QuadraticRun run(basis, c);
      double highest = 0.0;
      for (int t = 0; t < 40; ++t) {
        run.ask();
        if (per_joint) {
          // Each joint's own squared distance (the sum is the shared total).
          const Eigen::MatrixXd& samples = run.optimizer.ask();
          RowMatrixXd joint_totals(kK, kD);
          for (int k = 0; k < kK; ++k)
            for (int d = 0; d < kD; ++d)
              joint_totals(k, d) = (samples.col(k * kD + d) - run.target.col(d)).squaredNorm();
          run.optimizer.tell_per_joint(joint_totals);
        } else {
          run.tell();
        }
        for (int d = 0; d < kD; ++d) {
          const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> spectrum(
              run.optimizer.covariance(d), Eigen::EigenvaluesOnly);
          EXPECT_LE(spectrum.eigenvalues().maxCoeff(), 1.5 * 2.0 * (1.0 + 1e-9)) << t;
          EXPECT_GE(spectrum.eigenvalues().minCoeff(), 1e-4 * 2.0 * (1.0 - 1e-9)) << t;
          highest = std::max(highest, spectrum.eigenvalues().maxCoeff());
        }
      }
      EXPECT_GT(highest, 0.9 * 1.5 * 2.0) << "the ceiling was not reached: " << decay;
    }
  }
}
