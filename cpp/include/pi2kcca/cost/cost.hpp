#pragma once
// What the optimiser minimises: a cost per time step of each roll-out, so that the cost-to-go of
// Eq. (3) can be formed. Two costs ship with pi2kcca (docs/tasks.md):
//   ViaPointCost   (via_point_cost.hpp)   the paper's Eq. (17) on joint-space via points;
//   TaskSpaceCost  (task_space_cost.hpp)  the same acceleration and forcing terms, with the via
//                                         and end terms on the tool's pose (forward kinematics).
// A cost is a constant description; evaluating it allocates nothing. A user's own C++ cost
// derives from Cost and can drive Optimizer::step() like the built-in ones.

#include <Eigen/Core>

#include <memory>
#include <string>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/time_grid.hpp"
#include "pi2kcca/dmp/dmp.hpp"

namespace pi2kcca {

/// A cost's parts, summed over time and joints, for reporting. For Eq. (17) `via` and `end` are
/// its via and terminal terms; for the task-space cost `via` includes the via orientation terms,
/// `end` the terminal position and velocity terms, and `limits` the limit penalties.
struct CostBreakdown {
  double acceleration = 0, forcing = 0, via = 0, end = 0, limits = 0;
  double total() const { return acceleration + forcing + via + end + limits; }
};

class Cost {
 public:
  virtual ~Cost() = default;

  /// A copy of the same kind (the optimiser keeps its own).
  virtual std::unique_ptr<Cost> clone() const = 0;
  /// D, the joints of the trajectories it scores.
  virtual int n_dofs() const = 0;
  virtual const TimeGrid& grid() const = 0;
  int n_steps() const { return grid().n_steps(); }

  /// Per-step costs of the first `costs.rows()` roll-outs of a batch: costs is K x N, row k.
  /// Allocates nothing.
  void evaluate(const DmpRollout& rollouts, Eigen::Ref<RowMatrixXd> costs) const;
  /// The same for one trajectory: (N).
  Eigen::VectorXd evaluate(const Trajectory& trajectory) const;
  /// The parts for one trajectory; their total() equals evaluate(trajectory).sum().
  CostBreakdown breakdown(const Trajectory& trajectory) const;

  /// The cost's name in messages ("ViaPointCost", "TaskSpaceCost", ...).
  virtual std::string name() const { return "this cost"; }
  /// Whether the cost is a sum of per-joint terms, J(W) = sum_d J_d(w_d), each of which it can
  /// report per step (evaluate_per_joint): what the optimiser's credit "per_joint" needs.
  virtual bool supports_per_joint() const { return false; }
  /// Why it cannot report per-joint terms (for the refusal of credit "per_joint"); unused when
  /// supports_per_joint().
  virtual std::string per_joint_refusal() const {
    return "it does not report its terms per joint";
  }
  /// Per-joint per-step costs of the first `costs.rows()` roll-outs of a batch: costs is
  /// K x (D N), row k, columns d N .. d N + N - 1 joint d's costs c_{k,d,i} (the memory of a
  /// (K, D, N) array in C order). Summed over d they are evaluate()'s, to rounding. Throws
  /// std::invalid_argument unless supports_per_joint(). Allocates nothing.
  void evaluate_per_joint(const DmpRollout& rollouts, Eigen::Ref<RowMatrixXd> costs) const;
  /// The same for one trajectory: D x N, row d joint d's per-step costs.
  RowMatrixXd evaluate_per_joint(const Trajectory& trajectory) const;

 protected:
  Cost() = default;
  Cost(const Cost&) = default;
  Cost& operator=(const Cost&) = default;

  /// What a cost implements: the per-step costs of the first `rollouts` roll-outs from buffers
  /// laid out as DmpRollout's (N rows; row n holds roll-out k's joints in columns k D .. k D +
  /// D - 1), into row k of `costs`, rows `stride` apart; and, if `parts` is not null, their
  /// parts added into it. The shapes are checked by the caller. Allocates nothing when `parts`
  /// is null.
  virtual void evaluate_rows(const RowMatrixXd& y, const RowMatrixXd& yd, const RowMatrixXd& ydd,
                             const RowMatrixXd& af, int rollouts, double* costs,
                             Eigen::Index stride, CostBreakdown* parts) const = 0;
  /// What a cost that supports_per_joint() implements: as evaluate_rows, with joint d's
  /// per-step costs of roll-out k at costs + k stride + d N. The default refuses.
  virtual void evaluate_joint_rows(const RowMatrixXd& y, const RowMatrixXd& yd,
                                   const RowMatrixXd& ydd, const RowMatrixXd& af, int rollouts,
                                   double* costs, Eigen::Index stride) const;

 private:
  void check_trajectory(const Trajectory& trajectory) const;
  void require_per_joint() const;
};

namespace detail {

/// Eq. (17)'s immediate cost w_acc sum_d ydd_d^2 + w_f sum_d a_f,d^2 of every step but the last
/// (which has none: its entry is set to 0), for `rollouts` roll-outs laid out as DmpRollout's
/// buffers (row n, column k D + d; `columns` per row): row k of `costs`, rows `stride` apart.
/// w_acc and w_f include Eq. (17)'s 0.5. Shared by both built-in costs; allocates nothing.
void immediate_costs(int steps, int rollouts, int dofs, int columns, const double* ydd,
                     const double* af, double w_acc, double w_f, double* costs,
                     std::ptrdiff_t stride);

/// Adds the two parts of the immediate cost of one roll-out (as immediate_costs computes them)
/// to `parts`: for breakdown(), not a hot path.
void add_immediate_parts(int steps, int dofs, int columns, const double* ydd, const double* af,
                         double w_acc, double w_f, CostBreakdown& parts);

}  // namespace detail

}  // namespace pi2kcca
