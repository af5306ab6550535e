// Tests of the tasks module: task files (TOML), the presets, inverse kinematics of their
// Cartesian points, and reports. References are independent of the module: the paper's and the
// kinematics notes' published numbers, the planar two-link formula, hand-built trajectories.

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "pi2kcca/pi2kcca.hpp"

using pi2kcca::Task;
using pi2kcca::TaskReport;
using pi2kcca::Trajectory;

namespace {

constexpr double kMm = 1e-3;
// The paper's points are given to 0.1 mm, and the IK tolerance is 1e-3 mm.
constexpr double kPublishedMm = 0.1;

const std::string kPresetDir =
    std::string(PI2KCCA_SOURCE_DIR) + "/python/pi2kcca/data/tasks";

std::string read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

void write(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// `text` with the one occurrence of `from` replaced; fails the test if there is none, so that a
// test cannot pass vacuously after a preset changes.
std::string edit(const std::string& text, const std::string& from, const std::string& to) {
  const size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << "'" << from << "' not in the text";
  EXPECT_EQ(text.find(from, at + 1), std::string::npos) << "'" << from << "' occurs twice";
  if (at == std::string::npos) return text;
  return text.substr(0, at) + to + text.substr(at + from.size());
}

// The message of the std::invalid_argument that building a task from `text` throws.
std::string error_of(const std::string& text, const std::string& base_dir = ".") {
  try {
    Task::from_toml(text, base_dir, "edited.toml");
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

// A trajectory on the task's grid that holds `q` at every step (zero velocity, acceleration,
// forcing): a hand-built trajectory, not a DMP's.
Trajectory constant_trajectory(const Task& task, const Eigen::VectorXd& q) {
  const int steps = task.grid().n_steps(), n = task.n_joints();
  Trajectory t;
  t.times = Eigen::VectorXd::LinSpaced(steps, 0.0, task.grid().duration());
  t.positions = q.transpose().replicate(steps, 1);
  t.velocities = pi2kcca::RowMatrixXd::Zero(steps, n);
  t.accelerations = pi2kcca::RowMatrixXd::Zero(steps, n);
  t.forcing = pi2kcca::RowMatrixXd::Zero(steps, n);
  return t;
}

Eigen::Vector2d planar(double q1, double q2) {  // the SCARA as a 0.1 m + 0.1 m planar arm
  return {0.1 * std::cos(q1) + 0.1 * std::cos(q1 + q2),
          0.1 * std::sin(q1) + 0.1 * std::sin(q1 + q2)};
}

class TempDir {
 public:
  TempDir() {
    char pattern[] = "/tmp/pi2kcca-tasks-XXXXXX";
    path_ = ::mkdtemp(pattern);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

}  // namespace

// --- Presets ---------------------------------------------------------------------------------

TEST(TaskPresets, NamesAndEmbeddedTextsAreThePackageFiles) {
  EXPECT_EQ(pi2kcca::task_names(),
            (std::vector<std::string>{"sawyer-one-via", "sawyer-one-via-gap",
                                      "sawyer-one-via-task", "scara-one-via",
                                      "scara-one-via-task", "scara-two-via", "scara-two-via-gap",
                                      "scara-two-via-task"}));
  for (const auto& name : pi2kcca::task_names())
    EXPECT_EQ(pi2kcca::preset_toml(name), read(kPresetDir + "/" + name + ".toml")) << name;
  EXPECT_THROW(pi2kcca::preset_toml("scara-three-via"), std::invalid_argument);
}

TEST(TaskPresets, EveryPresetLoadsAndItsCartesianPointsAreReachedByIk) {
  for (const auto& name : pi2kcca::task_names()) {
    SCOPED_TRACE(name);
    const Task task = pi2kcca::load_task(name);
    EXPECT_EQ(task.name(), name);
    EXPECT_FALSE(task.description().empty());
    EXPECT_EQ(task.toml(), pi2kcca::preset_toml(name));
    EXPECT_EQ(task.iterations(), 80);  // the paper's protocol
    EXPECT_EQ(task.repeats(), 20);
    EXPECT_GT(task.exploration(), 0.0);
    pi2kcca::KinematicsSolver solver(task.chain());
    EXPECT_TRUE(task.chain().within_limits(task.start_q()));
    EXPECT_TRUE(task.chain().within_limits(task.end_q()));
    // The FK of the joint-space points reproduces the Cartesian points as written in the file.
    for (const auto* point : {&task.config().start, &task.config().end})
      if (point->position) {
        const Eigen::VectorXd& q = point == &task.config().start ? task.start_q() : task.end_q();
        EXPECT_LT((solver.position(q) - *point->position).norm() / kMm, kPublishedMm);
      }
    ASSERT_FALSE(task.via_points().empty());
    for (const auto& via : task.via_points()) {
      ASSERT_TRUE(via.position.has_value());
      EXPECT_LT((solver.position(via.q) - *via.position).norm() / kMm, kPublishedMm);
      EXPECT_TRUE(task.chain().within_limits(via.q));
      EXPECT_EQ(via.step, task.grid().index_of(via.time));
    }
    if (task.cost_space() == pi2kcca::CostSpace::kJoint) {
      // Eq. (17) uses those joint-space points and the end configuration.
      const auto* cost = dynamic_cast<const pi2kcca::ViaPointCost*>(&task.cost());
      ASSERT_NE(cost, nullptr);
      ASSERT_EQ(cost->via_points().size(), task.via_points().size());
      for (size_t v = 0; v < task.via_points().size(); ++v)
        EXPECT_EQ(cost->via_points()[v].position, task.via_points()[v].q);
      EXPECT_EQ(cost->goal(), task.end_q());
    } else {
      // The task-space cost uses the Cartesian points themselves.
      const auto* cost = dynamic_cast<const pi2kcca::TaskSpaceCost*>(&task.cost());
      ASSERT_NE(cost, nullptr);
      ASSERT_EQ(cost->via_points().size(), task.via_points().size());
      for (size_t v = 0; v < task.via_points().size(); ++v) {
        EXPECT_EQ(cost->via_points()[v].position, *task.via_points()[v].position);
        EXPECT_EQ(cost->via_steps()[v], task.via_points()[v].step);
      }
      EXPECT_EQ(cost->end_position(), task.end_position());
    }
  }
}

TEST(TaskPresets, EveryPaperPresetHasATaskSpaceTwin) {
  for (const std::string name : {"scara-one-via", "scara-two-via", "sawyer-one-via"}) {
    SCOPED_TRACE(name);
    const Task joint = pi2kcca::load_task(name), task = pi2kcca::load_task(name + "-task");
    EXPECT_EQ(joint.cost_space(), pi2kcca::CostSpace::kJoint);
    EXPECT_EQ(task.cost_space(), pi2kcca::CostSpace::kTask);
    // The same movement problem: robot, grid, points, demonstration and DMP.
    EXPECT_EQ(task.joint_names(), joint.joint_names());
    EXPECT_EQ(task.grid().n_steps(), joint.grid().n_steps());
    EXPECT_EQ(task.start_q(), joint.start_q());
    EXPECT_EQ(task.end_q(), joint.end_q());
    EXPECT_EQ(task.end_position(), joint.end_position());
    ASSERT_EQ(task.via_points().size(), joint.via_points().size());
    for (size_t v = 0; v < task.via_points().size(); ++v)
      EXPECT_EQ(task.via_points()[v].target_position, joint.via_points()[v].target_position);
    EXPECT_EQ(task.dmp().weights(), joint.dmp().weights());
  }
}

TEST(TaskToml, CostSpaceWeightsAndTolerances) {
  std::string text = pi2kcca::preset_toml("scara-two-via-task");
  text = edit(text, "via = 1e16", "via = 2e13");
  text = edit(text, "[success]\n", "[success]\norientation_deg = 3.5\n");
  text = edit(text, "end_velocity = 1e3", "end_velocity = 5.0");
  text = edit(text, "joint_limits = 1e14", "joint_limits = 7.0");
  text = edit(text, "velocity_limits = 1e14", "velocity_limits = 0.0");
  const Task task = Task::from_toml(text);
  const auto& cost = dynamic_cast<const pi2kcca::TaskSpaceCost&>(task.cost());
  EXPECT_EQ(cost.weights().via, 2e13);
  EXPECT_EQ(cost.weights().end_velocity, 5.0);
  EXPECT_EQ(cost.weights().joint_limits, 7.0);
  EXPECT_EQ(cost.weights().velocity_limits, 0.0);
  EXPECT_EQ(task.tolerances().via_mm, 1.0);
  EXPECT_EQ(task.tolerances().end_mm, 5.0);
  EXPECT_EQ(task.tolerances().orientation_deg, 3.5);
  // The paper's preset: joint space, the library's default tolerances.
  const Task joint = pi2kcca::load_task("scara-two-via");
  EXPECT_EQ(joint.tolerances().via_mm, pi2kcca::Tolerances{}.via_mm);
  EXPECT_EQ(joint.tolerances().end_mm, pi2kcca::Tolerances{}.end_mm);
}

TEST(TaskToml, CostSpaceErrorsNameTheKey) {
  const std::string joint = pi2kcca::preset_toml("scara-two-via");
  const std::string task = pi2kcca::preset_toml("scara-two-via-task");
  EXPECT_NE(error_of(edit(task, "space = \"task\"", "space = \"cartesian\""))
                .find("[cost] space must be \"joint\""),
            std::string::npos);
  EXPECT_NE(error_of(edit(joint, "end = 1e3", "end = 1e3\nend_velocity = 1.0"))
                .find("[cost] end_velocity is a weight of the task-space cost"),
            std::string::npos);
  EXPECT_NE(error_of(edit(task, "end_mm = 5.0", "end_mm = 0.0"))
                .find("[success] end_mm must be > 0, got 0"),
            std::string::npos);
  EXPECT_NE(error_of(edit(task, "end_mm = 5.0", "end_cm = 5.0")).find("unknown key 'end_cm'"),
            std::string::npos);
  const std::string rpy = "time = 1.8\nrpy = [0.0, 0.0, 0.5]";
  EXPECT_NE(error_of(edit(joint, "time = 1.8", rpy)).find("used only by the task-space cost"),
            std::string::npos);
  EXPECT_NE(error_of(edit(task, "time = 1.8", "time = 1.8\nrpy = [0.0, 0.5]"))
                .find("rpy must have 3 entries"),
            std::string::npos);
}

TEST(TaskReports, ViaOrientationIsMeasuredAndPartOfSuccess) {
  // The SCARA tool turns about z by q1 + q2 + q3 (q3 is the tool's rotation; q4 is locked).
  std::string text = pi2kcca::preset_toml("scara-one-via-task");
  text = edit(text, "time = 1.8", "time = 1.8\nrpy = [0.0, 0.0, 0.7]");
  const Task task = Task::from_toml(text);
  ASSERT_TRUE(task.via_points()[0].rotation.has_value());
  // Pose IK met the orientation too: the via configuration turns the tool by 0.7 rad.
  const Eigen::VectorXd& q = task.via_points()[0].q;
  pi2kcca::KinematicsSolver solver(task.chain());
  const Eigen::Matrix4d pose = solver.forward_kinematics(q);
  EXPECT_NEAR(std::atan2(pose(1, 0), pose(0, 0)), 0.7, 1e-5);
  // A trajectory holding the via configuration: 0 mm, 0 degrees at the via point.
  const pi2kcca::TipErrors at_via = task.tip_errors(constant_trajectory(task, q));
  EXPECT_LT(at_via.via_mm[0], 1e-3);
  EXPECT_LT(at_via.via_orientation_deg[0], 1e-3);
  // Turning the last joint by 0.1 rad moves nothing of the position and 5.73 degrees of the
  // orientation, beyond the default 2-degree tolerance.
  Eigen::VectorXd turned = q;
  turned[2] += 0.1;
  const pi2kcca::TipErrors off = task.tip_errors(constant_trajectory(task, turned));
  EXPECT_LT(off.via_mm[0], 1e-3);
  // (to the IK's orientation tolerance, 1e-6 rad = 5.7e-5 degrees)
  EXPECT_NEAR(off.via_orientation_deg[0], 0.1 * 180.0 / M_PI, 6e-5);
  EXPECT_FALSE(off.within_tolerances);
  // The paper's preset has no orientation: NaN.
  const Task plain = pi2kcca::load_task("scara-one-via-task");
  EXPECT_TRUE(std::isnan(plain.tip_errors(plain.dmp().weights()).via_orientation_deg[0]));
}

TEST(TaskReports, WithinTolerancesFollowsTheMillimetres) {
  const Task task = pi2kcca::load_task("scara-one-via-task");
  // Holding the via configuration misses the end point (by the distance between them) only.
  const pi2kcca::TipErrors at_via =
      task.tip_errors(constant_trajectory(task, task.via_points()[0].q));
  EXPECT_LT(at_via.via_mm[0], 1e-3);
  // (to the IK's position tolerance, 1e-3 mm)
  EXPECT_NEAR(at_via.end_mm,
              1000.0 * (task.via_points()[0].target_position - task.end_position()).norm(), 1e-3);
  EXPECT_FALSE(at_via.within_tolerances);
  std::string text = pi2kcca::preset_toml("scara-one-via-task");
  text = edit(text, "end_mm = 5.0", "end_mm = " + std::to_string(at_via.end_mm + 0.01));
  EXPECT_TRUE(Task::from_toml(text).tip_errors(constant_trajectory(task, task.via_points()[0].q))
                  .within_tolerances);
}

TEST(TaskPresets, PaperNumbers) {
  const Task one = pi2kcca::load_task("scara-one-via");
  const Task two = pi2kcca::load_task("scara-two-via");
  const Task sawyer = pi2kcca::load_task("sawyer-one-via");
  // Section 5.1: start (0, 0, 0) and end (0.7068, 1.1796, 0) rad, i.e. (20, 0, 0) cm and
  // (4.5, 16, 0) cm to the paper's rounding.
  for (const Task* task : {&one, &two}) {
    EXPECT_EQ(task->start_q(), Eigen::Vector3d(0.0, 0.0, 0.0));
    EXPECT_EQ(task->end_q(), Eigen::Vector3d(0.7068, 1.1796, 0.0));
    EXPECT_LT((task->start_position() - Eigen::Vector3d(0.20, 0.0, 0.0)).norm(), 1e-12);
    EXPECT_LT((task->end_position() - Eigen::Vector3d(0.045, 0.16, 0.0)).norm() / kMm, 0.51);
    EXPECT_EQ(task->grid().n_steps(), 501);
    EXPECT_EQ(task->joint_names(), (std::vector<std::string>{"q1", "q2", "q3"}));
  }
  ASSERT_EQ(one.via_points().size(), 1u);
  EXPECT_DOUBLE_EQ(one.via_points()[0].time, 1.8);
  // Section 5.2, and their joint-space images in the kinematics notes (4 decimals).
  ASSERT_EQ(two.via_points().size(), 2u);
  EXPECT_DOUBLE_EQ(two.via_points()[0].time, 1.8);
  EXPECT_DOUBLE_EQ(two.via_points()[1].time, 3.6);
  const Eigen::Vector3d published[] = {{0.3299, 0.1777, 0.0}, {0.4003, 0.8876, 0.0}};
  for (int v = 0; v < 2; ++v)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(two.via_points()[v].q[j], published[v][j], 1e-4);
  // Section 5.3: six joints, right_j6 locked; the paper's three points in mm.
  EXPECT_EQ(sawyer.n_joints(), 6);
  EXPECT_EQ(sawyer.joint_names(), (std::vector<std::string>{"right_j0", "right_j1", "right_j2",
                                                            "right_j3", "right_j4", "right_j5"}));
  EXPECT_EQ(sawyer.chain().fixed_joints().count("right_j6"), 1u);
  EXPECT_LT((sawyer.start_position() - Eigen::Vector3d(0.697, 0.159, 0.514)).norm(), 1e-12);
  EXPECT_LT((sawyer.end_position() - Eigen::Vector3d(0.300, -0.569, -0.065)).norm(), 1e-12);
  ASSERT_EQ(sawyer.via_points().size(), 1u);
  EXPECT_DOUBLE_EQ(sawyer.via_points()[0].time, 1.2);
  EXPECT_LT((*sawyer.via_points()[0].position - Eigen::Vector3d(0.840, -0.248, 0.595)).norm(),
            1e-12);
}

TEST(TaskPresets, DemonstrationDmpReproducesStartAndEnd) {
  // The DMP starts exactly at start_q. At t = tau the phase is down to 1% (alpha_x = ln 100),
  // and the fitted forcing term reproduces the minimum-jerk demonstration to well under a
  // milliradian there; 1e-3 rad (or m) is the tolerance.
  for (const auto& name : pi2kcca::task_names()) {
    SCOPED_TRACE(name);
    const Task task = pi2kcca::load_task(name);
    EXPECT_EQ(task.dmp().y0(), task.start_q());
    EXPECT_EQ(task.dmp().goal(), task.end_q());
    EXPECT_DOUBLE_EQ(task.dmp().tau(), task.grid().duration());
    const pi2kcca::Demonstration& demo = task.demonstration();
    EXPECT_LT((demo.positions.row(0).transpose() - task.start_q()).norm(), 1e-12);
    EXPECT_LT((demo.positions.bottomRows(1).transpose() - task.end_q()).norm(), 1e-12);
    const Trajectory out = task.dmp().rollout(task.grid());
    EXPECT_LT((out.positions.row(0).transpose() - task.start_q()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((out.positions.bottomRows(1).transpose() - task.end_q()).cwiseAbs().maxCoeff(), 1e-3);
    // The demonstration does not already pass the via points: there is something to learn.
    const TaskReport report = task.evaluate(out);
    for (double error : report.via_errors_mm) EXPECT_GT(error, 10.0);
    EXPECT_LT(report.end_error_mm, 1.0);
    EXPECT_TRUE(report.joint_limit_violations.empty());
    EXPECT_TRUE(report.velocity_limit_violations.empty());
  }
}

// --- Task files --------------------------------------------------------------------------------

TEST(TaskToml, EditedCopyOfAPresetLoads) {
  TempDir dir;
  const std::string path = dir / "my-task.toml";
  std::string text = pi2kcca::preset_toml("scara-one-via");
  text = edit(text, "name = \"scara-one-via\"\n", "");
  text = edit(text, "time = 1.8", "time = 2.5");
  text = edit(text, "iterations = 80", "iterations = 12");
  write(path, text);
  const Task task = pi2kcca::load_task(path);
  EXPECT_EQ(task.name(), "my-task");  // the file's stem, since the name was removed
  EXPECT_EQ(task.config().source, path);
  ASSERT_EQ(task.via_points().size(), 1u);
  EXPECT_DOUBLE_EQ(task.via_points()[0].time, 2.5);
  EXPECT_EQ(task.via_points()[0].step, 250);
  EXPECT_EQ(dynamic_cast<const pi2kcca::ViaPointCost&>(task.cost()).via_steps(),
            std::vector<int>{250});
  EXPECT_EQ(task.iterations(), 12);
  EXPECT_EQ(task.toml(), text);
}

TEST(TaskToml, JointSpaceViaPointsAndPositionUnits) {
  std::string text = pi2kcca::preset_toml("scara-two-via");
  text = edit(text, "position_cm = [18.2, 8.1, 0.0]", "q = [0.3, 0.2, 0.1]");
  text = edit(text, "position_cm = [12.0, 13.5, 0.0]", "position = [0.12, 0.135, 0.0]");
  const Task task = Task::from_toml(text);
  const auto& via = task.via_points();
  EXPECT_FALSE(via[0].position.has_value());
  EXPECT_EQ(via[0].q, Eigen::Vector3d(0.3, 0.2, 0.1));
  const Eigen::Vector2d p = planar(0.3, 0.2);
  EXPECT_LT((via[0].target_position - Eigen::Vector3d(p.x(), p.y(), 0.0)).norm(), 1e-12);
  // Metres and centimetres give the same joint-space point.
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(via[1].q[j], pi2kcca::load_task("scara-two-via").via_points()[1].q[j], 1e-9);
}

TEST(TaskToml, RelativeUrdfAndCsvPathsAreResolvedAgainstTheFilesFolder) {
  TempDir dir;
  std::filesystem::create_directory(dir / "robots");
  write(dir / "robots/arm.urdf", pi2kcca::builtin_robot_urdf("scara"));
  // A recording with a header, sampled at 50 Hz: minimum jerk to (0.6, 1.0, 0) over 5 s.
  std::ostringstream csv;
  csv << "time,q1,q2,q3\n";
  for (int i = 0; i <= 250; ++i) {
    const double t = i * 0.02, s = t / 5.0;
    const double f = 10 * std::pow(s, 3) - 15 * std::pow(s, 4) + 6 * std::pow(s, 5);
    csv << t << "," << 0.6 * f << "," << 1.0 * f << ",0\n";
  }
  write(dir / "demo.csv", csv.str());
  std::string text = pi2kcca::preset_toml("scara-one-via");
  text = edit(text, "builtin = \"scara\"", "urdf = \"robots/arm.urdf\"");
  text = edit(text, "type = \"minimum_jerk\"", "type = \"csv\"\npath = \"demo.csv\"");
  write(dir / "task.toml", text);
  const Task task = pi2kcca::load_task(dir / "task.toml");
  EXPECT_EQ(task.config().urdf_path, dir / "robots/arm.urdf");
  EXPECT_EQ(task.robot().name(), "scara");
  // The recording is the demonstration; the DMP is anchored at the task's start and end.
  EXPECT_NEAR(task.demonstration().positions(task.grid().n_steps() - 1, 0), 0.6, 1e-9);
  EXPECT_EQ(task.dmp().goal(), Eigen::Vector3d(0.7068, 1.1796, 0.0));
  // The same file from another folder, as text, fails to find them: paths are not resolved
  // against the working directory.
  EXPECT_NE(error_of(text, "/nonexistent").find("/nonexistent/robots/arm.urdf"), std::string::npos);
}

// --- Reports -----------------------------------------------------------------------------------

TEST(TaskReports, ATrajectoryThroughTheJointViaPointHasNoViaError) {
  const Task task = pi2kcca::load_task("scara-two-via");
  Trajectory t = constant_trajectory(task, task.end_q());
  const auto& via = task.via_points();
  t.positions.row(via[0].step) = via[0].q.transpose();
  const TaskReport report = task.evaluate(t);
  ASSERT_EQ(report.via_errors_mm.size(), 2u);
  EXPECT_LT(report.via_errors_mm[0], 1e-3);  // the IK tolerance, 1e-6 m
  EXPECT_LT(report.end_error_mm, 1e-9);
  // The second via point is not passed: its error is the distance of the end point from it,
  // by the planar formula.
  const Eigen::Vector2d end = planar(0.7068, 1.1796);
  EXPECT_NEAR(report.via_errors_mm[1], (end - Eigen::Vector2d(0.12, 0.135)).norm() / kMm, 1e-3);
  // Eq. (17) by hand: no acceleration or forcing, the squared joint error at the second via
  // point, nothing at the end (zero velocity, at the goal).
  EXPECT_NEAR(report.cost, 1e11 * (task.end_q() - via[1].q).squaredNorm(), 1e-3);
  EXPECT_DOUBLE_EQ(report.cost, task.cost().evaluate(t).sum());
  EXPECT_TRUE(report.joint_limit_violations.empty());
  EXPECT_TRUE(report.velocity_limit_violations.empty());
}

TEST(TaskReports, CartesianErrorsAreDistancesByForwardKinematics) {
  // A joint-space via point, missed by turning q1 by delta: the tip turns about the base by
  // delta, so it misses by the chord 2 r sin(delta / 2).
  std::string text = pi2kcca::preset_toml("scara-one-via");
  text = edit(text, "position_cm = [18.2, 8.1, 0.0]", "q = [0.3, 0.5, 0.0]");
  const Task task = Task::from_toml(text);
  const double delta = 0.01;
  Trajectory t = constant_trajectory(task, task.end_q());
  t.positions.row(task.via_points()[0].step) = Eigen::RowVector3d(0.3 + delta, 0.5, 0.0);
  t.positions.bottomRows(1) = Eigen::RowVector3d(0.7068, 1.1796 - delta, 0.0);
  const TaskReport report = task.evaluate(t);
  const double r = planar(0.3, 0.5).norm();
  EXPECT_NEAR(report.via_errors_mm[0], 2 * r * std::sin(delta / 2) / kMm, 1e-9);
  // The end: the elbow turned by -delta moves the tip by the chord of link 2.
  EXPECT_NEAR(report.end_error_mm, 2 * 0.1 * std::sin(delta / 2) / kMm, 1e-9);
  const auto path = task.end_effector_path(t);
  ASSERT_EQ(path.rows(), task.grid().n_steps());
  ASSERT_EQ(path.cols(), 3);
  EXPECT_NEAR(path(0, 0), planar(0.7068, 1.1796).x(), 1e-12);
}

TEST(TaskReports, LimitViolationsSayWhichJointWhenAndByHowMuch) {
  const Task task = pi2kcca::load_task("scara-one-via");  // q2 in [-2.5, 2.5], 3 rad/s
  Trajectory t = constant_trajectory(task, task.end_q());
  for (int n = 100; n <= 150; ++n) t.positions(n, 1) = 2.5 + 0.001 * (n - 100);  // 1 s .. 1.5 s
  t.positions(300, 0) = -2.7;                                                    // 3 s
  t.velocities(400, 2) = -7.0;                                                   // q3: 6 rad/s
  const TaskReport report = task.evaluate(t);
  ASSERT_EQ(report.joint_limit_violations.size(), 2u);
  const auto& upper = report.joint_limit_violations[0];  // sorted by start time
  EXPECT_EQ(upper.joint, "q2");
  EXPECT_EQ(upper.kind, "upper");
  EXPECT_EQ(upper.unit, "rad");
  EXPECT_NEAR(upper.start_time, 1.01, 1e-12);  // at 1.00 s q2 is exactly at its limit: allowed
  EXPECT_NEAR(upper.end_time, 1.5, 1e-12);
  EXPECT_NEAR(upper.time, 1.5, 1e-12);
  EXPECT_NEAR(upper.value, 2.55, 1e-12);
  EXPECT_DOUBLE_EQ(upper.limit, 2.5);
  EXPECT_NEAR(upper.excess, 0.05, 1e-12);
  const auto& lower = report.joint_limit_violations[1];
  EXPECT_EQ(lower.joint, "q1");
  EXPECT_EQ(lower.kind, "lower");
  EXPECT_NEAR(lower.time, 3.0, 1e-12);
  EXPECT_NEAR(lower.excess, 0.2, 1e-12);
  EXPECT_NE(lower.describe().find("q1 below its lower limit -2.5 rad by 0.2 rad at 3 s"),
            std::string::npos)
      << lower.describe();
  ASSERT_EQ(report.velocity_limit_violations.size(), 1u);
  const auto& fast = report.velocity_limit_violations[0];
  EXPECT_EQ(fast.joint, "q3");
  EXPECT_EQ(fast.kind, "velocity");
  EXPECT_NEAR(fast.time, 4.0, 1e-12);
  EXPECT_DOUBLE_EQ(fast.value, -7.0);
  EXPECT_DOUBLE_EQ(fast.limit, -6.0);
  EXPECT_DOUBLE_EQ(fast.excess, 1.0);
  // JSON carries the same records.
  const std::string json = report.to_json();
  EXPECT_NE(json.find("\"joint\":\"q2\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"velocity_limit_violations\":[{"), std::string::npos) << json;
  EXPECT_NE(report.summary().find("q3 faster than its velocity limit 6 rad/s by 1 rad/s"),
            std::string::npos)
      << report.summary();
}

TEST(TaskReports, WrongShapesAreRefused) {
  const Task task = pi2kcca::load_task("scara-one-via");
  Trajectory t = constant_trajectory(task, task.end_q());
  t.accelerations.resize(10, 3);
  EXPECT_THROW(task.evaluate(t), std::invalid_argument);
  EXPECT_THROW(task.end_effector_path(pi2kcca::RowMatrixXd::Zero(5, 2)), std::invalid_argument);
}

// --- Bad input ---------------------------------------------------------------------------------

struct BadInput {
  const char* what;
  const char* preset;
  const char* from;
  const char* to;
  std::vector<std::string> expected;  // substrings of the message
};

void PrintTo(const BadInput& bad, std::ostream* out) { *out << bad.what; }

class TaskErrors : public ::testing::TestWithParam<BadInput> {};

TEST_P(TaskErrors, AreClearAndNameTheProblem) {
  const BadInput& bad = GetParam();
  const std::string message = error_of(edit(pi2kcca::preset_toml(bad.preset), bad.from, bad.to));
  EXPECT_EQ(message.rfind("edited.toml", 0), 0u) << message;  // names the file first
  for (const auto& part : bad.expected)
    EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
}

INSTANTIATE_TEST_SUITE_P(
    TaskFiles, TaskErrors,
    ::testing::Values(
        BadInput{"via time outside the movement",
                 "scara-one-via",
                 "time = 1.8",
                 "time = 6.0",
                 {"[[via]] 1 time 6 s is outside the movement [0, 5] s"}},
        BadInput{"via time off the grid",
                 "scara-one-via",
                 "time = 1.8",
                 "time = 1.805",
                 {"[[via]] 1 time", "not on the time grid"}},
        BadInput{"missing key",
                 "scara-one-via",
                 "dt = 0.01",
                 "",
                 {"[movement] is missing the key 'dt'"}},
        BadInput{"misspelt section",
                 "scara-two-via",
                 "[learning]",
                 "[learnings]",
                 {"unknown key 'learnings'", "did you mean 'learning'?"}},
        BadInput{
            "misspelt key",
            "scara-one-via",
            "duration = 5.0",
            "duraton = 5.0",
            {"edited.toml:17:", "unknown key 'duraton' in [movement]", "did you mean 'duration'?"}},
        BadInput{"misspelt point key",
                 "sawyer-one-via",
                 "position_mm = [840.0",
                 "positon_mm = [840.0",
                 {"unknown key 'positon_mm' in [[via]] 1", "did you mean 'position_mm'?"}},
        BadInput{"wrong type",
                 "scara-one-via",
                 "duration = 5.0",
                 "duration = \"5\"",
                 {"[movement] duration must be a number, got a string"}},
        BadInput{"wrong type in an array",
                 "scara-one-via",
                 "q = [0.0, 0.0, 0.0]",
                 "q = [0.0, \"a\", 0.0]",
                 {"[start] q must be an array of numbers", "entry 2 is a string"}},
        BadInput{"integer required",
                 "scara-one-via",
                 "iterations = 80",
                 "iterations = 80.5",
                 {"[learning] iterations must be a whole number"}},
        BadInput{"unknown robot",
                 "scara-one-via",
                 "builtin = \"scara\"",
                 "builtin = \"puma\"",
                 {"unknown built-in robot 'puma'", "sawyer, scara"}},
        BadInput{"unknown link",
                 "scara-one-via",
                 "tip_link = \"tool\"",
                 "tip_link = \"hand\"",
                 {"[robot]", "hand"}},
        BadInput{"out of reach",
                 "scara-one-via",
                 "position_cm = [18.2, 8.1, 0.0]",
                 "position_cm = [30.0, 0.0, 0.0]",
                 {"[[via]] 1 position (0.3, 0, 0) m is out of reach", "100.000 mm"}},
        BadInput{"Sawyer out of reach",
                 "sawyer-one-via",
                 "position_mm = [300.0, -569.0, -65.0]",
                 "position_mm = [1500.0, -569.0, -65.0]",
                 {"[end] position", "out of reach", " mm from the target"}},
        BadInput{"wrong number of joints",
                 "scara-one-via",
                 "q = [0.7068, 1.1796, 0.0]",
                 "q = [0.7068, 1.1796]",
                 {"[end] q must have 3 entries", "q1, q2, q3", "got 2"}},
        BadInput{"outside the limits",
                 "scara-one-via",
                 "q = [0.7068, 1.1796, 0.0]",
                 "q = [0.7068, 2.9, 0.0]",
                 {"[end] q: q2 = 2.9 is outside its limits"}},
        BadInput{"two kinds of point",
                 "scara-one-via",
                 "q = [0.0, 0.0, 0.0]",
                 "q = [0.0, 0.0, 0.0]\nposition = [0.2, 0.0, 0.0]",
                 {"[start] must give exactly one of q", "both q and position"}},
        BadInput{"reference of a joint point",
                 "scara-one-via",
                 "q = [0.0, 0.0, 0.0]",
                 "q = [0.0, 0.0, 0.0]\nreference = [0.0, 0.0, 0.0]",
                 {"[start] reference is the inverse-kinematics reference of a Cartesian point"}},
        BadInput{"bad format_version",
                 "scara-one-via",
                 "format_version = 1",
                 "format_version = 2",
                 {"format_version 2 is not supported", "format_version = 1"}},
        BadInput{"bad format",
                 "scara-one-via",
                 "format = \"pi2kcca.task\"",
                 "format = \"pi2kcca.dmp\"",
                 {"format must be \"pi2kcca.task\"", "pi2kcca.dmp"}},
        BadInput{"no format",
                 "scara-one-via",
                 "format = \"pi2kcca.task\"\n",
                 "",
                 {"missing the key 'format'"}},
        BadInput{"TOML syntax",
                 "scara-one-via",
                 "dt = 0.01",
                 "dt = = 0.01",
                 {"edited.toml:18:", "TOML syntax error"}},
        BadInput{"negative weight",
                 "scara-one-via",
                 "via = 1e11",
                 "via = -1e11",
                 {"[cost] via must be >= 0"}},
        BadInput{"bad exploration",
                 "scara-one-via",
                 "exploration = 300.0",
                 "exploration = 0.0",
                 {"[learning] exploration must be in (0, 1e+12]"}},
        BadInput{"huge exploration",
                 "scara-one-via",
                 "exploration = 300.0",
                 "exploration = 1e300",
                 {"[learning] exploration must be in (0, 1e+12]", "got 1e+300"}},
        BadInput{"via points out of order",
                 "scara-two-via",
                 "time = 3.6",
                 "time = 1.0",
                 {"via points must be listed in time order"}},
        BadInput{"bad demonstration type",
                 "scara-one-via",
                 "type = \"minimum_jerk\"",
                 "type = \"spline\"",
                 {"[demonstration] type must be"}},
        BadInput{"missing CSV",
                 "scara-one-via",
                 "type = \"minimum_jerk\"",
                 "type = \"csv\"\npath = \"no-such.csv\"",
                 {"[demonstration]", "no-such.csv"}},
        BadInput{"duration not a whole number of steps",
                 "scara-one-via",
                 "duration = 5.0",
                 "duration = 5.005",
                 {"[movement]", "whole number of time steps"}}),
    [](const ::testing::TestParamInfo<BadInput>& info) {
      std::string name = info.param.what;
      for (char& c : name)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return name;
    });

TEST(TaskErrorsMore, LoadTaskOfNeitherAPresetNorAFile) {
  try {
    pi2kcca::load_task("scara-three-via");
    FAIL() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what())
                  .find("neither a preset (sawyer-one-via, sawyer-one-via-gap, "
                        "sawyer-one-via-task, scara-one-via, scara-one-via-task, scara-two-via, "
                        "scara-two-via-gap, scara-two-via-task) nor a task file"),
              std::string::npos)
        << error.what();
  }
}

TEST(TaskErrorsMore, CsvOfTheWrongLength) {
  TempDir dir;
  write(dir / "short.csv", "time,q1,q2,q3\n0,0,0,0\n1,0.7068,1.1796,0\n");
  std::string text = pi2kcca::preset_toml("scara-one-via");
  text = edit(text, "type = \"minimum_jerk\"", "type = \"csv\"\npath = \"short.csv\"");
  const std::string message = error_of(text, dir.path());
  EXPECT_NE(message.find("lasts 1 s"), std::string::npos) << message;
  EXPECT_NE(message.find("[movement] duration is 5 s"), std::string::npos) << message;
}

TEST(TaskErrorsMore, NamesThatWouldLeaveOrNestTheResultFoldersAreRefused) {
  // A task's name names its result folders: "../../../../escape-test" made `pi2kcca run` write
  // above the working folder and "a/b" nested folders (issue 27).
  const std::string text = pi2kcca::preset_toml("scara-one-via");
  const std::string rule = pi2kcca::kTaskNameRule;
  const std::string too_long(101, 'a');
  for (const std::string& bad : std::vector<std::string>{"../../../../escape-test", "a/b", "..",
                                                         ".hidden", "", "my task", "tâche",
                                                         "a:b", too_long}) {
    SCOPED_TRACE(bad);
    const std::string message =
        error_of(edit(text, "name = \"scara-one-via\"", "name = \"" + bad + "\""));
    // The file and line, the value and the rule.
    EXPECT_NE(message.find("edited.toml:6: name \"" + bad +
                           "\" is not a valid task name: expected " + rule),
              std::string::npos)
        << message;
  }
  EXPECT_FALSE(pi2kcca::is_valid_task_name(too_long));
  for (const std::string& good :
       std::vector<std::string>{"a", "my-task_2.v1", "A.b", std::string(100, 'z')}) {
    EXPECT_TRUE(pi2kcca::is_valid_task_name(good)) << good;
    EXPECT_EQ(Task::from_toml(edit(text, "name = \"scara-one-via\"", "name = \"" + good + "\""))
                  .name(),
              good);
  }
  // Every preset's name follows the rule (the shipped names must stay loadable).
  for (const auto& name : pi2kcca::task_names()) EXPECT_TRUE(pi2kcca::is_valid_task_name(name));
  // A file without a name is named after the file: the same rule applies, with the fix.
  TempDir dir;
  const std::string path = dir / "my task.toml";
  write(path, edit(text, "name = \"scara-one-via\"\n", ""));
  try {
    Task::from_file(path);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find("its file's name gives \"my task\", which is not a valid task name"),
              std::string::npos)
        << message;
    EXPECT_NE(message.find("add a name = "), std::string::npos) << message;
  }
}

// --- Regressions found by fuzzing (fuzz/fuzz_task.py) ----------------------------------------

TEST(TaskErrorsMore, TasksTooBigToBuildInSecondsAreRefused) {
  const std::string text = pi2kcca::preset_toml("scara-two-via");
  // n_basis = 10000 on 20,001 steps took many minutes to fit (N M^2 = 2e12).
  std::string message = error_of(edit(edit(text, "n_basis = 10", "n_basis = 10000"),
                                      "duration = 5.0", "duration = 200.0"));
  EXPECT_NE(message.find("[dmp] n_basis must be in [2, 1000], got 10000"), std::string::npos)
      << message;
  message = error_of(edit(edit(text, "n_basis = 10", "n_basis = 1000"), "duration = 5.0",
                          "duration = 200.0"));
  EXPECT_NE(message.find("too much to fit"), std::string::npos) << message;
  // 1e8 steps (7 GB for the demonstration alone) passed the time grid's own bound.
  message = error_of(edit(text, "duration = 5.0", "duration = 999999.99"));
  EXPECT_NE(message.find("[movement] duration / dt = 99999999 steps is more than the 1000000"),
            std::string::npos)
      << message;
  // The bounds leave room: 100,000 steps with the preset's 10 basis functions still load.
  EXPECT_EQ(Task::from_toml(edit(text, "duration = 5.0", "duration = 1000.0")).grid().n_steps(),
            100001);
}

TEST(TaskErrorsMore, DirectoriesAreNotFiles) {
  TempDir dir;
  std::string text = pi2kcca::preset_toml("scara-one-via");
  std::string message =
      error_of(edit(text, "builtin = \"scara\"", "urdf = \"" + dir.path() + "\""));
  EXPECT_NE(message.find("cannot read the URDF file '" + dir.path() + "': it is a directory"),
            std::string::npos)
      << message;
  message = error_of(edit(text, "type = \"minimum_jerk\"",
                          "type = \"csv\"\npath = \"" + dir.path() + "\""));
  EXPECT_NE(message.find("cannot read the recording '" + dir.path() + "': it is a directory"),
            std::string::npos)
      << message;
  try {
    Task::from_file(dir.path());
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& error) {
    EXPECT_NE(std::string(error.what()).find("it is a directory"), std::string::npos)
        << error.what();
  }
}

TEST(TaskErrorsMore, IntegersBeyondADoublesPrecisionAreNumbers) {
  // toml++'s value<double>() is empty for 2^63 - 1, and .value() threw std::bad_optional_access
  // instead of a message about the key.
  const std::string text = pi2kcca::preset_toml("scara-two-via");
  std::string message = error_of(edit(text, "duration = 5.0", "duration = 9223372036854775807"));
  EXPECT_NE(message.find("[movement]: duration / dt = 922337203685477580800 steps is more than"),
            std::string::npos)
      << message;
  message = error_of(edit(text, "q = [0.7068, 1.1796, 0.0]", "q = [9223372036854775807, 0, 0]"));
  EXPECT_NE(message.find("[end] q: q1 = 9.22337e+18 is outside its limits"), std::string::npos)
      << message;
  message = error_of(edit(text, "q4 = 0.0", "q4 = -9223372036854775807"));
  EXPECT_NE(message.find("fixed joint 'q4' = -9223372036854775808 is outside its limits"),
            std::string::npos)
      << message;
}

TEST(SuccessTracker, AgreesWithTipErrorsOfEachMeanAndCountsRollouts) {
  // Loose via tolerance, so that success comes within a few iterations.
  std::string text = pi2kcca::preset_toml("scara-two-via-task");
  text = edit(text, "via_mm = 1.0", "via_mm = 40.0");
  const Task task = Task::from_toml(text);
  pi2kcca::OptimizerConfig config;
  config.algorithm = pi2kcca::Algorithm::kPi2Cma;
  config.exploration = task.exploration();
  config.n_rollouts = 7;
  config.seed = 5;
  pi2kcca::Optimizer optimizer(task.dmp(), task.cost(), config);
  pi2kcca::SuccessTracker tracker(task, config.n_rollouts);
  std::optional<int> first;
  for (int p = 0; p <= 15; ++p) {
    if (p > 0) optimizer.step();
    const pi2kcca::TipErrors& seen = tracker.observe(p, optimizer.mean());
    // Independently: the DMP's own roll-out of the same weights and a new solver.
    const pi2kcca::TipErrors direct = task.tip_errors(optimizer.mean());
    EXPECT_EQ(seen.via_mm, direct.via_mm) << p;
    EXPECT_EQ(seen.end_mm, direct.end_mm) << p;
    EXPECT_EQ(seen.within_tolerances, direct.within_tolerances) << p;
    if (direct.within_tolerances && !first) first = p;
    EXPECT_EQ(tracker.max_via_error_curve_mm().back(),
              *std::max_element(direct.via_mm.begin(), direct.via_mm.end()));
  }
  ASSERT_TRUE(first.has_value()) << "40 mm should be met within 15 iterations";
  EXPECT_EQ(tracker.first_iteration(), first);
  EXPECT_EQ(tracker.rollouts_to_success(), *first * 7LL);
  EXPECT_EQ(tracker.at_end(), task.tip_errors(optimizer.mean()).within_tolerances);
  EXPECT_EQ(tracker.end_error_curve_mm().size(), 16u);
  EXPECT_THROW(tracker.observe(15, optimizer.mean()), std::invalid_argument);
  EXPECT_THROW(tracker.observe(16, Eigen::MatrixXd::Zero(2, 2)), std::invalid_argument);
}

TEST(Optimizer, EvaluateMeanIsTheCostOfTheMeansRollOut) {
  for (const std::string name : {"scara-two-via", "sawyer-one-via-task"}) {
    const Task task = pi2kcca::load_task(name);
    pi2kcca::OptimizerConfig config;
    config.exploration = task.exploration();
    pi2kcca::Optimizer optimizer(task.dmp(), task.cost(), config);
    for (int p = 0; p < 3; ++p) optimizer.step();
    EXPECT_EQ(optimizer.evaluate_mean(),
              task.cost().evaluate(task.dmp().rollout(optimizer.mean(), task.grid())).sum())
        << name;
  }
}
