#pragma once
// Dynamic Movement Primitives, Section 2 of the paper, Eqs. (1)-(2).
//
// Per joint d (Eq. (1)):
//   tau^2 ydd = alpha_y (beta_y (g - y) - tau yd) + h(x) x (g - y0)
//   tau xd    = -alpha_x x
//   h(x)      = sum_i Psi_i(x) w_i / sum_i Psi_i(x),  Psi_i(x) = exp(-(x - c_i)^2 / (2 sigma_i^2))
// The forcing-term acceleration is a_f = h(x) x (g - y0) / tau^2, so that ydd = a_z + a_f.

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/time_grid.hpp"

namespace pi2kcca {

/// Hyper-parameters of a DMP; everything but the start, goal, time constant and weights.
struct DmpConfig {
  /// M, the number of basis functions per joint (>= 2).
  int n_basis = 10;
  /// Spring constant of the transformation system.
  double alpha_y = 25.0;
  /// Damper constant; unset means alpha_y / 4, the critically damped choice.
  std::optional<double> beta_y;
  /// Decay of the canonical system: x(tau) = exp(-alpha_x). ln(100) puts x(tau) at 1%.
  double alpha_x = 4.605170185988091;
  /// Height at which neighbouring basis functions intersect, in (0, 1).
  double basis_overlap = 0.5;
};

/// One trajectory on a time grid: rows are time steps, columns joints.
struct Trajectory {
  Eigen::VectorXd times;       ///< (N)
  RowMatrixXd positions;       ///< y   (N x D)
  RowMatrixXd velocities;      ///< yd  (N x D)
  RowMatrixXd accelerations;   ///< ydd (N x D)
  RowMatrixXd forcing;         ///< a_f (N x D), the forcing term's share of ydd
};

/// A learned movement: D joints sharing one canonical system and one basis.
/// This is the constant model; DmpRollout holds the workspace that integrates it.
class Dmp {
 public:
  /// A DMP from y0 to goal (each D) with time constant tau and zero weights.
  Dmp(const Eigen::VectorXd& y0, const Eigen::VectorXd& goal, double tau,
      const DmpConfig& config = {});
  /// A DMP with every parameter given, as read back from a file.
  Dmp(const Eigen::VectorXd& y0, const Eigen::VectorXd& goal, double tau, double alpha_y,
      double beta_y, double alpha_x, const Eigen::VectorXd& centres,
      const Eigen::VectorXd& widths, const Eigen::MatrixXd& weights);

  int n_dofs() const { return static_cast<int>(y0_.size()); }
  int n_basis() const { return static_cast<int>(centres_.size()); }
  const Eigen::VectorXd& y0() const { return y0_; }
  const Eigen::VectorXd& goal() const { return goal_; }
  double tau() const { return tau_; }
  double alpha_y() const { return alpha_y_; }
  double beta_y() const { return beta_y_; }
  double alpha_x() const { return alpha_x_; }
  /// Basis centres c_i in phase (M), equally spaced in time over [0, tau].
  const Eigen::VectorXd& centres() const { return centres_; }
  /// Basis widths sigma_i in phase (M).
  const Eigen::VectorXd& widths() const { return widths_; }
  /// Weights omega, one row per joint (D x M).
  const Eigen::MatrixXd& weights() const { return weights_; }
  void set_weights(const Eigen::MatrixXd& weights);

  /// Scale of each joint's forcing term, g - y0 (D). A joint whose goal equals its start has
  /// scale 0 and so no forcing term: it stays where it is (the paper's q3).
  Eigen::VectorXd forcing_scale() const;

  /// Canonical system, Eq. (1) second line, in closed form: x(t) = exp(-alpha_x t / tau).
  double phase(double t) const;
  /// Normalised activations Psi_i(x) / sum_j Psi_j(x) at phase x (M).
  Eigen::VectorXd normalised_basis(double x) const;
  /// The regression matrix of Eq. (2) on a grid: row n is x_n Psi(x_n) / sum Psi(x_n) (N x M),
  /// so that the forcing term of joint d is  f_d = (g_d - y0_d) * basis_matrix * w_d.
  RowMatrixXd basis_matrix(const TimeGrid& grid) const;

  /// Integrates the DMP with its own weights (allocates; DmpRollout is the allocation-free path).
  Trajectory rollout(const TimeGrid& grid) const;
  /// Integrates the DMP with other weights (D x M).
  Trajectory rollout(const Eigen::MatrixXd& weights, const TimeGrid& grid) const;

 private:
  void validate() const;

  Eigen::VectorXd y0_, goal_;
  double tau_, alpha_y_, beta_y_, alpha_x_;
  Eigen::VectorXd centres_, widths_;
  Eigen::MatrixXd weights_;
};

/// Joints whose |g - y0| is at most this get no forcing term (radians or metres).
constexpr double kStillJointTolerance = 1e-9;

/// Batched, allocation-free integration of K weight matrices of one DMP (the workspace of Dmp).
///
/// All buffers are N x (K D), row-major: row n is time step n, column k * D + d is joint d of
/// roll-out k. In numpy terms each buffer is a C-ordered (N, K, D) array.
class DmpRollout {
 public:
  DmpRollout(const Dmp& dmp, const TimeGrid& grid, int batch_size);

  /// Integrates K weight matrices. `weights` is M x (K D), column k * D + d holding w_{k,d}:
  /// exactly the memory of a C-ordered (K, D, M) array. Allocates nothing.
  void run(const Eigen::Ref<const Eigen::MatrixXd>& weights);
  /// The same with weights that change every step (exploration noise drawn anew per step):
  /// M x (K N D), column (k N + n) D + d holding w_{k,d} at step n, i.e. a C-ordered
  /// (K, N, D, M) array. Allocates nothing.
  void run_time_varying(const Eigen::Ref<const Eigen::MatrixXd>& weights);

  int batch_size() const { return batch_size_; }
  int n_dofs() const { return n_dofs_; }
  int n_basis() const { return static_cast<int>(basis_.cols()); }
  int n_steps() const { return static_cast<int>(basis_.rows()); }
  const TimeGrid& grid() const { return grid_; }

  /// Whether run() or run_time_varying() has integrated weights yet.
  bool has_run() const { return has_run_; }
  /// The buffers of the last run (N x (K D)). Before the first run they hold nothing but
  /// zeros, which read like a roll-out standing at the goal: std::logic_error then
  /// (RuntimeError in Python), naming what to call.
  const RowMatrixXd& positions() const { return after_run(y_, "positions"); }
  const RowMatrixXd& velocities() const { return after_run(yd_, "velocities"); }
  const RowMatrixXd& accelerations() const { return after_run(ydd_, "accelerations"); }
  const RowMatrixXd& forcing() const { return after_run(af_, "forcing"); }
  /// The DMP's basis matrix on this grid (N x M), see Dmp::basis_matrix.
  const RowMatrixXd& basis_matrix() const { return basis_; }

 private:
  const RowMatrixXd& after_run(const RowMatrixXd& buffer, const char* name) const {
    if (!has_run_) fail_before_run(name);
    return buffer;
  }
  [[noreturn]] static void fail_before_run(const char* name);

  TimeGrid grid_;
  int batch_size_, n_dofs_;
  bool has_run_ = false;
  RowMatrixXd basis_;                 // N x M
  Eigen::RowVectorXd goal_, e0_;      // (K D): goal and start error y0 - g per column
  Eigen::RowVectorXd force_scale_;    // (K D): (g - y0) / tau^2 per column
  // Exact discretisation of the spring-damper with the forcing linear over each step:
  // [e, v]_{n+1} = Phi [e, v]_n + hold0 a_f,n + hold1 a_f,n+1, with e = y - g.
  double phi00_, phi01_, phi10_, phi11_;
  std::array<double, 2> hold0_, hold1_;
  double stiffness_, damping_;        // ydd = -stiffness e - damping v + a_f
  RowMatrixXd scaled_weights_;        // M x (K D): the weights times force_scale_
  RowMatrixXd y_, yd_, ydd_, af_;     // N x (K D)
  Eigen::RowVectorXd state_e_, state_v_;  // (K D): e and v between spans of steps (dmp.cpp)
};

}  // namespace pi2kcca
