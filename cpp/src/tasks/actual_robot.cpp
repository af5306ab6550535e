#include "pi2kcca/tasks/actual_robot.hpp"

#include <string>
#include <utility>

#include "pi2kcca/robots/kinematics_solver.hpp"

namespace pi2kcca {

namespace {

// The errors of the task's [robot.actual] for `seed`; the task has checked the spec when it was
// built.
CalibrationErrors draw_errors(const Task& task, std::uint64_t seed) {
  require(task.has_actual_robot(), "task '", task.name(),
          "' has no actual robot: its file has no [robot.actual] table (docs/tasks.md, \"A "
          "robot beside the model\")");
  return task.config().actual_robot->draw(task.chain(), seed);
}

}  // namespace

ActualRobot Task::actual_robot(std::uint64_t seed) const { return ActualRobot(*this, seed); }

ActualRobot::ActualRobot(const Task& task, std::uint64_t seed)
    : task_(task),
      seed_(task.has_actual_robot() ? task.config().actual_robot->seed.value_or(seed) : seed),
      errors_(draw_errors(task, seed)),
      chain_(perturbed_chain(task.chain(), errors_)) {
  // The parser admits [robot.actual] only with the task-space cost: Eq. (17) in joint space is
  // on the commanded joints, which the robot's geometry does not change.
  const auto* model = dynamic_cast<const TaskSpaceCost*>(&task.cost());
  require(model != nullptr, "task '", task.name(), "' has an actual robot but a ",
          task.cost().name(), ", whose value the robot's geometry does not change");
  cost_ = std::make_shared<const TaskSpaceCost>(chain_, model->grid(), model->end_position(),
                                                model->via_points(), model->weights());
}

TaskReport ActualRobot::evaluate(const Trajectory& trajectory) const {
  return task_.evaluate(trajectory, *cost_, chain_);
}

TipErrors ActualRobot::tip_errors(const Trajectory& trajectory) const {
  require_shape(trajectory.positions, task_.grid().n_steps(), task_.n_joints(),
                "trajectory positions (N x n)");
  KinematicsSolver solver(chain_);
  return task_.tip_errors(solver, trajectory.positions);
}

TipErrors ActualRobot::tip_errors(const Eigen::MatrixXd& weights) const {
  return tip_errors(task_.dmp().rollout(weights, task_.grid()));
}

RowMatrixXd ActualRobot::end_effector_path(const RowMatrixXd& positions) const {
  require(positions.cols() == task_.n_joints(), "joint positions must have ", task_.n_joints(),
          " columns, one per joint (", join_names(task_.joint_names()), "), got ",
          positions.cols());
  require_finite(positions, "joint positions");
  KinematicsSolver solver(chain_);
  return solver.positions(positions);
}

ToolPositions ActualRobot::measure(const Trajectory& trajectory) const {
  const RowMatrixXd& q = trajectory.positions;
  const int steps = task_.grid().n_steps();
  require_shape(q, steps, task_.n_joints(), "trajectory positions (N x n)");
  require_finite(q, "trajectory positions");
  KinematicsSolver solver(chain_);
  const std::vector<TaskViaPoint>& via = task_.via_points();
  ToolPositions out;
  out.via.resize(static_cast<Eigen::Index>(via.size()), 3);
  Eigen::Vector3d p;
  for (size_t v = 0; v < via.size(); ++v) {
    solver.tip_pose(&q(via[v].step, 0), p);
    out.via.row(static_cast<Eigen::Index>(v)) = p.transpose();
  }
  solver.tip_pose(&q(steps - 1, 0), out.end);
  return out;
}

ToolPositions ActualRobot::measure(const Eigen::MatrixXd& weights) const {
  return measure(task_.dmp().rollout(weights, task_.grid()));
}

}  // namespace pi2kcca
