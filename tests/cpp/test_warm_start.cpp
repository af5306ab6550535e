// Tests of the warm starts from the model (tasks/warm_start.hpp). References are independent of
// the code under test: the costs' own evaluate() (the residuals' sum of squares must be it),
// central finite differences of the residuals (their Jacobian), fresh roll-outs of the DMP (its
// affine map), and finite differences of the cost itself (the optimum's optimality).

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <tuple>
#include <vector>
#include <stdexcept>
#include <string>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::CostResiduals;
using pi2kcca::Task;

namespace {

double cost_of(const Task& task, const Eigen::MatrixXd& weights) {
  return task.cost().evaluate(task.dmp().rollout(weights, task.grid())).sum();
}

// The demonstration's weights plus seeded Gaussian noise of `size` times their largest entry.
Eigen::MatrixXd perturbed(const Task& task, double size, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd w = task.dmp().weights();
  const double scale = size * std::max(1.0, w.cwiseAbs().maxCoeff());
  for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] += scale * normal(rng);
  return w;
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

// The SCARA one-via task-space twin with an orientation at its via point.
Task oriented_scara() {
  return Task::from_toml(replaced(pi2kcca::preset_toml("scara-one-via-task"), "time = 1.8",
                                  "time = 1.8\nrpy = [0.0, 0.0, 0.7]"));
}

// Central finite differences of the residuals: each column within 1e-6 of the Jacobian's
// column norm (the task-space terms are smooth; the O(h^2) error at h = 1e-3 of the weights'
// scale is far below that), away from the hinges' kinks.
void expect_jacobian_matches_differences(CostResiduals& problem, const Eigen::MatrixXd& w,
                                         const std::string& what) {
  const Eigen::MatrixXd J = problem.jacobian(w);
  ASSERT_EQ(J.rows(), problem.n_residuals());
  ASSERT_EQ(J.cols(), problem.n_parameters());
  const double h = 1e-3 * std::max(1.0, w.cwiseAbs().maxCoeff());
  const int M = static_cast<int>(w.cols());
  for (int c = 0; c < J.cols(); ++c) {
    Eigen::MatrixXd plus = w, minus = w;
    plus(c / M, c % M) += h;
    minus(c / M, c % M) -= h;
    const Eigen::VectorXd r_plus = problem.residuals(plus), r_minus = problem.residuals(minus);
    Eigen::VectorXd error = (r_plus - r_minus) / (2.0 * h) - J.col(c);
    // A hinge that changes side within the step has a kink there, where differences say
    // nothing: such rows (0 on one side only) are left out, and counted.
    int kinks = 0;
    for (Eigen::Index j = 0; j < error.size(); ++j)
      if ((r_plus[j] == 0.0) != (r_minus[j] == 0.0)) {
        error[j] = 0.0;
        ++kinks;
      }
    EXPECT_LE(kinks, 2) << what << ", column " << c;
    EXPECT_LE(error.norm(), 1e-6 * J.col(c).norm() + 1e-9) << what << ", column " << c;
  }
}

}  // namespace

TEST(WarmStart, ResidualsSumOfSquaresIsTheCostOnEveryPreset) {
  for (const std::string& name : pi2kcca::task_names()) {
    const Task task = pi2kcca::load_task(name);
    CostResiduals problem(task);
    EXPECT_EQ(problem.n_parameters(), task.dmp().n_dofs() * task.dmp().n_basis());
    for (double size : {0.0, 0.3, 3.0}) {
      const Eigen::MatrixXd w = perturbed(task, size, 7);
      const Eigen::VectorXd r = problem.residuals(w);
      ASSERT_EQ(r.size(), problem.n_residuals());
      const double J = cost_of(task, w);
      EXPECT_NEAR(r.squaredNorm(), J, 1e-12 * J) << name << ", noise " << size;
    }
  }
}

TEST(WarmStart, ResidualsCoverTheLimitPenaltiesAndTheOrientation) {
  // Large weights on the Sawyer break velocity and position limits: the limit part of the cost
  // must be non-zero for this check to mean anything.
  const Task sawyer = pi2kcca::load_task("sawyer-one-via-task");
  const Eigen::MatrixXd wild = perturbed(sawyer, 30.0, 3);
  const pi2kcca::CostBreakdown parts =
      sawyer.cost().breakdown(sawyer.dmp().rollout(wild, sawyer.grid()));
  ASSERT_GT(parts.limits, 0.01 * parts.total());
  CostResiduals problem(sawyer);
  EXPECT_NEAR(problem.residuals(wild).squaredNorm(), parts.total(), 1e-12 * parts.total());

  const Task scara = oriented_scara();
  CostResiduals oriented(scara);
  CostResiduals plain(pi2kcca::load_task("scara-one-via-task"));
  EXPECT_EQ(oriented.n_residuals(), plain.n_residuals() + 9);
  for (double size : {0.0, 0.5}) {
    const Eigen::MatrixXd w = perturbed(scara, size, 11);
    const pi2kcca::CostBreakdown b = scara.cost().breakdown(scara.dmp().rollout(w, scara.grid()));
    EXPECT_NEAR(oriented.residuals(w).squaredNorm(), b.total(), 1e-12 * b.total());
  }
}

TEST(WarmStart, DmpIsAffineInItsWeights) {
  // y(w) = y(0) + S w for a weight matrix the sensitivities were not built from.
  const Task task = pi2kcca::load_task("sawyer-one-via-task");
  CostResiduals problem(task);
  const Eigen::MatrixXd w = perturbed(task, 2.0, 5);
  const pi2kcca::Trajectory with = task.dmp().rollout(w, task.grid());
  const pi2kcca::Trajectory without =
      task.dmp().rollout(Eigen::MatrixXd::Zero(w.rows(), w.cols()), task.grid());
  const int D = static_cast<int>(w.rows()), M = static_cast<int>(w.cols());
  Eigen::VectorXd flat(D * M);
  for (int d = 0; d < D; ++d) flat.segment(d * M, M) = w.row(d).transpose();
  for (const auto& [sensitivity, a, b] :
       {std::tuple{&problem.position_sensitivity(), &with.positions, &without.positions},
        std::tuple{&problem.velocity_sensitivity(), &with.velocities, &without.velocities},
        std::tuple{&problem.acceleration_sensitivity(), &with.accelerations,
                   &without.accelerations},
        std::tuple{&problem.forcing_sensitivity(), &with.forcing, &without.forcing}}) {
    ASSERT_EQ(sensitivity->cols(), D * M);
    const pi2kcca::RowMatrixXd change = *a - *b;
    for (int d = 0; d < D; ++d) {
      const Eigen::VectorXd predicted = sensitivity->middleCols(d * M, M) * flat.segment(d * M, M);
      EXPECT_LE((predicted - change.col(d)).cwiseAbs().maxCoeff(),
                1e-9 * std::max(1.0, change.col(d).cwiseAbs().maxCoeff()))
          << "joint " << d;
    }
  }
}

TEST(WarmStart, JacobianMatchesCentralDifferences) {
  for (const std::string name : {"scara-two-via", "sawyer-one-via", "scara-two-via-task",
                                 "sawyer-one-via-task"}) {
    const Task task = pi2kcca::load_task(name);
    CostResiduals problem(task);
    expect_jacobian_matches_differences(problem, task.dmp().weights(), name);
    expect_jacobian_matches_differences(problem, perturbed(task, 0.5, 13), name + " perturbed");
  }
  const Task scara = oriented_scara();
  CostResiduals oriented(scara);
  expect_jacobian_matches_differences(oriented, perturbed(scara, 0.5, 17), "oriented SCARA");
}

TEST(WarmStart, JacobianOfTheActiveHinges) {
  // Where limits are broken the hinges' rows are the sensitivities times +-sqrt(w_lim): checked
  // by differences of steps small enough (1e-6 of the weights) that no hinge of this point
  // changes side (a kink would show as an error of order one in its row).
  const Task task = pi2kcca::load_task("sawyer-one-via-task");
  CostResiduals problem(task);
  const Eigen::MatrixXd w = perturbed(task, 30.0, 3);
  const Eigen::MatrixXd J = problem.jacobian(w);
  const Eigen::VectorXd r = problem.residuals(w);
  const int N = task.grid().n_steps(), D = task.n_joints();
  const int limit_rows = 2 * N * D;  // the last rows: position, then velocity hinges
  ASSERT_GT(r.tail(limit_rows).cwiseAbs().maxCoeff(), 0.0);
  const double h = 1e-6 * w.cwiseAbs().maxCoeff();
  const int M = static_cast<int>(w.cols());
  for (int c = 0; c < J.cols(); c += 7) {
    Eigen::MatrixXd plus = w, minus = w;
    plus(c / M, c % M) += h;
    minus(c / M, c % M) -= h;
    const Eigen::VectorXd difference =
        ((problem.residuals(plus) - problem.residuals(minus)) / (2.0 * h)).tail(limit_rows);
    const Eigen::VectorXd analytic = J.col(c).tail(limit_rows);
    EXPECT_LE((difference - analytic).norm(), 1e-5 * analytic.norm() + 1e-6) << "column " << c;
  }
}

TEST(WarmStart, CompressedProblemHasTheFullProblemsNormalEquations) {
  // What the solver works on: the same |r|^2, J^T J and J^T r in D M + 1 rows, on a joint-space
  // task (every row constant), the Sawyer with limits broken (hinge rows at w) and an oriented
  // via point.
  const Task sawyer = pi2kcca::load_task("sawyer-one-via-task");
  const Task scara = oriented_scara();
  const Task joint = pi2kcca::load_task("scara-two-via");
  for (const auto& [task, w] : {std::pair{&sawyer, perturbed(sawyer, 30.0, 3)},
                                std::pair{&sawyer, perturbed(sawyer, 0.0, 1)},
                                std::pair{&scara, perturbed(scara, 0.5, 17)},
                                std::pair{&joint, perturbed(joint, 0.5, 19)}}) {
    CostResiduals problem(*task);
    const int n = problem.n_parameters();
    Eigen::VectorXd flat(n);
    for (Eigen::Index d = 0; d < w.rows(); ++d)
      flat.segment(d * w.cols(), w.cols()) = w.row(d).transpose();
    Eigen::VectorXd r;
    Eigen::MatrixXd J;
    problem.compressed(flat, r, J);
    ASSERT_EQ(r.size(), n + 1);
    ASSERT_EQ(J.rows(), n + 1);
    ASSERT_EQ(J.cols(), n);
    const Eigen::VectorXd full_r = problem.residuals(w);
    const Eigen::MatrixXd full_J = problem.jacobian(w);
    const double cost = cost_of(*task, w);
    EXPECT_NEAR(r.squaredNorm(), cost, 1e-10 * cost) << task->name();
    const Eigen::MatrixXd gram = full_J.transpose() * full_J;
    EXPECT_LE((J.transpose() * J - gram).norm(), 1e-10 * gram.norm()) << task->name();
    const Eigen::VectorXd gradient = full_J.transpose() * full_r;
    EXPECT_LE((J.transpose() * r - gradient).norm(), 1e-9 * gradient.norm()) << task->name();
  }
}

TEST(WarmStart, ModelWarmStartFindsAMinimumOfTheCost) {
  // Optimality by the cost itself: no step of 1e-4 of the weights' scale along any single
  // weight lowers J by more than rounding. On joint-space tasks J is a convex quadratic, so
  // this is the global minimum; on the task-space Sawyer a local one.
  for (const std::string name : {"scara-two-via", "sawyer-one-via", "sawyer-one-via-task"}) {
    const Task task = pi2kcca::load_task(name);
    const pi2kcca::WarmStartResult result = pi2kcca::model_warm_start(task);
    EXPECT_EQ(result.method, "model");
    ASSERT_EQ(result.weights.rows(), task.dmp().n_dofs());
    ASSERT_EQ(result.weights.cols(), task.dmp().n_basis());
    EXPECT_DOUBLE_EQ(result.cost, cost_of(task, result.weights));
    EXPECT_DOUBLE_EQ(result.initial_cost, cost_of(task, task.dmp().weights()));
    EXPECT_LT(result.cost, result.initial_cost);
    EXPECT_GE(result.iterations, 1);
    EXPECT_GE(result.evaluations, result.iterations);
    EXPECT_EQ(result.status.rfind("converged", 0), 0u) << name << ": " << result.status;
    const double h = 1e-4 * std::max(1.0, result.weights.cwiseAbs().maxCoeff());
    for (Eigen::Index k = 0; k < result.weights.size(); ++k)
      for (double sign : {-1.0, 1.0}) {
        Eigen::MatrixXd w = result.weights;
        w.data()[k] += sign * h;
        EXPECT_GE(cost_of(task, w), result.cost * (1.0 - 1e-9)) << name << ", weight " << k;
      }
  }
}

TEST(WarmStart, ModelWarmStartMeetsTheSawyerTolerances) {
  const Task task = pi2kcca::load_task("sawyer-one-via-task");
  const pi2kcca::WarmStartResult result = pi2kcca::model_warm_start(task);
  const pi2kcca::TipErrors errors = task.tip_errors(result.weights);
  EXPECT_TRUE(errors.within_tolerances);
  EXPECT_LT(errors.via_mm[0], 0.01);
  // An outside measurement (issue 25): J = 1.864e9 at the optimum, within 1.1x.
  EXPECT_LE(result.cost, 1.1 * 1.864e9);
  EXPECT_GE(result.cost, 1.864e9 / 1.1);
}

TEST(WarmStart, KinematicWarmStartPassesTheViaPointsCloserThanTheDemonstration) {
  for (const std::string& name : pi2kcca::task_names()) {
    const Task task = pi2kcca::load_task(name);
    const pi2kcca::WarmStartResult result = pi2kcca::kinematic_warm_start(task);
    EXPECT_EQ(result.method, "kinematic");
    EXPECT_EQ(result.iterations, 0);
    EXPECT_DOUBLE_EQ(result.cost, cost_of(task, result.weights));
    const pi2kcca::TipErrors before = task.tip_errors(task.dmp().weights());
    const pi2kcca::TipErrors after = task.tip_errors(result.weights);
    for (size_t v = 0; v < before.via_mm.size(); ++v)
      EXPECT_LT(after.via_mm[v], 0.5 * before.via_mm[v]) << name << ", via point " << v + 1;
  }
}

TEST(WarmStart, KinematicWarmStartIsTheBestPositionFit) {
  // The least-squares fit's normal equations: the misfit of the fitted positions against the
  // path, rebuilt here from its definition, is orthogonal to every weight's sensitivity,
  // S_d^T (y_d - path_d) = 0.
  const Task task = pi2kcca::load_task("scara-two-via");
  const pi2kcca::WarmStartResult result = pi2kcca::kinematic_warm_start(task);
  CostResiduals problem(task);
  const pi2kcca::Trajectory fitted = task.dmp().rollout(result.weights, task.grid());
  // The path: piecewise minimum jerk through start, via configurations and end.
  const int N = task.grid().n_steps(), M = task.dmp().n_basis();
  std::vector<double> t{0.0};
  std::vector<Eigen::VectorXd> q{task.start_q()};
  for (const pi2kcca::TaskViaPoint& via : task.via_points()) {
    t.push_back(via.time);
    q.push_back(via.q);
  }
  t.push_back(task.grid().duration());
  q.push_back(task.end_q());
  pi2kcca::RowMatrixXd path(N, task.n_joints());
  for (int n = 0; n < N; ++n) {
    const double time = task.grid().time(n);
    size_t k = 0;
    while (k + 2 < t.size() && time >= t[k + 1]) ++k;
    const double s = (time - t[k]) / (t[k + 1] - t[k]);
    path.row(n) = (q[k] + (q[k + 1] - q[k]) * (s * s * s * (10 - 15 * s + 6 * s * s))).transpose();
  }
  EXPECT_LT((path.row(N - 1) - task.end_q().transpose()).norm(), 1e-12);
  const pi2kcca::RowMatrixXd misfit = fitted.positions - path;
  for (int d = 0; d < task.n_joints(); ++d) {
    if (task.dmp().forcing_scale()[d] == 0.0) continue;
    const Eigen::MatrixXd S = problem.position_sensitivity().middleCols(d * M, M);
    const Eigen::VectorXd gradient = S.transpose() * misfit.col(d);
    EXPECT_LE(gradient.cwiseAbs().maxCoeff(),
              1e-9 * S.norm() * std::max(1.0, misfit.col(d).norm()))
        << "joint " << d;
  }
}

TEST(WarmStart, BadOptionsAreNamed) {
  const Task task = pi2kcca::load_task("scara-one-via");
  const auto message = [&](const pi2kcca::WarmStartOptions& options) -> std::string {
    try {
      pi2kcca::model_warm_start(task, options);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no error";
  };
  pi2kcca::WarmStartOptions o;
  o.max_iterations = 0;
  EXPECT_EQ(message(o), "WarmStartOptions.max_iterations must be in [1, 100000], got 0");
  o = {};
  o.function_tolerance = -1e-3;
  EXPECT_EQ(message(o), "WarmStartOptions.function_tolerance must be in [0, 1), got -0.001");
  o = {};
  o.parameter_tolerance = std::nan("");
  EXPECT_NE(message(o).find("WarmStartOptions.parameter_tolerance must be in [0, 1), got"),
            std::string::npos);
  o = {};
  o.gradient_tolerance = 1.0;
  EXPECT_EQ(message(o), "WarmStartOptions.gradient_tolerance must be in [0, 1), got 1");
  // A cap that stops it early is not an error: it says so.
  o = {};
  o.max_iterations = 1;
  const pi2kcca::WarmStartResult capped =
      pi2kcca::model_warm_start(pi2kcca::load_task("sawyer-one-via-task"), o);
  EXPECT_EQ(capped.iterations, 1);
  EXPECT_EQ(capped.status, "stopped: max_iterations reached");
  EXPECT_LE(capped.cost, capped.initial_cost);
}
