#pragma once
// The cost of the paper's experiments, Eq. (17), per joint d:
//   immediate, every step i < N:   0.5 (w_acc ydd_d(i)^2 + w_f a_f,d(i)^2)
//   at each via time m:            w_via (y_d(m) - y_v,d)^2
//   at the end N:                  w_end (yd_d(N)^2 + (y_d(N) - y_g,d)^2)
// summed over the joints. Costs are returned per time step so that the cost-to-go of Eq. (3)
// can be formed: the immediate cost of step n and any via cost of step n sit in column n, the
// terminal cost in the last column.

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/time_grid.hpp"
#include "pi2kcca/cost/cost.hpp"
#include "pi2kcca/dmp/dmp.hpp"

namespace pi2kcca {

/// The weights of Eq. (17); the defaults are the paper's.
struct CostWeights {
  double acceleration = 1e7;  ///< w_acc on ydd^2 (the 0.5 of Eq. (17) is applied on top)
  double forcing = 1.0;       ///< w_f on a_f^2 (1 in the paper)
  double via = 1e11;          ///< w_via on the squared via-point error
  double end = 1e3;           ///< w_end on the final velocity and position error
};

/// A joint-space via point: the movement should pass `position` (D) at `time` seconds.
struct ViaPoint {
  double time;
  Eigen::VectorXd position;
};

class ViaPointCost final : public Cost {
 public:
  /// `goal` (D) is y_g of Eq. (17). Via times must lie on the grid inside the movement.
  ViaPointCost(const TimeGrid& grid, const Eigen::VectorXd& goal,
               const std::vector<ViaPoint>& via_points, const CostWeights& weights = {});

  std::unique_ptr<Cost> clone() const override { return std::make_unique<ViaPointCost>(*this); }
  int n_dofs() const override { return static_cast<int>(goal_.size()); }
  const TimeGrid& grid() const override { return grid_; }
  const Eigen::VectorXd& goal() const { return goal_; }
  const std::vector<ViaPoint>& via_points() const { return via_points_; }
  /// The grid step of each via point.
  const std::vector<int>& via_steps() const { return via_steps_; }
  const CostWeights& weights() const { return weights_; }

  // evaluate() and breakdown() are Cost's; breakdown's `limits` is 0.

  std::string name() const override { return "ViaPointCost"; }
  /// Eq. (17) is a sum of per-joint terms: joint d's per-step cost is
  /// 0.5 (w_acc ydd_d^2 + w_f a_f,d^2) + w_via (y_d(m) - y_v,d)^2 + w_end (yd_d(N)^2 +
  /// (y_d(N) - y_g,d)^2), each term where the summed cost has it (evaluate_per_joint).
  bool supports_per_joint() const override { return true; }

 private:
  void evaluate_rows(const RowMatrixXd& y, const RowMatrixXd& yd, const RowMatrixXd& ydd,
                     const RowMatrixXd& af, int rollouts, double* costs, Eigen::Index stride,
                     CostBreakdown* parts) const override;
  void evaluate_joint_rows(const RowMatrixXd& y, const RowMatrixXd& yd, const RowMatrixXd& ydd,
                           const RowMatrixXd& af, int rollouts, double* costs,
                           Eigen::Index stride) const override;

  TimeGrid grid_;
  Eigen::VectorXd goal_;
  std::vector<ViaPoint> via_points_;
  std::vector<int> via_steps_;
  CostWeights weights_;
};

}  // namespace pi2kcca
