#pragma once
// The task-space cost: Eq. (17) with its via and end terms measured on the tool instead of on
// the joints. Per roll-out, in SI units:
//   immediate, every step i < N:   0.5 (w_acc sum_d ydd_d(i)^2 + w_f sum_d a_f,d(i)^2)  (Eq. (17))
//   at each via time m:            w_via |p(q(m)) - p_v|^2
//                                  + w_rot (3 - tr(R_v^T R(q(m))))   if the point has a rotation
//   at the end N:                  w_end |p(q(N)) - p_g|^2 + w_end_vel sum_d yd_d(N)^2
//   every step (0 turns it off):   w_lim sum_d (excess of q_d beyond its position limits)^2
//                                  + w_vlim sum_d (excess of |yd_d| beyond its velocity limit)^2
// p(q) and R(q) are the tool frame's position and orientation by forward kinematics (KDL) of the
// chain; 3 - tr(R_v^T R) = 2 (1 - cos angle) ~ angle^2 for small angles. Costs stay per time step,
// so PI^2's cost-to-go (Eq. (3)) works unchanged.
//
// Why: Eq. (17) with joint-space via points is a sum of per-joint terms (J(W) = sum_d J_d(w_d)),
// so nothing couples the joints. A via point for the tool couples them through the kinematics,
// and leaves the arm free to choose how it gets there (docs/tasks.md, docs/results.md).

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/time_grid.hpp"
#include "pi2kcca/cost/cost.hpp"
#include "pi2kcca/dmp/dmp.hpp"
#include "pi2kcca/robots/kinematic_chain.hpp"

namespace pi2kcca {

/// The weights of the task-space cost. The defaults are chosen by the measurement in
/// docs/tasks.md ("Choosing the task-space weights").
struct TaskSpaceWeights {
  double acceleration = 1e7;      ///< w_acc on ydd^2, as Eq. (17) (the 0.5 is applied on top)
  double forcing = 1.0;           ///< w_f on a_f^2, as Eq. (17)
  double via = 1e16;              ///< w_via, per m^2 of the tool's distance from a via point
  /// w_rot, per rad^2 (small angles) of a via orientation error: 2 degrees cost what 2 mm do.
  double orientation = 3e13;
  double end = 1e16;              ///< w_end, per m^2 of the tool's distance from the end point
  double end_velocity = 1e3;      ///< w_end_vel, per (rad/s)^2 (or (m/s)^2) of final velocity
  /// w_lim, per rad^2 (or m^2) beyond a URDF position limit, every step (0: off). On by
  /// default, so that a learned movement stays executable: 0.1 rad beyond a limit for 10 steps
  /// costs what a 30 mm via miss does.
  double joint_limits = 1e14;
  /// w_vlim, per (rad/s)^2 (or (m/s)^2) beyond a URDF velocity limit, every step (0: off).
  double velocity_limits = 1e14;
};

/// A via point for the tool: its position (m, the chain's base frame) at `time` (s), and
/// optionally its orientation (a rotation matrix).
struct TaskSpaceViaPoint {
  double time = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  std::optional<Eigen::Matrix3d> rotation;
};

class TaskSpaceCost final : public Cost {
 public:
  /// The cost on `chain`'s tip link. `end_position` is p_g (m). Via times must lie on the grid
  /// inside the movement. Throws std::invalid_argument naming a bad weight, time or rotation.
  TaskSpaceCost(const KinematicChain& chain, const TimeGrid& grid,
                const Eigen::Vector3d& end_position,
                const std::vector<TaskSpaceViaPoint>& via_points,
                const TaskSpaceWeights& weights = {});
  /// A copy computes with a kinematics workspace of its own.
  TaskSpaceCost(const TaskSpaceCost& other);
  TaskSpaceCost& operator=(const TaskSpaceCost&) = delete;
  ~TaskSpaceCost() override;

  std::unique_ptr<Cost> clone() const override { return std::make_unique<TaskSpaceCost>(*this); }
  int n_dofs() const override { return chain_.n_joints(); }
  const TimeGrid& grid() const override { return grid_; }
  const KinematicChain& chain() const { return chain_; }
  const Eigen::Vector3d& end_position() const { return end_position_; }
  const std::vector<TaskSpaceViaPoint>& via_points() const { return via_points_; }
  /// The grid step of each via point.
  const std::vector<int>& via_steps() const { return via_steps_; }
  const TaskSpaceWeights& weights() const { return weights_; }

  std::string name() const override { return "TaskSpaceCost"; }
  /// Not a sum of per-joint terms: credit "per_joint" refuses it (supports_per_joint() false).
  std::string per_joint_refusal() const override {
    return "its via and end terms are on the tool's pose, which couples the joints through the "
           "forward kinematics, so its cost is not a sum of per-joint terms";
  }

  // evaluate() and breakdown() are Cost's. Thread-safe: calls on one object take turns on its
  // kinematics workspace (an optimiser has its own copy).

 private:
  struct Workspace;
  void evaluate_rows(const RowMatrixXd& y, const RowMatrixXd& yd, const RowMatrixXd& ydd,
                     const RowMatrixXd& af, int rollouts, double* costs, Eigen::Index stride,
                     CostBreakdown* parts) const override;

  KinematicChain chain_;
  TimeGrid grid_;
  Eigen::Vector3d end_position_;
  std::vector<TaskSpaceViaPoint> via_points_;
  std::vector<int> via_steps_;
  TaskSpaceWeights weights_;
  std::unique_ptr<Workspace> workspace_;
};

}  // namespace pi2kcca
