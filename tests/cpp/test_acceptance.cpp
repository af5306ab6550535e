// Tests of the elitist mean acceptance and of a step size above 1 (docs/algorithms.md,
// "Converging and holding (issue 26)"): hand-checked sequences on the tiny problem, against an
// optimiser with the paper's acceptance that draws the same exploration, and the invariants on
// a via-point problem.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"
#include "optimizer_fixtures.hpp"

using pi2kcca::Algorithm;
using pi2kcca::MeanAcceptance;
using pi2kcca::Optimizer;
using pi2kcca::OptimizerConfig;
using pi2kcca::RowMatrixXd;
using pi2kcca::StepSizeControl;
using pi2kcca::testing::tiny_basis;
using pi2kcca::testing::tiny_config;

namespace {

RowMatrixXd tiny_costs() {
  RowMatrixXd costs(3, 4);
  costs << 1.0, 2.0, 0.5, 3.0, 0.2, 1.0, 2.5, 1.0, 3.0, 0.1, 0.2, 0.4;
  return costs;
}

Eigen::MatrixXd start() {
  Eigen::MatrixXd w(1, 2);
  w << 0.3, -0.7;
  return w;
}

}  // namespace

TEST(MeanAcceptance, ElitistByHand) {
  // PI^2 keeps lambda_init I and s = 1 here, so both optimisers draw the same exploration and
  // Eq. (4)'s correction of iteration p is the same for both (it does not depend on the mean):
  // the paper's optimiser gives c_p = its mean after minus before. The elitist one must then
  // go: J 10 (first: accepted, m0 + c0), 12 (worse: back to m0), 30 (the best mean again, a
  // revisit: accepted whatever its J, m0 + c2), 9 (better: accepted, m3 + c3), 9 (equal: not
  // worse, accepted), 11 (worse: back to the mean of the second 9).
  for (MeanAcceptance acceptance : {MeanAcceptance::kElitist, MeanAcceptance::kElitistUpdate}) {
    OptimizerConfig c = tiny_config(Algorithm::kPi2);
    Optimizer paper(start(), tiny_basis(), c);
    c.mean_acceptance = acceptance;
    Optimizer o(start(), tiny_basis(), c);
    const bool discard = acceptance == MeanAcceptance::kElitist;
    // With kElitistUpdate there are no revisits: the third J is a new mean's, worse than 10.
    const std::vector<double> j = {10.0, 12.0, 30.0, 9.0, 9.0, 11.0};
    Eigen::MatrixXd best = start();
    double best_j = std::numeric_limits<double>::infinity();
    bool revisit = false;
    for (size_t p = 0; p < j.size(); ++p) {
      const Eigen::MatrixXd before_paper = paper.mean(), before = o.mean();
      paper.ask();
      o.ask();
      ASSERT_EQ(paper.exploration(), o.exploration()) << p;
      paper.tell(tiny_costs(), j[p]);
      o.tell(tiny_costs(), j[p]);
      const Eigen::MatrixXd step = paper.mean() - before_paper;
      Eigen::MatrixXd expected;
      if (revisit || j[p] <= best_j) {
        best = before;
        expected = before + step;
        revisit = false;
      } else {
        expected = discard ? best : Eigen::MatrixXd(best + step);
        revisit = discard;
      }
      best_j = std::min(best_j, j[p]);
      EXPECT_LT((o.mean() - expected).norm(), 1e-15 * (1.0 + expected.norm())) << p;
      EXPECT_EQ(o.history().back().accepted_cost, best_j) << p;
      EXPECT_TRUE(std::isnan(paper.history().back().accepted_cost)) << p;
    }
    // The first worse mean went back to exactly the start (discard) or the start plus c1.
    EXPECT_EQ(o.exploration_scale(), 1.0);
  }
}

TEST(MeanAcceptance, ConcludeEndsAtTheBestMean) {
  OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
  c.mean_acceptance = MeanAcceptance::kElitist;
  // The start, J 5: the best; the mean moves to a candidate (the same one for both).
  Optimizer o(start(), tiny_basis(), c), better(start(), tiny_basis(), c);
  for (Optimizer* opt : {&o, &better}) {
    opt->ask();
    opt->tell(tiny_costs(), 5.0);
  }
  const Eigen::MatrixXd candidate = o.mean();
  ASSERT_GT((candidate - start()).norm(), 0.0);
  ASSERT_EQ(better.mean(), candidate);
  // The candidate is better: it stays, and is the best from now on.
  EXPECT_EQ(better.conclude(4.0), 4.0);
  EXPECT_EQ(better.mean(), candidate);
  EXPECT_EQ(better.conclude(4.5), 4.5);  // itself again (a noisy J): the best mean, kept
  EXPECT_EQ(better.mean(), candidate);
  // The candidate is worse: the start comes back with its J; a second conclude keeps it.
  EXPECT_EQ(o.conclude(6.0), 5.0);
  EXPECT_EQ(o.mean(), start());
  EXPECT_EQ(o.conclude(5.0), 5.0);
  EXPECT_EQ(o.mean(), start());
  // The paper's acceptance: nothing changes.
  Optimizer paper(start(), tiny_basis(), tiny_config(Algorithm::kPi2Cma));
  paper.ask();
  paper.tell(tiny_costs(), 5.0);
  const Eigen::MatrixXd m = paper.mean();
  EXPECT_EQ(paper.conclude(6.0), 6.0);
  EXPECT_EQ(paper.mean(), m);
  // Refused: pending samples, an infinite J, and (elitist) an unknown J.
  paper.ask();
  EXPECT_THROW(paper.conclude(1.0), std::invalid_argument);
  EXPECT_THROW(o.conclude(std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_THROW(o.conclude(std::nan("")), std::invalid_argument);
}

TEST(MeanAcceptance, SuccessRuleAboveOneByHand) {
  // target 0.5, rate 0.2: log s += 0.1 after a J below every J before, -= 0.1 after a worse
  // one; s in [covariance_floor, step_size_max = exp(0.25)]. With the elitist acceptance a
  // revisit of the best mean (after each worse J) leaves s alone.
  OptimizerConfig c = tiny_config(Algorithm::kPi2);
  c.step_size_control = StepSizeControl::kSuccessRule;
  c.step_size_target = 0.5;
  c.step_size_rate = 0.2;
  c.step_size_max = std::exp(0.25);
  c.mean_acceptance = MeanAcceptance::kElitist;
  Optimizer o(start(), tiny_basis(), c);
  // J:        10 (first), 9, 8, 7 (capped), 7.5 (worse), 99 (revisit), 6, 6.5, 1 (revisit).
  const std::vector<double> j = {10.0, 9.0, 8.0, 7.0, 7.5, 99.0, 6.0, 6.5, 1.0};
  const std::vector<double> log_s = {0.0, 0.1, 0.2, 0.25, 0.15, 0.15, 0.25, 0.15, 0.15};
  for (size_t p = 0; p < j.size(); ++p) {
    o.ask();
    o.tell(tiny_costs(), j[p]);
    EXPECT_NEAR(std::log(o.exploration_scale()), log_s[p], 1e-14) << p;
    EXPECT_EQ(o.history().back().exploration_scale, o.exploration_scale());
  }
  // Without elitism the same rule, capped at 1 by default.
  OptimizerConfig d = tiny_config(Algorithm::kPi2);
  d.step_size_control = StepSizeControl::kSuccessRule;
  d.step_size_target = 0.5;
  d.step_size_rate = 0.2;
  Optimizer capped(start(), tiny_basis(), d);
  for (double cost : {10.0, 9.0, 8.0}) {
    capped.ask();
    capped.tell(tiny_costs(), cost);
    EXPECT_EQ(capped.exploration_scale(), 1.0);
  }
}

TEST(MeanAcceptance, HoldsOnAViaPointProblem) {
  // step() on the SCARA-like problem: the accepted J is the running minimum of the J of the
  // means sampled around, the mean after conclude() is the best evaluated one (its J is that
  // minimum), and after the first iteration step() allocates nothing for PI^2 and PI^2-CMA
  // (the KCCA variants allocate in their fits and records, as without an elitist acceptance:
  // Pi2.StepAllocatesNothing checks the same two).
  const pi2kcca::testing::Problem p = pi2kcca::testing::scara_like();
  for (MeanAcceptance acceptance : {MeanAcceptance::kElitist, MeanAcceptance::kElitistUpdate}) {
    for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma, Algorithm::kPi2CmaKcca}) {
      OptimizerConfig c;
      c.algorithm = a;
      c.exploration = 300.0;
      c.mean_acceptance = acceptance;
      c.step_size_control = StepSizeControl::kSuccessRule;
      c.step_size_max = 4.0;
      c.covariance_floor = 1e-12;  // bounds that do not bind (see Pi2.StepAllocatesNothing)
      c.covariance_ceiling = 1e12;
      c.seed = 3;
      Optimizer o(p.dmp, p.cost, c);
      o.step();
      const bool allocation_free = a != Algorithm::kPi2CmaKcca;
      Eigen::internal::set_is_malloc_allowed(!allocation_free);
      for (int i = 0; i < 3; ++i) o.step();
      Eigen::internal::set_is_malloc_allowed(true);
      for (int i = 0; i < 56; ++i) o.step();
      double low = std::numeric_limits<double>::infinity();
      int rejected = 0;
      for (const auto& r : o.history()) {
        rejected += r.noise_free_cost > low;
        low = std::min(low, r.noise_free_cost);
        EXPECT_EQ(r.accepted_cost, low);
        EXPECT_LE(r.exploration_scale, 4.0);
      }
      EXPECT_GT(rejected, 0);  // the rule was exercised
      const double kept = o.conclude(o.evaluate_mean());
      EXPECT_LE(kept, low);
      EXPECT_EQ(o.evaluate_mean(), kept);
      EXPECT_LT(kept, o.history().front().noise_free_cost);
    }
  }
}

TEST(MeanAcceptance, OptionsAreChecked) {
  const auto make = [](auto set) {
    OptimizerConfig c;
    set(c);
    return Optimizer(Eigen::MatrixXd::Zero(1, 2), tiny_basis(), c);
  };
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_max = 0.99; }), std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_max = 2e4; }), std::invalid_argument);
  EXPECT_THROW(make([](OptimizerConfig& c) { c.step_size_max = std::nan(""); }),
               std::invalid_argument);
  EXPECT_EQ(pi2kcca::parse_mean_acceptance("elitist"), MeanAcceptance::kElitist);
  EXPECT_EQ(pi2kcca::mean_acceptance_name(MeanAcceptance::kElitistUpdate), "elitist_update");
  EXPECT_THROW(pi2kcca::parse_mean_acceptance("elite"), std::invalid_argument);
  // The elitist acceptance needs J of the mean: refused without it, nothing changed.
  OptimizerConfig c = tiny_config(Algorithm::kPi2);
  c.mean_acceptance = MeanAcceptance::kElitist;
  Optimizer o(start(), tiny_basis(), c);
  o.ask();
  EXPECT_THROW(o.tell(tiny_costs()), std::invalid_argument);
  EXPECT_TRUE(o.history().empty());
  EXPECT_EQ(o.mean(), start());
}
