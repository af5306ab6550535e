// Tests of per-joint credit (OptimizerConfig::credit, docs/algorithms.md "Per-joint credit
// (issue 14)"): a small case (K = 3, D = 2, N = 4) against Eqs. (3)-(5) and (7) evaluated
// literally per joint, hand-computed probabilities, per-joint costs that sum to Eq. (17), one
// joint equal to shared credit bit for bit, the independence of a separable joint from the
// others' noise, and the refusals (task-space cost, wrong tell).

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"
#include "optimizer_fixtures.hpp"

using pi2kcca::Algorithm;
using pi2kcca::CostToGo;
using pi2kcca::Credit;
using pi2kcca::Optimizer;
using pi2kcca::OptimizerConfig;
using pi2kcca::RowMatrixXd;

namespace {

using pi2kcca::testing::tiny_basis;

// tiny_config with per-joint credit.
OptimizerConfig tiny_config(Algorithm a) {
  OptimizerConfig c = pi2kcca::testing::tiny_config(a);
  c.credit = Credit::kPerJoint;
  return c;
}

// One joint's Eqs. (3)-(5) and (7), literally: explicit projections M_j = R^-1 b b^T /
// (b^T R^-1 b) (b b^T / b^T b for R = 0), explicit sums, the normalised softmax with h = 10.
struct Reference {
  RowMatrixXd cost_to_go;      // K x N
  RowMatrixXd probabilities;   // K x N
  Eigen::VectorXd correction;  // M
  Eigen::MatrixXd covariance;  // M x M
};

Reference literal_joint_update(const RowMatrixXd& basis, const RowMatrixXd& costs,
                               const Eigen::VectorXd& w, const std::vector<Eigen::VectorXd>& eps,
                               const Eigen::MatrixXd& R) {
  const int K = 3, N = 4, M = 2;
  const double h = 10.0;
  const bool control = R.size() > 0;
  const Eigen::MatrixXd metric = control ? Eigen::MatrixXd(R.inverse())
                                         : Eigen::MatrixXd(Eigen::MatrixXd::Identity(M, M));
  std::vector<Eigen::MatrixXd> projection(N);
  for (int i = 0; i < N; ++i) {
    const Eigen::VectorXd b = basis.row(i).transpose();
    projection[i] = metric * b * b.transpose() / b.dot(metric * b);
  }
  Reference r;
  r.cost_to_go = RowMatrixXd::Zero(K, N);
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < N; ++i)
      for (int j = i; j < N; ++j) {
        r.cost_to_go(k, i) += costs(k, j);
        if (control) {
          const Eigen::VectorXd v = w + projection[j] * eps[k];
          r.cost_to_go(k, i) += 0.5 * v.dot(R * v);  // Eq. (3): joint d's own control cost
        }
      }
  const RowMatrixXd& S = r.cost_to_go;
  r.probabilities.resize(K, N);
  for (int i = 0; i < N; ++i) {
    const double lo = S.col(i).minCoeff(), hi = S.col(i).maxCoeff();
    double total = 0;
    for (int k = 0; k < K; ++k) total += std::exp(-h * (S(k, i) - lo) / (hi - lo));
    for (int k = 0; k < K; ++k)
      r.probabilities(k, i) = std::exp(-h * (S(k, i) - lo) / (hi - lo)) / total;
  }
  r.correction = Eigen::VectorXd::Zero(M);
  for (int m = 0; m < M; ++m) {
    double numerator = 0, denominator = 0;
    for (int i = 0; i < N; ++i) {
      Eigen::VectorXd step = Eigen::VectorXd::Zero(M);  // Eq. (4)
      for (int k = 0; k < K; ++k) step += r.probabilities(k, i) * projection[i] * eps[k];
      const double activation = basis(i, m) / basis.row(i).sum();
      numerator += (N - i) * activation * step[m];
      denominator += (N - i) * activation;
    }
    r.correction[m] = numerator / denominator;
  }
  r.covariance = Eigen::MatrixXd::Zero(M, M);  // Eqs. (6)-(7) on the exploration
  double weights = 0;
  for (int i = 0; i < N; ++i) {
    for (int k = 0; k < K; ++k)
      r.covariance += (N - i) * r.probabilities(k, i) * eps[k] * eps[k].transpose();
    weights += N - i;
  }
  r.covariance /= weights;
  return r;
}

using pi2kcca::testing::one_joint;
using pi2kcca::testing::Problem;
using pi2kcca::testing::scara_like;

// Two joints, one via point each.
Problem two_joints() {
  const pi2kcca::TimeGrid grid(3.0, 0.01);
  Eigen::VectorXd s(2), g(2), via(2);
  s << 0, 0.5;
  g << 1, -0.3;
  via << 0.6, 0.4;
  return {grid, pi2kcca::fit_dmp(pi2kcca::minimum_jerk(s, g, grid)),
          pi2kcca::ViaPointCost(grid, g, {{1.2, via}})};
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Credit, SmallCaseMatchesTheEquationsPerJointEvaluatedLiterally) {
  // Joint 1's costs favour roll-out 2, joint 2's roll-out 0: shared credit would give both
  // joints one ranking, per-joint credit gives each its own.
  RowMatrixXd costs(3, 8);  // (K, D N): joint 1's 4 steps, then joint 2's
  costs << 1.0, 2.0, 0.5, 3.0, /**/ 0.1, 0.2, 0.1, 0.3,  //
      0.2, 1.0, 2.5, 1.0, /**/ 0.9, 0.4, 0.8, 0.2,       //
      0.3, 0.1, 0.2, 0.4, /**/ 2.0, 1.5, 1.0, 3.0;
  Eigen::MatrixXd w0(2, 2);
  w0 << 0.3, -0.7, 1.2, 0.4;
  Eigen::MatrixXd R(2, 2);
  R << 2.0, 0.5, 0.5, 3.0;
  for (bool control : {false, true}) {
    OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
    if (control) c.control_cost = R;
    Optimizer o(w0, tiny_basis(), c);
    const Eigen::MatrixXd samples = o.ask();  // M x (K D), column k D + d
    o.tell_per_joint(costs);
    for (int d = 0; d < 2; ++d) {
      std::vector<Eigen::VectorXd> eps;
      for (int k = 0; k < 3; ++k) eps.push_back(samples.col(k * 2 + d) - w0.row(d).transpose());
      const Reference r = literal_joint_update(tiny_basis(), costs.middleCols(d * 4, 4),
                                               w0.row(d).transpose(), eps,
                                               control ? R : Eigen::MatrixXd());
      const pi2kcca::Pi2Update& u = o.joint_update(d);
      EXPECT_NEAR((u.cost_to_go() - r.cost_to_go).norm(), 0.0, 1e-12) << d << control;
      // The elites are joint d's roll-outs by its own total, best first.
      const std::vector<int> by_own_total = d == 0 ? std::vector<int>{2, 1, 0}
                                                   : std::vector<int>{0, 1, 2};
      if (!control) EXPECT_EQ(u.elites(), by_own_total) << d;
      for (int e = 0; e < 3; ++e)
        for (int i = 0; i < 4; ++i)
          EXPECT_NEAR(u.probabilities()(e, i), r.probabilities(u.elites()[e], i), 1e-12);
      EXPECT_NEAR((o.mean().row(d).transpose() - (w0.row(d).transpose() + r.correction)).norm(),
                  0.0, 1e-12)
          << d << control;
      EXPECT_NEAR((o.covariance(d) - r.covariance).norm(), 0.0, 1e-12) << d << control;
    }
    // The history's totals are the joints' S_{k,0} summed.
    double best = 1e300;
    for (int k = 0; k < 3; ++k)
      best = std::min(best, o.joint_update(0).cost_to_go()(k, 0) +
                                o.joint_update(1).cost_to_go()(k, 0));
    EXPECT_DOUBLE_EQ(o.history().back().best_cost, best);
  }
}

TEST(Credit, PerJointTotalsGiveHandComputedProbabilities) {
  // (K, D) totals: joint d's every step sees its own total, so P is the same at every step,
  // P_k = exp(-h (S_k - min S) / (max S - min S)) / sum, h = 10. Joint 1's totals 1, 2, 3 give
  // exponents 0, -5, -10; joint 2's 6, 4, 5 give -10, 0, -5 (elites 1, 2, 0).
  Optimizer o(Eigen::MatrixXd::Zero(2, 2), tiny_basis(), tiny_config(Algorithm::kPi2));
  o.ask();
  RowMatrixXd totals(3, 2);
  totals << 1.0, 6.0, 2.0, 4.0, 3.0, 5.0;
  o.tell_per_joint(totals);
  const double z = 1.0 + std::exp(-5.0) + std::exp(-10.0);
  const std::vector<double> expected = {1.0 / z, std::exp(-5.0) / z, std::exp(-10.0) / z};
  EXPECT_EQ(o.joint_update(0).elites(), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(o.joint_update(1).elites(), (std::vector<int>{1, 2, 0}));
  for (int d = 0; d < 2; ++d)
    for (int e = 0; e < 3; ++e)
      for (int i = 0; i < 4; ++i)
        EXPECT_NEAR(o.joint_update(d).probabilities()(e, i), expected[e], 1e-15) << d << e << i;
  // Shared credit on the same totals summed (7, 6, 8) ranks 1, 0, 2 for both joints.
  OptimizerConfig shared = tiny_config(Algorithm::kPi2);
  shared.credit = Credit::kShared;
  Optimizer s(Eigen::MatrixXd::Zero(2, 2), tiny_basis(), shared);
  s.ask();
  s.tell(totals.rowwise().sum());
  EXPECT_EQ(s.last_update().elites(), (std::vector<int>{1, 0, 2}));
}

TEST(Credit, PerJointCostsSumToEquation17AndAllocateNothing) {
  for (const auto& make : {one_joint, two_joints, scara_like}) {
    const Problem p = make();
    const int K = 5, D = p.dmp.n_dofs(), M = p.dmp.n_basis(), N = p.grid.n_steps();
    ASSERT_TRUE(p.cost.supports_per_joint());
    pi2kcca::DmpRollout roller(p.dmp, p.grid, K);
    std::mt19937_64 random(3);
    std::normal_distribution<double> normal(0.0, 20.0);
    Eigen::MatrixXd weights(M, K * D);
    for (int k = 0; k < K; ++k)
      for (int d = 0; d < D; ++d)
        for (int m = 0; m < M; ++m) weights(m, k * D + d) = p.dmp.weights()(d, m) + normal(random);
    roller.run(weights);
    RowMatrixXd summed(K, N), per_joint(K, D * N);
    p.cost.evaluate(roller, summed);
    Eigen::internal::set_is_malloc_allowed(false);
    p.cost.evaluate_per_joint(roller, per_joint);
    Eigen::internal::set_is_malloc_allowed(true);
    RowMatrixXd sum = RowMatrixXd::Zero(K, N);
    for (int d = 0; d < D; ++d) sum += per_joint.middleCols(d * N, N);
    // To rounding: the joints' terms are added in another order (relative 1e-13 per step).
    EXPECT_LE((sum - summed).cwiseAbs().maxCoeff(), 1e-13 * summed.cwiseAbs().maxCoeff()) << D;
    EXPECT_GT(summed.cwiseAbs().maxCoeff(), 0.0);
    // One trajectory: (D, N), row d joint d's, as row 0 of the batch's.
    const Eigen::MatrixXd w = weights.leftCols(D).transpose();
    const RowMatrixXd single = p.cost.evaluate_per_joint(p.dmp.rollout(w, p.grid));
    for (int d = 0; d < D; ++d)
      EXPECT_LE((single.row(d) - per_joint.block(0, d * N, 1, N)).cwiseAbs().maxCoeff(),
                1e-9 * summed.row(0).cwiseAbs().maxCoeff());
  }
  // A joint's cost depends on that joint alone: Eq. (17)'s joint 2 terms by hand on a
  // trajectory whose joint 2 is at rest at its goal (zero cost) and whose joint 1 is not.
  const Problem p = two_joints();
  pi2kcca::Trajectory t;
  const int N = p.grid.n_steps();
  t.positions = Eigen::MatrixXd::Zero(N, 2);
  t.positions.col(1).setConstant(-0.3);
  t.positions(p.cost.via_steps()[0], 1) = 0.4;  // joint 2 on its via point at the via time
  t.velocities = Eigen::MatrixXd::Zero(N, 2);
  t.velocities(N - 1, 0) = 0.5;
  t.accelerations = Eigen::MatrixXd::Zero(N, 2);
  t.accelerations(3, 0) = 0.01;
  t.forcing = Eigen::MatrixXd::Zero(N, 2);
  const RowMatrixXd c = p.cost.evaluate_per_joint(t);
  EXPECT_EQ(c.row(1).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_DOUBLE_EQ(c(0, 3), 0.5 * 1e7 * 1e-4);                 // 0.5 w_acc ydd^2
  EXPECT_DOUBLE_EQ(c(0, p.cost.via_steps()[0]), 1e11 * 0.36);  // w_via (0 - 0.6)^2
  EXPECT_DOUBLE_EQ(c(0, N - 1), 1e3 * (0.25 + 1.0));           // w_end (0.5^2 + (0 - 1)^2)
}

TEST(Credit, OneJointIsSharedCreditBitForBit) {
  const Problem p = one_joint();
  for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma})
    for (CostToGo to_go : {CostToGo::kPerStep, CostToGo::kTotal}) {
      OptimizerConfig c;
      c.algorithm = a;
      c.exploration = 100.0;
      c.cost_to_go = to_go;
      c.n_elites = 7;
      c.seed = 11;
      Optimizer shared(p.dmp, p.cost, c);
      c.credit = Credit::kPerJoint;
      Optimizer per_joint(p.dmp, p.cost, c);
      for (int i = 0; i < 25; ++i) {
        shared.step();
        per_joint.step();
      }
      EXPECT_EQ(shared.mean(), per_joint.mean());
      EXPECT_EQ(shared.covariance(0), per_joint.covariance(0));
      ASSERT_EQ(shared.history().size(), per_joint.history().size());
      for (size_t i = 0; i < shared.history().size(); ++i) {
        EXPECT_EQ(shared.history()[i].noise_free_cost, per_joint.history()[i].noise_free_cost);
        EXPECT_EQ(shared.history()[i].best_cost, per_joint.history()[i].best_cost);
      }
      EXPECT_EQ(shared.evaluate_mean(), per_joint.evaluate_mean());
    }
}

TEST(Credit, ASeparableJointIgnoresTheOtherJointsNoise) {
  // The DMP's joints roll out independently and Eq. (17) is a sum of per-joint terms, so joint
  // 2's costs do not depend on joint 1's noise. Altering joint 1's noise (its initial
  // covariance, with the same normals drawn) leaves joint 2's updates exactly alone under
  // per-joint credit, and changes them under shared credit.
  const Problem p = two_joints();
  const int M = p.dmp.n_basis();
  for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma}) {
    auto run = [&](Credit credit, double joint1_variance) {
      OptimizerConfig c;
      c.algorithm = a;
      c.credit = credit;
      c.seed = 5;
      c.initial_covariances = {joint1_variance * Eigen::MatrixXd::Identity(M, M),
                               100.0 * Eigen::MatrixXd::Identity(M, M)};
      c.exploration = 100.0;
      Optimizer o(p.dmp, p.cost, c);
      for (int i = 0; i < 6; ++i) o.step();
      return std::pair<Eigen::RowVectorXd, Eigen::MatrixXd>(o.mean().row(1), o.covariance(1));
    };
    const auto per_joint = run(Credit::kPerJoint, 100.0);
    const auto per_joint_altered = run(Credit::kPerJoint, 400.0);
    EXPECT_EQ(per_joint.first, per_joint_altered.first);
    EXPECT_EQ(per_joint.second, per_joint_altered.second);
    const auto shared = run(Credit::kShared, 100.0);
    const auto shared_altered = run(Credit::kShared, 400.0);
    EXPECT_GT((shared.first - shared_altered.first).norm(), 1e-6 * shared.first.norm());
  }
}

TEST(Credit, PerJointLearnsAndAllocatesNothing) {
  const Problem p = scara_like();
  for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma})
    for (CostToGo to_go : {CostToGo::kPerStep, CostToGo::kTotal}) {
      OptimizerConfig c;
      c.algorithm = a;
      c.exploration = 300.0;
      c.cost_to_go = to_go;
      c.credit = Credit::kPerJoint;
      c.covariance_floor = 1e-12;  // bounds that do not bind (an eigendecomposition allocates)
      c.covariance_ceiling = 1e12;
      c.seed = 2;
      Optimizer o(p.dmp, p.cost, c);
      o.step();
      Eigen::internal::set_is_malloc_allowed(false);
      for (int i = 0; i < 3; ++i) o.step();
      Eigen::internal::set_is_malloc_allowed(true);
      for (int i = 0; i < 56; ++i) o.step();
      // Bound: more than 80% of the initial noise-free cost removed in 60 iterations.
      EXPECT_LT(o.evaluate_mean(), 0.2 * o.history().front().noise_free_cost)
          << pi2kcca::algorithm_name(a) << " " << pi2kcca::cost_to_go_name(to_go);
      // J of the mean in the history is the sum of its joints' costs: evaluate_mean()'s to
      // rounding.
      OptimizerConfig same = c;
      Optimizer twin(p.dmp, p.cost, same);
      const double j0 = twin.evaluate_mean();
      EXPECT_NEAR(o.history().front().noise_free_cost, j0, 1e-12 * j0);
    }
}

TEST(Credit, KccaOuterLoopKeepsTheSharedSelection) {
  const Problem p = scara_like();
  OptimizerConfig c;
  c.algorithm = Algorithm::kPi2CmaKcca;
  c.exploration = 300.0;
  c.credit = Credit::kPerJoint;
  c.n_elites = 5;
  c.seed = 3;
  Optimizer o(p.dmp, p.cost, c);
  for (int i = 0; i < 12; ++i) o.step();
  EXPECT_TRUE(std::isfinite(o.evaluate_mean()));
  // The outer loop's update ranks by the summed total S_{k,0} = sum_d S_{k,d,0}.
  const std::vector<int>& elites = o.last_update().elites();
  ASSERT_EQ(elites.size(), 5u);
  auto total = [&](int k) {
    double s = 0;
    for (int d = 0; d < 3; ++d) s += o.joint_update(d).cost_to_go()(k, 0);
    return s;
  };
  for (size_t e = 1; e < elites.size(); ++e)
    EXPECT_LE(total(elites[e - 1]), total(elites[e]) * (1 + 1e-12));
  for (int k = 0; k < c.n_rollouts; ++k)
    EXPECT_NEAR(o.last_update().cost_to_go()(k, 0), total(k), 1e-12 * total(k));
}

TEST(Credit, TaskSpaceCostIsRefusedNamingTheOptionAndWhy) {
  const pi2kcca::Task task = pi2kcca::load_task("sawyer-one-via-task");
  EXPECT_FALSE(task.cost().supports_per_joint());
  OptimizerConfig c;
  c.credit = Credit::kPerJoint;
  const std::string what = message_of([&] { Optimizer(task.dmp(), task.cost(), c); });
  for (const char* word : {"credit 'per_joint'", "TaskSpaceCost", "couples the joints", "shared"})
    EXPECT_NE(what.find(word), std::string::npos) << word << ": " << what;
  const std::string direct = message_of([&] {
    task.cost().evaluate_per_joint(task.dmp().rollout(task.dmp().weights(), task.grid()));
  });
  EXPECT_NE(direct.find("TaskSpaceCost cannot report per-joint costs"), std::string::npos)
      << direct;
  c.credit = Credit::kShared;
  EXPECT_NO_THROW(Optimizer(task.dmp(), task.cost(), c));
}

TEST(Credit, WrongTellIsRefusedAndLeavesTheStateAlone) {
  OptimizerConfig c = tiny_config(Algorithm::kPi2Cma);
  Optimizer o(Eigen::MatrixXd::Zero(2, 2), tiny_basis(), c);
  o.ask();
  const Eigen::MatrixXd mean = o.mean();
  EXPECT_NE(message_of([&] { o.tell(RowMatrixXd::Ones(3, 4)); })
                .find("credit 'per_joint' needs each joint's own costs: tell_per_joint() with "
                      "(K, D N) = (3, 8)"),
            std::string::npos);
  EXPECT_NE(message_of([&] { o.tell_per_joint(RowMatrixXd::Ones(3, 5)); })
                .find("per-joint costs must be (K, D N) = (3, 8) per joint and step or (K, D) = "
                      "(3, 2) per-joint totals, got (3, 5)"),
            std::string::npos);
  EXPECT_THROW(o.tell_per_joint(RowMatrixXd::Ones(2, 8)), std::invalid_argument);
  RowMatrixXd bad = RowMatrixXd::Ones(3, 8);
  bad(1, 6) = std::nan("");
  EXPECT_THROW(o.tell_per_joint(bad), std::invalid_argument);
  EXPECT_EQ(o.mean(), mean);
  EXPECT_TRUE(o.history().empty());
  EXPECT_NE(message_of([&] { o.last_update(); }).find("joint_update(d)"), std::string::npos);
  EXPECT_THROW(o.joint_update(2), std::invalid_argument);
  o.tell_per_joint(RowMatrixXd::Ones(3, 8));  // the ask still stands
  EXPECT_EQ(o.history().size(), 1u);

  c.credit = Credit::kShared;
  Optimizer shared(Eigen::MatrixXd::Zero(2, 2), tiny_basis(), c);
  shared.ask();
  EXPECT_NE(message_of([&] { shared.tell_per_joint(RowMatrixXd::Ones(3, 8)); })
                .find("tell_per_joint() needs credit 'per_joint'"),
            std::string::npos);
  EXPECT_NE(message_of([&] { shared.joint_update(0); }).find("needs credit 'per_joint'"),
            std::string::npos);
}

TEST(Credit, NamesParseBothWaysAndBadNamesAreNamed) {
  for (Credit c : {Credit::kShared, Credit::kPerJoint})
    EXPECT_EQ(pi2kcca::parse_credit(pi2kcca::credit_name(c)), c);
  for (CostToGo c : {CostToGo::kPerStep, CostToGo::kTotal})
    EXPECT_EQ(pi2kcca::parse_cost_to_go(pi2kcca::cost_to_go_name(c)), c);
  EXPECT_EQ(pi2kcca::credit_name(Credit::kPerJoint), "per_joint");
  EXPECT_EQ(pi2kcca::cost_to_go_name(CostToGo::kTotal), "total");
  EXPECT_NE(message_of([] { pi2kcca::parse_credit("perjoint"); })
                .find("credit must be 'shared' (every joint from the summed costs) or "
                      "'per_joint' (each joint from its own costs), got 'perjoint'"),
            std::string::npos);
  EXPECT_EQ(message_of([] { pi2kcca::parse_cost_to_go("totals"); }),
            "cost_to_go must be 'per_step' or 'total', got 'totals'");
  EXPECT_EQ(OptimizerConfig().credit, Credit::kShared);
}
