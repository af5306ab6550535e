#include "pi2kcca/cost/cost.hpp"

namespace pi2kcca {

void Cost::evaluate(const DmpRollout& rollouts, Eigen::Ref<RowMatrixXd> costs) const {
  require(rollouts.n_dofs() == n_dofs(), "the roll-outs have ", rollouts.n_dofs(),
          " joints, the cost ", n_dofs());
  require(rollouts.n_steps() == n_steps(), "the roll-outs have ", rollouts.n_steps(),
          " steps, the cost ", n_steps());
  require(costs.cols() == n_steps() && costs.rows() <= rollouts.batch_size(),
          "costs must be (K, N) with K <= ", rollouts.batch_size(), " and N = ", n_steps());
  evaluate_rows(rollouts.positions(), rollouts.velocities(), rollouts.accelerations(),
                rollouts.forcing(), static_cast<int>(costs.rows()), costs.data(),
                costs.outerStride(), nullptr);
}

void Cost::check_trajectory(const Trajectory& t) const {
  require_shape(t.positions, n_steps(), n_dofs(), "trajectory positions (N x D)");
  require_shape(t.velocities, n_steps(), n_dofs(), "trajectory velocities (N x D)");
  require_shape(t.accelerations, n_steps(), n_dofs(), "trajectory accelerations (N x D)");
  require_shape(t.forcing, n_steps(), n_dofs(), "trajectory forcing (N x D)");
}

Eigen::VectorXd Cost::evaluate(const Trajectory& t) const {
  check_trajectory(t);
  Eigen::VectorXd costs(n_steps());
  evaluate_rows(t.positions, t.velocities, t.accelerations, t.forcing, 1, costs.data(),
                costs.size(), nullptr);
  return costs;
}

CostBreakdown Cost::breakdown(const Trajectory& t) const {
  check_trajectory(t);
  Eigen::VectorXd costs(n_steps());
  CostBreakdown parts;
  evaluate_rows(t.positions, t.velocities, t.accelerations, t.forcing, 1, costs.data(),
                costs.size(), &parts);
  return parts;
}

void Cost::require_per_joint() const {
  if (!supports_per_joint())
    fail(name(), " cannot report per-joint costs: ", per_joint_refusal());
}

void Cost::evaluate_per_joint(const DmpRollout& rollouts, Eigen::Ref<RowMatrixXd> costs) const {
  require_per_joint();
  require(rollouts.n_dofs() == n_dofs(), "the roll-outs have ", rollouts.n_dofs(),
          " joints, the cost ", n_dofs());
  require(rollouts.n_steps() == n_steps(), "the roll-outs have ", rollouts.n_steps(),
          " steps, the cost ", n_steps());
  require(costs.cols() == n_dofs() * n_steps() && costs.rows() <= rollouts.batch_size(),
          "per-joint costs must be (K, D N) with K <= ", rollouts.batch_size(), " and D N = ",
          n_dofs(), " x ", n_steps());
  evaluate_joint_rows(rollouts.positions(), rollouts.velocities(), rollouts.accelerations(),
                      rollouts.forcing(), static_cast<int>(costs.rows()), costs.data(),
                      costs.outerStride());
}

RowMatrixXd Cost::evaluate_per_joint(const Trajectory& t) const {
  require_per_joint();
  check_trajectory(t);
  RowMatrixXd costs(n_dofs(), n_steps());  // row-major: row d at d N, as one roll-out's row
  evaluate_joint_rows(t.positions, t.velocities, t.accelerations, t.forcing, 1, costs.data(),
                      costs.size());
  return costs;
}

void Cost::evaluate_joint_rows(const RowMatrixXd&, const RowMatrixXd&, const RowMatrixXd&,
                               const RowMatrixXd&, int, double*, Eigen::Index) const {
  require_per_joint();  // a cost that claims per-joint terms must implement them
  fail(name(), " says it supports per-joint costs but does not implement evaluate_joint_rows");
}

namespace detail {

void add_immediate_parts(int steps, int dofs, int columns, const double* ydd, const double* af,
                         double w_acc, double w_f, CostBreakdown& parts) {
  // Each part from the same kernel as the costs, so that the parts add up to them.
  Eigen::VectorXd part(steps);
  immediate_costs(steps, 1, dofs, columns, ydd, af, w_acc, 0.0, part.data(), 0);
  parts.acceleration += part.sum();
  immediate_costs(steps, 1, dofs, columns, ydd, af, 0.0, w_f, part.data(), 0);
  parts.forcing += part.sum();
}

}  // namespace detail

}  // namespace pi2kcca
