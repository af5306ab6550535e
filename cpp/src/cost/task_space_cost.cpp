#include "pi2kcca/cost/task_space_cost.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>
#include <utility>

#include "pi2kcca/robots/kinematics_solver.hpp"

namespace pi2kcca {

// The mutable part: KDL writes into the chain it computes on (kinematics_solver.hpp), so each
// cost object has a solver of its own, and concurrent calls on one object take turns.
struct TaskSpaceCost::Workspace {
  explicit Workspace(const KinematicChain& chain) : solver(chain) {}
  std::mutex mutex;
  KinematicsSolver solver;
};

TaskSpaceCost::TaskSpaceCost(const KinematicChain& chain, const TimeGrid& grid,
                             const Eigen::Vector3d& end_position,
                             const std::vector<TaskSpaceViaPoint>& via_points,
                             const TaskSpaceWeights& weights)
    : chain_(chain),
      grid_(grid),
      end_position_(end_position),
      via_points_(via_points),
      weights_(weights),
      workspace_(std::make_unique<Workspace>(chain)) {
  require_finite(end_position, "end position");
  for (const auto& [value, name] :
       {std::pair{weights.acceleration, "acceleration"}, std::pair{weights.forcing, "forcing"},
        std::pair{weights.via, "via"}, std::pair{weights.orientation, "orientation"},
        std::pair{weights.end, "end"}, std::pair{weights.end_velocity, "end_velocity"},
        std::pair{weights.joint_limits, "joint_limits"},
        std::pair{weights.velocity_limits, "velocity_limits"}}) {
    require_finite(value, std::string("cost weight '") + name + "'");
    require(value >= 0.0, "cost weight '", name, "' must be >= 0, got ", value);
  }
  for (size_t v = 0; v < via_points.size(); ++v) {
    const std::string what = "via point " + std::to_string(v + 1);
    require_finite(via_points[v].position, what + " position");
    if (via_points[v].rotation) require_rotation(*via_points[v].rotation, what + " rotation");
    via_steps_.push_back(grid.index_of(via_points[v].time, (what + " time").c_str()));
  }
}

TaskSpaceCost::TaskSpaceCost(const TaskSpaceCost& other)
    : Cost(other),
      chain_(other.chain_),
      grid_(other.grid_),
      end_position_(other.end_position_),
      via_points_(other.via_points_),
      via_steps_(other.via_steps_),
      weights_(other.weights_),
      workspace_(std::make_unique<Workspace>(other.chain_)) {}

TaskSpaceCost::~TaskSpaceCost() = default;

void TaskSpaceCost::evaluate_rows(const RowMatrixXd& y, const RowMatrixXd& yd,
                                  const RowMatrixXd& ydd, const RowMatrixXd& af, int rollouts,
                                  double* costs, Eigen::Index stride, CostBreakdown* parts) const {
  const int steps = n_steps(), dofs = n_dofs(), columns = static_cast<int>(ydd.cols());
  // The immediate terms of Eq. (17), by the same kernel as ViaPointCost.
  const double w_acc = 0.5 * weights_.acceleration, w_f = 0.5 * weights_.forcing;
  detail::immediate_costs(steps, rollouts, dofs, columns, ydd.data(), af.data(), w_acc, w_f,
                          costs, stride);
  if (parts)
    detail::add_immediate_parts(steps, dofs, columns, ydd.data(), af.data(), w_acc, w_f, *parts);

  std::lock_guard<std::mutex> lock(workspace_->mutex);
  KinematicsSolver& solver = workspace_->solver;
  Eigen::Vector3d p;
  Eigen::Matrix3d rotation;
  for (int k = 0; k < rollouts; ++k) {
    const int column0 = k * dofs;
    double* row = costs + k * stride;
    for (size_t v = 0; v < via_steps_.size(); ++v) {
      const int m = via_steps_[v];
      const TaskSpaceViaPoint& via = via_points_[v];
      solver.tip_pose(&y(m, column0), p, via.rotation ? &rotation : nullptr);
      double c = weights_.via * (p - via.position).squaredNorm();
      // 3 - tr(R_v^T R) = 2 (1 - cos angle): the orientation error, ~ angle^2 when small.
      if (via.rotation)
        c += weights_.orientation * (3.0 - via.rotation->cwiseProduct(rotation).sum());
      row[m] += c;
      if (parts) parts->via += c;
    }
    solver.tip_pose(&y(steps - 1, column0), p);
    double velocity = 0.0;
    for (int d = 0; d < dofs; ++d) {
      const double v = yd(steps - 1, column0 + d);
      velocity += v * v;
    }
    const double end =
        weights_.end * (p - end_position_).squaredNorm() + weights_.end_velocity * velocity;
    row[steps - 1] += end;
    if (parts) parts->end += end;
  }

  // Limit penalties: every step, only when asked for (a weight of 0 skips the pass).
  const bool positions = weights_.joint_limits > 0.0, velocities = weights_.velocity_limits > 0.0;
  if (!positions && !velocities) return;
  const Eigen::VectorXd &lo = chain_.lower_limits(), &hi = chain_.upper_limits(),
                        &vmax = chain_.velocity_limits();
  for (int n = 0; n < steps; ++n) {
    for (int k = 0; k < rollouts; ++k) {
      const int column0 = k * dofs;
      double position_excess = 0.0, velocity_excess = 0.0;
      for (int d = 0; d < dofs; ++d) {
        const double q = y(n, column0 + d);
        const double e = std::max({0.0, q - hi[d], lo[d] - q});
        position_excess += e * e;
        const double s = std::max(0.0, std::abs(yd(n, column0 + d)) - vmax[d]);
        velocity_excess += s * s;
      }
      const double c = (positions ? weights_.joint_limits * position_excess : 0.0) +
                       (velocities ? weights_.velocity_limits * velocity_excess : 0.0);
      costs[k * stride + n] += c;
      if (parts) parts->limits += c;
    }
  }
}

}  // namespace pi2kcca
