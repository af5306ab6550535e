#include "pi2kcca/tasks/refinement.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/LU>
#include <Eigen/SVD>

namespace pi2kcca {

namespace {

const TaskSpaceCost& tool_cost_of(const Task& task, const char* what) {
  const auto* cost = dynamic_cast<const TaskSpaceCost*>(&task.cost());
  require(cost != nullptr, what, " needs a task-space cost ([cost] space = \"task\"): the "
          "measured tool positions are its targets; the task '", task.name(), "' has a ",
          task.cost().name());
  return *cost;
}

// B's condition number beyond which the Broyden estimate is taken as lost and reset to I: a
// nearly singular B would turn a millimetre of error into a step of metres.
constexpr double kMaxCondition = 1e6;
// Target moves shorter than this (m) carry no secant information above rounding.
constexpr double kMinSecant = 1e-12;

}  // namespace

std::shared_ptr<const TaskSpaceCost> retargeted_cost(const Task& task,
                                                     const RowMatrixXd& via_targets,
                                                     const Eigen::Vector3d& end_target) {
  const TaskSpaceCost& cost = tool_cost_of(task, "retargeted_cost");
  const auto V = static_cast<Eigen::Index>(cost.via_points().size());
  require_shape(via_targets, V, 3, "via targets (V x 3)");
  require_finite(via_targets, "via targets");
  require_finite(end_target, "end target");
  std::vector<TaskSpaceViaPoint> via = cost.via_points();
  for (Eigen::Index v = 0; v < V; ++v) via[v].position = via_targets.row(v).transpose();
  return std::make_shared<TaskSpaceCost>(cost.chain(), cost.grid(), end_target, via,
                                         cost.weights());
}

void check_refinement_options(const RefinementOptions& o) {
  require(std::isfinite(o.trust_radius) && o.trust_radius > 0.0,
          "RefinementOptions.trust_radius must be a finite length > 0 (m), got ", o.trust_radius);
  check_warm_start_options(o.solver);
}

ErrorInformedRefinement::ErrorInformedRefinement(const Task& task,
                                                 const Eigen::MatrixXd& initial_weights,
                                                 const RefinementOptions& options)
    : task_(task), options_(options) {
  check_refinement_options(options);
  const TaskSpaceCost& cost = tool_cost_of(task, "error-informed refinement");
  require_shape(initial_weights, task.dmp().n_dofs(), task.dmp().n_basis(),
                "initial weights (D x M)");
  require_finite(initial_weights, "initial weights");
  V_ = static_cast<int>(cost.via_points().size());
  n_ = 3 * V_ + (options.correct_end ? 3 : 0);
  via_targets_.resize(V_, 3);
  for (int v = 0; v < V_; ++v) via_targets_.row(v) = cost.via_points()[v].position.transpose();
  end_target_ = cost.end_position();
  goal_ = stacked(via_targets_, end_target_);
  targets_ = goal_;
  w_via_ = cost.weights().via;
  w_end_ = cost.weights().end;
  mean_ = initial_weights;
  B_ = Eigen::MatrixXd::Identity(n_, n_);
  radius_ = options.trust_radius;
}

Eigen::VectorXd ErrorInformedRefinement::stacked(const RowMatrixXd& via,
                                                 const Eigen::Vector3d& end) const {
  Eigen::VectorXd out(n_);
  for (int v = 0; v < V_; ++v) out.segment<3>(3 * v) = via.row(v).transpose();
  if (options_.correct_end) out.segment<3>(3 * V_) = end;
  return out;
}

void ErrorInformedRefinement::set_targets(const Eigen::VectorXd& t) {
  targets_ = t;
  for (int v = 0; v < V_; ++v) via_targets_.row(v) = t.segment<3>(3 * v).transpose();
  if (options_.correct_end) end_target_ = t.segment<3>(3 * V_);
}

void ErrorInformedRefinement::tell(const RowMatrixXd& via, const Eigen::Vector3d& end) {
  require_shape(via, V_, 3, "measured via positions (V x 3)");
  require_finite(via, "measured via positions");
  require_finite(end, "measured end position");
  const TaskSpaceCost& cost = tool_cost_of(task_, "error-informed refinement");

  RefinementRecord record;
  for (int v = 0; v < V_; ++v)
    record.via_errors_mm.push_back(
        1000.0 * (via.row(v).transpose() - cost.via_points()[v].position).norm());
  record.end_error_mm = 1000.0 * (end - cost.end_position()).norm();
  const Eigen::VectorXd measured = stacked(via, end);
  const Eigen::VectorXd error = measured - goal_;
  // The measured part of the task's cost that the targets act on (its own weights).
  double tool_cost = w_via_ * error.head(3 * V_).squaredNorm();
  if (options_.correct_end) tool_cost += w_end_ * error.tail(3).squaredNorm();
  record.tool_cost = tool_cost;

  if (has_best_) {
    // Broyden's ("good") update from the step just tried, from the best trial's targets to
    // these: B += (dm - B dt) dt^T / (dt^T dt), the least change of B that explains it.
    const Eigen::VectorXd dt = targets_ - best_targets_, dm = measured - best_measured_;
    if (options_.broyden && dt.norm() > kMinSecant) {
      B_ += (dm - B_ * dt) * dt.transpose() / dt.squaredNorm();
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(B_);
      const Eigen::VectorXd& s = svd.singularValues();
      if (!(s[n_ - 1] > 0.0 && s[0] / s[n_ - 1] <= kMaxCondition))
        B_ = Eigen::MatrixXd::Identity(n_, n_);
    }
    record.accepted = tool_cost <= best_cost_;
    if (!record.accepted) radius_ = 0.5 * dt.norm();  // undo, and try a shorter step
  } else {
    record.accepted = true;
  }
  if (record.accepted) {
    if (has_best_) radius_ = std::min(options_.trust_radius, 2.0 * radius_);
    has_best_ = true;
    best_targets_ = targets_;
    best_measured_ = measured;
    best_weights_ = mean_;
    best_cost_ = tool_cost;
  }

  // The quasi-Newton step from the best trial, within the trust radius.
  Eigen::VectorXd step = -B_.fullPivLu().solve(best_measured_ - goal_);
  if (step.norm() > radius_) step *= radius_ / step.norm();
  record.step = step.norm();
  record.trust_radius = radius_;
  const Eigen::VectorXd next = best_targets_ + step;
  RowMatrixXd next_via(V_, 3);
  for (int v = 0; v < V_; ++v) next_via.row(v) = next.segment<3>(3 * v).transpose();
  const Eigen::Vector3d next_end =
      options_.correct_end ? Eigen::Vector3d(next.segment<3>(3 * V_)) : cost.end_position();
  const auto moved = retargeted_cost(task_, next_via, next_end);
  const WarmStartResult solved = model_optimum(task_, *moved, best_weights_, options_.solver);
  record.solver_iterations = solved.iterations;
  record.model_cost = solved.cost;
  set_targets(next);
  mean_ = solved.weights;
  history_.push_back(std::move(record));
}

}  // namespace pi2kcca
