// Tests of the robots module (URDF -> KDL, FK, Jacobian, IK). Each compares against something
// independent: the planar two-link formula, the paper's and the manufacturer's published
// numbers, a product of the URDF's own transforms computed here with Eigen, finite differences.

#include <gtest/gtest.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <functional>
#include <random>
#include <string>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::IkOptions;
using pi2kcca::IkResult;
using pi2kcca::IkTarget;
using pi2kcca::KinematicChain;
using pi2kcca::KinematicsSolver;
using pi2kcca::RobotModel;

namespace {

constexpr double kMm = 1e-3;
constexpr double kPublished = 0.1 * kMm;  // the paper's and manufacturer's points, 0.1 mm

Eigen::VectorXd vec(std::initializer_list<double> values) {
  Eigen::VectorXd v(values.size());
  int i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

// A configuration drawn uniformly inside the chain's limits (continuous joints in [-pi, pi]).
Eigen::VectorXd random_configuration(const KinematicChain& chain, std::mt19937_64& random,
                                     double margin = 0.0) {
  Eigen::VectorXd q(chain.n_joints());
  for (int j = 0; j < chain.n_joints(); ++j) {
    const double lo = std::isfinite(chain.lower_limits()[j]) ? chain.lower_limits()[j] : -M_PI;
    const double hi = std::isfinite(chain.upper_limits()[j]) ? chain.upper_limits()[j] : M_PI;
    q[j] = std::uniform_real_distribution<double>(lo + margin, hi - margin)(random);
  }
  return q;
}

// The pose of `tip` in `base` computed straight from urdfdom's parse, independently of our
// converter: T = prod over joints of T_origin * M(q), with M a rotation about or translation
// along the joint's axis (in the joint frame).
Eigen::Isometry3d urdf_pose(const std::string& urdf, const std::string& base,
                            const std::string& tip, const KinematicChain& chain,
                            const Eigen::VectorXd& q) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(urdf);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (std::string link = tip; link != base;) {
    const urdf::JointConstSharedPtr joint = model->getLink(link)->parent_joint;
    const urdf::Pose& o = joint->parent_to_joint_origin_transform;
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.translate(Eigen::Vector3d(o.position.x, o.position.y, o.position.z));
    step.rotate(Eigen::Quaterniond(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z));
    const Eigen::Vector3d axis = Eigen::Vector3d(joint->axis.x, joint->axis.y, joint->axis.z);
    double value = 0.0;
    for (int j = 0; j < chain.n_joints(); ++j)
      if (chain.joint_names()[j] == joint->name) value = q[j];
    if (chain.fixed_joints().count(joint->name)) value = chain.fixed_joints().at(joint->name);
    if (joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS)
      step.rotate(Eigen::AngleAxisd(value, axis.normalized()));
    if (joint->type == urdf::Joint::PRISMATIC) step.translate(value * axis.normalized());
    pose = step * pose;
    link = joint->parent_link_name;
  }
  return pose;
}

// The angle of R_a^T R_b.
double rotation_angle(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

std::string source_file(const std::string& relative) {
  return std::string(PI2KCCA_SOURCE_DIR) + "/" + relative;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  return "(no exception)";
}

// A URDF with odd axes, rotated origins, a prismatic and a continuous joint, and a floating and
// a planar joint on side branches.
const char* const kTestUrdf = R"(<?xml version="1.0"?>
<robot name="odd">
  <link name="root"/> <link name="a"/> <link name="b"/> <link name="c"/> <link name="d"/>
  <link name="flying"/> <link name="sliding"/> <link name="after_flying"/>
  <joint name="ja" type="revolute">
    <parent link="root"/> <child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.5 1.1"/> <axis xyz="1 2 -0.5"/>
    <limit lower="-2" upper="2" velocity="1" effort="0"/>
  </joint>
  <joint name="jb" type="prismatic">
    <parent link="a"/> <child link="b"/>
    <origin xyz="0 0.4 0" rpy="1.2 0 0.4"/> <axis xyz="0 1 1"/>
    <limit lower="-0.3" upper="0.3" velocity="0.2" effort="0"/>
  </joint>
  <joint name="jc" type="continuous">
    <parent link="b"/> <child link="c"/>
    <origin xyz="0.25 0 0.05" rpy="0 0.7 0"/> <axis xyz="0 0 -1"/>
  </joint>
  <joint name="jd" type="fixed">
    <parent link="c"/> <child link="d"/>
    <origin xyz="0.05 0.02 0.1" rpy="0.1 0.2 0.3"/>
  </joint>
  <joint name="jfloat" type="floating">
    <parent link="a"/> <child link="flying"/>
  </joint>
  <joint name="jafter" type="revolute">
    <parent link="flying"/> <child link="after_flying"/> <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1" effort="0"/>
  </joint>
  <joint name="jplanar" type="planar">
    <parent link="root"/> <child link="sliding"/> <axis xyz="0 0 1"/>
  </joint>
</robot>)";

class Scara : public ::testing::Test {
 protected:
  RobotModel robot = RobotModel::builtin("scara");
  // The paper's three joints q1, q2, q3: q4 stays at the working height z = 0.
  KinematicChain chain{robot, "base_link", "tool", {{"q4", 0.0}}};
  KinematicsSolver solver{chain};
};

class Sawyer : public ::testing::Test {
 protected:
  RobotModel robot = RobotModel::builtin("sawyer");
  KinematicChain arm{robot, "base", "right_hand"};
  // The paper's six joints: right_j6 (q7) moves no position of right_hand.
  KinematicChain six{robot, "base", "right_hand", {{"right_j6", 0.0}}};
  KinematicsSolver arm_solver{arm};
  KinematicsSolver six_solver{six};
  // The manufacturer's named pose "neutral", without q7 for the six-joint chain.
  Eigen::VectorXd neutral = vec({0, -1.18, 0, 2.18, 0, 0.57, 3.3161});
  Eigen::VectorXd neutral6 = neutral.head(6);
};

}  // namespace

// --- Built-in robots ------------------------------------------------------------------------

TEST(BuiltinRobots, AreTheShippedFilesAndUnknownNamesAreListed) {
  EXPECT_EQ(pi2kcca::builtin_robot_names(), (std::vector<std::string>{"sawyer", "scara"}));
  for (const std::string name : {"scara", "sawyer"}) {
    // The embedded text is the package data file, byte for byte.
    EXPECT_EQ(pi2kcca::builtin_robot_urdf(name),
              pi2kcca::read_file(source_file("python/pi2kcca/data/robots/" + name + ".urdf")));
    EXPECT_EQ(RobotModel::builtin(name).name(), name);
  }
  const std::string message = message_of([] { RobotModel::builtin("puma"); });
  EXPECT_NE(message.find("'puma'"), std::string::npos) << message;
  EXPECT_NE(message.find("sawyer, scara"), std::string::npos) << message;
}

TEST(BuiltinRobots, ExposeJointNamesAndPublishedLimits) {
  const RobotModel sawyer = RobotModel::builtin("sawyer");
  const KinematicChain arm(sawyer, "base", "right_hand");
  EXPECT_EQ(arm.joint_names(),
            (std::vector<std::string>{"right_j0", "right_j1", "right_j2", "right_j3", "right_j4",
                                      "right_j5", "right_j6"}));
  EXPECT_EQ(arm.link_names().front(), "base");
  EXPECT_EQ(arm.link_names().size(), 10u);
  // The manufacturer's limits (docs/robots.md).
  EXPECT_TRUE(arm.lower_limits().isApprox(
      vec({-3.0503, -3.8095, -3.0426, -3.0439, -2.9761, -2.9761, -4.7124}), 1e-15));
  EXPECT_TRUE(arm.upper_limits().isApprox(
      vec({3.0503, 2.2736, 3.0426, 3.0439, 2.9761, 2.9761, 4.7124}), 1e-15));
  EXPECT_TRUE(
      arm.velocity_limits().isApprox(vec({1.74, 1.328, 1.957, 1.957, 3.485, 3.485, 4.545}), 1e-15));

  const KinematicChain scara(RobotModel::builtin("scara"), "", "tool");
  EXPECT_EQ(scara.base_link(), "base_link");
  EXPECT_EQ(scara.joint_names(), (std::vector<std::string>{"q1", "q2", "q3", "q4"}));
  EXPECT_EQ(scara.joint_types(),
            (std::vector<std::string>{"revolute", "revolute", "revolute", "prismatic"}));
}

// --- SCARA ----------------------------------------------------------------------------------

TEST_F(Scara, ForwardKinematicsIsThePlanarTwoLinkFormula) {
  const KinematicChain full(robot, "base_link", "tool");
  KinematicsSolver fk(full);
  std::mt19937_64 random(4);
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::VectorXd q = random_configuration(full, random);
    const Eigen::Matrix4d pose = fk.forward_kinematics(q);
    const double l1 = 0.10, l2 = 0.10;
    EXPECT_NEAR(pose(0, 3), l1 * std::cos(q[0]) + l2 * std::cos(q[0] + q[1]), 1e-14);
    EXPECT_NEAR(pose(1, 3), l1 * std::sin(q[0]) + l2 * std::sin(q[0] + q[1]), 1e-14);
    EXPECT_NEAR(pose(2, 3), q[3], 1e-14);
    // The tool turns about z by q1 + q2 + q3.
    const Eigen::Matrix3d expected =
        Eigen::AngleAxisd(q[0] + q[1] + q[2], Eigen::Vector3d::UnitZ()).toRotationMatrix();
    EXPECT_LT(rotation_angle(pose.topLeftCorner<3, 3>(), expected), 1e-12);
    // The elbow (link2's origin) is at l1 (cos q1, sin q1).
    const Eigen::Vector3d elbow = fk.position(q, "link2");
    EXPECT_NEAR(elbow[0], l1 * std::cos(q[0]), 1e-14);
    EXPECT_NEAR(elbow[1], l1 * std::sin(q[0]), 1e-14);
  }
}

TEST_F(Scara, ReproducesThePapersStartAndEndPoints) {
  // Section 5.1: (0, 0, 0) rad -> (20, 0, 0) cm and (0.7068, 1.1796, 0) rad -> (4.5, 16, 0) cm.
  EXPECT_LT((solver.position(vec({0, 0, 0})) - Eigen::Vector3d(0.20, 0, 0)).norm(), kPublished);
  EXPECT_LT((solver.position(vec({0.7068, 1.1796, 0})) - Eigen::Vector3d(0.045, 0.16, 0)).norm(),
            kPublished);
}

TEST_F(Scara, InverseKinematicsFindsThePublishedViaPointsOnTheElbowBranchOfTheReference) {
  // kinematics.md: the via points' joint images on the q2 > 0 branch, to 4 decimals.
  const Eigen::Vector3d via1(0.182, 0.081, 0.0), via2(0.120, 0.135, 0.0);
  const Eigen::VectorXd image1 = vec({0.3299, 0.1777, 0.0}), image2 = vec({0.4003, 0.8876, 0.0});
  for (const Eigen::VectorXd& reference : {vec({0, 0, 0}), vec({0.7068, 1.1796, 0})}) {
    for (const auto& [via, image] : {std::pair{via1, image1}, std::pair{via2, image2}}) {
      const Eigen::VectorXd q = solver.inverse_kinematics({via}, reference);
      EXPECT_GT(q[1], 0.0);
      EXPECT_LT((q - image).cwiseAbs().maxCoeff(), 1e-4) << q.transpose();
      EXPECT_LT((solver.position(q) - via).norm(), 1e-6);
    }
  }
  // A reference on the other branch gets the other branch: (q1 + q2, -q2), the mirror image.
  const Eigen::VectorXd q = solver.inverse_kinematics({via2}, vec({1.5, -0.9, 0}));
  EXPECT_LT(q[1], 0.0);
  EXPECT_NEAR(q[0], 0.4003 + 0.8876, 1e-4);
  EXPECT_NEAR(q[1], -0.8876, 1e-4);
}

TEST_F(Scara, InverseKinematicsRespectsJointLimits) {
  // The same arm with an elbow that only bends one way (q2 in [0.05, 2.5]): the reference asks
  // for the q2 < 0 branch, the limits allow only q2 > 0.
  std::string urdf = pi2kcca::builtin_robot_urdf("scara");
  const std::string q2_limit = R"(<limit lower="-2.5" upper="2.5" velocity="3.0" effort="1.0"/>
  </joint>

  <!-- l2)";
  const size_t at = urdf.find(q2_limit);
  ASSERT_NE(at, std::string::npos);
  urdf.replace(at, q2_limit.size(), R"(<limit lower="0.05" upper="2.5" velocity="3.0" effort="1.0"/>
  </joint>

  <!-- l2)");
  const KinematicChain one_way(RobotModel::from_urdf_string(urdf), "", "tool", {{"q4", 0.0}});
  KinematicsSolver ik(one_way);
  const Eigen::VectorXd q =
      ik.inverse_kinematics({Eigen::Vector3d(0.120, 0.135, 0.0)}, vec({1.5, -0.9, 0}));
  EXPECT_LT((q - vec({0.4003, 0.8876, 0.0})).cwiseAbs().maxCoeff(), 1e-4) << q.transpose();
  EXPECT_TRUE(one_way.within_limits(q));
}

TEST_F(Scara, OutOfReachTargetsSayHowFarTheyAre) {
  // Beyond the stretched arm: 0.30 m from the base, 0.10 m more than l1 + l2.
  const IkResult far = solver.solve_ik({Eigen::Vector3d(0.30, 0.0, 0.0)}, vec({0.1, 0.2, 0}));
  EXPECT_FALSE(far.success);
  EXPECT_NEAR(far.position_error, 0.100, 1e-6);
  EXPECT_TRUE(chain.within_limits(far.q));
  std::string message =
      message_of([&] { solver.inverse_kinematics({Eigen::Vector3d(0.30, 0, 0)}, vec({0, 0, 0})); });
  EXPECT_NE(message.find("100.000 mm"), std::string::npos) << message;
  EXPECT_NE(message.find("out of reach"), std::string::npos) << message;

  // Too near the base: |q2| <= 2.5 keeps the tool at least sqrt(0.02 (1 + cos 2.5)) = 63.07 mm
  // from the base; 30 mm is reachable only with the elbow folded past its limit.
  const double nearest = std::sqrt(0.02 * (1.0 + std::cos(2.5)));
  const IkResult near = solver.solve_ik({Eigen::Vector3d(0.03, 0.0, 0.0)}, vec({0.1, 2.0, 0}));
  EXPECT_FALSE(near.success);
  EXPECT_NEAR(near.position_error, nearest - 0.03, 1e-6);
  message = message_of(
      [&] { solver.inverse_kinematics({Eigen::Vector3d(0.03, 0.0, 0.0)}, vec({0.1, 2.0, 0})); });
  EXPECT_NE(message.find("only outside the limits"), std::string::npos) << message;
  EXPECT_NE(message.find("q2 = "), std::string::npos) << message;
}

TEST_F(Scara, FullPoseInverseKinematicsRoundTrips) {
  // The four-joint arm with a pose target: position and tool orientation (q1 + q2 + q3).
  const KinematicChain full(robot, "base_link", "tool");
  KinematicsSolver ik(full);
  std::mt19937_64 random(11);
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::VectorXd q_true = random_configuration(full, random, 0.05);
    const Eigen::Matrix4d pose = ik.forward_kinematics(q_true);
    const Eigen::VectorXd q =
        ik.inverse_kinematics({pose.topRightCorner<3, 1>(), pose.topLeftCorner<3, 3>()},
                              q_true + 0.2 * Eigen::VectorXd::Ones(4));
    const Eigen::Matrix4d reached = ik.forward_kinematics(q);
    EXPECT_LT((reached.topRightCorner<3, 1>() - pose.topRightCorner<3, 1>()).norm(), 1e-6);
    EXPECT_LT(rotation_angle(reached.topLeftCorner<3, 3>(), pose.topLeftCorner<3, 3>()), 1e-6);
    EXPECT_TRUE(full.within_limits(q));
  }
}

// --- Sawyer ---------------------------------------------------------------------------------

TEST_F(Sawyer, ZeroConfigurationPutsTheHandAtThePublishedPoint) {
  const Eigen::Vector3d hand = arm_solver.position(Eigen::VectorXd::Zero(7));
  EXPECT_LT((hand - Eigen::Vector3d(1.0155, 0.1603, 0.3170)).norm(), kPublished)
      << hand.transpose() / kMm;
  // base and right_arm_base_link coincide.
  EXPECT_TRUE(arm_solver.forward_kinematics(Eigen::VectorXd::Zero(7), "right_arm_base_link")
                  .isApprox(Eigen::Matrix4d::Identity()));
}

TEST(Converter, MatchesTheProductOfTheUrdfTransforms) {
  // Every link of the Sawyer, and of a URDF with odd axes and rotated origins, against the pose
  // composed here from urdfdom's parse.
  struct Case {
    std::string urdf, base, tip;
  };
  const std::string sawyer = pi2kcca::builtin_robot_urdf("sawyer");
  for (const Case& c : {Case{sawyer, "base", "right_hand"}, Case{sawyer, "right_l1", "right_l5"},
                        Case{kTestUrdf, "root", "d"}}) {
    const KinematicChain chain(RobotModel::from_urdf_string(c.urdf), c.base, c.tip);
    KinematicsSolver fk(chain);
    std::mt19937_64 random(7);
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::VectorXd q = random_configuration(chain, random);
      for (const std::string& link : chain.link_names()) {
        const Eigen::Isometry3d expected = urdf_pose(c.urdf, c.base, link, chain, q);
        const Eigen::Matrix4d pose = fk.forward_kinematics(q, link);
        EXPECT_LT((pose.topRightCorner<3, 1>() - expected.translation()).norm(), 1e-12) << link;
        EXPECT_LT(rotation_angle(pose.topLeftCorner<3, 3>(), expected.rotation()), 1e-12) << link;
      }
    }
  }
}

TEST_F(Sawyer, LockingAJointFoldsItIntoTheChain) {
  const KinematicChain locked(robot, "base", "right_hand", {{"right_j6", 0.3}, {"right_j2", -1.0}});
  KinematicsSolver fk(locked);
  EXPECT_EQ(locked.n_joints(), 5);
  EXPECT_EQ(locked.joint_names(),
            (std::vector<std::string>{"right_j0", "right_j1", "right_j3", "right_j4", "right_j5"}));
  EXPECT_TRUE(locked.velocity_limits().isApprox(vec({1.74, 1.328, 1.957, 3.485, 3.485})));
  std::mt19937_64 random(3);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q5 = random_configuration(locked, random);
    const Eigen::VectorXd q7 = vec({q5[0], q5[1], -1.0, q5[2], q5[3], q5[4], 0.3});
    EXPECT_TRUE(fk.forward_kinematics(q5).isApprox(arm_solver.forward_kinematics(q7), 1e-14));
  }
  // right_j6 moves no position of right_hand, which is why the paper can drop it.
  for (double q7 : {-4.0, -1.0, 0.5, 4.0}) {
    Eigen::VectorXd q = neutral;
    q[6] = q7;
    EXPECT_LT((arm_solver.position(q) - arm_solver.position(neutral)).norm(), 1e-12);
  }
}

TEST_F(Sawyer, ReachesThePapersPointsInsideTheLimits) {
  // Section 5.3: start, via (at 1.2 s) and end, in mm in the base frame.
  for (const Eigen::Vector3d& point_mm :
       {Eigen::Vector3d(697, 159, 514), Eigen::Vector3d(840, -248, 595),
        Eigen::Vector3d(300, -569, -65)}) {
    const Eigen::Vector3d target = point_mm * kMm;
    const IkResult result = six_solver.solve_ik({target}, neutral6);
    ASSERT_TRUE(result.success) << result.message;
    EXPECT_TRUE(six.within_limits(result.q));
    EXPECT_LT((six_solver.position(result.q) - target).norm(), kPublished);
    EXPECT_LE(result.position_error, 1e-6);
    // The same with all seven joints.
    const Eigen::VectorXd q7 = arm_solver.inverse_kinematics({target}, neutral);
    EXPECT_TRUE(arm.within_limits(q7));
    EXPECT_LT((arm_solver.position(q7) - target).norm(), kPublished);
  }
}

TEST_F(Sawyer, ForwardAndInverseKinematicsRoundTrip) {
  std::mt19937_64 random(2024);
  for (int trial = 0; trial < 25; ++trial) {
    const Eigen::VectorXd q_true = random_configuration(arm, random, 0.05);
    const Eigen::Matrix4d pose = arm_solver.forward_kinematics(q_true);
    // Full pose, seven joints, from a reference 0.3 rad away in every joint.
    const Eigen::VectorXd reference = (q_true + 0.3 * Eigen::VectorXd::Ones(7))
                                          .cwiseMin(arm.upper_limits())
                                          .cwiseMax(arm.lower_limits());
    const Eigen::VectorXd q = arm_solver.inverse_kinematics(
        {pose.topRightCorner<3, 1>(), pose.topLeftCorner<3, 3>()}, reference);
    const Eigen::Matrix4d reached = arm_solver.forward_kinematics(q);
    EXPECT_LT((reached.topRightCorner<3, 1>() - pose.topRightCorner<3, 1>()).norm(), 1e-6);
    EXPECT_LT(rotation_angle(reached.topLeftCorner<3, 3>(), pose.topLeftCorner<3, 3>()), 1e-6);
    EXPECT_TRUE(arm.within_limits(q));
    // Position only, six joints.
    const Eigen::Vector3d p = pose.topRightCorner<3, 1>();
    const Eigen::VectorXd q6 = six_solver.inverse_kinematics({p}, neutral6);
    EXPECT_LT((six_solver.position(q6) - p).norm(), 1e-6);
    EXPECT_TRUE(six.within_limits(q6));
  }
}

TEST_F(Sawyer, JacobianMatchesFiniteDifferencesOfForwardKinematics) {
  std::mt19937_64 random(5);
  const double h = 1e-6;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = random_configuration(arm, random);
    for (const std::string link : {"right_hand", "right_l3"}) {
      const Eigen::MatrixXd jacobian = arm_solver.jacobian(q, link);
      ASSERT_EQ(jacobian.rows(), 6);
      ASSERT_EQ(jacobian.cols(), 7);
      for (int j = 0; j < 7; ++j) {
        Eigen::VectorXd plus = q, minus = q;
        plus[j] += h;
        minus[j] -= h;
        const Eigen::Matrix4d a = arm_solver.forward_kinematics(plus, link);
        const Eigen::Matrix4d b = arm_solver.forward_kinematics(minus, link);
        const Eigen::Vector3d linear = (a - b).topRightCorner<3, 1>() / (2 * h);
        // R(q + h) R(q - h)^T = exp([w] 2h): its axis-angle is w 2h.
        const Eigen::AngleAxisd turn(
            Eigen::Matrix3d(a.topLeftCorner<3, 3>() * b.topLeftCorner<3, 3>().transpose()));
        const Eigen::Vector3d angular = turn.axis() * turn.angle() / (2 * h);
        EXPECT_LT((jacobian.col(j).head<3>() - linear).norm(), 1e-7) << link << " joint " << j;
        EXPECT_LT((jacobian.col(j).tail<3>() - angular).norm(), 1e-7) << link << " joint " << j;
      }
    }
  }
  // The base does not move.
  EXPECT_TRUE(arm_solver.jacobian(neutral, "base").isZero());
}

TEST(Jacobian, PrismaticAndContinuousJointsMatchFiniteDifferences) {
  const KinematicChain chain(RobotModel::from_urdf_string(kTestUrdf), "root", "d");
  KinematicsSolver solver(chain);
  EXPECT_EQ(chain.joint_types(), (std::vector<std::string>{"revolute", "prismatic", "continuous"}));
  EXPECT_TRUE(std::isinf(chain.lower_limits()[2]) && std::isinf(chain.upper_limits()[2]));
  const Eigen::VectorXd q = vec({0.4, -0.1, 2.5});
  const Eigen::MatrixXd jacobian = solver.jacobian(q);
  const double h = 1e-6;
  for (int j = 0; j < 3; ++j) {
    Eigen::VectorXd plus = q, minus = q;
    plus[j] += h;
    minus[j] -= h;
    const Eigen::Vector3d linear = (solver.position(plus) - solver.position(minus)) / (2 * h);
    EXPECT_LT((jacobian.col(j).head<3>() - linear).norm(), 1e-8);
  }
}

TEST_F(Sawyer, InverseKinematicsIsDeterministicAndSolversCopy) {
  const IkTarget target{Eigen::Vector3d(0.840, -0.248, 0.595), std::nullopt};
  IkOptions options;
  options.seed = 42;
  const IkResult a = six_solver.solve_ik(target, neutral6, options);
  KinematicsSolver copy = six_solver;
  const IkResult b = copy.solve_ik(target, neutral6, options);
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.n_solutions, b.n_solutions);
  EXPECT_EQ(a.n_attempts, 17);
  KinematicsSolver moved = std::move(copy);
  EXPECT_EQ(moved.solve_ik(target, neutral6, options).q, a.q);
}

// --- Bad input ------------------------------------------------------------------------------

TEST(RobotErrors, MalformedUrdfNamesTheProblem) {
  const std::string no_limits = R"(<robot name="x"><link name="a"/><link name="b"/>
    <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>)";
  std::string message = message_of([&] { RobotModel::from_urdf_string(no_limits); });
  EXPECT_NE(message.find("could not parse URDF"), std::string::npos) << message;
  EXPECT_NE(message.find("limits"), std::string::npos) << message;

  message = message_of([] { RobotModel::from_urdf_string("<robot name='x'><link name='a'>"); });
  EXPECT_NE(message.find("could not parse URDF"), std::string::npos) << message;
  message = message_of([] { RobotModel::from_urdf_string("  "); });
  EXPECT_NE(message.find("empty"), std::string::npos) << message;
  const std::string two_roots = R"(<robot name="x"><link name="a"/><link name="b"/></robot>)";
  message = message_of([&] { RobotModel::from_urdf_string(two_roots); });
  EXPECT_NE(message.find("could not parse URDF"), std::string::npos) << message;

  message = message_of([] { RobotModel::from_urdf_file("/nonexistent/robot.urdf"); });
  EXPECT_NE(message.find("/nonexistent/robot.urdf"), std::string::npos) << message;
}

TEST(RobotErrors, FilesLoadAndTheirErrorsNameThePath) {
  const std::string path = std::string(::testing::TempDir()) + "/pi2kcca_odd.urdf";
  std::ofstream(path) << kTestUrdf;
  EXPECT_EQ(RobotModel::from_urdf_file(path).name(), "odd");
  std::ofstream(path) << "<robot name='broken'>";
  const std::string message = message_of([&] { RobotModel::from_urdf_file(path); });
  EXPECT_NE(message.find("could not parse URDF"), std::string::npos) << message;
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

TEST(RobotErrors, UnknownLinksAreListed) {
  const RobotModel sawyer = RobotModel::builtin("sawyer");
  std::string message = message_of([&] { KinematicChain(sawyer, "base", "right_gripper"); });
  EXPECT_NE(message.find("unknown tip link 'right_gripper'"), std::string::npos) << message;
  EXPECT_NE(message.find("right_l3"), std::string::npos) << message;
  message = message_of([&] { KinematicChain(sawyer, "world", "right_hand"); });
  EXPECT_NE(message.find("unknown base link 'world'"), std::string::npos) << message;
  message = message_of([&] { KinematicChain(sawyer, "right_l4", "right_l2"); });
  EXPECT_NE(message.find("not below base link"), std::string::npos) << message;
  message = message_of([&] { KinematicChain(sawyer, "right_l6", "right_hand"); });
  EXPECT_NE(message.find("no joint left to move"), std::string::npos) << message;

  KinematicsSolver solver(KinematicChain(sawyer, "base", "right_l4"));
  message = message_of([&] { solver.position(Eigen::VectorXd::Zero(5), "right_hand"); });
  EXPECT_NE(message.find("not on the chain"), std::string::npos) << message;
}

TEST(RobotErrors, FloatingAndPlanarJointsAreNamed) {
  const RobotModel odd = RobotModel::from_urdf_string(kTestUrdf);
  EXPECT_EQ(odd.joint("jfloat").type, "floating");
  EXPECT_EQ(odd.joint("jplanar").type, "planar");
  // Chains that avoid them are fine; chains through them are refused, naming the joint.
  EXPECT_EQ(KinematicChain(odd, "root", "d").n_joints(), 3);
  EXPECT_EQ(KinematicChain(odd, "flying", "after_flying").n_joints(), 1);
  std::string message = message_of([&] { KinematicChain(odd, "root", "after_flying"); });
  EXPECT_NE(message.find("joint 'jfloat' of type floating"), std::string::npos) << message;
  message = message_of([&] { KinematicChain(odd, "root", "sliding"); });
  EXPECT_NE(message.find("joint 'jplanar' of type planar"), std::string::npos) << message;
}

TEST(RobotErrors, BadFixedJoints) {
  const RobotModel sawyer = RobotModel::builtin("sawyer");
  std::string message =
      message_of([&] { KinematicChain(sawyer, "base", "right_l3", {{"right_j6", 0.0}}); });
  EXPECT_NE(message.find("fixed joint 'right_j6' is not a moving joint"), std::string::npos)
      << message;
  message = message_of([&] { KinematicChain(sawyer, "base", "right_hand", {{"right_j1", 3.0}}); });
  EXPECT_NE(message.find("outside its limits"), std::string::npos) << message;
  message = message_of([&] { KinematicChain(sawyer, "base", "right_hand", {{"right_j1", NAN}}); });
  EXPECT_NE(message.find("must be finite"), std::string::npos) << message;
}

TEST_F(Sawyer, WrongSizesAndNanAreRefused) {
  std::string message = message_of([&] { arm_solver.position(Eigen::VectorXd::Zero(6)); });
  EXPECT_NE(message.find("must have 7 entries"), std::string::npos) << message;
  Eigen::VectorXd q = neutral;
  q[3] = NAN;
  message = message_of([&] { arm_solver.forward_kinematics(q); });
  EXPECT_NE(message.find("must be finite"), std::string::npos) << message;
  EXPECT_THROW(arm_solver.jacobian(q), std::invalid_argument);
  EXPECT_THROW(arm_solver.positions(pi2kcca::RowMatrixXd::Zero(5, 6)), std::invalid_argument);
  message =
      message_of([&] { six_solver.inverse_kinematics({Eigen::Vector3d(0.7, 0, 0.5)}, neutral); });
  EXPECT_NE(message.find("reference must have 6 entries"), std::string::npos) << message;
  message = message_of(
      [&] { six_solver.inverse_kinematics({Eigen::Vector3d(0.7, NAN, 0.5)}, neutral6); });
  EXPECT_NE(message.find("target position must be finite"), std::string::npos) << message;
  message = message_of([&] {
    six_solver.inverse_kinematics({Eigen::Vector3d(0.7, 0, 0.5), 2 * Eigen::Matrix3d::Identity()},
                                  neutral6);
  });
  EXPECT_NE(message.find("rotation matrix"), std::string::npos) << message;
  IkOptions options;
  options.position_tolerance = 0.0;
  EXPECT_THROW(six_solver.solve_ik({Eigen::Vector3d(0.7, 0, 0.5)}, neutral6, options),
               std::invalid_argument);
}

TEST_F(Sawyer, PositionsAlongATrajectory) {
  pi2kcca::RowMatrixXd trajectory(3, 7);
  trajectory.row(0) = Eigen::VectorXd::Zero(7).transpose();
  trajectory.row(1) = neutral.transpose();
  trajectory.row(2) = (0.5 * neutral).transpose();
  const pi2kcca::RowMatrixXd p = arm_solver.positions(trajectory);
  ASSERT_EQ(p.rows(), 3);
  ASSERT_EQ(p.cols(), 3);
  for (int n = 0; n < 3; ++n)
    EXPECT_EQ(p.row(n).transpose(), arm_solver.position(trajectory.row(n).transpose()));
}

// --- Regressions found by fuzzing (tests/python/test_fuzz.py, fuzz/) -------------------------

TEST_F(Scara, IkFromAFarAwayReferenceTerminates) {
  // A reference of 1e17 rad or more (any |k| >= 2^53 whole turns away) hung into_limits in a
  // loop over k as a double, where ++k no longer changed k.
  for (const double far : {1e17, -1e17, 1e300, 1e308, -1e308}) {
    const IkResult result = solver.solve_ik({Eigen::Vector3d(0.15, 0.05, 0.0)}, vec({far, 0, 0}));
    EXPECT_TRUE(result.success) << far << ": " << result.message;
    EXPECT_TRUE(chain.within_limits(result.q)) << far;
    EXPECT_LT(result.position_error, 1e-6) << far;
  }
}

TEST_F(Scara, IkSeedsAndIterationsAreBounded) {
  // 2^31 - 1 seeds were all drawn up front (tens of GB); both counts now have a clear bound.
  IkOptions options;
  options.n_seeds = 2147483647;
  std::string message = message_of(
      [&] { solver.solve_ik({Eigen::Vector3d(0.15, 0.05, 0.0)}, vec({0, 0, 0}), options); });
  EXPECT_NE(message.find("n_seeds must be in [0, 10000], got 2147483647"), std::string::npos)
      << message;
  options = IkOptions();
  options.max_iterations = 2147483647;
  message = message_of(
      [&] { solver.solve_ik({Eigen::Vector3d(0.15, 0.05, 0.0)}, vec({0, 0, 0}), options); });
  EXPECT_NE(message.find("max_iterations must be in [1, 100000]"), std::string::npos) << message;
  // Seeds are drawn one at a time now; every one is still tried.
  options = IkOptions();
  options.n_seeds = 40;
  const IkResult many =
      solver.solve_ik({Eigen::Vector3d(0.15, 0.05, 0.0)}, vec({0, 0, 0}), options);
  EXPECT_TRUE(many.success);
  EXPECT_EQ(many.n_attempts, 41);
  EXPECT_LE(many.n_solutions, 41);
}

TEST_F(Scara, NanToleranceOfWithinLimitsIsRefused) {
  const std::string message = message_of([&] { chain.within_limits(vec({0, 0, 0}), NAN); });
  EXPECT_NE(message.find("tolerance must be a number, got nan"), std::string::npos) << message;
}

TEST(RobotErrors, OverflowingForwardKinematicsIsAnErrorNotInf) {
  // Two prismatic joints along x at 1e308 m each: every input is finite, the sum is not.
  const std::string urdf = R"(<robot name="long">
    <link name="a"/> <link name="b"/> <link name="c"/>
    <joint name="j1" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
      <limit lower="-1e308" upper="1e308" velocity="1" effort="1"/></joint>
    <joint name="j2" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/>
      <limit lower="-1e308" upper="1e308" velocity="1" effort="1"/></joint>
  </robot>)";
  KinematicsSolver solver(KinematicChain(RobotModel::from_urdf_string(urdf), "a", "c"));
  EXPECT_DOUBLE_EQ(solver.position(vec({1.0, 2.0}))[0], 3.0);
  std::string message = message_of([&] { solver.position(vec({1e308, 1e308})); });
  EXPECT_NE(message.find("non-finite pose"), std::string::npos) << message;
  message = message_of([&] { solver.forward_kinematics(vec({1e308, 1e308})); });
  EXPECT_NE(message.find("non-finite pose"), std::string::npos) << message;
}

TEST(RobotErrors, LinksCutOffFromTheRootByACycleAreRefused) {
  // urdfdom accepts b -> c -> b beside the root a; the model silently lost b and c.
  const std::string urdf = R"(<robot name="cycle">
    <link name="a"/> <link name="b"/> <link name="c"/>
    <joint name="k" type="fixed"><parent link="b"/><child link="c"/></joint>
    <joint name="m" type="fixed"><parent link="c"/><child link="b"/></joint>
  </robot>)";
  const std::string message = message_of([&] { RobotModel::from_urdf_string(urdf); });
  EXPECT_NE(message.find("link(s) b, c cannot be reached from the root link 'a'"),
            std::string::npos)
      << message;
}

TEST(RobotErrors, DocumentsThatAreNotUtf8AreRefused) {
  // A name that is not UTF-8 parsed, and then could not be handed to Python.
  const std::string message = message_of(
      [] { RobotModel::from_urdf_string("<robot name='r'><link name='a\xff'/></robot>"); });
  EXPECT_NE(message.find("not valid UTF-8 (byte 29 of"), std::string::npos) << message;
  // Well-formed multi-byte UTF-8 is fine.
  EXPECT_EQ(RobotModel::from_urdf_string("<robot name='r\xc3\xa9'><link name='a'/></robot>").name(),
            "r\xc3\xa9");
}

TEST(RobotErrors, ADirectoryIsNotAUrdfFile) {
  const std::string message =
      message_of([] { RobotModel::from_urdf_file(std::string(::testing::TempDir())); });
  EXPECT_NE(message.find("it is a directory"), std::string::npos) << message;
}

// IkResult::position_error is the true distance, however small: KDL's Vector::Norm() read 0
// below 1 um, so a tolerance under 1 um was reported met while the tip was 0.46 um away.
TEST_F(Sawyer, IkPositionErrorIsTheTrueDistanceAndTightTolerancesHold) {
  std::mt19937_64 random(7);
  IkOptions options;
  options.position_tolerance = 1e-9;
  int zeros = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d p = six_solver.position(random_configuration(six, random, 0.05));
    const IkResult result = six_solver.solve_ik({p}, neutral6, options);
    const double distance = (six_solver.position(result.q) - p).norm();
    EXPECT_DOUBLE_EQ(result.position_error, distance) << trial;
    if (result.success) EXPECT_LE(distance, 1e-9) << trial;
    zeros += result.position_error == 0.0 && distance > 0.0;
  }
  EXPECT_EQ(zeros, 0);
}

// Bad URDF found by tests/python/bad_inputs (issue 16's census).
TEST(RobotModel, CensusDefectsAreRefusedWithTheirNames) {
  const auto has = [](const std::string& text, const std::string& part) {
    return text.find(part) != std::string::npos;
  };
  const auto nested = [](int depth) {
    std::string text = "<robot name=\"r\"><link name=\"a\">";
    for (int i = 0; i < depth; ++i) text += "<x>";
    for (int i = 0; i < depth; ++i) text += "</x>";
    return text + "</link></robot>";
  };
  // TinyXML recurses once per level: 5,000 levels overflowed a 1 MiB thread stack, 20,000 took
  // minutes. Refused by a linear scan before urdfdom sees them.
  for (const int depth : {99, 5000, 20000}) {
    const std::string m = message_of([&] { RobotModel::from_urdf_string(nested(depth)); });
    EXPECT_TRUE(has(m, "nested more than 100 levels deep")) << m;
  }
  // Comments, CDATA, declarations and quoted '>' do not count as elements.
  const std::string decorated =
      "<?xml version=\"1.0\"?><!-- <a><b> -->"
      "<robot name=\"r\"><link name=\"a\"><x v=\"/>\"/><![CDATA[<y>]]></link></robot>";
  EXPECT_EQ(RobotModel::from_urdf_string(decorated).name(), "r");

  for (const std::string& text : {std::string("this is not a robot"),
                                  std::string("{\"robot\": {\"name\": \"r\"}}"),
                                  std::string("format = \"pi2kcca.task\"\n")}) {
    const std::string m = message_of([&] { RobotModel::from_urdf_string(text); });
    EXPECT_TRUE(has(m, "could not parse URDF: the text is not XML")) << m;
  }
  const std::string two = message_of([] {
    RobotModel::from_urdf_string(
        "<robot name=\"a\"><link name=\"l\"/></robot><robot name=\"b\"><link name=\"x\"/></robot>");
  });
  EXPECT_TRUE(has(two, "2 top-level elements (<robot>, <robot>)")) << two;
  const std::string mimic = message_of([] {
    RobotModel::from_urdf_string(
        "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/>"
        "<joint name=\"j\" type=\"continuous\"><parent link=\"a\"/><child link=\"b\"/>"
        "<mimic joint=\"zz\"/></joint></robot>");
  });
  EXPECT_TRUE(has(mimic, "joint 'j' mimics joint 'zz', which the robot does not have")) << mimic;
}
