// Tests of error-informed refinement (tasks/refinement.hpp) and of the model's optimum from given
// weights (tasks/warm_start.hpp). References: the task's own cost and warm start (which the
// retargeted cost and model_optimum must reproduce), a hand-computed change of the cost when a
// target moves, a robot whose only error is a known base translation (measured = planned + b,
// so one correction must remove it), and Broyden's secant condition.

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::ErrorInformedRefinement;
using pi2kcca::RefinementOptions;
using pi2kcca::RowMatrixXd;
using pi2kcca::Task;

namespace {

// sawyer-one-via-task executed by a robot whose only error is `actual` ([robot.actual] keys).
Task sawyer_with(const std::string& actual) {
  return Task::from_toml(pi2kcca::preset_toml("sawyer-one-via-task") + "\n[robot.actual]\n" +
                         actual + "\n");
}

RowMatrixXd via_targets_of(const Task& task) {
  RowMatrixXd via(task.via_points().size(), 3);
  for (size_t v = 0; v < task.via_points().size(); ++v)
    via.row(v) = task.via_points()[v].target_position.transpose();
  return via;
}

double max_via_error_mm(const Task& task, const pi2kcca::ToolPositions& p) {
  double worst = 0.0;
  for (size_t v = 0; v < task.via_points().size(); ++v)
    worst = std::max(worst,
                     1000.0 * (p.via.row(v).transpose() - task.via_points()[v].target_position)
                                  .norm());
  return worst;
}

}  // namespace

TEST(Refinement, RetargetedCostAtTheTasksTargetsIsTheTasksCost) {
  const Task task = pi2kcca::load_task("scara-two-via-task");
  const auto cost = pi2kcca::retargeted_cost(task, via_targets_of(task), task.end_position());
  const pi2kcca::Trajectory movement = task.dmp().rollout(task.dmp().weights(), task.grid());
  EXPECT_EQ(cost->evaluate(movement).sum(), task.cost().evaluate(movement).sum());
}

TEST(Refinement, MovingATargetChangesTheCostByItsWeightedSquares) {
  // J' - J = w_via (|p - t'|^2 - |p - t|^2) for via point 0 moved from t to t' (p: the tool at
  // its time), the other terms unchanged. Here t' = t + d, so J' - J = w_via (|d|^2 - 2 d.(p-t)).
  const Task task = pi2kcca::load_task("scara-two-via-task");
  const pi2kcca::Trajectory movement = task.dmp().rollout(task.dmp().weights(), task.grid());
  const pi2kcca::RowMatrixXd path = task.end_effector_path(movement);
  const Eigen::Vector3d p = path.row(task.via_points()[0].step).transpose();
  const Eigen::Vector3d t = task.via_points()[0].target_position, d(0.003, -0.002, 0.0);
  RowMatrixXd via = via_targets_of(task);
  via.row(0) += d.transpose();
  const auto moved = pi2kcca::retargeted_cost(task, via, task.end_position());
  const double w_via = 1e16;  // the preset's
  const double expected = w_via * (d.squaredNorm() - 2.0 * d.dot(p - t));
  const double got =
      moved->evaluate(movement).sum() - task.cost().evaluate(movement).sum();
  EXPECT_NEAR(got, expected, 1e-9 * std::abs(task.cost().evaluate(movement).sum()));
}

TEST(Refinement, ModelOptimumFromTheDemonstrationIsTheWarmStartBitForBit) {
  const Task task = pi2kcca::load_task("scara-one-via-task");
  const pi2kcca::WarmStartResult a = pi2kcca::model_warm_start(task);
  const pi2kcca::WarmStartResult b =
      pi2kcca::model_optimum(task, task.cost(), task.dmp().weights());
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.cost, b.cost);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(Refinement, OneCorrectionRemovesAPureBaseTranslation) {
  // The robot is the model moved by b = (3, -2, 1) mm: the tool is where the model puts it, plus
  // b, so moving the targets by -b and re-solving must put the robot's tool on them, to within
  // the solver's tolerance (the model optimum reaches its targets to ~0.001 mm).
  const Task task = sawyer_with("base_offset_mm = [3.0, -2.0, 1.0]");
  const pi2kcca::ActualRobot robot = task.actual_robot(0);
  const Eigen::MatrixXd start = pi2kcca::model_warm_start(task).weights;
  ErrorInformedRefinement refinement(task, start);
  const pi2kcca::ToolPositions before = robot.measure(refinement.mean());
  const double b = std::sqrt(9.0 + 4.0 + 1.0);
  EXPECT_NEAR(max_via_error_mm(task, before), b, 0.01);
  refinement.tell(before.via, before.end);
  const pi2kcca::ToolPositions after = robot.measure(refinement.mean());
  EXPECT_LT(max_via_error_mm(task, after), 0.01);
  // The targets moved by minus the measured error (B = I at first, the step within the radius).
  EXPECT_LT((refinement.via_targets().row(0) - (2.0 * via_targets_of(task).row(0) - before.via))
                .norm(),
            1e-12);
  ASSERT_EQ(refinement.history().size(), 1u);
  EXPECT_TRUE(refinement.history()[0].accepted);
}

TEST(Refinement, BroydensUpdateMeetsTheSecantCondition) {
  // After the second tell, B maps the last target step to the measured change: B dt = dm.
  const Task task = sawyer_with("base_rpy_deg = [0.0, 0.0, 0.5]\nbase_offset_mm = [2.0, 1.0, 0.0]");
  const pi2kcca::ActualRobot robot = task.actual_robot(0);
  ErrorInformedRefinement refinement(task, pi2kcca::model_warm_start(task).weights);
  pi2kcca::ToolPositions m0 = robot.measure(refinement.mean());
  const RowMatrixXd t0 = refinement.via_targets();
  const Eigen::Vector3d e0 = refinement.end_target();
  refinement.tell(m0.via, m0.end);
  const RowMatrixXd t1 = refinement.via_targets();
  const Eigen::Vector3d e1 = refinement.end_target();
  const pi2kcca::ToolPositions m1 = robot.measure(refinement.mean());
  refinement.tell(m1.via, m1.end);
  ASSERT_TRUE(refinement.history()[1].accepted);
  Eigen::VectorXd dt(6), dm(6);
  dt << (t1 - t0).row(0).transpose(), e1 - e0;
  dm << (m1.via - m0.via).row(0).transpose(), m1.end - m0.end;
  EXPECT_LT((refinement.jacobian_estimate() * dt - dm).norm(), 1e-12);
  // And the via error shrinks: 0.5 degrees of yaw at ~0.9 m is ~8 mm before.
  EXPECT_GT(max_via_error_mm(task, m0), 5.0);
  EXPECT_LT(max_via_error_mm(task, robot.measure(refinement.mean())), 0.5);
}

TEST(Refinement, BadInputsAreRefusedByName) {
  const Task task = sawyer_with("base_offset_mm = [3.0, -2.0, 1.0]");
  const Eigen::MatrixXd start = task.dmp().weights();
  RefinementOptions options;
  options.trust_radius = 0.0;
  EXPECT_THROW(ErrorInformedRefinement(task, start, options), std::invalid_argument);
  EXPECT_THROW(ErrorInformedRefinement(task, Eigen::MatrixXd::Zero(2, 2)),
               std::invalid_argument);
  // A joint-space task: its cost has no tool targets.
  EXPECT_THROW(ErrorInformedRefinement(pi2kcca::load_task("scara-one-via"),
                                       pi2kcca::load_task("scara-one-via").dmp().weights()),
               std::invalid_argument);
  ErrorInformedRefinement refinement(task, start);
  try {
    refinement.tell(RowMatrixXd::Zero(2, 3), Eigen::Vector3d::Zero());
    FAIL() << "a wrong shape was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("measured via positions"), std::string::npos);
  }
  RowMatrixXd nan = RowMatrixXd::Zero(1, 3);
  nan(0, 1) = std::nan("");
  EXPECT_THROW(refinement.tell(nan, Eigen::Vector3d::Zero()), std::invalid_argument);
  EXPECT_TRUE(refinement.history().empty());
  EXPECT_EQ(refinement.mean(), start);
}
