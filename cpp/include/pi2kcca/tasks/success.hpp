#pragma once
// Success in millimetres over a run: after every update, whether the noise-free mean meets the
// task's tolerances (TaskConfig::tolerances), the first iteration and roll-out count at which it
// did, and the tool's errors along the way. The tracker is the workspace (a one-roll-out buffer
// and a kinematics solver, made once); the Task it follows is the constant model. One tracker
// per run and thread. The errors are those of the planning model's tool, or of a task's actual
// robot (ActualRobot, tasks/actual_robot.hpp): where the roll-outs run on that robot, success is
// what its tool did.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "pi2kcca/dmp/dmp.hpp"
#include "pi2kcca/robots/kinematics_solver.hpp"
#include "pi2kcca/tasks/task.hpp"

namespace pi2kcca {

class ActualRobot;

class SuccessTracker {
 public:
  /// Follows runs of `task` (which must outlive the tracker) with K = `n_rollouts` perturbed
  /// roll-outs per iteration: the roll-outs to success are K times the first iteration that
  /// met the tolerances (the noise-free evaluations of the mean are not counted).
  SuccessTracker(const Task& task, int n_rollouts);
  /// The same on a task's actual robot (which must outlive the tracker): the errors of its
  /// tool, its forward kinematics on its perturbed chain (ActualRobot::tip_errors), against
  /// the task's targets and tolerances.
  SuccessTracker(const ActualRobot& robot, int n_rollouts);

  /// The mean weights (D x M) after `iteration` updates (0 for the initial DMP); iterations
  /// must be observed in increasing order. Returns that mean's errors.
  const TipErrors& observe(int iteration, const Eigen::MatrixXd& weights);

  /// The first observed iteration whose mean met the tolerances, and K times it.
  std::optional<int> first_iteration() const { return first_; }
  std::optional<long long> rollouts_to_success() const;
  /// Whether the last observed mean meets them.
  bool at_end() const { return last_.within_tolerances; }
  const TipErrors& last_errors() const { return last_; }
  /// Per observed iteration: the largest via error and the end error (mm).
  const std::vector<double>& max_via_error_curve_mm() const { return via_curve_; }
  const std::vector<double>& end_error_curve_mm() const { return end_curve_; }

 private:
  // Measures `task`'s tool on `chain`: the task's own, or an actual robot's.
  SuccessTracker(const Task& task, const KinematicChain& chain, int n_rollouts);

  const Task& task_;
  int n_rollouts_;
  DmpRollout rollout_;
  KinematicsSolver solver_;
  Eigen::MatrixXd columns_;  // M x D: the weights as DmpRollout::run takes them
  std::optional<int> first_;
  int last_iteration_ = -1;
  TipErrors last_;
  std::vector<double> via_curve_, end_curve_;
};

}  // namespace pi2kcca
