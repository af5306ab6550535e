#pragma once
// A hand-built trajectory shared by the cost tests (test_cost.cpp, test_task_space_cost.cpp), so
// that their hand computations start from the same numbers.

#include "pi2kcca/dmp/dmp.hpp"

namespace pi2kcca::testing {

// 2 joints, 5 steps (dt = 0.5 s): hand-picked numbers.
inline Trajectory small_trajectory() {
  Trajectory t;
  t.times = Eigen::VectorXd::LinSpaced(5, 0.0, 2.0);
  t.positions.resize(5, 2);
  t.velocities.resize(5, 2);
  t.accelerations.resize(5, 2);
  t.forcing.resize(5, 2);
  t.positions << 0, 1, 0.2, 1.1, 0.5, 1.3, 0.8, 1.4, 0.9, 1.5;
  t.velocities << 0, 0, 0.4, 0.2, 0.6, 0.3, 0.5, 0.2, 0.1, 0.05;
  t.accelerations << 1, -1, 0.5, 0.2, 0.0, 0.1, -0.4, -0.3, -0.8, -0.2;
  t.forcing << 2, 1, 1, 0.5, 0.5, 0.2, 0.1, 0.1, 0.0, 0.0;
  return t;
}

}  // namespace pi2kcca::testing
