#include "pi2kcca/tasks/success.hpp"

#include <algorithm>

#include "pi2kcca/tasks/actual_robot.hpp"

namespace pi2kcca {

SuccessTracker::SuccessTracker(const Task& task, int n_rollouts)
    : SuccessTracker(task, task.chain(), n_rollouts) {}

SuccessTracker::SuccessTracker(const ActualRobot& robot, int n_rollouts)
    : SuccessTracker(robot.task(), robot.chain(), n_rollouts) {}

SuccessTracker::SuccessTracker(const Task& task, const KinematicChain& chain, int n_rollouts)
    : task_(task),
      n_rollouts_(n_rollouts),
      rollout_(task.dmp(), task.grid(), 1),
      solver_(chain),
      columns_(task.dmp().n_basis(), task.dmp().n_dofs()) {
  require(n_rollouts >= 1, "n_rollouts (K) must be >= 1, got ", n_rollouts);
}

const TipErrors& SuccessTracker::observe(int iteration, const Eigen::MatrixXd& weights) {
  require(iteration > last_iteration_, "iterations must be observed in increasing order: ",
          iteration, " after ", last_iteration_);
  require_shape(weights, task_.dmp().n_dofs(), task_.dmp().n_basis(), "weights (D x M)");
  require_finite(weights, "weights");
  columns_ = weights.transpose();
  rollout_.run(columns_);
  last_ = task_.tip_errors(solver_, rollout_.positions());
  last_iteration_ = iteration;
  via_curve_.push_back(last_.via_mm.empty()
                           ? 0.0
                           : *std::max_element(last_.via_mm.begin(), last_.via_mm.end()));
  end_curve_.push_back(last_.end_mm);
  if (last_.within_tolerances && !first_) first_ = iteration;
  return last_;
}

std::optional<long long> SuccessTracker::rollouts_to_success() const {
  if (!first_) return std::nullopt;
  return static_cast<long long>(*first_) * n_rollouts_;
}

}  // namespace pi2kcca
