#include "pi2kcca/cost/via_point_cost.hpp"

#include "pi2kcca/common/hot_loop.hpp"

namespace pi2kcca {

ViaPointCost::ViaPointCost(const TimeGrid& grid, const Eigen::VectorXd& goal,
                           const std::vector<ViaPoint>& via_points, const CostWeights& weights)
    : grid_(grid), goal_(goal), via_points_(via_points), weights_(weights) {
  require(goal.size() >= 1, "goal must have at least one joint");
  require_finite(goal, "goal");
  for (const auto& [value, name] : {std::pair{weights.acceleration, "acceleration"},
                                    std::pair{weights.forcing, "forcing"},
                                    std::pair{weights.via, "via"}, std::pair{weights.end, "end"}}) {
    require_finite(value, std::string("cost weight '") + name + "'");
    require(value >= 0.0, "cost weight '", name, "' must be >= 0, got ", value);
  }
  for (size_t v = 0; v < via_points.size(); ++v) {
    const std::string what = "via point " + std::to_string(v + 1);
    require(via_points[v].position.size() == goal.size(), what, " must have ", goal.size(),
            " joint values (one per joint), got ", via_points[v].position.size());
    require_finite(via_points[v].position, what);
    via_steps_.push_back(grid.index_of(via_points[v].time, (what + " time").c_str()));
  }
}

namespace {

// Eq. (17)'s immediate cost 0.5 (w_acc sum_d ydd_d^2 + w_f sum_d a_f,d^2) of every step but the
// last (which has none), for `rollouts` roll-outs: row n of ydd and af holds roll-out k's joints
// in columns k D .. k D + D - 1. One pass over the rows in order; costs row k, `stride` apart.
// Dofs > 0 fixes the number of joints at compile time, so that the sum over them unrolls;
// 0 takes it from `dofs`.
template <int Dofs>
[[gnu::always_inline]] inline void immediate_costs_for(int steps, int rollouts, int dofs,
                                                       int columns, const double* __restrict ydd,
                                                       const double* __restrict af, double w_acc,
                                                       double w_f, double* __restrict costs,
                                                       std::ptrdiff_t stride) {
  const int D = Dofs > 0 ? Dofs : dofs;
  for (int n = 0; n + 1 < steps; ++n) {
    const double* __restrict a = ydd + static_cast<std::ptrdiff_t>(n) * columns;
    const double* __restrict f = af + static_cast<std::ptrdiff_t>(n) * columns;
    for (int k = 0; k < rollouts; ++k) {
      double acceleration = 0.0, forcing = 0.0;
      for (int d = 0; d < D; ++d) {
        acceleration += a[k * D + d] * a[k * D + d];
        forcing += f[k * D + d] * f[k * D + d];
      }
      costs[k * stride + n] = w_acc * acceleration + w_f * forcing;
    }
  }
  for (int k = 0; k < rollouts; ++k) costs[k * stride + steps - 1] = 0.0;
}

PI2KCCA_HOT_LOOP void immediate_costs_kernel(int steps, int rollouts, int dofs, int columns,
                                      const double* __restrict ydd, const double* __restrict af,
                                      double w_acc, double w_f, double* __restrict costs,
                                      std::ptrdiff_t stride) {
  switch (dofs) {  // the arms of the paper and most others: 1 to 7 joints
#define PI2KCCA_DOFS_CASE(D)                                                                  \
  case D:                                                                                     \
    return immediate_costs_for<D>(steps, rollouts, dofs, columns, ydd, af, w_acc, w_f, costs, \
                                  stride);
    PI2KCCA_DOFS_CASE(1)
    PI2KCCA_DOFS_CASE(2)
    PI2KCCA_DOFS_CASE(3)
    PI2KCCA_DOFS_CASE(4)
    PI2KCCA_DOFS_CASE(5)
    PI2KCCA_DOFS_CASE(6)
    PI2KCCA_DOFS_CASE(7)
#undef PI2KCCA_DOFS_CASE
    default:
      return immediate_costs_for<0>(steps, rollouts, dofs, columns, ydd, af, w_acc, w_f, costs,
                                    stride);
  }
}

// Eq. (17)'s immediate cost per joint, 0.5 (w_acc ydd_d^2 + w_f a_f,d^2), of every step but the
// last (0), for `rollouts` roll-outs: joint d of roll-out k at costs + k stride + d steps.
PI2KCCA_HOT_LOOP void joint_immediate_costs(int steps, int rollouts, int dofs, int columns,
                                            const double* __restrict ydd,
                                            const double* __restrict af, double w_acc,
                                            double w_f, double* __restrict costs,
                                            std::ptrdiff_t stride) {
  // One pass over the rows in order (each read once, contiguously); the writes go to K D rows
  // that advance together.
  for (int n = 0; n + 1 < steps; ++n) {
    const double* __restrict a = ydd + static_cast<std::ptrdiff_t>(n) * columns;
    const double* __restrict f = af + static_cast<std::ptrdiff_t>(n) * columns;
    for (int k = 0; k < rollouts; ++k)
      for (int d = 0; d < dofs; ++d) {
        const int c = k * dofs + d;
        costs[k * stride + static_cast<std::ptrdiff_t>(d) * steps + n] =
            w_acc * (a[c] * a[c]) + w_f * (f[c] * f[c]);
      }
  }
  for (int k = 0; k < rollouts; ++k)
    for (int d = 0; d < dofs; ++d)
      costs[k * stride + static_cast<std::ptrdiff_t>(d) * steps + steps - 1] = 0.0;
}

}  // namespace

namespace detail {

// Not itself a target_clones function: a declaration in a header would have to carry the
// attribute too. The kernel it calls is the cloned one.
void immediate_costs(int steps, int rollouts, int dofs, int columns, const double* ydd,
                     const double* af, double w_acc, double w_f, double* costs,
                     std::ptrdiff_t stride) {
  immediate_costs_kernel(steps, rollouts, dofs, columns, ydd, af, w_acc, w_f, costs, stride);
}

}  // namespace detail

void ViaPointCost::evaluate_rows(const RowMatrixXd& y, const RowMatrixXd& yd,
                                 const RowMatrixXd& ydd, const RowMatrixXd& af, int rollouts,
                                 double* costs, Eigen::Index stride, CostBreakdown* parts) const {
  const int steps = n_steps(), dofs = n_dofs(), columns = static_cast<int>(ydd.cols());
  const double w_acc = 0.5 * weights_.acceleration, w_f = 0.5 * weights_.forcing;
  detail::immediate_costs(steps, rollouts, dofs, columns, ydd.data(), af.data(), w_acc, w_f,
                          costs, stride);
  if (parts)
    detail::add_immediate_parts(steps, dofs, columns, ydd.data(), af.data(), w_acc, w_f, *parts);
  for (int k = 0; k < rollouts; ++k) {
    const int column0 = k * dofs;
    double* row = costs + k * stride;
    for (size_t v = 0; v < via_steps_.size(); ++v) {
      const int m = via_steps_[v];
      double error = 0.0;
      for (int d = 0; d < dofs; ++d) {
        const double e = y(m, column0 + d) - via_points_[v].position[d];
        error += e * e;
      }
      row[m] += weights_.via * error;
      if (parts) parts->via += weights_.via * error;
    }
    double end = 0.0;
    for (int d = 0; d < dofs; ++d) {
      const double v = yd(steps - 1, column0 + d), e = y(steps - 1, column0 + d) - goal_[d];
      end += v * v + e * e;
    }
    row[steps - 1] += weights_.end * end;
    if (parts) parts->end += weights_.end * end;
  }
}

void ViaPointCost::evaluate_joint_rows(const RowMatrixXd& y, const RowMatrixXd& yd,
                                       const RowMatrixXd& ydd, const RowMatrixXd& af,
                                       int rollouts, double* costs, Eigen::Index stride) const {
  const int steps = n_steps(), dofs = n_dofs(), columns = static_cast<int>(ydd.cols());
  // With one joint the joint's cost is the cost: the same kernel, so that credit "per_joint"
  // of a one-joint task is credit "shared" bit for bit (the order of the additions differs
  // below, which changes the last bit).
  if (dofs == 1) return evaluate_rows(y, yd, ydd, af, rollouts, costs, stride, nullptr);
  const double w_acc = 0.5 * weights_.acceleration, w_f = 0.5 * weights_.forcing;
  joint_immediate_costs(steps, rollouts, dofs, columns, ydd.data(), af.data(), w_acc, w_f, costs,
                        stride);
  for (int k = 0; k < rollouts; ++k) {
    const int column0 = k * dofs;
    for (int d = 0; d < dofs; ++d) {
      double* row = costs + k * stride + static_cast<std::ptrdiff_t>(d) * steps;
      for (size_t v = 0; v < via_steps_.size(); ++v) {
        const int m = via_steps_[v];
        const double e = y(m, column0 + d) - via_points_[v].position[d];
        row[m] += weights_.via * (e * e);
      }
      const double v = yd(steps - 1, column0 + d), e = y(steps - 1, column0 + d) - goal_[d];
      row[steps - 1] += weights_.end * (v * v + e * e);
    }
  }
}

}  // namespace pi2kcca
