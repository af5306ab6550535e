#include "pi2kcca/tasks/warm_start.hpp"

// Eigen's unsupported LevenbergMarquardt module (MINPACK's lmder, ported), from Debian's
// libeigen3-dev, which the core already needs: no new dependency. Why it and not Ceres: the
// problem has at most a few hundred unknowns (D M = 60 on the Sawyer) and dense residuals of
// one kind, for which a dense QR-based trust-region Levenberg-Marquardt is the textbook
// method; Ceres would add a dependency (libceres-dev and its glog, gflags, SuiteSparse) for
// sparse solvers, automatic differentiation and robust losses that this problem does not use,
// since its Jacobian is computed exactly here. The QR of the Jacobian (not the normal
// equations) matters: the via weights make J's Hessian span some 16 orders of magnitude.
#include <unsupported/Eigen/LevenbergMarquardt>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/QR>

#include "pi2kcca/robots/kinematics_solver.hpp"

namespace pi2kcca {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The DMP's trajectory is affine in its weights: dmp.cpp integrates a linear system whose
// input, the forcing term, is linear in w (Eq. (1)-(2)), and each joint only sees its own
// weights. So the roll-out of unit weights minus the zero-weight roll-out is, exactly up to
// rounding, the derivative of the trajectory with respect to that weight: M + 1 roll-outs in
// one batch give them all. Column d M + i of each matrix is d(joint d)/d w_{d,i}.
struct Sensitivities {
  RowMatrixXd y, yd, ydd, af;             // N x D M
  RowMatrixXd free_y;                     // N x D: the roll-out with zero weights
};

Sensitivities dmp_sensitivities(const Dmp& dmp, const TimeGrid& grid) {
  const int D = dmp.n_dofs(), M = dmp.n_basis(), N = grid.n_steps();
  DmpRollout batch(dmp, grid, M + 1);
  // Roll-out 0: zero weights; roll-out i + 1: weight i of every joint 1 (the joints do not
  // interact, so one roll-out serves all D of them).
  Eigen::MatrixXd weights = Eigen::MatrixXd::Zero(M, (M + 1) * D);
  for (int i = 0; i < M; ++i)
    for (int d = 0; d < D; ++d) weights(i, (i + 1) * D + d) = 1.0;
  batch.run(weights);
  Sensitivities s;
  const auto difference = [&](const RowMatrixXd& buffer, RowMatrixXd& out) {
    out.resize(N, D * M);
    for (int d = 0; d < D; ++d)
      for (int i = 0; i < M; ++i) out.col(d * M + i) = buffer.col((i + 1) * D + d) - buffer.col(d);
  };
  difference(batch.positions(), s.y);
  difference(batch.velocities(), s.yd);
  difference(batch.accelerations(), s.ydd);
  difference(batch.forcing(), s.af);
  s.free_y = batch.positions().leftCols(D);
  return s;
}

Eigen::VectorXd flatten(const Eigen::MatrixXd& weights) {  // D x M -> (D M), row by row
  Eigen::VectorXd w(weights.size());
  for (Eigen::Index d = 0; d < weights.rows(); ++d)
    w.segment(d * weights.cols(), weights.cols()) = weights.row(d).transpose();
  return w;
}

Eigen::MatrixXd unflatten(const Eigen::VectorXd& w, int D, int M) {
  Eigen::MatrixXd weights(D, M);
  for (int d = 0; d < D; ++d) weights.row(d) = w.segment(d * M, M).transpose();
  return weights;
}

double cost_of(const Task& task, const Cost& cost, const Eigen::MatrixXd& weights) {
  return cost.evaluate(task.dmp().rollout(weights, task.grid())).sum();
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

}  // namespace

void check_warm_start_options(const WarmStartOptions& o) {
  require(o.max_iterations >= 1 && o.max_iterations <= WarmStartOptions::kMaxIterations,
          "WarmStartOptions.max_iterations must be in [1, ", WarmStartOptions::kMaxIterations,
          "], got ", o.max_iterations);
  for (const auto& [value, name] : {std::pair{o.function_tolerance, "function_tolerance"},
                                    std::pair{o.parameter_tolerance, "parameter_tolerance"},
                                    std::pair{o.gradient_tolerance, "gradient_tolerance"}})
    require(std::isfinite(value) && value >= 0.0 && value < 1.0, "WarmStartOptions.", name,
            " must be in [0, 1), got ", value);
}

// ---------------------------------------------------------------------------------------------
// CostResiduals

struct CostResiduals::Impl {
  Impl(const Task& task, const Cost& cost);

  // Model: the task's DMP, grid and cost (a copy of it, so that this outlives no one), and the
  // DMP's sensitivities.
  Dmp dmp;
  TimeGrid grid;
  std::unique_ptr<Cost> cost;
  const ViaPointCost* joint_cost = nullptr;
  const TaskSpaceCost* tool_cost = nullptr;
  int N, D, M;
  Sensitivities s;
  // The first row of each block of residuals, and their number.
  int acceleration_row = 0, forcing_row = 0, via_row = 0, end_row = 0, position_limit_row = 0,
      velocity_limit_row = 0, rows = 0;
  // The rows whose Jacobian depends on w (the tool's via and end position rows, the hinges),
  // and the triangular factor ((D M + 1) square) of [J | r] of the others at w = 0.
  std::vector<int> variable_rows;
  Eigen::MatrixXd constant_factor;
  // Workspace.
  DmpRollout rollout;
  std::optional<KinematicsSolver> solver;
  Eigen::VectorXd full_r;
  Eigen::MatrixXd full_J, stack;

  void run(const Eigen::VectorXd& w) {
    // run() takes M x D, column d the weights of joint d: the memory of w, row by row.
    rollout.run(Eigen::Map<const Eigen::MatrixXd>(w.data(), M, D));
  }
  void residuals(const Eigen::VectorXd& w, Eigen::VectorXd& r);
  void jacobian(const Eigen::VectorXd& w, Eigen::MatrixXd& J);
  void compressed(const Eigen::VectorXd& w, Eigen::VectorXd& r, Eigen::MatrixXd& J);
  void factor_constant_rows();
  // Row `row` of J += scale x (row n of a sensitivity), for joint d's M columns.
  // The residual scales of Eq. (17)'s 0.5 w_acc ydd^2 + 0.5 w_f a_f^2: sqrt(0.5 w) each.
  std::pair<double, double> acceleration_and_forcing_scales() const {
    const double w_acc = joint_cost ? joint_cost->weights().acceleration
                                    : tool_cost->weights().acceleration;
    const double w_f = joint_cost ? joint_cost->weights().forcing : tool_cost->weights().forcing;
    return {std::sqrt(0.5 * w_acc), std::sqrt(0.5 * w_f)};
  }
  void add_joint_row(Eigen::MatrixXd& J, int row, const RowMatrixXd& sensitivity, int n, int d,
                     double scale) const {
    for (int i = 0; i < M; ++i) J(row, d * M + i) += scale * sensitivity(n, d * M + i);
  }
};

CostResiduals::Impl::Impl(const Task& task, const Cost& the_cost)
    : dmp(task.dmp()),
      grid(task.grid()),
      cost(the_cost.clone()),
      N(task.grid().n_steps()),
      D(task.dmp().n_dofs()),
      M(task.dmp().n_basis()),
      rollout(task.dmp(), task.grid(), 1) {
  joint_cost = dynamic_cast<const ViaPointCost*>(cost.get());
  tool_cost = dynamic_cast<const TaskSpaceCost*>(cost.get());
  require(joint_cost || tool_cost, "a warm start from the model needs the task's cost as a sum "
          "of squares, which pi2kcca knows for ViaPointCost and TaskSpaceCost; the task's cost "
          "is ", cost->name());
  require(cost->n_dofs() == D && cost->grid().n_steps() == N &&
              cost->grid().dt() == grid.dt(),
          "the cost to minimise must be of the task's ", D, " joints and ", N, " steps of ",
          grid.dt(), " s; got ", cost->n_dofs(), " joints and ", cost->grid().n_steps(),
          " steps of ", cost->grid().dt(), " s");
  s = dmp_sensitivities(dmp, grid);
  rows = 0;
  acceleration_row = rows;
  rows += (N - 1) * D;  // every step but the last, as Eq. (17)
  forcing_row = rows;
  rows += (N - 1) * D;
  via_row = rows;
  end_row = rows;
  position_limit_row = velocity_limit_row = rows;
  if (joint_cost) {
    rows += static_cast<int>(joint_cost->via_points().size()) * D;
    end_row = rows;
    rows += 2 * D;  // final velocity and position error per joint
    position_limit_row = velocity_limit_row = rows;
  } else {
    for (const TaskSpaceViaPoint& via : tool_cost->via_points()) rows += via.rotation ? 12 : 3;
    end_row = rows;
    rows += 3 + D;  // the tool's end position, the final joint velocities
    position_limit_row = rows;
    if (tool_cost->weights().joint_limits > 0.0) rows += N * D;
    velocity_limit_row = rows;
    if (tool_cost->weights().velocity_limits > 0.0) rows += N * D;
    solver.emplace(tool_cost->chain());
    for (int row = via_row; row < end_row + 3; ++row) variable_rows.push_back(row);
    for (int row = position_limit_row; row < rows; ++row) variable_rows.push_back(row);
  }
  factor_constant_rows();
}

// The rows outside variable_rows are affine in w with a constant Jacobian A: r_c(w) = A w + b.
// With [A | b] = Q R_0, R_0 = [R, c; 0, beta], the factor of [A | A w + b] is R_0 [I, w; 0, 1]
// = [R, R w + c; 0, beta], for any w: factorised once.
void CostResiduals::Impl::factor_constant_rows() {
  const int n = D * M;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  residuals(zero, full_r);
  jacobian(zero, full_J);
  std::vector<bool> variable(rows, false);
  for (int row : variable_rows) variable[row] = true;
  // At least n + 1 rows (zeros beyond the constant ones, which change no factor), so that the
  // factor is square even on a grid too short to determine the weights.
  const int count = rows - static_cast<int>(variable_rows.size());
  Eigen::MatrixXd constant = Eigen::MatrixXd::Zero(std::max(count, n + 1), n + 1);
  for (int row = 0, k = 0; row < rows; ++row) {
    if (variable[row]) continue;
    constant.row(k).head(n) = full_J.row(row);
    constant(k++, n) = full_r[row];
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(constant);
  constant_factor = qr.matrixQR().topRows(n + 1).triangularView<Eigen::Upper>();
}

void CostResiduals::Impl::compressed(const Eigen::VectorXd& w, Eigen::VectorXd& r,
                                     Eigen::MatrixXd& J) {
  const int n = D * M;
  // The variable rows at w, but for the hinges inside their limits: their residual is 0 and
  // so is their Jacobian row (jacobian()), which adds nothing to the factor.
  residuals(w, full_r);
  if (!variable_rows.empty()) jacobian(w, full_J);
  const auto needed = [&](int row) { return row < position_limit_row || full_r[row] != 0.0; };
  int used = 0;
  for (int row : variable_rows) used += needed(row);
  stack.setZero(n + 1 + used, n + 1);
  stack.topLeftCorner(n + 1, n) = constant_factor.leftCols(n);
  stack.col(n).head(n + 1) = constant_factor.leftCols(n) * w + constant_factor.col(n);
  int k = n + 1;
  for (int row : variable_rows) {
    if (!needed(row)) continue;
    stack.row(k).head(n) = full_J.row(row);
    stack(k++, n) = full_r[row];
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack);
  const Eigen::MatrixXd factor = qr.matrixQR().topRows(n + 1).triangularView<Eigen::Upper>();
  J = factor.leftCols(n);
  r = factor.col(n);
}

void CostResiduals::Impl::residuals(const Eigen::VectorXd& w, Eigen::VectorXd& r) {
  run(w);
  const RowMatrixXd &y = rollout.positions(), &yd = rollout.velocities(),
                    &ydd = rollout.accelerations(), &af = rollout.forcing();
  r.resize(rows);
  const auto [c_acc, c_f] = acceleration_and_forcing_scales();
  for (int n = 0; n + 1 < N; ++n)
    for (int d = 0; d < D; ++d) {
      r[acceleration_row + n * D + d] = c_acc * ydd(n, d);
      r[forcing_row + n * D + d] = c_f * af(n, d);
    }
  const int last = N - 1;
  if (joint_cost) {
    const CostWeights& weights = joint_cost->weights();
    const double c_via = std::sqrt(weights.via), c_end = std::sqrt(weights.end);
    int row = via_row;
    for (size_t v = 0; v < joint_cost->via_points().size(); ++v) {
      const int m = joint_cost->via_steps()[v];
      for (int d = 0; d < D; ++d)
        r[row++] = c_via * (y(m, d) - joint_cost->via_points()[v].position[d]);
    }
    for (int d = 0; d < D; ++d) {
      r[end_row + d] = c_end * yd(last, d);
      r[end_row + D + d] = c_end * (y(last, d) - joint_cost->goal()[d]);
    }
    return;
  }
  const TaskSpaceWeights& weights = tool_cost->weights();
  Eigen::Vector3d p;
  Eigen::Matrix3d rotation;
  int row = via_row;
  for (size_t v = 0; v < tool_cost->via_points().size(); ++v) {
    const TaskSpaceViaPoint& via = tool_cost->via_points()[v];
    const int m = tool_cost->via_steps()[v];
    solver->tip_pose(&y(m, 0), p, via.rotation ? &rotation : nullptr);
    r.segment<3>(row) = std::sqrt(weights.via) * (p - via.position);
    row += 3;
    if (via.rotation) {
      // w_rot (3 - tr(R_v^T R)) = (w_rot / 2) |R - R_v|_F^2: nine squares.
      const Eigen::Matrix3d e = std::sqrt(0.5 * weights.orientation) * (rotation - *via.rotation);
      r.segment<9>(row) = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(e.data());
      row += 9;
    }
  }
  solver->tip_pose(&y(last, 0), p);
  r.segment<3>(end_row) = std::sqrt(weights.end) * (p - tool_cost->end_position());
  for (int d = 0; d < D; ++d) r[end_row + 3 + d] = std::sqrt(weights.end_velocity) * yd(last, d);
  const KinematicChain& chain = tool_cost->chain();
  const Eigen::VectorXd &lo = chain.lower_limits(), &hi = chain.upper_limits(),
                        &vmax = chain.velocity_limits();
  if (weights.joint_limits > 0.0) {
    const double c = std::sqrt(weights.joint_limits);
    for (int n = 0; n < N; ++n)
      for (int d = 0; d < D; ++d)
        r[position_limit_row + n * D + d] = c * std::max({0.0, y(n, d) - hi[d], lo[d] - y(n, d)});
  }
  if (weights.velocity_limits > 0.0) {
    const double c = std::sqrt(weights.velocity_limits);
    for (int n = 0; n < N; ++n)
      for (int d = 0; d < D; ++d)
        r[velocity_limit_row + n * D + d] = c * std::max(0.0, std::abs(yd(n, d)) - vmax[d]);
  }
}

void CostResiduals::Impl::jacobian(const Eigen::VectorXd& w, Eigen::MatrixXd& J) {
  J.setZero(rows, D * M);
  const auto [c_acc, c_f] = acceleration_and_forcing_scales();
  for (int n = 0; n + 1 < N; ++n)
    for (int d = 0; d < D; ++d) {
      add_joint_row(J, acceleration_row + n * D + d, s.ydd, n, d, c_acc);
      add_joint_row(J, forcing_row + n * D + d, s.af, n, d, c_f);
    }
  const int last = N - 1;
  if (joint_cost) {  // affine in w: the Jacobian is constant
    const CostWeights& weights = joint_cost->weights();
    const double c_via = std::sqrt(weights.via), c_end = std::sqrt(weights.end);
    int row = via_row;
    for (int m : joint_cost->via_steps())
      for (int d = 0; d < D; ++d) add_joint_row(J, row++, s.y, m, d, c_via);
    for (int d = 0; d < D; ++d) {
      add_joint_row(J, end_row + d, s.yd, last, d, c_end);
      add_joint_row(J, end_row + D + d, s.y, last, d, c_end);
    }
    return;
  }
  run(w);
  const RowMatrixXd &y = rollout.positions(), &yd = rollout.velocities();
  const TaskSpaceWeights& weights = tool_cost->weights();
  Eigen::Vector3d p;
  Eigen::Matrix3d rotation;
  // The tool's terms through the chain rule: dp/dw_{d,i} = J_p(q)[:, d] dq_d/dw_{d,i}, and for
  // the orientation dR/dq_d = [omega_d]x R, omega_d the angular column d of KDL's geometric
  // Jacobian (base frame).
  int row = via_row;
  for (size_t v = 0; v < tool_cost->via_points().size(); ++v) {
    const TaskSpaceViaPoint& via = tool_cost->via_points()[v];
    const int m = tool_cost->via_steps()[v];
    const Eigen::VectorXd q = y.row(m).transpose();
    const Eigen::MatrixXd kinematic = solver->jacobian(q);
    const double c_via = std::sqrt(weights.via);
    for (int j = 0; j < 3; ++j)
      for (int d = 0; d < D; ++d) add_joint_row(J, row + j, s.y, m, d, c_via * kinematic(j, d));
    row += 3;
    if (via.rotation) {
      solver->tip_pose(q.data(), p, &rotation);
      const double c_rot = std::sqrt(0.5 * weights.orientation);
      for (int d = 0; d < D; ++d) {
        const Eigen::Matrix3d dR = skew(kinematic.block<3, 1>(3, d)) * rotation;
        for (int k = 0; k < 9; ++k)  // column-major entries, as in residuals()
          add_joint_row(J, row + k, s.y, m, d, c_rot * dR(k % 3, k / 3));
      }
      row += 9;
    }
  }
  {
    const Eigen::VectorXd q = y.row(last).transpose();
    const Eigen::MatrixXd kinematic = solver->jacobian(q);
    const double c_end = std::sqrt(weights.end), c_vel = std::sqrt(weights.end_velocity);
    for (int j = 0; j < 3; ++j)
      for (int d = 0; d < D; ++d)
        add_joint_row(J, end_row + j, s.y, last, d, c_end * kinematic(j, d));
    for (int d = 0; d < D; ++d) add_joint_row(J, end_row + 3 + d, s.yd, last, d, c_vel);
  }
  // The hinges: slope +-1 where beyond a limit, 0 inside (and exactly at it).
  const KinematicChain& chain = tool_cost->chain();
  const Eigen::VectorXd &lo = chain.lower_limits(), &hi = chain.upper_limits(),
                        &vmax = chain.velocity_limits();
  if (weights.joint_limits > 0.0) {
    const double c = std::sqrt(weights.joint_limits);
    for (int n = 0; n < N; ++n)
      for (int d = 0; d < D; ++d) {
        const double above = y(n, d) - hi[d], below = lo[d] - y(n, d);
        if (above > 0.0 && above >= below)
          add_joint_row(J, position_limit_row + n * D + d, s.y, n, d, c);
        else if (below > 0.0)
          add_joint_row(J, position_limit_row + n * D + d, s.y, n, d, -c);
      }
  }
  if (weights.velocity_limits > 0.0) {
    const double c = std::sqrt(weights.velocity_limits);
    for (int n = 0; n < N; ++n)
      for (int d = 0; d < D; ++d)
        if (std::abs(yd(n, d)) > vmax[d])
          add_joint_row(J, velocity_limit_row + n * D + d, s.yd, n, d, yd(n, d) > 0 ? c : -c);
  }
}

CostResiduals::CostResiduals(const Task& task)
    : impl_(std::make_unique<Impl>(task, task.cost())) {}
CostResiduals::CostResiduals(const Task& task, const Cost& cost)
    : impl_(std::make_unique<Impl>(task, cost)) {}
CostResiduals::~CostResiduals() = default;
CostResiduals::CostResiduals(CostResiduals&&) noexcept = default;
CostResiduals& CostResiduals::operator=(CostResiduals&&) noexcept = default;

int CostResiduals::n_residuals() const { return impl_->rows; }
int CostResiduals::n_parameters() const { return impl_->D * impl_->M; }

Eigen::VectorXd CostResiduals::residuals(const Eigen::MatrixXd& weights) {
  require_shape(weights, impl_->D, impl_->M, "weights (D x M)");
  require_finite(weights, "weights");
  Eigen::VectorXd r;
  impl_->residuals(flatten(weights), r);
  return r;
}

Eigen::MatrixXd CostResiduals::jacobian(const Eigen::MatrixXd& weights) {
  require_shape(weights, impl_->D, impl_->M, "weights (D x M)");
  require_finite(weights, "weights");
  Eigen::MatrixXd J;
  impl_->jacobian(flatten(weights), J);
  return J;
}

void CostResiduals::residuals(const Eigen::VectorXd& w, Eigen::VectorXd& r) {
  impl_->residuals(w, r);
}
void CostResiduals::jacobian(const Eigen::VectorXd& w, Eigen::MatrixXd& J) {
  impl_->jacobian(w, J);
}
void CostResiduals::compressed(const Eigen::VectorXd& w, Eigen::VectorXd& r, Eigen::MatrixXd& J) {
  impl_->compressed(w, r, J);
}

const RowMatrixXd& CostResiduals::position_sensitivity() const { return impl_->s.y; }
const RowMatrixXd& CostResiduals::velocity_sensitivity() const { return impl_->s.yd; }
const RowMatrixXd& CostResiduals::acceleration_sensitivity() const { return impl_->s.ydd; }
const RowMatrixXd& CostResiduals::forcing_sensitivity() const { return impl_->s.af; }

// ---------------------------------------------------------------------------------------------
// The two warm starts

namespace {

// Eigen's LevenbergMarquardt calls operator() for residuals and df() for the Jacobian.
// Both work on the compressed problem (CostResiduals::compressed), which has the full
// problem's steps: the solver's QR is then of (D M + 1) x D M.
struct LmFunctor : Eigen::DenseFunctor<double> {
  explicit LmFunctor(CostResiduals& problem)
      : Eigen::DenseFunctor<double>(problem.n_parameters(), problem.n_parameters() + 1),
        problem_(problem) {}
  int operator()(const Eigen::VectorXd& w, Eigen::VectorXd& r) const {
    problem_.compressed(w, r, scratch_J_);
    // A trial step so long that the roll-out overflows: a value worse than any finite start,
    // so that the solver rejects the step and shrinks its trust region.
    if (!all_finite(r.data(), r.size())) r.setConstant(1e150 / std::sqrt(double(r.size())));
    return 0;
  }
  int df(const Eigen::VectorXd& w, Eigen::MatrixXd& jacobian) const {
    problem_.compressed(w, scratch_r_, jacobian);
    return 0;
  }
  CostResiduals& problem_;
  mutable Eigen::VectorXd scratch_r_;
  mutable Eigen::MatrixXd scratch_J_;
};

const char* describe(Eigen::LevenbergMarquardtSpace::Status status) {
  using namespace Eigen::LevenbergMarquardtSpace;
  switch (status) {
    case RelativeReductionTooSmall:
      return "converged: relative reduction of J below function_tolerance";
    case RelativeErrorTooSmall:
      return "converged: relative step below parameter_tolerance";
    case RelativeErrorAndReductionTooSmall:
      return "converged: relative reduction of J below function_tolerance and relative step "
             "below parameter_tolerance";
    case CosinusTooSmall:
      return "converged: gradient below gradient_tolerance";
    case TooManyFunctionEvaluation:
      return "stopped: too many cost evaluations (20 per iteration)";
    case FtolTooSmall:
      return "converged: no further reduction of J at machine precision";
    case XtolTooSmall:
      return "converged: no shorter step at machine precision";
    case GtolTooSmall:
      return "converged: gradient zero at machine precision";
    case Running:
      return "stopped: max_iterations reached";
    default:
      return "stopped: the solver refused its input";
  }
}

}  // namespace

WarmStartResult model_optimum(const Task& task, const Cost& cost,
                              const Eigen::MatrixXd& initial_weights,
                              const WarmStartOptions& options) {
  const Clock::time_point start = Clock::now();
  check_warm_start_options(options);
  require_shape(initial_weights, task.dmp().n_dofs(), task.dmp().n_basis(),
                "initial weights (D x M)");
  require_finite(initial_weights, "initial weights");
  CostResiduals problem(task, cost);
  LmFunctor functor(problem);
  Eigen::LevenbergMarquardt<LmFunctor> lm(functor);
  lm.setFtol(options.function_tolerance);
  lm.setXtol(options.parameter_tolerance);
  lm.setGtol(options.gradient_tolerance);
  lm.setMaxfev(20 * static_cast<Eigen::Index>(options.max_iterations));

  WarmStartResult result;
  result.method = "model";
  result.initial_cost = cost_of(task, cost, initial_weights);
  Eigen::VectorXd w = flatten(initial_weights);
  Eigen::LevenbergMarquardtSpace::Status status = lm.minimizeInit(w);
  require(status != Eigen::LevenbergMarquardtSpace::ImproperInputParameters,
          "Levenberg-Marquardt refused its input (options ", options.function_tolerance, ", ",
          options.parameter_tolerance, ", ", options.gradient_tolerance, ")");
  status = Eigen::LevenbergMarquardtSpace::Running;
  while (result.iterations < options.max_iterations &&
         status == Eigen::LevenbergMarquardtSpace::Running) {
    status = lm.minimizeOneStep(w);
    ++result.iterations;
  }
  result.evaluations = static_cast<int>(lm.nfev());
  result.status = describe(status);
  result.weights = unflatten(w, task.dmp().n_dofs(), task.dmp().n_basis());
  result.cost = cost_of(task, cost, result.weights);
  result.seconds = seconds_since(start);
  return result;
}

WarmStartResult model_warm_start(const Task& task, const WarmStartOptions& options) {
  return model_optimum(task, task.cost(), task.dmp().weights(), options);
}

WarmStartResult kinematic_warm_start(const Task& task) {
  const Clock::time_point start = Clock::now();
  const Dmp& dmp = task.dmp();
  const TimeGrid& grid = task.grid();
  const int N = grid.n_steps(), D = dmp.n_dofs(), M = dmp.n_basis();

  // The knots: start, each via point's joint configuration (IK of a Cartesian point, from the
  // demonstration's branch, when the task was built), end.
  std::vector<double> times{0.0};
  std::vector<Eigen::VectorXd> knots{task.start_q()};
  for (const TaskViaPoint& via : task.via_points()) {
    times.push_back(via.time);
    knots.push_back(via.q);
  }
  times.push_back(grid.time(N - 1));
  knots.push_back(task.end_q());

  // Piecewise minimum jerk, each piece from rest to rest: q = q_a + (q_b - q_a) (10 s^3 -
  // 15 s^4 + 6 s^5), s the share of the piece's time gone. Rest at the knots keeps every piece
  // the minimum-jerk movement between its two configurations; a spline through the knots would
  // be smoother, but the DMP's fit smooths the stops anyway, and each piece stays inside the box
  // of its two end configurations, so inside the joint limits.
  RowMatrixXd path(N, D);
  size_t piece = 0;
  for (int n = 0; n < N; ++n) {
    const double t = grid.time(n);
    while (piece + 2 < times.size() && t >= times[piece + 1]) ++piece;
    const double length = times[piece + 1] - times[piece];
    const double s = length > 0.0 ? std::clamp((t - times[piece]) / length, 0.0, 1.0) : 1.0;
    const double shape = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    path.row(n) = (knots[piece] + (knots[piece + 1] - knots[piece]) * shape).transpose();
  }

  // Positions are affine in the weights, y_d = free_d + S_d w_d: one linear least-squares fit
  // per joint (column-pivoting QR).
  const Sensitivities s = dmp_sensitivities(dmp, grid);
  const Eigen::VectorXd scale = dmp.forcing_scale();
  Eigen::MatrixXd weights = dmp.weights();
  for (int d = 0; d < D; ++d) {
    if (scale[d] == 0.0) continue;  // no forcing term: the weights change nothing
    const Eigen::MatrixXd S = s.y.middleCols(d * M, M);
    const Eigen::VectorXd target = path.col(d) - s.free_y.col(d);
    weights.row(d) = S.colPivHouseholderQr().solve(target).transpose();
  }

  WarmStartResult result;
  result.method = "kinematic";
  result.weights = weights;
  result.initial_cost = cost_of(task, task.cost(), dmp.weights());
  result.cost = cost_of(task, task.cost(), weights);
  result.status =
      "fitted: least squares on the positions of a piecewise minimum-jerk path through the via "
      "configurations";
  result.seconds = seconds_since(start);
  return result;
}

}  // namespace pi2kcca
