// Tests of a robot beside its model: calibration errors (robots/calibration.hpp), the perturbed
// chain, the task file's [robot.actual] and [learning] warm_start, and the ActualRobot of a task.
// References are independent of the module: the planar two-link formula on the SCARA, rigid
// transforms applied by hand, the task-space cost's terms computed from forward kinematics.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::CalibrationErrors;
using pi2kcca::CalibrationSpec;
using pi2kcca::KinematicChain;
using pi2kcca::KinematicsSolver;
using pi2kcca::RobotModel;
using pi2kcca::Task;

namespace {

constexpr double kL = 0.10;  // the SCARA's link lengths (kinematics.md)

KinematicChain scara() {
  return KinematicChain(RobotModel::builtin("scara"), "base_link", "tool", {{"q4", 0.0}});
}

KinematicChain sawyer() {
  return KinematicChain(RobotModel::builtin("sawyer"), "base", "right_hand", {{"right_j6", 0.0}});
}

// Configurations spread over the limits (finite ones; the SCARA's are all finite).
std::vector<Eigen::VectorXd> configurations(const KinematicChain& chain, int count) {
  std::mt19937_64 random(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::VectorXd> out;
  for (int k = 0; k < count; ++k) {
    Eigen::VectorXd q(chain.n_joints());
    for (int j = 0; j < chain.n_joints(); ++j)
      q[j] = chain.lower_limits()[j] +
             unit(random) * (chain.upper_limits()[j] - chain.lower_limits()[j]);
    out.push_back(q);
  }
  return out;
}

void expect_throws_with(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    for (const std::string& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << part << "' not in: " << e.what();
  }
}

}  // namespace

TEST(Calibration, ZeroErrorsGiveTheNominalForwardKinematicsExactly) {
  for (const KinematicChain& chain : {scara(), sawyer()}) {
    const KinematicChain actual = pi2kcca::perturbed_chain(chain, CalibrationErrors::zero(chain));
    KinematicsSolver nominal_fk(chain), actual_fk(actual);
    for (const Eigen::VectorXd& q : configurations(chain, 50)) {
      const Eigen::Matrix4d a = actual_fk.forward_kinematics(q);
      const Eigen::Matrix4d b = nominal_fk.forward_kinematics(q);
      for (int i = 0; i < 16; ++i) EXPECT_EQ(a.data()[i], b.data()[i]) << chain.robot_name();
    }
  }
}

TEST(Calibration, AJointZeroOffsetIsTheModelAtQPlusTheOffset) {
  const KinematicChain chain = scara();
  CalibrationErrors errors = CalibrationErrors::zero(chain);
  errors.joint_offsets << 0.01, -0.02, 0.03;
  KinematicsSolver actual(pi2kcca::perturbed_chain(chain, errors)), nominal(chain);
  for (const Eigen::VectorXd& q : configurations(chain, 20)) {
    // The planar two-link arm by hand: the tool at l1 u(q1 + d1) + l2 u(q1 + d1 + q2 + d2).
    const double a1 = q[0] + 0.01, a12 = a1 + q[1] - 0.02;
    const Eigen::Vector3d expected(kL * std::cos(a1) + kL * std::cos(a12),
                                   kL * std::sin(a1) + kL * std::sin(a12), 0.0);
    EXPECT_LT((actual.position(q) - expected).norm(), 1e-15);
    // The wrist (q3) turns the tool frame by q1 + q2 + q3 + all three offsets.
    const Eigen::Matrix4d pose = actual.forward_kinematics(q);
    const double yaw = std::atan2(pose(1, 0), pose(0, 0));
    EXPECT_NEAR(std::remainder(yaw - (q.sum() + 0.02), 2 * M_PI), 0.0, 1e-14);
    const Eigen::VectorXd shifted = q + errors.joint_offsets;
    EXPECT_LT((actual.forward_kinematics(q) - nominal.forward_kinematics(shifted)).norm(), 1e-15);
  }
}

TEST(Calibration, ASegmentOffsetMovesTheJointWithItsOrigin) {
  const KinematicChain chain = scara();
  ASSERT_EQ(chain.n_segments(), 4);  // link1, link2, link3, tool
  CalibrationErrors errors = CalibrationErrors::zero(chain);
  const double dx = 0.002, dy = -0.001;
  errors.segment_offsets[1] = Eigen::Vector3d(dx, dy, 0.0);  // link2: the elbow's origin
  KinematicsSolver actual(pi2kcca::perturbed_chain(chain, errors));
  for (const Eigen::VectorXd& q : configurations(chain, 20)) {
    // The elbow axis sits at R(q1) (l1 + dx, dy), and the forearm turns about it.
    const Eigen::Vector2d elbow = Eigen::Rotation2Dd(q[0]) * Eigen::Vector2d(kL + dx, dy);
    const Eigen::Vector2d tool = elbow + Eigen::Rotation2Dd(q[0] + q[1]) * Eigen::Vector2d(kL, 0);
    EXPECT_LT((actual.position(q) - Eigen::Vector3d(tool[0], tool[1], 0.0)).norm(), 1e-15);
  }
}

TEST(Calibration, TheBaseTransformMovesEveryToolPositionRigidly) {
  for (const KinematicChain& chain : {scara(), sawyer()}) {
    CalibrationErrors errors = CalibrationErrors::zero(chain);
    errors.base_translation = Eigen::Vector3d(0.004, -0.003, 0.002);
    KinematicsSolver shifted(pi2kcca::perturbed_chain(chain, errors)), nominal(chain);
    errors.base_rotation = pi2kcca::rotation_from_rpy(Eigen::Vector3d(0.01, -0.02, 0.03));
    KinematicsSolver moved(pi2kcca::perturbed_chain(chain, errors));
    for (const Eigen::VectorXd& q : configurations(chain, 30)) {
      const Eigen::Vector3d p = nominal.position(q);
      // Exactly the vector: to the rounding of one addition per coordinate (|p| < 1.1 m).
      EXPECT_LT((shifted.position(q) - (p + errors.base_translation)).norm(), 1e-15);
      EXPECT_LT((moved.position(q) - (errors.base_rotation * p + errors.base_translation)).norm(),
                1e-15);
      // The orientation turns with the base too.
      const Eigen::Matrix3d r = nominal.forward_kinematics(q).topLeftCorner<3, 3>();
      EXPECT_LT((moved.forward_kinematics(q).topLeftCorner<3, 3>() - errors.base_rotation * r)
                    .norm(),
                1e-14);
    }
  }
}

TEST(Calibration, TheJacobianOfThePerturbedChainMatchesItsForwardKinematics) {
  // The solvers of the perturbed chain see the moved axes: a central difference of its FK.
  const KinematicChain chain = sawyer();
  CalibrationSpec spec;
  spec.joint_offset_sd = 0.01;
  spec.segment_offset_sd.setConstant(0.002);
  spec.base_translation_sd.setConstant(0.01);
  spec.base_rpy_sd.setConstant(0.02);
  KinematicsSolver actual(pi2kcca::perturbed_chain(chain, spec.draw(chain, 5)));
  const Eigen::VectorXd q = configurations(chain, 1)[0];
  const Eigen::MatrixXd jacobian = actual.jacobian(q);
  const double h = 1e-6;
  for (int j = 0; j < chain.n_joints(); ++j) {
    Eigen::VectorXd plus = q, minus = q;
    plus[j] += h;
    minus[j] -= h;
    const Eigen::Vector3d difference = (actual.position(plus) - actual.position(minus)) / (2 * h);
    EXPECT_LT((jacobian.block(0, j, 3, 1) - difference).norm(), 1e-8) << "joint " << j;
  }
}

TEST(Calibration, TheSameSeedGivesTheSameDrawAndAnotherSeedAnother) {
  const KinematicChain chain = sawyer();
  CalibrationSpec spec;
  spec.joint_offset_sd = 0.001;
  spec.segment_offset_sd.setConstant(0.0003);
  spec.base_translation_sd.setConstant(0.004);
  spec.base_rpy_sd.setConstant(0.004);
  const CalibrationErrors a = spec.draw(chain, 7), b = spec.draw(chain, 7), c = spec.draw(chain, 8);
  EXPECT_EQ(a.joint_offsets, b.joint_offsets);
  EXPECT_EQ(a.base_translation, b.base_translation);
  EXPECT_EQ(a.base_rotation, b.base_rotation);
  for (size_t i = 0; i < a.segment_offsets.size(); ++i)
    EXPECT_EQ(a.segment_offsets[i], b.segment_offsets[i]);
  EXPECT_NE(a.joint_offsets, c.joint_offsets);
  EXPECT_NE(a.base_translation, c.base_translation);
  // A seed in the spec fixes the draw whatever the run's seed.
  spec.seed = 7;
  EXPECT_EQ(spec.draw(chain, 123).joint_offsets, a.joint_offsets);
  // A given kind is not drawn, and leaves the draws of the others alone.
  CalibrationSpec given = spec;
  given.seed.reset();
  given.joint_offsets = Eigen::VectorXd::Constant(chain.n_joints(), 0.002);
  const CalibrationErrors d = given.draw(chain, 7);
  EXPECT_EQ(d.joint_offsets, *given.joint_offsets);
  EXPECT_EQ(d.base_translation, a.base_translation);
  EXPECT_EQ(d.segment_offsets[3], a.segment_offsets[3]);
}

TEST(Calibration, TheDrawnErrorsHaveTheDocumentedStandardDeviations) {
  // 2,000 draws; every kind pooled over its entries. The sample sd of n normals has a relative
  // standard error of 1 / sqrt(2 n) (under 1.2% here), the mean an error of sd / sqrt(n): the
  // tolerances are 4% of the sd and 4 standard errors of the mean.
  const KinematicChain chain = sawyer();  // 6 revolute joints, 9 segments
  CalibrationSpec spec;
  spec.joint_offset_sd = 0.002;
  spec.segment_offset_sd = Eigen::Vector3d(0.0003, 0.0005, 0.0007);
  spec.base_translation_sd = Eigen::Vector3d(0.004, 0.004, 0.001);
  spec.base_rpy_sd = Eigen::Vector3d(0.003, 0.003, 0.006);
  const int draws = 2000;
  std::vector<std::vector<double>> samples(10);  // joints; segment x, y, z; base x, y, z; rpy
  for (int s = 0; s < draws; ++s) {
    const CalibrationErrors e = spec.draw(chain, static_cast<std::uint64_t>(s));
    for (int j = 0; j < chain.n_joints(); ++j) samples[0].push_back(e.joint_offsets[j]);
    for (const Eigen::Vector3d& o : e.segment_offsets)
      for (int a = 0; a < 3; ++a) samples[1 + a].push_back(o[a]);
    for (int a = 0; a < 3; ++a) samples[4 + a].push_back(e.base_translation[a]);
    // R = Rz(yaw) Ry(pitch) Rx(roll) gives its angles back for |pitch| < pi / 2.
    const Eigen::Matrix3d& r = e.base_rotation;
    const Eigen::Vector3d rpy(std::atan2(r(2, 1), r(2, 2)), -std::asin(r(2, 0)),
                              std::atan2(r(1, 0), r(0, 0)));
    for (int a = 0; a < 3; ++a) samples[7 + a].push_back(rpy[a]);
  }
  const double expected[10] = {spec.joint_offset_sd,      spec.segment_offset_sd[0],
                               spec.segment_offset_sd[1], spec.segment_offset_sd[2],
                               spec.base_translation_sd[0], spec.base_translation_sd[1],
                               spec.base_translation_sd[2], spec.base_rpy_sd[0],
                               spec.base_rpy_sd[1],       spec.base_rpy_sd[2]};
  for (int k = 0; k < 10; ++k) {
    const Eigen::Map<const Eigen::VectorXd> x(samples[k].data(),
                                              static_cast<Eigen::Index>(samples[k].size()));
    const double mean = x.mean();
    const double sd = std::sqrt((x.array() - mean).square().sum() / (x.size() - 1));
    EXPECT_NEAR(sd / expected[k], 1.0, 0.04) << "kind " << k;
    EXPECT_LT(std::abs(mean), 4.0 * expected[k] / std::sqrt(double(x.size()))) << "kind " << k;
  }
}

TEST(Calibration, BadErrorsAreRefusedByName) {
  const KinematicChain chain = scara();
  CalibrationErrors errors = CalibrationErrors::zero(chain);
  errors.joint_offsets.resize(2);
  expect_throws_with([&] { pi2kcca::perturbed_chain(chain, errors); },
                     {"joint offsets must have 3 entries", "q1, q2, q3", "got 2"});
  errors = CalibrationErrors::zero(chain);
  errors.segment_offsets.pop_back();
  expect_throws_with([&] { pi2kcca::perturbed_chain(chain, errors); },
                     {"segment offsets must have 4 entries", "link1, link2, link3, tool"});
  errors = CalibrationErrors::zero(chain);
  errors.base_rotation(0, 0) = 2.0;
  expect_throws_with([&] { pi2kcca::perturbed_chain(chain, errors); }, {"base rotation"});
  // The prismatic q4, when it moves, takes no zero offset.
  const KinematicChain four(RobotModel::builtin("scara"), "base_link", "tool");
  errors = CalibrationErrors::zero(four);
  errors.joint_offsets[3] = 0.001;
  expect_throws_with([&] { pi2kcca::perturbed_chain(four, errors); },
                     {"joint 'q4' is prismatic"});
  CalibrationSpec spec;
  spec.joint_offset_sd = -1.0;
  expect_throws_with([&] { spec.draw(chain, 0); }, {"joint offset sd", "-1"});
}

// --- the task file ----------------------------------------------------------------------------

namespace {

std::string twin(const std::string& extra_robot, const std::string& extra_learning = "") {
  std::string text = pi2kcca::preset_toml("scara-two-via-task");
  const std::string fixed = "fixed_joints = { q4 = 0.0 }\n";
  text.replace(text.find(fixed), fixed.size(), fixed + "\n[robot.actual]\n" + extra_robot);
  const std::string exploration = "exploration = 900.0";
  text.replace(text.find(exploration), exploration.size(), exploration + "\n" + extra_learning);
  return text;
}

void expect_parse_error(const std::string& text, const std::vector<std::string>& parts) {
  expect_throws_with([&] { Task::from_toml(text, ".", "t.toml"); }, parts);
}

}  // namespace

TEST(CalibrationTaskFile, ReadsTheActualRobotInSiUnits) {
  const Task task = Task::from_toml(twin("joint_offsets_deg = [0.1, -0.2, 0.0]\n"
                                         "link_offset_sd_mm = [0.3, 0.3, 0.0]\n"
                                         "base_offset_mm = [1.0, 2.0, 0.0]\n"
                                         "base_rotation_sd_deg = 0.5\n"
                                         "seed = 9\n",
                                         "warm_start = \"model\"\n"));
  ASSERT_TRUE(task.has_actual_robot());
  EXPECT_EQ(task.warm_start(), pi2kcca::WarmStart::kModel);
  const CalibrationSpec& spec = *task.config().actual_robot;
  EXPECT_DOUBLE_EQ((*spec.joint_offsets)[1], -0.2 * M_PI / 180.0);
  EXPECT_DOUBLE_EQ(spec.segment_offset_sd[0], 0.0003);
  EXPECT_EQ(spec.segment_offset_sd[2], 0.0);
  EXPECT_DOUBLE_EQ((*spec.base_translation)[1], 0.002);
  EXPECT_DOUBLE_EQ(spec.base_rpy_sd[2], 0.5 * M_PI / 180.0);
  EXPECT_EQ(*spec.seed, 9u);
  // The file's seed fixes the draw: every run's robot is the same.
  EXPECT_EQ(task.actual_robot(1).errors().base_rotation,
            task.actual_robot(2).errors().base_rotation);
  EXPECT_EQ(task.actual_robot(1).seed(), 9u);
}

TEST(CalibrationTaskFile, ParseErrorsNameTheKeyAndTheValue) {
  expect_parse_error(twin("joint_offsets_deg = [0.1, 0.1, 0.1]\njoint_offset_sd_deg = 0.1\n"),
                     {"t.toml:", "[robot.actual] gives both joint_offsets_deg",
                      "joint_offset_sd_deg"});
  expect_parse_error(twin("base_offset_mm = [1, 2, 3]\nbase_offset_sd_mm = 1\n"),
                     {"both base_offset_mm", "base_offset_sd_mm"});
  expect_parse_error(twin("joint_offset_sd_dg = 0.1\n"),
                     {"unknown key 'joint_offset_sd_dg' in [robot.actual]",
                      "did you mean 'joint_offset_sd_deg'"});
  expect_parse_error(twin("joint_offset_sd_deg = -0.5\n"),
                     {"[robot.actual] joint_offset_sd_deg must be >= 0", "-0.5"});
  expect_parse_error(twin("base_offset_sd_mm = [1.0, -2.0, 0.0]\n"),
                     {"[robot.actual] base_offset_sd_mm must be >= 0", "-2"});
  expect_parse_error(twin("base_offset_sd_mm = [1.0, 2.0]\n"),
                     {"[robot.actual] base_offset_sd_mm must have 3 entries", "got 2"});
  expect_parse_error(twin("base_offset_mm = [1.0, inf, 0.0]\n"),
                     {"[robot.actual] base_offset_mm entry 2 must be finite"});
  expect_parse_error(twin("joint_offsets_deg = [0.1, 0.1]\n"),
                     {"t.toml: [robot.actual] joint_offsets_deg must have 3 entries",
                      "q1, q2, q3", "got 2"});
  expect_parse_error(twin("link_offsets_mm = [[0, 0, 0]]\n"),
                     {"[robot.actual] link_offsets_mm must have 4 entries",
                      "link1, link2, link3, tool", "got 1"});
  expect_parse_error(twin("link_offsets_mm = [[0, 0]]\n"),
                     {"[robot.actual] link_offsets_mm must be a list of [x, y, z]",
                      "entry 1 is not [x, y, z]"});
  expect_parse_error(twin("seed = -3\n"), {"[robot.actual] seed must be >= 0", "-3"});
  expect_parse_error(twin("seed = 1.5\n"), {"[robot.actual] seed must be a whole number"});
  expect_parse_error(twin("", "warm_start = \"demo\"\n"),
                     {"[learning] warm_start must be \"demonstration\"", "got \"demo\""});
  // On a joint-space task the robot's geometry would change nothing the cost sees.
  std::string joint = pi2kcca::preset_toml("scara-two-via");
  const std::string fixed = "fixed_joints = { q4 = 0.0 }\n";
  joint.replace(joint.find(fixed), fixed.size(), fixed + "[robot.actual]\nseed = 1\n");
  expect_parse_error(joint, {"[robot.actual]", "needs the task-space cost",
                             "[cost] space = \"task\""});
}

TEST(CalibrationTaskFile, WithoutTheTablesATaskIsTheSame) {
  for (const std::string& name : pi2kcca::task_names()) {
    const Task task = pi2kcca::load_task(name);
    const bool gap = name.size() > 4 && name.compare(name.size() - 4, 4, "-gap") == 0;
    EXPECT_EQ(task.has_actual_robot(), gap) << name;
    EXPECT_EQ(task.warm_start(), gap ? pi2kcca::WarmStart::kModel
                                     : pi2kcca::WarmStart::kDemonstration)
        << name;
    if (!gap) {
      expect_throws_with([&] { (void)task.actual_robot(0); }, {"has no actual robot"});
      continue;
    }
    // The planning side of a gap preset is its task-space twin's, bit for bit, but for the
    // SCARA's first via point, which scara-two-via-gap moves inside the arm's reach (the
    // paper's is 0.8 mm inside it, out of reach on half of the gap's robots; docs/tasks.md).
    std::string twin_text = pi2kcca::preset_toml(name.substr(0, name.size() - 4) + "-task");
    if (name == "scara-two-via-gap") {
      const std::string paper = "position_cm = [18.2, 8.1, 0.0]";
      ASSERT_NE(twin_text.find(paper), std::string::npos);
      twin_text.replace(twin_text.find(paper), paper.size(), "position_cm = [16.9, 7.5, 0.0]");
    }
    const Task twin_task = Task::from_toml(twin_text);
    const pi2kcca::Trajectory t = task.dmp().rollout(task.grid());
    EXPECT_EQ(task.cost().evaluate(t), twin_task.cost().evaluate(t)) << name;
    EXPECT_EQ(task.dmp().weights(), twin_task.dmp().weights()) << name;
    for (size_t v = 0; v < task.via_points().size(); ++v)
      EXPECT_EQ(task.via_points()[v].q, twin_task.via_points()[v].q) << name;
  }
}

// --- the actual robot of a task ----------------------------------------------------------------

TEST(ActualRobot, ItsCostIsTheTaskSpaceCostOfItsForwardKinematics) {
  const Task task = pi2kcca::load_task("sawyer-one-via-gap");
  const pi2kcca::ActualRobot robot = task.actual_robot(3);
  const pi2kcca::Trajectory t = task.dmp().rollout(task.grid());
  const auto& model = dynamic_cast<const pi2kcca::TaskSpaceCost&>(task.cost());
  const pi2kcca::TaskSpaceWeights& w = model.weights();
  KinematicsSolver fk(robot.chain());
  const int last = task.grid().n_steps() - 1;
  // The via and end terms by hand, from the actual robot's forward kinematics.
  const pi2kcca::TaskViaPoint& via = task.via_points()[0];
  const double via_term =
      w.via * (fk.position(t.positions.row(via.step).transpose()) - via.target_position)
                  .squaredNorm();
  const double end_term =
      w.end * (fk.position(t.positions.row(last).transpose()) - task.end_position()).squaredNorm() +
      w.end_velocity * t.velocities.row(last).squaredNorm();
  const pi2kcca::CostBreakdown actual = robot.cost().breakdown(t);
  const pi2kcca::CostBreakdown nominal = task.cost().breakdown(t);
  EXPECT_NEAR(actual.via, via_term, 1e-9 * via_term);
  EXPECT_NEAR(actual.end, end_term, 1e-9 * end_term);
  // The geometry changes only the terms on the tool.
  EXPECT_EQ(actual.acceleration, nominal.acceleration);
  EXPECT_EQ(actual.forcing, nominal.forcing);
  EXPECT_EQ(actual.limits, nominal.limits);
  EXPECT_NE(actual.via, nominal.via);
  EXPECT_EQ(robot.cost().name(), "TaskSpaceCost");

  // evaluate, tip_errors and measure agree with that forward kinematics.
  const pi2kcca::TaskReport report = robot.evaluate(t);
  EXPECT_DOUBLE_EQ(report.cost, actual.total());
  const Eigen::Vector3d p_via = fk.position(t.positions.row(via.step).transpose());
  EXPECT_DOUBLE_EQ(report.via_errors_mm[0], 1000.0 * (p_via - via.target_position).norm());
  const pi2kcca::TipErrors errors = robot.tip_errors(task.dmp().weights());
  EXPECT_DOUBLE_EQ(errors.via_mm[0], report.via_errors_mm[0]);
  EXPECT_DOUBLE_EQ(errors.end_mm, report.end_error_mm);
  const pi2kcca::ToolPositions measured = robot.measure(t);
  ASSERT_EQ(measured.via.rows(), 1);
  EXPECT_EQ(Eigen::Vector3d(measured.via.row(0).transpose()), p_via);
  EXPECT_EQ(measured.end, fk.position(t.positions.row(last).transpose()));
  EXPECT_EQ(robot.end_effector_path(t.positions).row(via.step), p_via.transpose());

  // An optimiser made with the robot's cost performs its roll-outs on the robot.
  pi2kcca::OptimizerConfig config;
  config.exploration = task.exploration();
  pi2kcca::Optimizer on_robot(task.dmp(), robot.cost(), config);
  EXPECT_EQ(on_robot.evaluate_mean(), robot.cost().evaluate(t).sum());
  pi2kcca::Optimizer on_model(task.dmp(), task.cost(), config);
  EXPECT_EQ(on_model.evaluate_mean(), task.cost().evaluate(t).sum());
  EXPECT_NE(on_robot.evaluate_mean(), on_model.evaluate_mean());
}

TEST(ActualRobot, TheGapPresetsMissTheirViaPointsByCentimetreOrder) {
  // The proxy for the model's optimum (which passes its via points exactly on the model): the
  // joint-space via configuration, executed on the actual robot. docs/tasks.md reports the
  // range over seeds 0-19; here it must stay within 1-40 mm for every seed, and have a median
  // in 5-20 mm.
  for (const std::string name : {"sawyer-one-via-gap", "scara-two-via-gap"}) {
    const Task task = pi2kcca::load_task(name);
    std::vector<double> misses;
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      KinematicsSolver fk(task.actual_robot(seed).chain());
      double worst = 0.0;
      for (const pi2kcca::TaskViaPoint& via : task.via_points())
        worst = std::max(worst, 1000.0 * (fk.position(via.q) - via.target_position).norm());
      misses.push_back(worst);
      EXPECT_GT(worst, 1.0) << name << " seed " << seed;
      EXPECT_LT(worst, 40.0) << name << " seed " << seed;
    }
    std::sort(misses.begin(), misses.end());
    const double median = 0.5 * (misses[9] + misses[10]);
    EXPECT_GT(median, 5.0) << name;
    EXPECT_LT(median, 20.0) << name;
  }
}

TEST(ActualRobot, ItsCostIsThreadSafeAsTheTaskSpaceCost) {
  // Calls on one robot's cost from several threads take turns on its kinematics workspace: each
  // thread's answers are the single-threaded ones, bit for bit.
  const Task task = pi2kcca::load_task("scara-two-via-gap");
  const pi2kcca::ActualRobot robot = task.actual_robot(4);
  std::vector<pi2kcca::Trajectory> movements;
  for (int k = 0; k < 4; ++k) {
    Eigen::MatrixXd w = task.dmp().weights();
    w.array() += 3.0 * k;
    movements.push_back(task.dmp().rollout(w, task.grid()));
  }
  std::vector<Eigen::VectorXd> expected;
  for (const auto& t : movements) expected.push_back(robot.cost().evaluate(t));
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int k = 0; k < 4; ++k)
    threads.emplace_back([&, k] {
      for (int repeat = 0; repeat < 50; ++repeat) {
        const int m = (k + repeat) % 4;
        if (robot.cost().evaluate(movements[m]) != expected[m]) ++mismatches[k];
        if (robot.tip_errors(movements[m]).via_mm != robot.tip_errors(movements[m]).via_mm)
          ++mismatches[k];
      }
    });
  for (std::thread& t : threads) t.join();
  for (int k = 0; k < 4; ++k) EXPECT_EQ(mismatches[k], 0) << "thread " << k;
}

TEST(ActualRobot, SuccessOnItIsWhatItsToolDid) {
  // The model's optimum meets the tolerances on the planning model (0 roll-outs, issue 25) but
  // not on the actual robot, which misses the via point by millimetres: a tracker on the robot
  // must see the robot's errors (ActualRobot::tip_errors, bit for bit), not the model's.
  const Task task = pi2kcca::load_task("sawyer-one-via-gap");
  const pi2kcca::ActualRobot robot = task.actual_robot(3);
  const Eigen::MatrixXd optimum = pi2kcca::model_warm_start(task).weights;
  pi2kcca::SuccessTracker on_model(task, 5);
  pi2kcca::SuccessTracker on_robot(robot, 5);
  const std::vector<Eigen::MatrixXd> means = {task.dmp().weights(), optimum};
  for (int p = 0; p < 2; ++p) {
    const pi2kcca::TipErrors model = on_model.observe(p, means[p]);
    const pi2kcca::TipErrors actual = on_robot.observe(p, means[p]);
    const pi2kcca::TipErrors direct = robot.tip_errors(means[p]);
    EXPECT_EQ(actual.via_mm, direct.via_mm) << p;
    EXPECT_EQ(actual.end_mm, direct.end_mm) << p;
    EXPECT_EQ(actual.within_tolerances, direct.within_tolerances) << p;
    EXPECT_EQ(on_robot.max_via_error_curve_mm().back(), direct.via_mm[0]) << p;
    EXPECT_EQ(on_robot.end_error_curve_mm().back(), direct.end_mm) << p;
    EXPECT_NE(actual.via_mm, model.via_mm) << p;
  }
  ASSERT_LT(on_model.last_errors().via_mm[0], 0.1);  // the model's optimum, on the model
  EXPECT_GT(on_robot.last_errors().via_mm[0], task.tolerances().via_mm);
  EXPECT_EQ(on_model.first_iteration(), 1);
  EXPECT_EQ(on_model.rollouts_to_success(), 5LL);
  EXPECT_FALSE(on_robot.first_iteration().has_value());
  EXPECT_FALSE(on_robot.at_end());
}
