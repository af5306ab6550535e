#pragma once
// The description of a via-point task as written in a task file (docs/tasks.md), before anything
// is computed from it: Cartesian points are still Cartesian, the robot is still a name or a path.
// Task (task.hpp) builds the robot, runs inverse kinematics and fits the DMP from it.
//
// Task files are TOML, read by toml++ here and nowhere else: Python reads them through the same
// parser (the bindings). The format is versioned (`format = "pi2kcca.task"`,
// `format_version = 1`); unknown keys are refused rather than ignored, so that a misspelt key
// is an error and not a silently used default.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pi2kcca/cost/task_space_cost.hpp"
#include "pi2kcca/cost/via_point_cost.hpp"
#include "pi2kcca/dmp/demonstration.hpp"
#include "pi2kcca/dmp/dmp.hpp"
#include "pi2kcca/robots/calibration.hpp"

namespace pi2kcca {

/// The value of the `format` key of every task file.
inline constexpr const char* kTaskFormat = "pi2kcca.task";
/// The task-file format version this library reads and the presets are written in.
constexpr int kTaskFormatVersion = 1;

/// Bounds that keep building a task from a file to seconds and its memory to a few GB: at most
/// this many time steps (duration / dt) ...
constexpr int kMaxTaskSteps = 1000000;
/// ... this many basis functions M ...
constexpr int kMaxTaskBasis = 1000;
/// ... and at most this much work fitting the DMP, which takes ~ N M^2 operations (N steps,
/// M basis functions; 1e9 is about a second or two).
constexpr double kMaxTaskFitWork = 1e9;

/// A point of the movement (the start, the end or a via point), in joint space or Cartesian.
/// Exactly one of `q` and `position` is set.
struct TaskPoint {
  /// Joint configuration (n), rad or m, one value per joint of the chain.
  std::optional<Eigen::VectorXd> q;
  /// Position of the chain's tip link (3), m, in the chain's base-link frame.
  std::optional<Eigen::Vector3d> position;
  /// For a Cartesian point: the configuration (n) inverse kinematics should stay near, which
  /// picks the branch. Unset means the default of its kind (see docs/tasks.md).
  std::optional<Eigen::VectorXd> reference;
  /// For a Cartesian via point of a task-space task: the tool's orientation there (a rotation
  /// matrix, from the file's `rpy`); unset means position only.
  std::optional<Eigen::Matrix3d> rotation;
};

/// A via point as written: the point and the time (s) the movement should pass it.
struct TaskViaSpec {
  double time = 0.0;
  TaskPoint point;
};

enum class DemonstrationKind {
  /// Minimum jerk in joint space from the start to the end configuration.
  kMinimumJerk,
  /// A recorded CSV (a time column, one column per joint), resampled to dt.
  kCsv,
};

/// Which cost a task learns with (the file's `[cost] space`).
enum class CostSpace {
  /// The paper's Eq. (17): via and end points as joint configurations (ViaPointCost).
  kJoint,
  /// Via and end points for the tool, by forward kinematics (TaskSpaceCost).
  kTask,
};

/// "joint" or "task".
std::string cost_space_name(CostSpace space);

/// Where learning starts (the file's `[learning] warm_start`).
enum class WarmStart {
  /// The DMP fitted to the demonstration (the paper's start).
  kDemonstration,
  /// The weights that minimise the task's known cost on the planning model.
  kModel,
  /// A kinematic start: IK at the via times, a minimum-jerk joint path through them, fitted.
  kKinematic,
};

/// "demonstration", "model" or "kinematic".
std::string warm_start_name(WarmStart start);

/// When a movement counts as a success (the file's `[success]`): the tool within these
/// distances of every via point (at its time) and of the end point (at the last step), and
/// within the angle of every via orientation. The defaults are documented in docs/tasks.md.
struct Tolerances {
  double via_mm = 2.0;
  double end_mm = 10.0;
  double orientation_deg = 2.0;
};

/// Everything a task file says, with defaults filled in and relative paths resolved.
struct TaskConfig {
  /// Where the description came from (a path, "preset 'name'"), for error messages.
  std::string source;
  /// The folder relative paths were resolved against (the file's folder).
  std::string base_dir = ".";
  std::string name;
  /// One line.
  std::string description;

  /// A built-in robot ("scara", "sawyer"), or empty when `urdf_path` is set.
  std::string builtin_robot;
  /// A URDF file, or empty when `builtin_robot` is set.
  std::string urdf_path;
  std::string base_link, tip_link;
  /// Joints locked at a value (rad or m), e.g. the Sawyer's right_j6.
  std::map<std::string, double> fixed_joints;
  /// The robot that executes the roll-outs when it differs from the planning model above (the
  /// file's `[robot.actual]`, in SI units here); unset: the robot is its model.
  std::optional<CalibrationSpec> actual_robot;

  /// Movement duration and time step, s; the duration is a whole number of steps.
  double duration = 0.0, dt = 0.0;

  TaskPoint start, end;
  std::vector<TaskViaSpec> via;
  /// The cost: Eq. (17) in joint space (the paper's) or the task-space cost.
  CostSpace cost_space = CostSpace::kJoint;
  /// The weights of Eq. (17) (joint space); the paper's values unless the file says otherwise.
  CostWeights weights;
  /// The weights of the task-space cost (task space).
  TaskSpaceWeights task_weights;
  /// What counts as success.
  Tolerances tolerances;

  DemonstrationKind demonstration = DemonstrationKind::kMinimumJerk;
  /// The CSV file of a recorded demonstration.
  std::string demonstration_path;

  /// The DMP fitted to the demonstration.
  DmpConfig dmp;
  FitMethod fit_method = FitMethod::kLeastSquares;

  /// The paper's learning protocol: iterations per run and independent runs (repeats).
  int iterations = 80;
  int repeats = 20;
  /// lambda_init (OptimizerConfig::exploration), this task's default.
  double exploration = 1.0;
  /// Where learning starts.
  WarmStart warm_start = WarmStart::kDemonstration;
};

/// The longest task name (kTaskNameRule).
constexpr int kMaxTaskNameLength = 100;
/// The one rule for a task's name, which names folders of results (runs/NAME/...,
/// results/run-NAME-ALGORITHM) and so must not leave or nest them: 1 to 100 characters, each an
/// ASCII letter or digit, '-', '_' or '.', and not starting with '.' (no "..", no hidden folder).
inline constexpr const char* kTaskNameRule =
    "1 to 100 characters, each a letter (a-z, A-Z), a digit, '-', '_' or '.', not starting "
    "with '.'";
/// Whether `name` follows kTaskNameRule.
bool is_valid_task_name(const std::string& name);

/// Parses a task file's text. Relative paths in it (a URDF, a CSV) are resolved against
/// `base_dir`; `source` names the text in error messages (a path, or e.g. "preset 'x'").
/// Throws std::invalid_argument "<source>:<line>: ..." naming the key for a TOML syntax error, an
/// unknown format or format_version, a missing, unknown (with the nearest allowed key) or
/// wrongly typed key, or a bad value (including a task beyond the bounds above, or a `name`
/// against kTaskNameRule).
TaskConfig parse_task_toml(const std::string& text, const std::string& base_dir = ".",
                           const std::string& source = "task TOML");

}  // namespace pi2kcca
