#pragma once
// Warm starts from the model (issue 25, item 2): DMP weights computed from what the library
// already knows about a task (its cost, its kinematics), to start learning from instead of the
// demonstration's weights. Two methods, both returning a WarmStartResult:
//
//   model_warm_start      minimises the task's own cost J(w) (Eq. (17) or the task-space cost)
//                         over the DMP weights w (D x M) by Levenberg-Marquardt, from the
//                         demonstration's weights. J is written as a sum of squared residuals
//                         (CostResiduals); the DMP's trajectory is affine in w, so its
//                         derivatives with respect to w are computed once, exactly, and the
//                         task-space terms chain them with KDL's Jacobian.
//   kinematic_warm_start  the cheap variant: the joint-space via configurations the task holds
//                         (IK of its Cartesian via points), a piecewise minimum-jerk joint path
//                         through start, via points and end, and the weights whose movement
//                         fits that path's positions best (linear least squares).
//
// See docs/tasks.md, "Warm start", for what each one measures on the presets.

#include <Eigen/Core>

#include <memory>
#include <string>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/tasks/task.hpp"

namespace pi2kcca {

/// How model_warm_start stops. The tolerances are MINPACK's (Eigen's LevenbergMarquardt).
struct WarmStartOptions {
  /// The largest max_iterations accepted: more is a mistake rather than a request.
  static constexpr int kMaxIterations = 100000;

  /// Levenberg-Marquardt iterations (each one Jacobian and one QR factorisation), in
  /// [1, kMaxIterations]. Cost evaluations are capped at 20 per iteration.
  int max_iterations = 200;
  /// Stop when the actual and the predicted relative reduction of J in a step are both at most
  /// this (MINPACK's ftol), in [0, 1).
  double function_tolerance = 1e-10;
  /// Stop when the trust region is at most this fraction of the (scaled) weights' norm
  /// (MINPACK's xtol), in [0, 1).
  double parameter_tolerance = 1e-10;
  /// Stop when the cosine between the residuals and every Jacobian column is at most this
  /// (MINPACK's gtol), in [0, 1).
  double gradient_tolerance = 0.0;
};

/// Throws std::invalid_argument naming the first bad field of `options` and its valid range.
void check_warm_start_options(const WarmStartOptions& options);

/// What a warm start produced.
struct WarmStartResult {
  /// "model" or "kinematic".
  std::string method;
  /// The DMP weights (D x M) to start from: the task's DMP with these weights.
  Eigen::MatrixXd weights;
  /// J (the task's cost, Task::cost(), on the rolled-out movement) with the demonstration's
  /// weights, and with `weights`.
  double initial_cost = 0.0, cost = 0.0;
  /// Levenberg-Marquardt iterations (Jacobians) and cost evaluations; 0 for "kinematic".
  int iterations = 0, evaluations = 0;
  /// Why it stopped, in words (e.g. "converged: relative reduction of J below
  /// function_tolerance"), or how the kinematic weights were computed.
  std::string status;
  /// Wall time of the call (s), setting-up included.
  double seconds = 0.0;
};

/// The task's cost as a sum of squared residuals, J(w) = sum_j r_j(w)^2, with the exact
/// Jacobian dr/dw: what Levenberg-Marquardt minimises. Each term of the cost is one weighted
/// square (residual sqrt(weight) x value): Eq. (17)'s 0.5 w_acc ydd^2 and 0.5 w_f a_f^2 at
/// every step but the last, per joint; the via and end terms per joint (ViaPointCost) or per
/// coordinate of the tool's position (TaskSpaceCost); an orientation term w_rot (3 - tr(R_v^T
/// R)) as the nine entries of sqrt(w_rot / 2) (R - R_v), since |R - R_v|_F^2 = 2 (3 - tr(R_v^T
/// R)); the limit penalties as squared hinges, sqrt(w_lim) max(0, q - hi, lo - q) and
/// sqrt(w_vlim) max(0, |yd| - vmax) per step and joint (rows only for weights > 0).
///
/// Parameters are the weights (D x M) flattened row by row: entry d M + i is w_{d,i}.
/// A workspace (it keeps a roll-out and a kinematics solver): one per thread.
class CostResiduals {
 public:
  /// For `task`'s DMP and cost, which must be a ViaPointCost or a TaskSpaceCost (a cost of
  /// one's own has no residual form here: std::invalid_argument naming it). Rolls out M + 1
  /// weight matrices once for the DMP's affine map from weights to trajectory.
  explicit CostResiduals(const Task& task);
  /// The same for another `cost` of the task's DMP and grid (a ViaPointCost or a
  /// TaskSpaceCost with the task's joints and grid, e.g. retargeted_cost() of
  /// tasks/refinement.hpp): std::invalid_argument if its joints or grid differ.
  CostResiduals(const Task& task, const Cost& cost);
  ~CostResiduals();
  CostResiduals(CostResiduals&&) noexcept;
  CostResiduals& operator=(CostResiduals&&) noexcept;

  /// The number of residuals and of parameters (D M).
  int n_residuals() const;
  int n_parameters() const;

  /// r(w) for weights (D x M): its squared norm is the cost's total on the movement
  /// task.dmp().rollout(weights, task.grid()), to rounding.
  Eigen::VectorXd residuals(const Eigen::MatrixXd& weights);
  /// dr/dw (n_residuals x D M) at weights (D x M). The hinges' derivative is taken as 0 where
  /// they are exactly 0.
  Eigen::MatrixXd jacobian(const Eigen::MatrixXd& weights);

  /// The same on the flattened weights (D M). Nothing is checked.
  void residuals(const Eigen::VectorXd& w, Eigen::VectorXd& r);
  void jacobian(const Eigen::VectorXd& w, Eigen::MatrixXd& jacobian);

  /// The same least-squares problem in D M + 1 rows, what the solver works on: `r` (D M + 1)
  /// and `jacobian` (D M + 1 x D M) are the last and the other columns of the triangular factor
  /// R of the QR factorisation [J(w) | r(w)] = Q R, so that |r|^2 = J(w), and the Gauss-Newton
  /// and Levenberg-Marquardt steps (which need only J^T J, J^T r and |r|) are those of the
  /// full problem. Cheap because most rows have a constant Jacobian (the acceleration and
  /// forcing terms, and every row of Eq. (17)): their factor is computed once, and only the
  /// tool's rows and the limit hinges beyond a limit are factorised at w. On the Sawyer this
  /// replaces a QR of 7,224 x 60 by one of about 70 x 61.
  void compressed(const Eigen::VectorXd& w, Eigen::VectorXd& r, Eigen::MatrixXd& jacobian);

  /// The DMP's sensitivities, constant because the integration is linear in w (dmp.cpp):
  /// d y(n, d) / d w_{d,i} (N x D M, column d M + i; zero for other joints' weights), and the
  /// same for the velocities, accelerations and forcing.
  const RowMatrixXd& position_sensitivity() const;
  const RowMatrixXd& velocity_sensitivity() const;
  const RowMatrixXd& acceleration_sensitivity() const;
  const RowMatrixXd& forcing_sensitivity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Minimises the task's cost over the DMP weights by Levenberg-Marquardt (Eigen's
/// unsupported LevenbergMarquardt module), from the demonstration's weights
/// (task.dmp().weights()). Throws std::invalid_argument for bad options or a cost without a
/// residual form (see CostResiduals).
WarmStartResult model_warm_start(const Task& task, const WarmStartOptions& options = {});

/// The same minimisation of another `cost` of the task's DMP and grid (see CostResiduals)
/// from `initial_weights` (D x M, finite): model_warm_start(task, options) is
/// model_optimum(task, task.cost(), task.dmp().weights(), options), bit for bit. The result's
/// initial_cost and cost are `cost`'s. Used by error-informed refinement (tasks/refinement.hpp)
/// to re-solve the model's optimum for moved targets from the current weights.
WarmStartResult model_optimum(const Task& task, const Cost& cost,
                              const Eigen::MatrixXd& initial_weights,
                              const WarmStartOptions& options = {});

/// IK at the via times (TaskViaPoint::q, solved when the task was built), a piecewise
/// minimum-jerk joint path through the start, the via points and the end, each piece from rest
/// to rest (zero velocity and acceleration at every knot), and the weights whose DMP movement
/// fits that path's positions at every grid step best (linear least squares per joint). Joints
/// whose goal equals their start (no forcing term) keep the demonstration's weights.
WarmStartResult kinematic_warm_start(const Task& task);

}  // namespace pi2kcca
