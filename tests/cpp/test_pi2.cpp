// Tests of PI^2 (Eqs. (3)-(5)) and PI^2-CMA (Eqs. (6)-(7)): a tiny case against a literal
// evaluation of the equations written here, learning on via-point problems, determinism and
// bad input.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pi2kcca/common/exp_kernel.hpp"
#include "pi2kcca/pi2kcca.hpp"
#include "optimizer_fixtures.hpp"

using pi2kcca::Algorithm;
using pi2kcca::MeanAcceptance;
using pi2kcca::Optimizer;
using pi2kcca::OptimizerConfig;
using pi2kcca::RowMatrixXd;

namespace {

using pi2kcca::testing::tiny_basis;
using pi2kcca::testing::tiny_config;

// Eqs. (3)-(7) evaluated literally: explicit projection matrices, explicit sums.
struct Reference {
  RowMatrixXd probabilities;  // K x N
  Eigen::VectorXd correction;  // M
  Eigen::MatrixXd covariance;  // M x M
};

Reference literal_update(const RowMatrixXd& basis, const RowMatrixXd& costs,
                         const std::vector<Eigen::VectorXd>& eps, double h) {
  const int K = 3, N = 4, M = 2;
  Reference r;
  RowMatrixXd S = RowMatrixXd::Zero(K, N);
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < N; ++i)
      for (int j = i; j < N; ++j) S(k, i) += costs(k, j);
  r.probabilities.resize(K, N);
  for (int i = 0; i < N; ++i) {
    const double lo = S.col(i).minCoeff(), hi = S.col(i).maxCoeff();
    double total = 0;
    for (int k = 0; k < K; ++k) total += std::exp(-h * (S(k, i) - lo) / (hi - lo));
    for (int k = 0; k < K; ++k) r.probabilities(k, i) = std::exp(-h * (S(k, i) - lo) / (hi - lo)) / total;
  }
  std::vector<Eigen::VectorXd> per_step(N, Eigen::VectorXd::Zero(M));
  for (int i = 0; i < N; ++i) {
    const Eigen::VectorXd b = basis.row(i).transpose();
    const Eigen::MatrixXd projection = b * b.transpose() / b.dot(b);
    for (int k = 0; k < K; ++k) per_step[i] += r.probabilities(k, i) * projection * eps[k];
  }
  r.correction = Eigen::VectorXd::Zero(M);
  for (int m = 0; m < M; ++m) {
    double numerator = 0, denominator = 0;
    for (int i = 0; i < N; ++i) {
      const double activation = basis(i, m) / basis.row(i).sum();
      numerator += (N - i) * activation * per_step[i][m];
      denominator += (N - i) * activation;
    }
    r.correction[m] = numerator / denominator;
  }
  r.covariance = Eigen::MatrixXd::Zero(M, M);
  double weights = 0;
  for (int i = 0; i < N; ++i) {
    Eigen::MatrixXd at_step = Eigen::MatrixXd::Zero(M, M);
    for (int k = 0; k < K; ++k) at_step += r.probabilities(k, i) * eps[k] * eps[k].transpose();
    r.covariance += (N - i) * at_step;
    weights += N - i;
  }
  r.covariance /= weights;
  return r;
}

}  // namespace

TEST(Pi2, TinyCaseMatchesTheEquationsEvaluatedLiterally) {
  RowMatrixXd costs(3, 4);
  costs << 1.0, 2.0, 0.5, 3.0, 0.2, 1.0, 2.5, 1.0, 3.0, 0.1, 0.2, 0.4;
  Eigen::MatrixXd w0(1, 2);
  w0 << 0.3, -0.7;
  Optimizer o(w0, tiny_basis(), tiny_config(Algorithm::kPi2Cma));
  const Eigen::MatrixXd samples = o.ask();
  std::vector<Eigen::VectorXd> eps;
  for (int k = 0; k < 3; ++k) eps.push_back(samples.col(k) - w0.row(0).transpose());
  o.tell(costs);
  const Reference r = literal_update(tiny_basis(), costs, eps, 10.0);
  // With K_e = K the elites are all roll-outs, best (lowest total cost) first.
  for (int e = 0; e < 3; ++e)
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(o.last_update().probabilities()(e, i),
                  r.probabilities(o.last_update().elites()[e], i), 1e-12);
  EXPECT_NEAR((o.mean().row(0).transpose() - (w0.row(0).transpose() + r.correction)).norm(), 0.0,
              1e-12);
  EXPECT_NEAR((o.covariance(0) - r.covariance).norm(), 0.0, 1e-12);
  // PI^2 takes the same mean step and keeps its covariance.
  Optimizer plain(w0, tiny_basis(), tiny_config(Algorithm::kPi2));
  plain.ask();
  plain.tell(costs);
  EXPECT_NEAR((plain.mean() - o.mean()).norm(), 0.0, 1e-15);
  EXPECT_EQ((plain.covariance(0) - 0.5 * Eigen::MatrixXd::Identity(2, 2)).norm(), 0.0);
}

TEST(Pi2, ElitesAreTheLowestTotalCosts) {
  OptimizerConfig c = tiny_config(Algorithm::kPi2);
  c.n_rollouts = 5;
  c.n_elites = 2;
  Eigen::MatrixXd w0 = Eigen::MatrixXd::Zero(1, 2);
  Optimizer o(w0, tiny_basis(), c);
  o.ask();
  RowMatrixXd totals(5, 1);
  totals << 5.0, 1.0, 4.0, 0.5, 3.0;
  o.tell(totals);
  EXPECT_EQ(o.last_update().elites(), (std::vector<int>{3, 1}));
  // With totals only, every step sees the total: the probabilities are the same at every step.
  for (int i = 1; i < 4; ++i)
    EXPECT_NEAR((o.last_update().probabilities().col(i) - o.last_update().probabilities().col(0))
                    .norm(), 0.0, 1e-15);
}

TEST(Pi2, HugeCostsDoNotOverflowTheSoftmax) {
  for (bool normalise : {true, false}) {
    OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
    c.softmax.normalise = normalise;
    c.softmax.lambda = 1e9;
    Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
    o.ask();
    RowMatrixXd costs(3, 4);
    costs << 1e12, 3e12, 2e13, 1e14, 5e12, 1e12, 1e13, 2e14, 2e12, 2e12, 3e13, 1e14;
    o.tell(costs);
    EXPECT_TRUE(o.last_update().probabilities().allFinite());
    EXPECT_NEAR(o.last_update().probabilities().colwise().sum().maxCoeff(), 1.0, 1e-12);
    EXPECT_TRUE(o.mean().allFinite());
  }
}

// Costs from the paper's scale (1e8 - 1e14) up to the limit of a double keep the softmax finite;
// costs whose sums overflow a double are an error that says so and leaves the optimiser alone.
TEST(Pi2, CostsUpToTheLimitOfADoubleAndBeyond) {
  RowMatrixXd costs(3, 4);
  costs << 1, 3, 20, 100, 5, 1, 10, 200, 2, 2, 30, 100;  // row sums up to 216
  for (bool normalise : {true, false}) {
    for (double scale : {1e12, 1e50, 1e200, 1e305}) {
      OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
      c.softmax.normalise = normalise;
      Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
      o.ask();
      o.tell(costs * scale);
      const RowMatrixXd& p = o.last_update().probabilities();
      EXPECT_TRUE(p.allFinite()) << scale;
      EXPECT_NEAR((p.colwise().sum().array() - 1.0).abs().maxCoeff(), 0.0, 1e-12) << scale;
      EXPECT_TRUE(o.mean().allFinite()) << scale;
      EXPECT_TRUE(o.covariance(0).allFinite()) << scale;
    }
  }
  // Costs-to-go within 1e-307 of each other: h / range overflows, the probabilities do not.
  for (double tiny : {5e-324, 2.2e-308, 1e-300}) {
    Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), tiny_config(Algorithm::kPi2Cma));
    o.ask();
    o.tell(costs * tiny);
    const RowMatrixXd& p = o.last_update().probabilities();
    EXPECT_TRUE(p.allFinite()) << tiny;
    EXPECT_NEAR((p.colwise().sum().array() - 1.0).abs().maxCoeff(), 0.0, 1e-12) << tiny;
  }
  Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), tiny_config(Algorithm::kPi2Cma));
  o.ask();
  const Eigen::MatrixXd mean = o.mean(), covariance = o.covariance(0);
  try {
    o.tell(RowMatrixXd::Constant(3, 4, 1e308));  // finite, but 4e308 per roll-out
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("overflow"), std::string::npos) << e.what();
  }
  EXPECT_EQ(o.mean(), mean);
  EXPECT_EQ(o.covariance(0), covariance);
  EXPECT_TRUE(o.history().empty());
  o.tell(costs);  // the ask still stands
  EXPECT_EQ(o.history().size(), 1u);
}

// The softmax's exp() against the standard library's, over the whole range it is used on:
// within 2 ulp, exactly 1 at 0 and 0 where exp(x) is below the smallest normal double.
TEST(Pi2, SoftmaxExpMatchesStdExp) {
  EXPECT_EQ(pi2kcca::exp_nonpositive(0.0), 1.0);
  EXPECT_EQ(pi2kcca::exp_nonpositive(-0.0), 1.0);
  EXPECT_EQ(pi2kcca::exp_nonpositive(-708.5), 0.0);
  EXPECT_EQ(pi2kcca::exp_nonpositive(-1e300), 0.0);
  EXPECT_EQ(pi2kcca::exp_nonpositive(-std::numeric_limits<double>::max()), 0.0);
  EXPECT_TRUE(std::isnan(pi2kcca::exp_nonpositive(std::nan(""))));
  EXPECT_TRUE(std::isnan(pi2kcca::exp_nonpositive(-std::nan(""))));
  double worst_ulp = 0.0;
  for (int i = 0; i <= 200000; ++i) {
    // Dense near 0, where the softmax's exponents mostly are, and across [-708, 0].
    for (const double x : {-708.0 * i / 200000.0, -10.0 * i / 200000.0, -1e-6 * i}) {
      const double expected = std::exp(x);
      const double ulp = std::nextafter(expected, 2.0) - expected;
      worst_ulp = std::max(worst_ulp, std::abs(pi2kcca::exp_nonpositive(x) - expected) / ulp);
    }
  }
  EXPECT_LE(worst_ulp, 2.0);
}

TEST(Checks, AllFiniteFindsEveryNonFiniteEntryAtEveryPosition) {
  // Every length around the vector width, a bad value at every position, in a buffer whose
  // neighbours are bad too (so that reading past either end would be seen).
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()}) {
    for (int n = 0; n <= 13; ++n) {
      std::vector<double> buffer(n + 2, bad);
      for (int i = 1; i <= n; ++i) buffer[i] = (i % 2 ? 1.0 : -1.0) * 1e308;  // huge, finite
      EXPECT_TRUE(pi2kcca::all_finite(buffer.data() + 1, n)) << n;
      for (int i = 1; i <= n; ++i) {
        const double kept = buffer[i];
        buffer[i] = bad;
        EXPECT_FALSE(pi2kcca::all_finite(buffer.data() + 1, n)) << n << " " << i;
        buffer[i] = kept;
      }
    }
  }
  // require_finite takes the same pass for contiguous storage, and still names the entry.
  pi2kcca::RowMatrixXd costs = pi2kcca::RowMatrixXd::Ones(3, 5);
  costs(2, 1) = std::numeric_limits<double>::infinity();
  try {
    pi2kcca::require_finite(costs, "costs");
    FAIL() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("entry (2, 1) is inf"), std::string::npos)
        << error.what();
  }
  EXPECT_THROW(pi2kcca::require_finite(costs.leftCols(2), "costs"), std::invalid_argument);
  EXPECT_NO_THROW(pi2kcca::require_finite(costs.leftCols(1), "costs"));
}

// With fewer elites than basis functions (K_e < M), Sigma_new has rank <= K_e and its floored
// form comes from the low-rank factor, O(M^2 K_e), instead of an M x M eigendecomposition:
// the same matrix, exactly symmetric, whichever eigenvalues the floor lifts.
TEST(Cma, LowRankFlooringMatchesTheFullEigendecomposition) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  const int M = 30, N = 40, D = 2;
  RowMatrixXd basis(N, M);
  for (int i = 0; i < basis.size(); ++i) basis.data()[i] = std::abs(normal(rng));
  for (int elites : {1, 5, 12}) {
    OptimizerConfig c;
    c.algorithm = Algorithm::kPi2Cma;
    c.n_rollouts = 12;
    c.n_elites = elites;
    c.exploration = 2.0;
    c.mean_acceptance = MeanAcceptance::kAlways;  // tell() without J of the mean
    Optimizer o(Eigen::MatrixXd::Zero(D, M), basis, c);
    o.ask();
    RowMatrixXd costs(c.n_rollouts, N);
    for (int i = 0; i < costs.size(); ++i) costs.data()[i] = std::abs(normal(rng));
    o.tell(costs);
    for (double floor : {1e-6, 0.5, 3.0}) {  // none, some or all of the K_e lifted
      for (int d = 0; d < D; ++d) {
        Eigen::MatrixXd low(M, M), full(M, M);
        pi2kcca::CovarianceUpdate(M, N, elites)
            .compute(o.last_update(), o.exploration(), false, d, floor,
                     pi2kcca::CovarianceSamples::kExploration, low);
        pi2kcca::CovarianceUpdate(M, N).compute(o.last_update(), o.exploration(), false, d,
                                                floor, pi2kcca::CovarianceSamples::kExploration,
                                                full);
        EXPECT_LT((low - full).norm(), 1e-12 * full.norm()) << elites << " " << floor;
        EXPECT_EQ(low, low.transpose());
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> spectrum(low);
        EXPECT_GT(spectrum.eigenvalues().minCoeff(), floor - 1e-12 * full.norm());
      }
    }
  }
}

TEST(Cma, LimitEigenvaluesMatchesAnIndependentClamp) {
  // Random symmetric matrices whose spectra straddle, sit inside or sit outside [floor,
  // ceiling]; the result must be V clamp(L) V^T from Eigen's solver, in every shortcut.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  const int M = 10;
  pi2kcca::CovarianceUpdate update(M, 4);
  int changed = 0, unchanged = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Eigen::MatrixXd q(M, M);
    for (int i = 0; i < q.size(); ++i) q.data()[i] = normal(rng);
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(q);
    const Eigen::MatrixXd v = qr.householderQ();
    Eigen::VectorXd spectrum(M);
    for (int i = 0; i < M; ++i) spectrum[i] = std::pow(10.0, -3.0 + 5.0 * (trial % 7) / 6.0 *
                                                                  (0.5 + normal(rng) * 0.2));
    const Eigen::MatrixXd sigma = v * spectrum.asDiagonal() * v.transpose();
    const double floor = 1e-2, ceiling = trial % 3 == 0
                                             ? std::numeric_limits<double>::infinity()
                                             : 10.0;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> reference(sigma);
    const Eigen::MatrixXd expected =
        reference.eigenvectors() *
        reference.eigenvalues().cwiseMax(floor).cwiseMin(ceiling).asDiagonal() *
        reference.eigenvectors().transpose();
    const bool floor_holds = spectrum.minCoeff() >= floor;
    for (auto known : {pi2kcca::CovarianceUpdate::kNothing, pi2kcca::CovarianceUpdate::kFloorHolds}) {
      if (known == pi2kcca::CovarianceUpdate::kFloorHolds && !floor_holds) continue;
      Eigen::MatrixXd limited = sigma;
      update.limit_eigenvalues(limited, floor, ceiling, known);
      EXPECT_LT((limited - expected).norm(), 1e-12 * expected.norm()) << trial;
      if (limited == sigma) {
        ++unchanged;  // left exactly as it was: the shortcut
      } else {
        ++changed;
        EXPECT_EQ(limited, limited.transpose()) << trial;  // symmetrised when changed
      }
    }
  }
  EXPECT_GT(changed, 50);  // both kinds were exercised
  EXPECT_GT(unchanged, 50);
}

using pi2kcca::testing::one_joint;
using pi2kcca::testing::Problem;
using pi2kcca::testing::scara_like;

TEST(Pi2, BothAlgorithmsLearnViaPointTasks) {
  for (const auto& make : {one_joint, scara_like}) {
    const Problem p = make();
    for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma}) {
      for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
        OptimizerConfig c;
        c.algorithm = a;
        c.exploration = p.dmp.n_dofs() == 1 ? 100.0 : 300.0;
        c.seed = seed;
        Optimizer o(p.dmp, p.cost, c);
        for (int i = 0; i < 80; ++i) o.step();
        const double before = o.history().front().noise_free_cost;
        const double after = o.evaluate_mean();
        // Bound: more than 90% of the initial noise-free cost removed in 80 iterations.
        EXPECT_LT(after, 0.1 * before) << pi2kcca::algorithm_name(a) << " seed " << seed
                                       << " D = " << p.dmp.n_dofs();
      }
    }
  }
}

TEST(Pi2, CmaShrinksExplorationWhereTheCostIsSensitive) {
  // One joint, a via point at 1.8 s of 5 s: the first basis functions shape the movement up to
  // the via point, the last ones act where the phase x (and so the forcing term) is small.
  // PI^2-CMA turns exploration down along the first relative to the last, starting from an
  // isotropic covariance, and keeps it symmetric positive definite.
  const Problem p = one_joint();
  for (std::uint64_t seed : {0u, 1u, 2u}) {
    OptimizerConfig c;
    c.exploration = 100.0;
    c.seed = seed;
    // The paper's PI^2-CMA (Eq. (4) for every mean). With the elitist default the mean stays
    // at the best evaluated one and the first functions' variance shrinks less within 160
    // iterations (85 against 45 of the last ones' for seed 0).
    c.mean_acceptance = MeanAcceptance::kAlways;
    Optimizer o(p.dmp, p.cost, c);
    for (int i = 0; i < 160; ++i) o.step();
    const Eigen::MatrixXd& sigma = o.covariance(0);
    const double early = sigma.diagonal().head(3).mean(), late = sigma.diagonal().tail(3).mean();
    EXPECT_LT(early, 0.6 * late) << "seed " << seed;
    EXPECT_LT(early, 0.5 * 100.0) << "seed " << seed;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(sigma);
    EXPECT_GT(eigen.eigenvalues().minCoeff(), 0.0);
    EXPECT_EQ((sigma - sigma.transpose()).norm(), 0.0);
  }
}

TEST(Pi2, SameSeedSameHistoryOtherSeedOtherHistory) {
  const Problem p = scara_like();
  auto run = [&](std::uint64_t seed, bool time_varying) {
    OptimizerConfig c;
    c.exploration = 300.0;
    c.seed = seed;
    c.time_varying_noise = time_varying;
    Optimizer o(p.dmp, p.cost, c);
    for (int i = 0; i < 10; ++i) o.step();
    std::vector<double> h;
    for (const auto& r : o.history()) h.push_back(r.noise_free_cost);
    return h;
  };
  EXPECT_EQ(run(7, false), run(7, false));
  EXPECT_NE(run(7, false), run(8, false));
  EXPECT_EQ(run(7, true), run(7, true));
  EXPECT_NE(run(7, true), run(7, false));
}

// Eigen's guard asserts only in builds with assertions (scripts/sanitize.sh builds Debug); in
// Release this test runs the code but cannot see an allocation. PI^2-CMA allocates when an
// eigenvalue bound binds (Eigen's SelfAdjointEigenSolver takes a workspace of its own), so its
// bounds are set here where they do not bind.
// One step (which may allocate: the workspaces fill), then three that must not. Eigen's guard
// fails only in builds with assertions (the sanitizer build), where it has teeth.
static void step_without_allocating(Optimizer& o) {
  o.step();
  Eigen::internal::set_is_malloc_allowed(false);
  for (int i = 0; i < 3; ++i) o.step();
  Eigen::internal::set_is_malloc_allowed(true);
}

TEST(Pi2, StepAllocatesNothing) {
  const Problem p = scara_like();
  for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma}) {
    OptimizerConfig c;
    c.algorithm = a;
    c.exploration = 300.0;
    c.covariance_floor = 1e-12;
    c.covariance_ceiling = 1e12;
    Optimizer o(p.dmp, p.cost, c);
    step_without_allocating(o);
  }
}

TEST(Pi2, TimeVaryingNoiseLearnsToo) {
  const Problem p = scara_like();
  OptimizerConfig c;
  c.algorithm = Algorithm::kPi2;
  // Noise drawn anew every step averages out over the roll-out, so it needs a far larger
  // variance for the same exploration of the trajectory.
  c.exploration = 30000.0;
  c.time_varying_noise = true;
  Optimizer o(p.dmp, p.cost, c);
  for (int i = 0; i < 40; ++i) o.step();
  EXPECT_LT(o.evaluate_mean(), 0.5 * o.history().front().noise_free_cost);
}

TEST(Pi2, BadInputIsRejectedAndLeavesTheStateAlone) {
  const RowMatrixXd basis = tiny_basis();
  const Eigen::MatrixXd w0 = Eigen::MatrixXd::Zero(1, 2);
  auto with = [&](auto change) {
    OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
    change(c);
    return c;
  };
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) { c.n_rollouts = 1; })), std::invalid_argument);
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) { c.n_elites = 4; })), std::invalid_argument);
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) {
                 c.softmax.normalise = false;
                 c.softmax.lambda = 0.0;
               })),
               std::invalid_argument);
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) { c.exploration = -1.0; })),
               std::invalid_argument);
  // An exploration variance above kMaxExploration (1e300 gave J = 2.8e304 without a word),
  // as lambda_init or on an initial covariance's diagonal; the bound itself is accepted.
  Optimizer(w0, basis, with([](auto& c) { c.exploration = pi2kcca::kMaxExploration; }));
  try {
    Optimizer(w0, basis, with([](auto& c) { c.exploration = 1e300; }));
    ADD_FAILURE() << "exploration 1e300 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "exploration (lambda_init) must be in (0, 1e+12] (a variance of the "
                           "forcing-term weights; the presets use 30 to 3000), got 1e+300");
  }
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) {
                 c.initial_covariances = {2e12 * Eigen::MatrixXd::Identity(2, 2)};
               })),
               std::invalid_argument);
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) { c.covariance_ceiling = 1e-7; })),
               std::invalid_argument);  // below the floor
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) { c.covariance_ceiling = NAN; })),
               std::invalid_argument);
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) {
                 c.control_cost = Eigen::MatrixXd::Identity(2, 2);
                 c.control_cost(1, 1) = -1.0;
               })),
               std::invalid_argument);
  EXPECT_THROW(Optimizer(w0, basis, with([](auto& c) {
                 Eigen::MatrixXd bad(2, 2);
                 bad << 1, 2, 2, 1;  // eigenvalues 3 and -1
                 c.initial_covariances = {bad};
               })),
               std::invalid_argument);

  Optimizer o(w0, basis, tiny_config(Algorithm::kPi2Cma));
  EXPECT_THROW(o.tell(RowMatrixXd::Ones(3, 4)), std::invalid_argument);  // no ask() yet
  o.ask();
  const Eigen::MatrixXd mean = o.mean(), covariance = o.covariance(0);
  RowMatrixXd nan = RowMatrixXd::Ones(3, 4);
  nan(1, 2) = NAN;
  EXPECT_THROW(o.tell(nan), std::invalid_argument);
  EXPECT_THROW(o.tell(RowMatrixXd::Ones(3, 5)), std::invalid_argument);
  EXPECT_THROW(o.tell(RowMatrixXd::Ones(2, 4)), std::invalid_argument);
  EXPECT_EQ(o.mean(), mean);
  EXPECT_EQ(o.covariance(0), covariance);
  EXPECT_TRUE(o.history().empty());
  o.tell(RowMatrixXd::Ones(3, 4));  // still usable
  EXPECT_EQ(o.history().size(), 1u);
}

// Every covariance of PI^2-CMA stays exactly symmetric and positive definite, with its
// eigenvalues at or above the floor, over 10,000 iterations: on random costs spread over 18
// orders of magnitude for both readings of Eq. (6), and on the SCARA-like task through step().
TEST(Pi2, CovariancesStaySymmetricPositiveDefiniteOver10000Iterations) {
  // Counts asymmetric or not positive definite matrices; tracks the extreme eigenvalues
  // relative to the floor and to the ceiling (10 lambda_init by default).
  double largest = 0.0;
  auto check = [&largest](const Eigen::MatrixXd& sigma, double floor, double ceiling, int& bad,
                          double& smallest) {
    const Eigen::LLT<Eigen::MatrixXd> llt(sigma);
    if (sigma != sigma.transpose() || llt.info() != Eigen::Success) ++bad;
    const Eigen::VectorXd l = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(sigma).eigenvalues();
    smallest = std::min(smallest, l[0] / floor);
    largest = std::max(largest, l[l.size() - 1] / ceiling);
  };
  for (auto samples : {pi2kcca::CovarianceSamples::kExploration,
                       pi2kcca::CovarianceSamples::kCorrections}) {
    OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
    c.covariance_samples = samples;
    Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> exponent(-3.0, 15.0);
    int bad = 0;
    double smallest = std::numeric_limits<double>::infinity();
    RowMatrixXd costs(3, 4);
    for (int iteration = 0; iteration < 10000; ++iteration) {
      o.ask();
      for (int k = 0; k < 3; ++k)
        for (int i = 0; i < 4; ++i) costs(k, i) = std::pow(10.0, exponent(rng));
      o.tell(costs);
      check(o.covariance(0), c.covariance_floor * c.exploration,
            c.covariance_ceiling * c.exploration, bad, smallest);
    }
    EXPECT_EQ(bad, 0);
    EXPECT_GE(smallest, 1.0 - 1e-9);
    EXPECT_TRUE(o.mean().allFinite());
  }
  const Problem p = scara_like();
  OptimizerConfig c;
  c.algorithm = Algorithm::kPi2Cma;
  c.exploration = 300.0;
  Optimizer o(p.dmp, p.cost, c);
  int bad = 0;
  double smallest = std::numeric_limits<double>::infinity();
  largest = 0.0;
  for (int iteration = 0; iteration < 10000; ++iteration) {
    o.step();
    for (int d = 0; d < 3; ++d)
      check(o.covariance(d), c.covariance_floor * 300.0, c.covariance_ceiling * 300.0, bad,
            smallest);
  }
  EXPECT_EQ(bad, 0);
  EXPECT_GE(smallest, 1.0 - 1e-9);
  // The ceiling binds on this run (without it the largest eigenvalue passes 1e14 by iteration
  // 1,500 and the matrices stop being numerically positive definite).
  EXPECT_LE(largest, 1.0 + 1e-9);
  EXPECT_GE(largest, 0.99);
}

TEST(Optimizer, HugeRollOutCountsAreRefusedBeforeAllocating) {
  const pi2kcca::TimeGrid grid(5.0, 0.01);
  const pi2kcca::Dmp dmp(Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3), 5.0);
  const pi2kcca::ViaPointCost cost(grid, Eigen::VectorXd::Ones(3), {});
  pi2kcca::OptimizerConfig config;
  config.n_rollouts = 1000000;
  EXPECT_THROW(pi2kcca::Optimizer(dmp, cost, config), std::invalid_argument);
  // The external optimiser has no roll-outs of its own, but the update's buffers are K x N.
  EXPECT_THROW(pi2kcca::Optimizer(dmp.weights(), dmp.basis_matrix(grid), config),
               std::invalid_argument);
  config.n_rollouts = 1000;
  EXPECT_EQ(pi2kcca::Optimizer(dmp, cost, config).n_rollouts(), 1000);
}

// --- Step-size control (docs/algorithms.md, "Step-size control") -------------------------

namespace {

// Tells the tiny problem's optimiser costs that do not matter and the given noise-free costs.
void tell_noise_free(Optimizer& o, double noise_free_cost) {
  o.ask();
  RowMatrixXd costs(3, 4);
  costs << 1.0, 2.0, 0.5, 3.0, 0.2, 1.0, 2.5, 1.0, 3.0, 0.1, 0.2, 0.4;
  o.tell(costs, noise_free_cost);
}

}  // namespace

TEST(StepSize, SuccessRuleByHand) {
  // target 0.5, rate 0.2: log s += 0.1 when J falls below every J before it, -= 0.1
  // otherwise (equal is no success); the first tell has nothing to compare with; s <= 1.
  OptimizerConfig c = tiny_config(Algorithm::kPi2);
  c.step_size_control = pi2kcca::StepSizeControl::kSuccessRule;
  c.step_size_target = 0.5;
  c.step_size_rate = 0.2;
  Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
  Optimizer plain(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), tiny_config(Algorithm::kPi2));
  const std::vector<double> j = {10.0, 11.0, 12.0, 9.0, 9.5, 8.0, 8.0, 5.0, 4.0, 3.0};
  const std::vector<double> expected = {1.0, std::exp(-0.1), std::exp(-0.2), std::exp(-0.1),
                                        std::exp(-0.2), std::exp(-0.1), std::exp(-0.2),
                                        std::exp(-0.1), 1.0, 1.0};
  for (size_t p = 0; p < j.size(); ++p) {
    // PI^2 keeps lambda_init I, so this iteration's exploration is sqrt(s) times the unscaled
    // optimiser's (the same normal draws; s is the value before this update).
    const double s = o.exploration_scale();
    o.ask();
    plain.ask();
    EXPECT_LT((o.exploration() - std::sqrt(s) * plain.exploration()).norm(),
              1e-14 * plain.exploration().norm()) << p;
    tell_noise_free(o, j[p]);
    tell_noise_free(plain, j[p]);
    EXPECT_NEAR(o.exploration_scale(), expected[p], 1e-14) << p;
    EXPECT_EQ(o.history().back().exploration_scale, o.exploration_scale());
  }
  EXPECT_EQ(plain.exploration_scale(), 1.0);
  // Without the noise-free cost the rule cannot tell success; refused, state unchanged.
  o.ask();
  EXPECT_THROW(o.tell(RowMatrixXd::Ones(3, 4)), std::invalid_argument);
  EXPECT_EQ(o.history().size(), j.size());
}

TEST(StepSize, AnnealingDecaysToTheFloor) {
  OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
  c.step_size_control = pi2kcca::StepSizeControl::kAnneal;
  c.step_size_decay = 0.5;
  c.covariance_floor = 1e-3;
  Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
  for (int p = 1; p <= 12; ++p) {
    tell_noise_free(o, 1.0);
    EXPECT_DOUBLE_EQ(o.exploration_scale(), std::max(std::pow(0.5, p), 1e-3)) << p;
    // The covariance learns the shape of the unscaled exploration: its floor stays floor I.
    const Eigen::VectorXd l =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(o.covariance(0)).eigenvalues();
    EXPECT_GE(l.minCoeff(), (1.0 - 1e-9) * c.covariance_floor * c.exploration) << p;
  }
}

TEST(StepSize, CmaCovarianceLearnsTheUnscaledShape) {
  // Eq. (7) of exploration drawn from s Sigma, divided by s: the tiny case's literal covariance
  // of the unscaled draws (learning rate 1, s = 0.25 from the first update on).
  OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
  c.step_size_control = pi2kcca::StepSizeControl::kAnneal;
  c.step_size_decay = 0.25;
  Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
  tell_noise_free(o, 1.0);
  ASSERT_EQ(o.exploration_scale(), 0.25);
  const Eigen::MatrixXd samples = o.ask();
  std::vector<Eigen::VectorXd> eps;
  for (int k = 0; k < 3; ++k) eps.push_back((samples.col(k) - o.mean().row(0).transpose()) / 0.5);
  RowMatrixXd costs(3, 4);
  costs << 1.0, 2.0, 0.5, 3.0, 0.2, 1.0, 2.5, 1.0, 3.0, 0.1, 0.2, 0.4;
  o.tell(costs, 1.0);
  const Reference r = literal_update(tiny_basis(), costs, eps, 10.0);
  EXPECT_LT((o.covariance(0) - r.covariance).norm(), 1e-12 * r.covariance.norm());
}

TEST(StepSize, SuccessRuleShrinksExplorationOnAQuadraticBowl) {
  // J(w) = |w - w*|^2 told as totals: the mean converges to w*, s falls with the distance,
  // and the covariance stays symmetric positive definite.
  const Eigen::Vector2d target(3.0, -2.0);
  for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      OptimizerConfig c;
      c.algorithm = a;
      c.exploration = 1.0;
      c.step_size_control = pi2kcca::StepSizeControl::kSuccessRule;
      c.seed = seed;
      Optimizer o(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
      Optimizer fixed(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), [&] {
        OptimizerConfig f = c;
        f.step_size_control = pi2kcca::StepSizeControl::kNone;
        return f;
      }());
      auto run = [&](Optimizer& opt) {
        RowMatrixXd totals(c.n_rollouts, 1);
        for (int p = 0; p < 400; ++p) {
          const Eigen::MatrixXd& x = opt.ask();
          for (int k = 0; k < c.n_rollouts; ++k)
            totals(k, 0) = (x.col(k) - target).squaredNorm();
          opt.tell(totals, (opt.mean().row(0).transpose() - target).squaredNorm());
        }
        return (opt.mean().row(0).transpose() - target).squaredNorm();
      };
      const double controlled = run(o), uncontrolled = run(fixed);
      EXPECT_LT(o.exploration_scale(), 0.05) << seed;
      EXPECT_LT(controlled, 1e-3) << seed;
      EXPECT_LT(controlled, 0.1 * uncontrolled) << seed;  // below the fixed step's noise floor
      const Eigen::LLT<Eigen::MatrixXd> llt(o.covariance(0));
      EXPECT_EQ(llt.info(), Eigen::Success);
      EXPECT_EQ(o.covariance(0), o.covariance(0).transpose());
    }
  }
}

TEST(StepSize, DeterministicAndAllocationFree) {
  const Problem p = scara_like();
  for (auto control : {pi2kcca::StepSizeControl::kSuccessRule, pi2kcca::StepSizeControl::kAnneal,
                       pi2kcca::StepSizeControl::kNone}) {
    auto run = [&](std::uint64_t seed) {
      OptimizerConfig c;
      c.exploration = 300.0;
      c.step_size_control = control;
      // The total cost-to-go too (with kNone alone, that is the option's own check).
      if (control != pi2kcca::StepSizeControl::kAnneal) c.cost_to_go = pi2kcca::CostToGo::kTotal;
      c.seed = seed;
      c.covariance_floor = 1e-12;  // bounds that do not bind: see StepAllocatesNothing
      c.covariance_ceiling = 1e12;
      Optimizer o(p.dmp, p.cost, c);
      step_without_allocating(o);
      for (int i = 0; i < 20; ++i) o.step();
      std::vector<double> h;
      for (const auto& r : o.history()) h.push_back(r.noise_free_cost + r.exploration_scale);
      return h;
    };
    EXPECT_EQ(run(7), run(7));
    EXPECT_NE(run(7), run(8));
  }
}

TEST(StepSize, OptionsAreChecked) {
  const auto make = [](auto set) {
    OptimizerConfig c;
    set(c);
    return Optimizer(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
  };
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_target = 0.0; }), std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_target = 1.0; }), std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_rate = 0.0; }), std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_rate = std::nan(""); }),
               std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_decay = 1.5; }), std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_decay = 0.0; }), std::invalid_argument);
  EXPECT_EQ(pi2kcca::parse_step_size_control("anneal"), pi2kcca::StepSizeControl::kAnneal);
  EXPECT_THROW(pi2kcca::parse_step_size_control("annealing"), std::invalid_argument);
}

TEST(StepSize, TotalCostToGoEqualsTellingTotals) {
  // cost_to_go = kTotal in step() is tell() of the K roll-outs' totals, bit for bit.
  const Problem p = scara_like();
  OptimizerConfig c;
  c.exploration = 300.0;
  c.seed = 9;
  c.mean_acceptance = MeanAcceptance::kAlways;  // tell() of totals alone, without J of the mean
  OptimizerConfig total = c;
  total.cost_to_go = pi2kcca::CostToGo::kTotal;
  Optimizer inside(p.dmp, p.cost, total);
  Optimizer outside(p.dmp.weights(), p.dmp.basis_matrix(p.cost.grid()), c);
  pi2kcca::DmpRollout roller(p.dmp, p.cost.grid(), c.n_rollouts);
  RowMatrixXd costs(c.n_rollouts, p.cost.n_steps());
  for (int i = 0; i < 5; ++i) {
    inside.step();
    Eigen::MatrixXd samples = outside.ask();
    roller.run(samples);
    p.cost.evaluate(roller, costs);
    const RowMatrixXd totals = costs.rowwise().sum();
    outside.tell(totals);
  }
  EXPECT_EQ(inside.mean(), outside.mean());
  EXPECT_EQ(inside.covariance(0), outside.covariance(0));
}
