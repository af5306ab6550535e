// Tests of the cost of Eq. (17) against the formula evaluated by hand on small trajectories.

#include <gtest/gtest.h>

#include <cmath>

#include "pi2kcca/pi2kcca.hpp"
#include "small_trajectory.hpp"

using pi2kcca::CostWeights;
using pi2kcca::TimeGrid;
using pi2kcca::testing::small_trajectory;
using pi2kcca::ViaPointCost;

TEST(ViaPointCost, MatchesEquation17ByHand) {
  const TimeGrid grid(2.0, 0.5);
  Eigen::VectorXd goal(2), via(2);
  goal << 1.0, 1.6;
  via << 0.4, 1.2;
  const CostWeights w{2.0, 3.0, 5.0, 7.0};
  const ViaPointCost cost(grid, goal, {{1.0, via}}, w);
  EXPECT_EQ(cost.via_steps()[0], 2);
  const Eigen::VectorXd c = cost.evaluate(small_trajectory());
  // Step 0: 0.5 * (2 * (1 + 1) + 3 * (4 + 1)) = 9.5
  EXPECT_DOUBLE_EQ(c[0], 9.5);
  // Step 1: 0.5 * (2 * (0.25 + 0.04) + 3 * (1 + 0.25)) = 2.165
  EXPECT_NEAR(c[1], 2.165, 1e-15);
  // Step 2 (the via step): 0.5 * (2 * 0.01 + 3 * (0.25 + 0.04)) + 5 * (0.01 + 0.01) = 0.445 + 0.1
  EXPECT_NEAR(c[2], 0.545, 1e-15);
  // Step 3: 0.5 * (2 * (0.16 + 0.09) + 3 * 0.02) = 0.28
  EXPECT_NEAR(c[3], 0.28, 1e-15);
  // Step 4 (the end): no immediate cost; 7 * (0.01 + 0.0025 + 0.01 + 0.01) = 0.2275
  EXPECT_NEAR(c[4], 0.2275, 1e-15);
  const pi2kcca::CostBreakdown parts = cost.breakdown(small_trajectory());
  EXPECT_NEAR(parts.total(), c.sum(), 1e-14);
  EXPECT_NEAR(parts.via, 0.1, 1e-15);
  EXPECT_NEAR(parts.end, 0.2275, 1e-15);
}

TEST(ViaPointCost, BatchEvaluationMatchesSingleTrajectories) {
  const TimeGrid grid(5.0, 0.01);
  Eigen::VectorXd y0(2), g(2), via(2);
  y0 << 0.0, 0.5;
  g << 1.0, 1.5;
  via << 0.3, 0.9;
  pi2kcca::Dmp dmp(y0, g, 5.0);
  const ViaPointCost cost(grid, g, {{1.8, via}, {3.6, g}});
  pi2kcca::DmpRollout roller(dmp, grid, 3);
  const Eigen::MatrixXd weights = Eigen::MatrixXd::Random(dmp.n_basis(), 6) * 40;
  roller.run(weights);
  pi2kcca::RowMatrixXd costs(3, grid.n_steps());
  Eigen::internal::set_is_malloc_allowed(false);
  cost.evaluate(roller, costs);
  Eigen::internal::set_is_malloc_allowed(true);
  for (int k = 0; k < 3; ++k) {
    const Eigen::MatrixXd w = weights.middleCols(2 * k, 2).transpose();
    EXPECT_NEAR((cost.evaluate(dmp.rollout(w, grid)) - costs.row(k).transpose()).norm(), 0.0,
                1e-6 * costs.row(k).sum());
  }
}

TEST(ViaPointCost, RejectsViaPointsOffTheGridOrOfTheWrongSize) {
  const TimeGrid grid(5.0, 0.01);
  Eigen::VectorXd g(2), via(2), wrong(3);
  g << 1, 1;
  via << 0.5, 0.5;
  wrong << 0.5, 0.5, 0.5;
  EXPECT_THROW(ViaPointCost(grid, g, {{1.805, via}}), std::invalid_argument);
  EXPECT_THROW(ViaPointCost(grid, g, {{5.5, via}}), std::invalid_argument);
  EXPECT_THROW(ViaPointCost(grid, g, {{-1.0, via}}), std::invalid_argument);
  EXPECT_THROW(ViaPointCost(grid, g, {{1.8, wrong}}), std::invalid_argument);
  EXPECT_THROW(ViaPointCost(grid, g, {}, CostWeights{-1.0, 1, 1, 1}), std::invalid_argument);
  try {
    ViaPointCost(grid, g, {{1.805, via}});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not on the time grid"), std::string::npos);
  }
}
