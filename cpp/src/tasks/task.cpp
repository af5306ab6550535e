#include "pi2kcca/tasks/task.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <utility>

#include "pi2kcca/common/files.hpp"
#include "pi2kcca/pi2/optimizer.hpp"
#include "pi2kcca/robots/kinematics_solver.hpp"

namespace pi2kcca {

struct Task::Parts {
  TaskConfig config;
  RobotModel robot;
  KinematicChain chain;
  TimeGrid grid;
  Eigen::VectorXd start_q, end_q;
  Eigen::Vector3d start_position, end_position;
  std::vector<TaskViaPoint> via_points;
  Demonstration demonstration;
  Dmp dmp;
  std::shared_ptr<const Cost> cost;
};

namespace {

// Values as a person wrote them (6 significant digits), not to the last bit.
std::string format_number(double value) {
  std::ostringstream out;
  out.precision(6);
  out << value;
  return out.str();
}


// Runs `step`, prefixing any std::invalid_argument with the source and, unless the message
// names it already, the part of the task it concerns, so that an error from the robots or DMP
// modules still names the file and the key.
template <typename Step>
auto in_context(const std::string& source, const std::string& what, Step&& step) {
  try {
    return step();
  } catch (const std::invalid_argument& error) {
    fail(source, ": ", what, what.empty() ? "" : ": ", error.what());
  }
}

// A joint configuration of the task: the right size, finite, inside the limits.
void check_joint_values(const KinematicChain& chain, const Eigen::VectorXd& q,
                        const std::string& what) {
  require(q.size() == chain.n_joints(), what, " must have ", chain.n_joints(),
          " entries, one per joint (", join_names(chain.joint_names()), "), got ", q.size());
  require_finite(q, what);
}

void check_in_limits(const KinematicChain& chain, const Eigen::VectorXd& q,
                     const std::string& what) {
  for (int j = 0; j < chain.n_joints(); ++j)
    require(q[j] >= chain.lower_limits()[j] && q[j] <= chain.upper_limits()[j], what, ": ",
            chain.joint_names()[j], " = ", format_number(q[j]), " is outside its limits [",
            format_number(chain.lower_limits()[j]), ", ", format_number(chain.upper_limits()[j]),
            "]");
}

// The joint-space image of a point: q as given, or position-only IK from its reference (the
// file's, else `default_reference`). `position` receives the tip position.
Eigen::VectorXd resolve_point(KinematicsSolver& solver, const TaskPoint& point,
                              const Eigen::VectorXd& default_reference, const std::string& what,
                              Eigen::Vector3d& position) {
  const KinematicChain& chain = solver.chain();
  if (point.q) {
    check_joint_values(chain, *point.q, what + " q");
    check_in_limits(chain, *point.q, what + " q");
    position = solver.position(*point.q);
    return *point.q;
  }
  require(point.position.has_value(), what, " gives neither q nor a position");
  const Eigen::VectorXd& reference = point.reference ? *point.reference : default_reference;
  check_joint_values(chain, reference, what + " reference");
  IkTarget target;
  target.position = *point.position;
  target.rotation = point.rotation;
  // The defaults of IkOptions: a fixed seed, so that the same file always gives the same task.
  const IkResult result = solver.solve_ik(target, reference);
  if (!result.success)
    fail(what, " position ", format_vector(*point.position),
         " m is out of reach: ", result.message);
  position = *point.position;
  return result.q;
}

// The sizes of [robot.actual]'s given values, which only the chain knows, named by their keys;
// then a trial draw, which checks the rest.
void check_actual_robot(const std::string& source, const KinematicChain& chain,
                        const CalibrationSpec& spec) {
  if (spec.joint_offsets) {
    require(spec.joint_offsets->size() == chain.n_joints(), source,
            ": [robot.actual] joint_offsets_deg must have ", chain.n_joints(),
            " entries, one per joint (", join_names(chain.joint_names()), "), got ",
            spec.joint_offsets->size());
    for (int j = 0; j < chain.n_joints(); ++j)
      require(chain.joint_types()[j] != "prismatic" || (*spec.joint_offsets)[j] == 0.0, source,
              ": [robot.actual] joint_offsets_deg entry ", j + 1, " is for the prismatic joint '",
              chain.joint_names()[j], "': zero offsets are for revolute joints; give 0 for it");
  }
  if (spec.segment_offsets)
    require(static_cast<int>(spec.segment_offsets->size()) == chain.n_segments(), source,
            ": [robot.actual] link_offsets_mm must have ", chain.n_segments(),
            " entries, one per link after the base (",
            join_names(std::vector<std::string>(chain.link_names().begin() + 1,
                                                chain.link_names().end())),
            "), got ", spec.segment_offsets->size());
  in_context(source, "[robot.actual]", [&] { return spec.draw(chain, 0); });
}

}  // namespace

Task::Parts Task::build(const TaskConfig& config) {
  const std::string& source = config.source;
  RobotModel robot = in_context(source, "[robot]", [&] {
    return config.urdf_path.empty() ? RobotModel::builtin(config.builtin_robot)
                                    : RobotModel::from_urdf_file(config.urdf_path);
  });
  KinematicChain chain = in_context(source, "[robot]", [&] {
    return KinematicChain(robot, config.base_link, config.tip_link, config.fixed_joints);
  });
  const int n = chain.n_joints();
  const TimeGrid grid =
      in_context(source, "[movement]", [&] { return TimeGrid(config.duration, config.dt); });
  KinematicsSolver solver(chain);

  // A recording comes first: its configurations are the IK references of the points.
  std::optional<Demonstration> recording;
  if (config.demonstration == DemonstrationKind::kCsv) {
    recording = in_context(source, "[demonstration]", [&] {
      std::error_code error;
      require(!std::filesystem::is_directory(config.demonstration_path, error),
              "cannot read the recording '", config.demonstration_path, "': it is a directory");
      Demonstration demo = load_demonstration_csv(config.demonstration_path, config.dt);
      require(demo.n_dofs() == n, "the recording '", config.demonstration_path, "' has ",
              demo.n_dofs(), " joint columns, the chain has ", n, " joints (",
              join_names(chain.joint_names()), ")");
      require(demo.n_steps() == grid.n_steps(), "the recording '", config.demonstration_path,
              "' lasts ", demo.grid.duration(), " s on the dt = ", config.dt,
              " s grid, but [movement] duration is ", config.duration, " s");
      require(demo.joint_names.empty() || demo.joint_names == chain.joint_names(),
              "the recording's columns are named ", join_names(demo.joint_names),
              ", but the chain's joints are ", join_names(chain.joint_names()));
      demo.joint_names = chain.joint_names();
      return demo;
    });
  }

  // Default IK references (docs/tasks.md): the recording's configuration where there is one;
  // otherwise the zero configuration brought into the limits for the start, and the start's
  // configuration for the end, which keeps the end on the start's branch.
  Eigen::Vector3d start_position, end_position;
  const Eigen::VectorXd home =
      Eigen::VectorXd::Zero(n).cwiseMax(chain.lower_limits()).cwiseMin(chain.upper_limits());
  const Eigen::VectorXd start_q = in_context(source, "", [&] {
    const Eigen::VectorXd reference =
        recording ? Eigen::VectorXd(recording->positions.row(0).transpose()) : home;
    return resolve_point(solver, config.start, reference, "[start]", start_position);
  });
  const Eigen::VectorXd end_q = in_context(source, "", [&] {
    const Eigen::VectorXd reference =
        recording ? Eigen::VectorXd(recording->positions.bottomRows(1).transpose()) : start_q;
    return resolve_point(solver, config.end, reference, "[end]", end_position);
  });

  Demonstration demonstration = recording ? std::move(*recording) : [&] {
    Demonstration demo = minimum_jerk(start_q, end_q, grid);
    demo.joint_names = chain.joint_names();
    return demo;
  }();

  // Via points: the demonstration's configuration at the via time is the IK reference, the
  // branch the movement is on when it gets there.
  std::vector<TaskViaPoint> via_points;
  std::vector<ViaPoint> joint_via;
  for (size_t v = 0; v < config.via.size(); ++v) {
    const std::string what = "[[via]] " + std::to_string(v + 1);
    const TaskViaSpec& spec = config.via[v];
    TaskViaPoint point;
    point.time = spec.time;
    point.step =
        in_context(source, "", [&] { return grid.index_of(spec.time, (what + " time").c_str()); });
    point.position = spec.point.position;
    point.rotation = spec.point.rotation;
    point.q = in_context(source, "", [&] {
      const Eigen::VectorXd reference = demonstration.positions.row(point.step).transpose();
      return resolve_point(solver, spec.point, reference, what, point.target_position);
    });
    if (v > 0)
      require(spec.time > config.via[v - 1].time, source, ": ", what,
              ": via points must be listed in time order");
    joint_via.push_back({point.time, point.q});
    via_points.push_back(std::move(point));
  }

  // The DMP is fitted to the demonstration and anchored at the task's start and end. For the
  // minimum-jerk demonstration these are its own first and last points; a recording may start
  // and end elsewhere, and the DMP's (g - y0) scaling carries its shape over.
  const Dmp fitted = in_context(
      source, "[dmp]", [&] { return fit_dmp(demonstration, config.dmp, config.fit_method); });
  Dmp dmp(start_q, end_q, fitted.tau(), fitted.alpha_y(), fitted.beta_y(), fitted.alpha_x(),
          fitted.centres(), fitted.widths(), fitted.weights());

  const auto make_cost = [&]() -> std::shared_ptr<const Cost> {
    if (config.cost_space == CostSpace::kJoint)
      return std::make_shared<ViaPointCost>(grid, end_q, joint_via, config.weights);
    std::vector<TaskSpaceViaPoint> tool_via;
    for (const TaskViaPoint& point : via_points)
      tool_via.push_back({point.time, point.target_position, point.rotation});
    return std::make_shared<TaskSpaceCost>(chain, grid, end_position, tool_via,
                                           config.task_weights);
  };
  std::shared_ptr<const Cost> cost = in_context(source, "[cost]", make_cost);
  if (config.actual_robot) check_actual_robot(source, chain, *config.actual_robot);
  require(config.iterations >= 1 && config.repeats >= 1 && config.exploration > 0.0 &&
              config.exploration <= kMaxExploration,
          source, ": [learning] needs iterations >= 1, repeats >= 1 and exploration in (0, ",
          kMaxExploration, "]");

  return Task::Parts{config,
                     std::move(robot),
                     std::move(chain),
                     grid,
                     start_q,
                     end_q,
                     start_position,
                     end_position,
                     std::move(via_points),
                     std::move(demonstration),
                     std::move(dmp),
                     std::move(cost)};
}

namespace {

const char* unit_of(const KinematicChain& chain, int joint, bool velocity) {
  const bool prismatic = chain.joint_types()[joint] == "prismatic";
  if (velocity) return prismatic ? "m/s" : "rad/s";
  return prismatic ? "m" : "rad";
}

}  // namespace

Task::Task(const TaskConfig& config, std::string toml) : Task(build(config), std::move(toml)) {}

Task::Task(Parts&& parts, std::string toml)
    : config_(std::move(parts.config)),
      toml_(std::move(toml)),
      robot_(std::move(parts.robot)),
      chain_(std::move(parts.chain)),
      grid_(parts.grid),
      start_q_(std::move(parts.start_q)),
      end_q_(std::move(parts.end_q)),
      start_position_(parts.start_position),
      end_position_(parts.end_position),
      via_points_(std::move(parts.via_points)),
      demonstration_(std::move(parts.demonstration)),
      dmp_(std::move(parts.dmp)),
      cost_(std::move(parts.cost)) {
  if (config_.name.empty()) config_.name = "task";
}

Task Task::from_toml(const std::string& text, const std::string& base_dir,
                     const std::string& source) {
  return Task(parse_task_toml(text, base_dir, source), text);
}

Task Task::from_file(const std::string& path) {
  std::error_code error;
  require(!std::filesystem::is_directory(path, error), "cannot read the task file '", path,
          "': it is a directory");
  const std::string text = read_file(path);
  const std::filesystem::path p(path);
  const std::string folder = p.has_parent_path() ? p.parent_path().string() : ".";
  TaskConfig config = parse_task_toml(text, folder, path);
  if (config.name.empty()) {
    config.name = p.stem().string();
    require(is_valid_task_name(config.name), path, ": the task has no 'name', and its file's name ",
            "gives \"", config.name, "\", which is not a valid task name (expected ",
            kTaskNameRule, "); add a name = \"...\" line to the file");
  }
  return Task(config, text);
}

TaskReport Task::evaluate(const Trajectory& t) const { return evaluate(t, *cost_, chain_); }

TaskReport Task::evaluate(const Trajectory& t, const Cost& cost,
                          const KinematicChain& chain) const {
  const int steps = grid_.n_steps(), n = n_joints();
  require_shape(t.positions, steps, n, "trajectory positions (N x n)");
  require_shape(t.velocities, steps, n, "trajectory velocities (N x n)");
  require_shape(t.accelerations, steps, n, "trajectory accelerations (N x n)");
  require_shape(t.forcing, steps, n, "trajectory forcing (N x n)");
  require_finite(t.positions, "trajectory positions");
  require_finite(t.velocities, "trajectory velocities");
  require_finite(t.accelerations, "trajectory accelerations");
  require_finite(t.forcing, "trajectory forcing");

  TaskReport report;
  report.cost_breakdown = cost.breakdown(t);
  report.cost = report.cost_breakdown.total();
  // Finite input can still overflow the sums of squares (accelerations of 1e200): a report with
  // cost NaN or inf would look like a result.
  if (!std::isfinite(report.cost)) {
    const CostBreakdown& b = report.cost_breakdown;
    fail("the cost of this trajectory overflows a double (acceleration term ", b.acceleration,
         ", forcing ", b.forcing, ", via ", b.via, ", end ", b.end, ", limits ", b.limits,
         "; largest |trajectory accelerations| ", t.accelerations.cwiseAbs().maxCoeff(),
         ", |forcing| ", t.forcing.cwiseAbs().maxCoeff(), "): scale the trajectory down");
  }
  KinematicsSolver solver(chain);
  TipErrors errors = tip_errors(solver, t.positions);
  report.via_errors_mm = std::move(errors.via_mm);
  report.via_orientation_errors_deg = std::move(errors.via_orientation_deg);
  report.end_error_mm = errors.end_mm;
  report.within_tolerances = errors.within_tolerances;
  report.joint_limit_violations = find_limit_violations(chain, grid_, t.positions);
  report.velocity_limit_violations = find_velocity_violations(chain, grid_, t.velocities);
  return report;
}

TipErrors Task::tip_errors(const Trajectory& t) const {
  require_shape(t.positions, grid_.n_steps(), n_joints(), "trajectory positions (N x n)");
  KinematicsSolver solver(chain_);
  return tip_errors(solver, t.positions);
}

TipErrors Task::tip_errors(KinematicsSolver& solver, const RowMatrixXd& positions) const {
  const int steps = grid_.n_steps();
  require(solver.n_joints() == n_joints(), "the kinematics solver has ", solver.n_joints(),
          " joints, the task ", n_joints());
  require_shape(positions, steps, n_joints(), "joint positions (N x n)");
  require_finite(positions, "joint positions");
  constexpr double kDegreesPerRadian = 180.0 / 3.14159265358979323846;
  TipErrors errors;
  Eigen::Vector3d p;
  Eigen::Matrix3d r;
  bool within = true;
  for (const TaskViaPoint& via : via_points_) {
    solver.tip_pose(&positions(via.step, 0), p, &r);
    errors.via_mm.push_back(1000.0 * (p - via.target_position).norm());
    within = within && errors.via_mm.back() <= config_.tolerances.via_mm;
    double angle = std::numeric_limits<double>::quiet_NaN();
    if (via.rotation) {
      // The angle of R_v^T R from its trace, clamped against rounding just outside [-1, 1].
      const double c = std::clamp((via.rotation->cwiseProduct(r).sum() - 1.0) / 2.0, -1.0, 1.0);
      angle = std::acos(c) * kDegreesPerRadian;
      within = within && angle <= config_.tolerances.orientation_deg;
    }
    errors.via_orientation_deg.push_back(angle);
  }
  solver.tip_pose(&positions(steps - 1, 0), p);
  errors.end_mm = 1000.0 * (p - end_position_).norm();
  errors.within_tolerances = within && errors.end_mm <= config_.tolerances.end_mm;
  return errors;
}

TipErrors Task::tip_errors(const Eigen::MatrixXd& weights) const {
  return tip_errors(dmp_.rollout(weights, grid_));
}

RowMatrixXd Task::end_effector_path(const RowMatrixXd& positions) const {
  require(positions.cols() == n_joints(), "joint positions must have ", n_joints(),
          " columns, one per joint (", join_names(joint_names()), "), got ", positions.cols());
  require_finite(positions, "joint positions");
  KinematicsSolver solver(chain_);
  return solver.positions(positions);
}

RowMatrixXd Task::end_effector_path(const Trajectory& trajectory) const {
  return end_effector_path(trajectory.positions);
}

namespace {

// Scans each joint for stretches of consecutive steps where `beyond(j, value)` names a broken
// limit; one record per stretch, at its worst step.
template <typename Beyond>
std::vector<LimitViolation> find_stretches(const KinematicChain& chain, const TimeGrid& grid,
                                           const RowMatrixXd& values, bool velocity,
                                           Beyond&& beyond) {
  std::vector<LimitViolation> out;
  for (int j = 0; j < chain.n_joints(); ++j) {
    std::optional<LimitViolation> open;
    for (int n = 0; n <= values.rows(); ++n) {
      std::string kind;
      double limit = 0.0;
      const bool broken = n < values.rows() && beyond(j, values(n, j), kind, limit);
      if (open && (!broken || kind != open->kind)) {
        out.push_back(*open);
        open.reset();
      }
      if (!broken) continue;
      const double value = values(n, j), excess = std::abs(value - limit);
      if (!open) {
        open = LimitViolation{chain.joint_names()[j],
                              j,
                              kind,
                              unit_of(chain, j, velocity),
                              grid.time(n),
                              grid.time(n),
                              grid.time(n),
                              value,
                              limit,
                              excess};
      }
      open->end_time = grid.time(n);
      if (excess > open->excess) {
        open->time = grid.time(n);
        open->value = value;
        open->limit = limit;
        open->excess = excess;
      }
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const LimitViolation& a, const LimitViolation& b) {
    return a.start_time < b.start_time;
  });
  return out;
}

}  // namespace

std::vector<LimitViolation> find_limit_violations(const KinematicChain& chain, const TimeGrid& grid,
                                                  const RowMatrixXd& positions) {
  require_shape(positions, grid.n_steps(), chain.n_joints(), "joint positions (N x n)");
  return find_stretches(chain, grid, positions, false,
                        [&](int j, double q, std::string& kind, double& limit) {
                          if (q < chain.lower_limits()[j]) {
                            kind = "lower";
                            limit = chain.lower_limits()[j];
                            return true;
                          }
                          if (q > chain.upper_limits()[j]) {
                            kind = "upper";
                            limit = chain.upper_limits()[j];
                            return true;
                          }
                          return false;
                        });
}

std::vector<LimitViolation> find_velocity_violations(const KinematicChain& chain,
                                                     const TimeGrid& grid,
                                                     const RowMatrixXd& velocities) {
  require_shape(velocities, grid.n_steps(), chain.n_joints(), "joint velocities (N x n)");
  return find_stretches(chain, grid, velocities, true,
                        [&](int j, double v, std::string& kind, double& limit) {
                          const double vmax = chain.velocity_limits()[j];
                          if (std::abs(v) <= vmax) return false;
                          kind = "velocity";
                          limit = v > 0 ? vmax : -vmax;
                          return true;
                        });
}

}  // namespace pi2kcca
