// The KCCA outer loop's gated reading (cpp/include/pi2kcca/kcca/outer_loop.hpp): the null level
// of the gate, the gate itself, shrinking, the controls, the share of predicted roll-outs and
// joint 1's covariance. The paper's reading is pinned bit for bit in tests/python/test_pi2.py.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::Algorithm;
using pi2kcca::KccaControl;
using pi2kcca::KccaOuterLoop;
using pi2kcca::KccaSamples;
using pi2kcca::Optimizer;
using pi2kcca::OptimizerConfig;
using pi2kcca::OuterLoopSettings;
using pi2kcca::Pi2Update;
using pi2kcca::RowMatrixXd;

namespace {

constexpr int kDofs = 2, kBasis = 4, kRollouts = 30, kSteps = 3;

// Joint 1's deviations (K x M) and joint 2's: a smooth function of joint 1's (related) or
// independent draws of the same spread.
struct Pairs {
  RowMatrixXd first, second;
};

Pairs make_pairs(bool related, std::mt19937& rng) {
  std::normal_distribution<double> draw(0.0, 1.0);
  Pairs p{RowMatrixXd(kRollouts, kBasis), RowMatrixXd(kRollouts, kBasis)};
  for (int k = 0; k < kRollouts; ++k)
    for (int m = 0; m < kBasis; ++m) p.first(k, m) = draw(rng);
  for (int k = 0; k < kRollouts; ++k)
    for (int m = 0; m < kBasis; ++m)
      p.second(k, m) = related ? std::sin(p.first(k, m)) + 0.3 * p.first(k, (m + 1) % kBasis)
                               : draw(rng);
  return p;
}

// What the optimiser passes to observe(): the samples as M x (K D) around a mean, and an
// update whose K_e = K elites are every roll-out.
struct Iteration {
  Eigen::MatrixXd mean, samples;
  Pi2Update update;
};

Iteration make_iteration(const Pairs& p, double offset) {
  const RowMatrixXd basis = RowMatrixXd::Constant(kSteps, kBasis, 0.25);
  Iteration it{Eigen::MatrixXd::Constant(kDofs, kBasis, offset),
               Eigen::MatrixXd(kBasis, kRollouts * kDofs),
               Pi2Update(basis, kDofs, kRollouts, kRollouts, {}, Eigen::MatrixXd())};
  for (int k = 0; k < kRollouts; ++k) {
    it.samples.col(k * kDofs) = it.mean.row(0).transpose() + p.first.row(k).transpose();
    it.samples.col(k * kDofs + 1) = it.mean.row(1).transpose() + p.second.row(k).transpose();
  }
  RowMatrixXd costs(kRollouts, kSteps);
  for (int k = 0; k < kRollouts; ++k) costs.row(k).setConstant(1.0 + k);
  Eigen::MatrixXd noise = it.samples;
  for (int k = 0; k < kRollouts; ++k)
    for (int d = 0; d < kDofs; ++d) noise.col(k * kDofs + d) -= it.mean.row(d).transpose();
  Eigen::MatrixXd correction(kDofs, kBasis);
  it.update.compute(costs, it.mean, noise, false, correction);
  return it;
}

// Drives a loop to its prediction mode: J 100 (T_r undefined), 50 (T_r = 0.5: record this
// iteration's samples), 50 (T_r = 0: predict).
KccaOuterLoop predicting_loop(const OuterLoopSettings& settings, const Iteration& it) {
  KccaOuterLoop loop(kDofs, kBasis, kRollouts, kSteps, settings);
  loop.observe(100.0, it.mean, it.samples, it.update);
  EXPECT_EQ(loop.observe(50.0, it.mean, it.samples, it.update).mode, pi2kcca::KccaMode::kRecord);
  EXPECT_EQ(loop.observe(50.0, it.mean, it.samples, it.update).mode,
            pi2kcca::KccaMode::kPredict);
  return loop;
}

// Two joints, one via point: a small task for whole optimiser runs.
struct ViaTask {
  pi2kcca::Dmp dmp;
  pi2kcca::ViaPointCost cost;
};

ViaTask via_task() {
  const pi2kcca::TimeGrid grid(2.0, 0.01);
  Eigen::VectorXd start = Eigen::VectorXd::Zero(2), goal(2), via(2);
  goal << 1.0, 0.5;
  via << 0.2, 0.6;
  return {pi2kcca::fit_dmp(pi2kcca::minimum_jerk(start, goal, grid)),
          pi2kcca::ViaPointCost(grid, goal, {{0.8, via}})};
}

// PI^2-CMA-KCCA on via_task() without the gate: it predicts whenever the mode says so.
OptimizerConfig ungated() {
  OptimizerConfig c;
  c.algorithm = Algorithm::kPi2CmaKcca;
  c.exploration = 300.0;
  c.kcca.gate = false;
  return c;
}

// Every roll-out's raw deviation (the standardised ones are tested through the optimiser).
OuterLoopSettings elite_settings() {
  OuterLoopSettings s;
  s.samples = KccaSamples::kElites;
  s.best = 0;
  s.whiten = false;
  return s;
}

}  // namespace

// The null level is the gate_quantile of rho_1 between independent sample sets: independent
// sets drawn anew (another generator) exceed the 0.9 level about 10% of the time, and a
// relation far stronger than chance is above it. The level is the same on every call.
TEST(KccaGate, NullLevelIsTheQuantileOfIndependentCorrelations) {
  const pi2kcca::KccaOptions options;
  const double level = pi2kcca::null_correlation_level(kRollouts, kBasis, kBasis, options, 0.9);
  EXPECT_EQ(level, pi2kcca::null_correlation_level(kRollouts, kBasis, kBasis, options, 0.9));
  EXPECT_GT(level, 0.2);
  EXPECT_LT(level, 1.0 / (1.1 * 1.1));  // the ceiling of regularisation 0.1
  EXPECT_LT(pi2kcca::null_correlation_level(kRollouts, kBasis, kBasis, options, 0.5), level);
  std::mt19937 rng(11);
  int above = 0;
  const int trials = 200;
  pi2kcca::Kcca kcca(options);
  for (int t = 0; t < trials; ++t) {
    const Pairs p = make_pairs(false, rng);
    kcca.fit(p.first, p.second);
    above += kcca.correlations()[0] > level;
  }
  EXPECT_GT(above, trials * 0.03) << above;
  EXPECT_LT(above, trials * 0.2) << above;
  // Fewer samples in the same dimensions correlate more by chance.
  EXPECT_GT(pi2kcca::null_correlation_level(8, kBasis, kBasis, options, 0.9), level);
  EXPECT_THROW(pi2kcca::null_correlation_level(kRollouts, kBasis, kBasis, options, 1.0),
               std::invalid_argument);
}

// The gate opens for joint 2 when its samples are a function of joint 1's, and stays shut for
// independent ones (at most 3 of 10 independent sets pass the 0.95 level; all related do).
TEST(KccaGate, OpensForARelationAndStaysShutForIndependentSamples) {
  std::mt19937 rng(3);
  int related_open = 0, independent_open = 0;
  for (int t = 0; t < 10; ++t) {
    const KccaOuterLoop related = predicting_loop(elite_settings(), make_iteration(make_pairs(true, rng), 1.0));
    const KccaOuterLoop independent =
        predicting_loop(elite_settings(), make_iteration(make_pairs(false, rng), 1.0));
    EXPECT_TRUE(related.predicting());
    related_open += related.predicts(1);
    independent_open += independent.predicts(1);
  }
  EXPECT_EQ(related_open, 10);
  EXPECT_LE(independent_open, 3);
  // Without the gate, every fit is used.
  OuterLoopSettings ungated = elite_settings();
  ungated.gate = false;
  EXPECT_TRUE(predicting_loop(ungated, make_iteration(make_pairs(false, rng), 1.0)).predicts(1));
}

// Shrinking moves joint 2's exploration mean by rho_1 times the shift the pattern predicts.
TEST(KccaGate, ShrinkingScalesThePredictedShiftByTheCorrelation) {
  std::mt19937 rng(5);
  const Iteration it = make_iteration(make_pairs(true, rng), 2.0);
  OuterLoopSettings full = elite_settings();
  full.shrink = false;
  KccaOuterLoop shrunk = predicting_loop(elite_settings(), it);
  KccaOuterLoop whole = predicting_loop(full, it);
  const double rho = shrunk.fits()[0].correlations()[0];
  ASSERT_GT(rho, 0.5);
  Eigen::VectorXd a(kBasis), b(kBasis);
  for (int k = 0; k < 5; ++k) {
    const Eigen::VectorXd joint1 = it.samples.col(k * kDofs);
    shrunk.predict(1, joint1, it.mean, a);
    whole.predict(1, joint1, it.mean, b);
    const Eigen::VectorXd mean = it.mean.row(1).transpose();
    EXPECT_LT(((a - mean) - rho * (b - mean)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GT((b - mean).norm(), 0.0);
  }
}

// The offset control shifts joint 2 by its window's mean deviation, whatever joint 1 does; the
// shuffled control fits KCCA on pairs moved by one row.
TEST(KccaGate, ControlsDoWhatTheySay) {
  std::mt19937 rng(7);
  const Pairs pairs = make_pairs(true, rng);
  const Iteration it = make_iteration(pairs, -1.0);
  OuterLoopSettings offset = elite_settings();
  offset.control = KccaControl::kOffset;
  KccaOuterLoop loop = predicting_loop(offset, it);
  EXPECT_TRUE(loop.predicts(1));
  Eigen::VectorXd a(kBasis), b(kBasis);
  loop.predict(1, it.samples.col(0), it.mean, a);
  loop.predict(1, it.samples.col(2 * kDofs), it.mean, b);
  EXPECT_EQ(a, b);
  const Eigen::VectorXd expected =
      it.mean.row(1).transpose() + pairs.second.colwise().mean().transpose();
  EXPECT_LT((a - expected).cwiseAbs().maxCoeff(), 1e-12);

  OuterLoopSettings shuffled = elite_settings();
  shuffled.control = KccaControl::kShuffled;
  shuffled.gate = false;
  const KccaOuterLoop fitted = predicting_loop(shuffled, it);
  // The elites are in cost order, which is roll-out order here (costs 1 + k).
  RowMatrixXd moved(kRollouts, kBasis);
  for (int k = 0; k < kRollouts; ++k) moved.row(k) = pairs.second.row((k + 1) % kRollouts);
  pi2kcca::Kcca reference(shuffled.kcca);
  reference.fit(pairs.first, moved);
  // (the same to rounding: the loop's samples went through mean + deviation - mean)
  ASSERT_EQ(fitted.fits()[0].n_components(), reference.n_components());
  EXPECT_LT((fitted.fits()[0].correlations() - reference.correlations()).cwiseAbs().maxCoeff(),
            1e-9);
  // Moved pairs have lost the relation: their rho_1 is far below the matched pairs'.
  pi2kcca::Kcca matched(shuffled.kcca);
  matched.fit(pairs.first, pairs.second);
  EXPECT_LT(reference.correlations()[0], matched.correlations()[0] - 0.1);
  EXPECT_THROW(pi2kcca::parse_kcca_control("random"), std::invalid_argument);
}

// In the optimiser: only the first ceil(f K) roll-outs explore around predictions (their
// joint 2 noise differs from its random part), the others independently; PI^2-CMA-KCCA adapts
// joint 1's covariance unless joint1_cma is off (the paper's Section 4.3).
TEST(KccaGate, PredictedShareAndJointOneCovarianceInTheOptimizer) {
  const ViaTask task = via_task();
  const pi2kcca::Dmp& dmp = task.dmp;
  const pi2kcca::ViaPointCost& cost = task.cost;
  OptimizerConfig c = ungated();
  c.kcca.predicted_fraction = 0.3;
  Optimizer o(dmp, cost, c);
  int predicted_iterations = 0;
  for (int i = 0; i < 60; ++i) {
    const bool predicting = o.outer_loop()->predicting();
    o.ask();
    const int K = o.n_rollouts(), D = o.n_dofs();
    for (int k = 0; k < K; ++k) {
      const double shift =
          (o.noise().col(k * D + 1) - o.exploration().col(k * D + 1)).cwiseAbs().maxCoeff();
      // noise = (mean + exploration) - mean: exploration to rounding where nothing is shifted
      if (predicting && k < 3)
        EXPECT_GT(shift, 1e-6) << i << " " << k;
      else
        EXPECT_LT(shift, 1e-9) << i << " " << k;
    }
    predicted_iterations += predicting;
    o.step();
    // The history's diagnostics describe exactly the iterations that predicted.
    const pi2kcca::IterationRecord& r = o.history().back();
    EXPECT_EQ(std::isfinite(r.shift_size[0]), predicting) << i;
    if (predicting) EXPECT_GT(r.shift_size[0], 0.0);
  }
  EXPECT_GT(predicted_iterations, 0);
  EXPECT_NE(o.covariance(0), Eigen::MatrixXd::Identity(o.n_basis(), o.n_basis()) * 300.0);

  c.kcca.joint1_cma = false;
  Optimizer paper(dmp, cost, c);
  for (int i = 0; i < 10; ++i) paper.step();
  EXPECT_EQ(paper.covariance(0), Eigen::MatrixXd::Identity(o.n_basis(), o.n_basis()) * 300.0);
  EXPECT_NE(paper.covariance(1), Eigen::MatrixXd::Identity(o.n_basis(), o.n_basis()) * 300.0);

  c.kcca.predicted_fraction = 0.0;
  EXPECT_THROW(Optimizer(dmp, cost, c), std::invalid_argument);
}

// Whitened fits (the default): every roll-out's standardised deviation is (s Sigma_d)^{-1/2}
// (sample - mean) with the covariance it was drawn from, predicted or not, and a fit on the
// best roll-outs (kcca best) sees exactly those of its iteration's best.
TEST(KccaGate, FitsSeeTheStandardisedDeviationsOfTheBestRollouts) {
  const ViaTask task = via_task();
  const pi2kcca::Dmp& dmp = task.dmp;
  const pi2kcca::ViaPointCost& cost = task.cost;
  OptimizerConfig c = ungated();
  c.kcca.samples = KccaSamples::kElites;
  Optimizer o(dmp, cost, c);
  ASSERT_TRUE(o.outer_loop()->whitened());
  const int D = o.n_dofs(), M = o.n_basis(), K = o.n_rollouts();
  int checked_fits = 0, checked_predictions = 0;
  for (int i = 0; i < 60; ++i) {
    const bool predicting = o.outer_loop()->predicting();
    std::vector<Eigen::MatrixXd> factors;
    for (int d = 0; d < D; ++d) factors.push_back(Eigen::LLT<Eigen::MatrixXd>(o.covariance(d)).matrixL());
    o.ask();
    const Eigen::MatrixXd z = o.standardised();
    for (int k = 0; k < K; ++k)
      for (int d = 0; d < D; ++d) {
        const Eigen::VectorXd eps = o.samples().col(k * D + d) - o.mean().row(d).transpose();
        EXPECT_LT((factors[d] * z.col(k * D + d) - eps).cwiseAbs().maxCoeff(),
                  1e-9 * (1.0 + eps.cwiseAbs().maxCoeff()))
            << i << " " << k << " " << d;
      }
    checked_predictions += predicting;
    o.step();
    if (o.history().back().mode == pi2kcca::KccaMode::kRecord && !o.history().back().kcca_fallback) {
      const std::vector<int>& elites = o.last_update().elites();
      const RowMatrixXd& x = o.outer_loop()->fits()[0].x_train();
      ASSERT_EQ(x.rows(), 3);
      ASSERT_EQ(x.cols(), M);
      for (int e = 0; e < 3; ++e) EXPECT_EQ(x.row(e), z.col(elites[e] * D).transpose());
      ++checked_fits;
    }
  }
  EXPECT_GT(checked_fits, 0);
  EXPECT_GT(checked_predictions, 0);
}
