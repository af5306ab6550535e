// Tests of the task-space cost: against the formula with a closed-form forward kinematics (a
// planar two-link arm), batch against single trajectories, no allocation, the limit and
// orientation terms by hand, and the property that motivates it: Eq. (17) is separable across
// joints, the task-space cost is not (mixed second differences).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "pi2kcca/pi2kcca.hpp"
#include "small_trajectory.hpp"

using pi2kcca::KinematicChain;
using pi2kcca::RobotModel;
using pi2kcca::RowMatrixXd;
using pi2kcca::TaskSpaceCost;
using pi2kcca::TaskSpaceViaPoint;
using pi2kcca::TaskSpaceWeights;
using pi2kcca::TimeGrid;
using pi2kcca::testing::small_trajectory;

namespace {

// A planar arm: two revolute joints about z, links of 0.3 m and 0.2 m along x, so that the tool
// is at (0.3 cos q1 + 0.2 cos(q1 + q2), 0.3 sin q1 + 0.2 sin(q1 + q2), 0.1).
const char* kPlanarArm = R"(<robot name="planar">
  <link name="base"/><link name="upper"/><link name="fore"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1.0" upper="2.0" velocity="1.5" effort="10"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="2.0" effort="10"/></joint>
  <joint name="tip" type="fixed"><parent link="fore"/><child link="tool"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>)";

KinematicChain planar_chain() {
  return KinematicChain(RobotModel::from_urdf_string(kPlanarArm), "base", "tool");
}

Eigen::Vector3d planar_tip(double q1, double q2) {
  return {0.3 * std::cos(q1) + 0.2 * std::cos(q1 + q2),
          0.3 * std::sin(q1) + 0.2 * std::sin(q1 + q2), 0.1};
}


Eigen::Matrix3d rotation_z(double angle) {
  Eigen::Matrix3d r;
  r << std::cos(angle), -std::sin(angle), 0, std::sin(angle), std::cos(angle), 0, 0, 0, 1;
  return r;
}

}  // namespace

TEST(TaskSpaceCost, MatchesTheFormulaWithClosedFormKinematics) {
  const TimeGrid grid(2.0, 0.5);
  const Eigen::Vector3d via(0.2, 0.3, 0.1), end(0.0, 0.35, 0.1);
  TaskSpaceWeights w;
  w.acceleration = 2.0;
  w.forcing = 3.0;
  w.via = 5.0;
  w.end = 7.0;
  w.end_velocity = 11.0;
  const TaskSpaceCost cost(planar_chain(), grid, end, {{1.0, via, std::nullopt}}, w);
  EXPECT_EQ(cost.via_steps()[0], 2);
  const pi2kcca::Trajectory t = small_trajectory();
  const Eigen::VectorXd c = cost.evaluate(t);
  // The immediate terms are Eq. (17)'s: the same numbers as ViaPointCost's hand-computed test.
  EXPECT_DOUBLE_EQ(c[0], 9.5);
  EXPECT_NEAR(c[1], 2.165, 1e-15);
  EXPECT_NEAR(c[3], 0.28, 1e-15);
  // Step 2: 0.445 immediate + 5 |p(0.5, 1.3) - via|^2.
  EXPECT_NEAR(c[2], 0.445 + 5.0 * (planar_tip(0.5, 1.3) - via).squaredNorm(), 1e-14);
  // Step 4: 7 |p(0.9, 1.5) - end|^2 + 11 (0.1^2 + 0.05^2).
  EXPECT_NEAR(c[4], 7.0 * (planar_tip(0.9, 1.5) - end).squaredNorm() + 11.0 * 0.0125, 1e-14);
  const pi2kcca::CostBreakdown parts = cost.breakdown(t);
  EXPECT_NEAR(parts.total(), c.sum(), 1e-13);
  EXPECT_NEAR(parts.via, 5.0 * (planar_tip(0.5, 1.3) - via).squaredNorm(), 1e-15);
  EXPECT_EQ(parts.limits, 0.0);
}

TEST(TaskSpaceCost, OrientationTermIsTwiceOneMinusTheCosineOfTheAngle) {
  // The planar tool's orientation is a rotation about z by q1 + q2.
  const TimeGrid grid(2.0, 0.5);
  TaskSpaceWeights w;
  w.acceleration = w.forcing = w.via = w.end = w.end_velocity = 0.0;
  w.orientation = 4.0;
  const double target = 1.5;
  const TaskSpaceCost cost(planar_chain(), grid, Eigen::Vector3d::Zero(),
                           {{1.0, planar_tip(0.5, 1.3), rotation_z(target)}}, w);
  const Eigen::VectorXd c = cost.evaluate(small_trajectory());
  EXPECT_NEAR(c[2], 4.0 * 2.0 * (1.0 - std::cos(0.5 + 1.3 - target)), 1e-14);
  EXPECT_NEAR(c.sum(), c[2], 1e-15);
}

TEST(TaskSpaceCost, LimitPenaltiesAreTheSquaredExcessAtEveryStep) {
  const TimeGrid grid(2.0, 0.5);
  TaskSpaceWeights w;
  w.acceleration = w.forcing = w.via = w.end = w.end_velocity = 0.0;
  w.joint_limits = 3.0;
  w.velocity_limits = 5.0;
  const TaskSpaceCost cost(planar_chain(), grid, Eigen::Vector3d::Zero(), {}, w);
  pi2kcca::Trajectory t = small_trajectory();
  t.positions(1, 0) = 2.25;   // j1 0.25 above its upper limit 2.0
  t.positions(3, 1) = -2.75;  // j2 0.25 below its lower limit -2.5
  t.velocities(2, 0) = -1.75; // j1 0.25 faster than 1.5 rad/s
  t.velocities(2, 1) = 2.5;   // j2 0.5 faster than 2.0 rad/s
  const Eigen::VectorXd c = cost.evaluate(t);
  EXPECT_DOUBLE_EQ(c[0], 0.0);
  EXPECT_DOUBLE_EQ(c[1], 3.0 * 0.0625);
  EXPECT_DOUBLE_EQ(c[2], 5.0 * (0.0625 + 0.25));
  EXPECT_DOUBLE_EQ(c[3], 3.0 * 0.0625);
  EXPECT_DOUBLE_EQ(c[4], 0.0);
  EXPECT_DOUBLE_EQ(cost.breakdown(t).limits, c.sum());
}

TEST(TaskSpaceCost, BatchMatchesSingleTrajectoriesAndAllocatesNothing) {
  const pi2kcca::Task task = pi2kcca::load_task("sawyer-one-via-task");
  const pi2kcca::Cost& cost = task.cost();
  ASSERT_NE(dynamic_cast<const TaskSpaceCost*>(&cost), nullptr);
  const pi2kcca::Dmp& dmp = task.dmp();
  const int K = 4, D = dmp.n_dofs(), M = dmp.n_basis();
  pi2kcca::DmpRollout roller(dmp, task.grid(), K);
  std::mt19937_64 random(5);
  std::normal_distribution<double> normal(0.0, 30.0);
  Eigen::MatrixXd weights(M, K * D);
  for (int k = 0; k < K; ++k)
    for (int d = 0; d < D; ++d)
      for (int i = 0; i < M; ++i) weights(i, k * D + d) = dmp.weights()(d, i) + normal(random);
  roller.run(weights);
  RowMatrixXd costs(K, task.grid().n_steps());
  Eigen::internal::set_is_malloc_allowed(false);
  cost.evaluate(roller, costs);
  Eigen::internal::set_is_malloc_allowed(true);
  for (int k = 0; k < K; ++k) {
    const Eigen::MatrixXd w = weights.middleCols(k * D, D).transpose();
    const Eigen::VectorXd single = cost.evaluate(dmp.rollout(w, task.grid()));
    EXPECT_NEAR((single - costs.row(k).transpose()).norm(), 0.0, 1e-9 * single.sum()) << k;
  }
}

TEST(TaskSpaceCost, RefusesBadWeightsTimesAndRotations) {
  const TimeGrid grid(2.0, 0.5);
  const Eigen::Vector3d p(0.2, 0.3, 0.1);
  TaskSpaceWeights negative;
  negative.via = -1.0;
  EXPECT_THROW(TaskSpaceCost(planar_chain(), grid, p, {}, negative), std::invalid_argument);
  EXPECT_THROW(TaskSpaceCost(planar_chain(), grid, p, {{0.75, p, std::nullopt}}),
               std::invalid_argument);
  EXPECT_THROW(TaskSpaceCost(planar_chain(), grid, p, {{1.0, p, Eigen::Matrix3d::Zero()}}),
               std::invalid_argument);
  try {
    TaskSpaceCost(planar_chain(), grid, p, {}, negative);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cost weight 'via' must be >= 0"), std::string::npos)
        << e.what();
  }
}

// J(W) of a task's cost as a function of the DMP weights.
double total_cost(const pi2kcca::Task& task, const Eigen::MatrixXd& weights) {
  return task.cost().evaluate(task.dmp().rollout(weights, task.grid())).sum();
}

// The largest |mixed second difference| of J between a weight of joint 1 and one of another
// joint, relative to the largest second difference within joint 1, over the basis functions:
// 0 (to rounding) for a cost that is a sum of per-joint terms.
double coupling(const pi2kcca::Task& task, double h) {
  const Eigen::MatrixXd w0 = task.dmp().weights();
  const int D = task.dmp().n_dofs(), M = task.dmp().n_basis();
  const double j0 = total_cost(task, w0);
  double mixed = 0.0, within = 0.0;
  for (int i = 0; i < M; ++i) {
    Eigen::MatrixXd a = w0, aa = w0;
    a(0, i) += h;
    aa(0, i) += 2 * h;
    const double ja = total_cost(task, a);
    within = std::max(within, std::abs(total_cost(task, aa) - 2 * ja + j0));
    for (int d = 1; d < D; ++d) {
      for (int j = 0; j < M; ++j) {
        Eigen::MatrixXd b = w0, ab = a;
        b(d, j) += h;
        ab(d, j) += h;
        mixed = std::max(mixed, std::abs(total_cost(task, ab) - ja - total_cost(task, b) + j0));
      }
    }
  }
  return mixed / within;
}

TEST(TaskSpaceCost, JointsAreCoupledInTaskSpaceAndSeparableInJointSpace) {
  for (const std::string name : {"scara-two-via", "sawyer-one-via"}) {
    SCOPED_TRACE(name);
    const double h = 10.0;  // a weight step of the order of the tasks' exploration
    const double joint = coupling(pi2kcca::load_task(name), h);
    const double task = coupling(pi2kcca::load_task(name + "-task"), h);
    // Joint space: the mixed differences are rounding (the issue measured 0 to 6e-6 against
    // 2e7-8e8 within a joint). Task space: of the order of the terms within a joint.
    std::printf("%s: max |mixed second difference| / max within-joint: joint space %.3g, task "
                "space %.3g\n", name.c_str(), joint, task);
    EXPECT_LT(joint, 1e-9);
    EXPECT_GT(task, 1e-3);
  }
}
