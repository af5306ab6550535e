#pragma once
// What the optimiser tests (test_pi2.cpp, test_credit.cpp) share, so that both start from the
// same numbers: a tiny basis and configuration for hand computations, and joint-space via-point
// problems (Eq. (17)).

#include <Eigen/Core>

#include "pi2kcca/pi2kcca.hpp"

namespace pi2kcca::testing {

// K = 3, N = 4, M = 2: basis rows x_i * (normalised activations).
inline RowMatrixXd tiny_basis() {
  RowMatrixXd b(4, 2);
  b << 0.8, 0.2, 0.5, 0.3, 0.2, 0.3, 0.05, 0.15;
  return b;
}

// K = K_e = 3 for the tiny basis, Eq. (7) with learning rate 1 (the new covariance as is).
inline OptimizerConfig tiny_config(Algorithm a) {
  OptimizerConfig c;
  c.algorithm = a;
  c.n_rollouts = 3;
  c.n_elites = 3;
  c.exploration = 0.5;
  c.covariance_learning_rate = 1.0;
  c.covariance_floor = 1e-6;
  c.seed = 42;
  // Eq. (4) as written (every update applied to the mean): what the hand computations of the
  // tiny case follow; the elitist default has tests of its own (test_acceptance.cpp).
  c.mean_acceptance = MeanAcceptance::kAlways;
  return c;
}

struct Problem {
  TimeGrid grid;
  Dmp dmp;
  ViaPointCost cost;
};

// One joint from 0 to 1 through 0.4 at 1.8 s.
inline Problem one_joint() {
  const TimeGrid grid(5.0, 0.01);
  Eigen::VectorXd s(1), g(1), via(1);
  s << 0;
  g << 1;
  via << 0.4;
  return {grid, fit_dmp(minimum_jerk(s, g, grid)), ViaPointCost(grid, g, {{1.8, via}})};
}

// The paper's SCARA two-via task in joint space (via points from kinematics.md), 3 joints.
inline Problem scara_like() {
  const TimeGrid grid(5.0, 0.01);
  Eigen::VectorXd s(3), g(3), v1(3), v2(3);
  s << 0, 0, 0;
  g << 0.7068, 1.1796, 0;
  v1 << 0.3299, 0.1777, 0;
  v2 << 0.4003, 0.8876, 0;
  return {grid, fit_dmp(minimum_jerk(s, g, grid)),
          ViaPointCost(grid, g, {{1.8, v1}, {3.6, v2}})};
}

}  // namespace pi2kcca::testing
