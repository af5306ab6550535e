#pragma once
// Via-point tasks, the paper's Section 5: a robot, a start and an end, via points with their
// times, the cost of Eq. (17) and a demonstration. A Task is a constant description built once
// from a TaskConfig (usually a TOML task file): Cartesian points go through position-only inverse
// kinematics when the task is built, on the branch continuous with the movement, and become the
// joint-space via points the cost uses. The demonstration's DMP is fitted once too.
//
// Besides the paper's joint-space cost, a Task reports what a user cares about for a trajectory:
// Cartesian distances from the via points and the end point (mm, by forward kinematics) and
// violations of the joint and velocity limits. See docs/tasks.md.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/common/time_grid.hpp"
#include "pi2kcca/cost/cost.hpp"
#include "pi2kcca/cost/task_space_cost.hpp"
#include "pi2kcca/cost/via_point_cost.hpp"
#include "pi2kcca/dmp/demonstration.hpp"
#include "pi2kcca/dmp/dmp.hpp"
#include "pi2kcca/robots/kinematic_chain.hpp"
#include "pi2kcca/robots/kinematics_solver.hpp"
#include "pi2kcca/robots/robot_model.hpp"
#include "pi2kcca/tasks/task_config.hpp"

namespace pi2kcca {

/// A via point of a built task.
struct TaskViaPoint {
  /// When the movement should pass it (s), and that time's grid step.
  double time = 0.0;
  int step = 0;
  /// The joint-space via point y_v of Eq. (17) (n): as given, or the IK solution.
  Eigen::VectorXd q;
  /// The Cartesian point as given (m, base frame); unset for a point given in joint space.
  std::optional<Eigen::Vector3d> position;
  /// Where the tip should be (m): `position` if given, else the forward kinematics of q. The
  /// Cartesian via error of a report is measured from this.
  Eigen::Vector3d target_position = Eigen::Vector3d::Zero();
  /// The tool's orientation there (task-space tasks whose file gives `rpy`); unset: position only.
  std::optional<Eigen::Matrix3d> rotation;
};

/// How far the tool is from where the task wants it, and whether that is within the task's
/// tolerances (TaskConfig::tolerances).
struct TipErrors {
  /// Distance (mm) of the tool from each via point at its time.
  std::vector<double> via_mm;
  /// Angle (degrees) between the tool's and each via point's orientation; NaN for a via point
  /// without one.
  std::vector<double> via_orientation_deg;
  /// Distance (mm) of the tool at the last step from the end point.
  double end_mm = 0.0;
  /// Every via point, the end point and every via orientation within the tolerances.
  bool within_tolerances = false;
};

/// A stretch of consecutive steps where one joint is beyond one of its limits.
struct LimitViolation {
  std::string joint;
  int joint_index = 0;
  /// "lower" or "upper" (position limits), "velocity" (|velocity| above the velocity limit).
  std::string kind;
  /// "rad", "m", "rad/s" or "m/s", after the joint's type.
  std::string unit;
  /// First and last time (s) of the stretch.
  double start_time = 0.0, end_time = 0.0;
  /// The worst step of the stretch: its time (s), the joint's position or velocity there (rad,
  /// m, rad/s or m/s; signed), the limit it broke (signed like the value for velocities) and
  /// how far beyond it the value is (> 0).
  double time = 0.0, value = 0.0, limit = 0.0, excess = 0.0;

  /// E.g. "q2 above its upper limit 2.5 rad by 0.1 rad from 1.2 s to 1.5 s (worst 2.6 rad at
  /// 1.35 s)".
  std::string describe() const;
};

/// What a trajectory achieves on a task.
struct TaskReport {
  /// J of Eq. (17), and its parts.
  double cost = 0.0;
  CostBreakdown cost_breakdown;
  /// Cartesian distance (mm) of the tip from each via point at its time (one per via point).
  std::vector<double> via_errors_mm;
  /// Cartesian distance (mm) of the tip at the last step from the end point.
  double end_error_mm = 0.0;
  /// Orientation error (degrees) at each via point; NaN where the point gives no orientation.
  std::vector<double> via_orientation_errors_deg;
  /// Whether the errors above are all within the task's tolerances.
  bool within_tolerances = false;
  /// Position-limit and velocity-limit violations; empty when there are none.
  std::vector<LimitViolation> joint_limit_violations;
  std::vector<LimitViolation> velocity_limit_violations;

  /// The report as a JSON object (indent < 0: one line), the same fields by the same names.
  std::string to_json(int indent = -1) const;
  /// A few lines for people (no final newline).
  std::string summary() const;
};

class ActualRobot;

class Task {
 public:
  /// Builds the task: loads the robot and chain, runs inverse kinematics on the Cartesian points
  /// (see docs/tasks.md for the reference configurations), makes the demonstration, fits the
  /// DMP, and sets up the cost. `toml` is kept as the task's source text. Throws
  /// std::invalid_argument prefixed with config.source, naming the point or key, e.g. for an
  /// out-of-reach point (with the distance in mm), a via time outside the movement, a joint
  /// configuration of the wrong size or outside the limits, or an unknown robot.
  explicit Task(const TaskConfig& config, std::string toml = "");

  /// parse_task_toml, then the constructor.
  static Task from_toml(const std::string& text, const std::string& base_dir = ".",
                        const std::string& source = "task TOML");
  /// Reads a task file; relative paths in it are resolved against its folder.
  static Task from_file(const std::string& path);

  const TaskConfig& config() const { return config_; }
  const std::string& name() const { return config_.name; }
  const std::string& description() const { return config_.description; }
  /// The source text of the task file (empty for a task built from a TaskConfig alone).
  const std::string& toml() const { return toml_; }

  const RobotModel& robot() const { return robot_; }
  const KinematicChain& chain() const { return chain_; }
  const std::vector<std::string>& joint_names() const { return chain_.joint_names(); }
  /// n, the joints that move (3 for the SCARA tasks, 6 for the Sawyer's).
  int n_joints() const { return chain_.n_joints(); }
  const TimeGrid& grid() const { return grid_; }

  /// Start and end configurations (n), and the tip's positions there (3, m).
  const Eigen::VectorXd& start_q() const { return start_q_; }
  const Eigen::VectorXd& end_q() const { return end_q_; }
  const Eigen::Vector3d& start_position() const { return start_position_; }
  const Eigen::Vector3d& end_position() const { return end_position_; }
  const std::vector<TaskViaPoint>& via_points() const { return via_points_; }

  /// The demonstration on the task's grid (N x n), and the DMP fitted to it, which starts at
  /// start_q and has end_q as its goal.
  const Demonstration& demonstration() const { return demonstration_; }
  const Dmp& dmp() const { return dmp_; }
  /// The cost the task learns with: Eq. (17) with the joint-space via points and end_q as y_g
  /// (a ViaPointCost), or the task-space cost on the via and end points' tool positions (a
  /// TaskSpaceCost), as the file's `[cost] space` says.
  const Cost& cost() const { return *cost_; }
  CostSpace cost_space() const { return config_.cost_space; }
  const Tolerances& tolerances() const { return config_.tolerances; }

  int iterations() const { return config_.iterations; }
  int repeats() const { return config_.repeats; }
  double exploration() const { return config_.exploration; }
  /// Where learning starts (the file's [learning] warm_start; the demonstration by default).
  WarmStart warm_start() const { return config_.warm_start; }

  /// True if the file describes a robot that differs from the planning model ([robot.actual]).
  bool has_actual_robot() const { return config_.actual_robot.has_value(); }
  /// That robot for a run: its errors drawn from `seed` (the run's seed) unless the file fixes
  /// the draw. Defined in actual_robot.cpp (include pi2kcca/tasks/actual_robot.hpp). Throws
  /// std::invalid_argument if the task has no actual robot.
  ActualRobot actual_robot(std::uint64_t seed) const;

  /// The report of a trajectory on the task's grid (N x n). Thread-safe: each call makes its own
  /// kinematics workspace (this is not a hot path).
  TaskReport evaluate(const Trajectory& trajectory) const;
  /// The tool's errors at the via points and the end, by forward kinematics of a trajectory on
  /// the task's grid (N x n), or of the movement of the task's DMP with `weights` (D x M).
  TipErrors tip_errors(const Trajectory& trajectory) const;
  TipErrors tip_errors(const Eigen::MatrixXd& weights) const;
  /// The same from joint positions (N x n, finite) with a caller's kinematics workspace, for
  /// callers that measure often (SuccessTracker).
  TipErrors tip_errors(KinematicsSolver& solver, const RowMatrixXd& positions) const;
  /// The tip's positions (N x 3, m) along joint positions (N x n) or a trajectory.
  RowMatrixXd end_effector_path(const RowMatrixXd& positions) const;
  RowMatrixXd end_effector_path(const Trajectory& trajectory) const;

 private:
  friend class ActualRobot;
  // evaluate() with another cost and chain (an actual robot's).
  TaskReport evaluate(const Trajectory& trajectory, const Cost& cost,
                      const KinematicChain& chain) const;

  // Everything the constructor computes, built in one go (task.cpp) because most of the members
  // have no default state and each step needs the previous ones.
  struct Parts;
  static Parts build(const TaskConfig& config);
  Task(Parts&& parts, std::string toml);

  TaskConfig config_;
  std::string toml_;
  RobotModel robot_;
  KinematicChain chain_;
  TimeGrid grid_;
  Eigen::VectorXd start_q_, end_q_;
  Eigen::Vector3d start_position_, end_position_;
  std::vector<TaskViaPoint> via_points_;
  Demonstration demonstration_;
  Dmp dmp_;
  // Shared by copies of the task: a cost is constant (the task-space cost's kinematics
  // workspace is guarded inside it).
  std::shared_ptr<const Cost> cost_;
};

/// The preset tasks shipped with pi2kcca (the paper's three), sorted.
std::vector<std::string> task_names();
/// A preset's TOML text, embedded in the library at build time (the same files as the Python
/// package's data/tasks/). Throws std::invalid_argument listing the presets.
const std::string& preset_toml(const std::string& name);
/// A preset by name, or else a task file by path. Throws std::invalid_argument if it is
/// neither (listing the presets).
Task load_task(const std::string& name_or_path);

/// The joint position and velocity limit violations of a trajectory (positions and velocities
/// N x n on `grid`), as in TaskReport.
std::vector<LimitViolation> find_limit_violations(const KinematicChain& chain, const TimeGrid& grid,
                                                  const RowMatrixXd& positions);
std::vector<LimitViolation> find_velocity_violations(const KinematicChain& chain,
                                                     const TimeGrid& grid,
                                                     const RowMatrixXd& velocities);

}  // namespace pi2kcca
