#pragma once
// The robot that executes a task's roll-outs when it differs from the planning model: the
// task's chain with calibration errors (robots/calibration.hpp), drawn for a run from its seed
// or fixed by the task file's [robot.actual] (docs/tasks.md, "A robot beside the model").
//
// The planning model is what the library knows (Task::chain(), Task::cost()); the actual robot
// is what a roll-out measures. Its cost is the task's cost (the same class, weights and
// targets) with the actual robot's forward kinematics, so that an Optimizer constructed with
// ActualRobot::cost() performs its roll-outs "on the robot". Only the task-space cost is
// affected by the robot's geometry, which is why the parser refuses [robot.actual] on a
// joint-space task.

#include <Eigen/Core>
#include <cstdint>
#include <memory>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/cost/task_space_cost.hpp"
#include "pi2kcca/robots/calibration.hpp"
#include "pi2kcca/robots/kinematic_chain.hpp"
#include "pi2kcca/tasks/task.hpp"

namespace pi2kcca {

/// Where the actual robot's tool was: at each via time and at the end (m, the task's base
/// frame), as a tracker of the tool (a camera, a laser tracker) would measure it.
struct ToolPositions {
  /// One row per via point, at its time (V x 3).
  RowMatrixXd via;
  /// At the last step (3).
  Eigen::Vector3d end = Eigen::Vector3d::Zero();
};

class ActualRobot {
 public:
  /// The task's actual robot with its errors drawn from `seed` (the file's seed, if it fixes
  /// one, wins). Throws std::invalid_argument if the task has no [robot.actual].
  ActualRobot(const Task& task, std::uint64_t seed);

  /// The seed the errors were drawn from (the file's or the run's).
  std::uint64_t seed() const { return seed_; }
  const CalibrationErrors& errors() const { return errors_; }
  /// The perturbed chain: the same joints and limits as the task's, the actual geometry.
  const KinematicChain& chain() const { return chain_; }
  /// The task's cost measured on this robot: a TaskSpaceCost with the task's weights, via and
  /// end targets, on chain(). Thread-safe as TaskSpaceCost (calls take turns on its workspace;
  /// an Optimizer keeps its own copy).
  const TaskSpaceCost& cost() const { return *cost_; }

  /// Task::evaluate, Task::tip_errors and Task::end_effector_path with the actual robot's
  /// forward kinematics (the true tool positions): trajectories on the task's grid (N x n),
  /// weights (D x M) of the task's DMP. Thread-safe: each call has its own kinematics workspace.
  TaskReport evaluate(const Trajectory& trajectory) const;
  TipErrors tip_errors(const Trajectory& trajectory) const;
  TipErrors tip_errors(const Eigen::MatrixXd& weights) const;
  RowMatrixXd end_effector_path(const RowMatrixXd& positions) const;
  /// The tool's positions at the via times and the end, for a trajectory on the task's grid,
  /// or for the movement of the task's DMP with weights (D x M).
  ToolPositions measure(const Trajectory& trajectory) const;
  ToolPositions measure(const Eigen::MatrixXd& weights) const;

  /// The task this robot executes (a copy).
  const Task& task() const { return task_; }

 private:
  Task task_;
  std::uint64_t seed_;
  CalibrationErrors errors_;
  KinematicChain chain_;
  std::shared_ptr<const TaskSpaceCost> cost_;
};

}  // namespace pi2kcca
