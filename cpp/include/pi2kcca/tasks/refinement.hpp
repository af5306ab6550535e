#pragma once
// Error-informed refinement (issue 26, item 3): learning on a robot that differs from its model
// from the tool positions the robot reports, one trial per iteration, instead of from costs of
// K perturbed roll-outs. Iterative learning control on the model's targets:
//
//   execute the current weights w_k on the robot; measure the tool at the via times and the end,
//   m_k (one stacked vector of 3 (V + 1) coordinates, m); its error e_k = m_k - p* (p* the
//   task's targets);
//   correct the model's targets t (what the planning model is asked to reach; t_0 = p*) by a
//   quasi-Newton step t_{k+1} = t_k - B^-1 e_k, B an estimate of d(measured)/d(target), I at
//   first and corrected from the observed pairs by Broyden's ("good") update;
//   re-solve the model's optimum for the moved targets (model_optimum on retargeted_cost(),
//   Levenberg-Marquardt warm-started from w_k): w_{k+1}.
//
// Where the robot is the model up to a rigid base error (the bulk of the gap presets' errors),
// the measured position is R (planned position) + b, so the true B is R: one step with B = I
// removes a pure translation to within the solver's tolerance, and Broyden learns the rotation.
// A trust region keeps a bad step from being kept: the step is at most `trust_radius` long, and
// a trial whose measured tool cost (w_via sum |e_v|^2 + w_end |e_end|^2, the task cost's own
// weights) is higher than the best one's is undone (the next step starts from the best trial's
// targets and weights, the radius halved). See docs/algorithms.md, "Error-informed refinement".

#include <Eigen/Core>

#include <memory>
#include <vector>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/cost/task_space_cost.hpp"
#include "pi2kcca/tasks/task.hpp"
#include "pi2kcca/tasks/warm_start.hpp"

namespace pi2kcca {

/// The task's task-space cost with its tool targets moved: the same chain, grid, weights, via
/// times and via orientations, the via positions `via_targets` (V x 3, m, one row per via point
/// in the task's order) and the end position `end_target` (3, m). Throws std::invalid_argument
/// for a task whose cost is not a TaskSpaceCost, a wrong shape or a value that is not finite.
std::shared_ptr<const TaskSpaceCost> retargeted_cost(const Task& task,
                                                     const RowMatrixXd& via_targets,
                                                     const Eigen::Vector3d& end_target);

/// The options of ErrorInformedRefinement.
struct RefinementOptions {
  /// Correct B (d measured / d target) by Broyden's update from the observed pairs; false keeps
  /// B = I (plain iterative learning control: the targets move by minus the measured error).
  bool broyden = true;
  /// Move the end target too (by the measured end error), not only the via targets. The DMP
  /// ends at its goal in joint space, but its weights move the last step's joints a little
  /// (docs/algorithms.md says how much), so the tool's end can be corrected within limits.
  bool correct_end = true;
  /// The largest move of the stacked targets in one iteration (m, Euclidean norm), > 0 and
  /// finite: the initial trust radius, and its cap.
  double trust_radius = 0.05;
  /// The re-solve of the model's optimum for moved targets (model_optimum).
  WarmStartOptions solver;
};

/// Throws std::invalid_argument naming the first bad field and its valid range.
void check_refinement_options(const RefinementOptions& options);

/// One iteration of ErrorInformedRefinement, recorded when its measurement was told.
struct RefinementRecord {
  /// The measured errors of the executed weights (mm): per via point, and at the end.
  std::vector<double> via_errors_mm;
  double end_error_mm = 0.0;
  /// The measured tool cost of the executed weights (the task cost's via and end weights on the
  /// measured errors; the end's only with correct_end).
  double tool_cost = 0.0;
  /// Whether the trial was kept as the best so far (false: undone, the radius halved).
  bool accepted = false;
  /// The next step's length (m) and the trust radius it was limited by (m).
  double step = 0.0, trust_radius = 0.0;
  /// Levenberg-Marquardt iterations of the re-solve, and the model cost it reached.
  int solver_iterations = 0;
  double model_cost = 0.0;
};

class ErrorInformedRefinement {
 public:
  /// Refinement of `task`'s DMP from `initial_weights` (D x M, finite; e.g. the model's warm
  /// start). The task's cost must be a TaskSpaceCost (the measured tool positions are its
  /// targets' units): std::invalid_argument otherwise, or for bad options.
  ErrorInformedRefinement(const Task& task, const Eigen::MatrixXd& initial_weights,
                          const RefinementOptions& options = {});

  /// The weights to execute next (D x M): the current mean.
  const Eigen::MatrixXd& mean() const { return mean_; }
  /// The measured tool positions of mean() on the robot: via (V x 3, m, the task's via order)
  /// and end (3, m). Updates B, the targets and mean(). Throws std::invalid_argument for a wrong
  /// shape or a value that is not finite (nothing changes then).
  void tell(const RowMatrixXd& via, const Eigen::Vector3d& end);

  /// The targets the model is asked to reach now: via (V x 3) and end (3), m.
  const RowMatrixXd& via_targets() const { return via_targets_; }
  const Eigen::Vector3d& end_target() const { return end_target_; }
  /// B, the estimate of d(measured)/d(target) over the corrected coordinates (3 V, plus 3 with
  /// correct_end; via points first, x y z each).
  const Eigen::MatrixXd& jacobian_estimate() const { return B_; }
  double trust_radius() const { return radius_; }
  const RefinementOptions& options() const { return options_; }
  /// One record per tell().
  const std::vector<RefinementRecord>& history() const { return history_; }

 private:
  Eigen::VectorXd stacked(const RowMatrixXd& via, const Eigen::Vector3d& end) const;
  void set_targets(const Eigen::VectorXd& t);

  Task task_;
  RefinementOptions options_;
  int V_ = 0, n_ = 0;  // via points; corrected coordinates
  Eigen::VectorXd goal_;  // p*, stacked (n_)
  double w_via_ = 0.0, w_end_ = 0.0;
  Eigen::MatrixXd mean_;
  RowMatrixXd via_targets_;
  Eigen::Vector3d end_target_ = Eigen::Vector3d::Zero();
  Eigen::VectorXd targets_;  // stacked (n_)
  Eigen::MatrixXd B_;
  double radius_ = 0.0;
  // The best trial so far: its targets, weights, measured positions (stacked) and tool cost.
  bool has_best_ = false;
  Eigen::VectorXd best_targets_, best_measured_;
  Eigen::MatrixXd best_weights_;
  double best_cost_ = 0.0;
  std::vector<RefinementRecord> history_;
};

}  // namespace pi2kcca
