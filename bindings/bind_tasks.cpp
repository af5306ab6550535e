#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>

#include "numpy.hpp"
#include "pi2kcca/tasks/actual_robot.hpp"
#include "pi2kcca/tasks/success.hpp"
#include "pi2kcca/tasks/task.hpp"

namespace pi2kcca::bindings {

namespace {

// A pi2kcca.Trajectory as it is; anything else is read by attribute (or key, for a dict):
// positions, velocities, accelerations and forcing, each (N, n). So a trajectory computed in
// numpy can be evaluated without a constructor for Trajectory.
Trajectory to_trajectory(const py::handle& obj, const Task& task) {
  if (py::isinstance<Trajectory>(obj)) return obj.cast<Trajectory>();
  const bool mapping = py::isinstance<py::dict>(obj);
  const auto field = [&](const char* name) -> py::object {
    const bool present = mapping ? obj.cast<py::dict>().contains(name) : py::hasattr(obj, name);
    if (!present)
      fail("trajectory must be a pi2kcca.Trajectory or have ", mapping ? "the key '" : "'", name,
           "' (", task.grid().n_steps(), ", ", task.n_joints(), ")",
           mapping ? "" : " as an attribute");
    return mapping ? py::object(obj.cast<py::dict>()[name]) : obj.attr(name);
  };
  const int steps = task.grid().n_steps(), n = task.n_joints();
  Trajectory t;
  t.positions = to_matrix(field("positions"), "trajectory positions", steps, n);
  t.velocities = to_matrix(field("velocities"), "trajectory velocities", steps, n);
  t.accelerations = to_matrix(field("accelerations"), "trajectory accelerations", steps, n);
  t.forcing = to_matrix(field("forcing"), "trajectory forcing", steps, n);
  t.times = Eigen::VectorXd::LinSpaced(steps, 0.0, task.grid().duration());
  return t;
}

// A movement argument: weights (D, M) as an array, or a trajectory as evaluate() takes it.
bool is_trajectory(const py::object& movement) {
  return py::isinstance<Trajectory>(movement) || py::hasattr(movement, "positions") ||
         py::isinstance<py::dict>(movement);
}

// call(movement) of an ActualRobot on weights (D, M) of the task's DMP or on a trajectory, the
// argument converted first and the call made without the GIL.
template <typename Call>
auto on_movement(const ActualRobot& robot, const py::object& movement, Call call) {
  const Task& t = robot.task();
  if (!is_trajectory(movement)) {
    const Eigen::MatrixXd w = to_matrix(movement, "weights", t.dmp().n_dofs(), t.dmp().n_basis());
    py::gil_scoped_release release;
    return call(w);
  }
  const Trajectory trajectory = to_trajectory(movement, t);
  py::gil_scoped_release release;
  return call(trajectory);
}

py::object optional_position(const std::optional<Eigen::Vector3d>& p) {
  if (!p) return py::none();
  return to_numpy(*p);
}

}  // namespace

void bind_tasks(py::module_& m) {
  // Task is registered before the functions that take or return it, so that their signatures
  // (and the type stubs made from them) name it rather than the C++ type pi2kcca::Task.
  py::class_<Task> task(m, "Task",
                        "A via-point task (the paper's Section 5): robot and chain, start, end "
                        "and via points (Cartesian points already through IK), the demonstration "
                        "and its DMP, the cost of Eq. (17), and the learning protocol's "
                        "defaults. Constant.");
  m.def("task_names", &task_names, "Names of the preset tasks (the paper's three), sorted.");
  m.def("preset_toml", &preset_toml, py::arg("name"),
        "The TOML text of a preset task, ready to copy and edit (embedded in the library at "
        "build time; the same as the package's data/tasks/NAME.toml).");
  m.def(
      "load_task",
      [](const std::filesystem::path& name_or_path) { return load_task(name_or_path.string()); },
      py::arg("name_or_path"), py::call_guard<py::gil_scoped_release>(),
      "A preset task by name (see task_names()), or a task file (.toml) by path; relative paths "
      "inside a file are resolved against its folder. ValueError naming the file, the key and "
      "the problem for a bad file.");

  py::class_<TaskViaPoint>(m, "TaskViaPoint", "A via point of a Task.")
      .def_readonly("time", &TaskViaPoint::time, "When the movement should pass it, s.")
      .def_readonly("step", &TaskViaPoint::step, "The grid step of time.")
      .def_property_readonly(
          "q", [](const TaskViaPoint& v) { return to_numpy(v.q); },
          "The joint-space via point y_v of Eq. (17) (n,): as given, or the IK solution.")
      .def_property_readonly(
          "position", [](const TaskViaPoint& v) { return optional_position(v.position); },
          "The Cartesian point as given (3,), m in the base frame; None if given in joint "
          "space.")
      .def_property_readonly(
          "target_position", [](const TaskViaPoint& v) { return to_numpy(v.target_position); },
          "Where the tip should be (3,), m: position, or the FK of q for a joint-space point.")
      .def_property_readonly(
          "rotation",
          [](const TaskViaPoint& v) -> py::object {
            if (!v.rotation) return py::none();
            return to_numpy(RowMatrixXd(*v.rotation));
          },
          "The tool's orientation there (3, 3), or None (position only).")
      .def("__repr__", [](const TaskViaPoint& v) {
        return "TaskViaPoint(time=" + std::string(py::repr(py::float_(v.time))) +
               (v.position ? ", Cartesian" : ", joint space") + ")";
      });

  py::class_<LimitViolation>(m, "LimitViolation",
                             "A stretch of steps where one joint is beyond one of its limits.")
      .def_readonly("joint", &LimitViolation::joint)
      .def_readonly("joint_index", &LimitViolation::joint_index)
      .def_readonly("kind", &LimitViolation::kind, "'lower', 'upper' or 'velocity'.")
      .def_readonly("unit", &LimitViolation::unit, "'rad', 'm', 'rad/s' or 'm/s'.")
      .def_readonly("start_time", &LimitViolation::start_time, "First time of the stretch, s.")
      .def_readonly("end_time", &LimitViolation::end_time, "Last time of the stretch, s.")
      .def_readonly("time", &LimitViolation::time, "Time of the worst step, s.")
      .def_readonly("value", &LimitViolation::value,
                    "Position or velocity at the worst step (signed).")
      .def_readonly("limit", &LimitViolation::limit, "The limit broken (signed like value).")
      .def_readonly("excess", &LimitViolation::excess, "How far beyond the limit (> 0).")
      .def("describe", &LimitViolation::describe, "One readable line.")
      .def("__str__", &LimitViolation::describe)
      .def("__repr__",
           [](const LimitViolation& v) { return "LimitViolation('" + v.describe() + "')"; });

  py::class_<Tolerances>(m, "Tolerances",
                         "When a movement counts as a success: the tool within via_mm of every "
                         "via point, end_mm of the end point, orientation_deg of every via "
                         "orientation.")
      .def_readonly("via_mm", &Tolerances::via_mm)
      .def_readonly("end_mm", &Tolerances::end_mm)
      .def_readonly("orientation_deg", &Tolerances::orientation_deg)
      .def("__repr__", [](const Tolerances& t) {
        return "Tolerances(via_mm=" + std::string(py::repr(py::float_(t.via_mm))) +
               ", end_mm=" + std::string(py::repr(py::float_(t.end_mm))) +
               ", orientation_deg=" + std::string(py::repr(py::float_(t.orientation_deg))) + ")";
      });

  py::class_<TipErrors>(m, "TipErrors", "How far the tool is from the task's points.")
      .def_readonly("via_mm", &TipErrors::via_mm, "Distance from each via point at its time, mm.")
      .def_readonly("via_orientation_deg", &TipErrors::via_orientation_deg,
                    "Orientation error at each via point, degrees (NaN: none given).")
      .def_readonly("end_mm", &TipErrors::end_mm, "Distance from the end point at the end, mm.")
      .def_readonly("within_tolerances", &TipErrors::within_tolerances)
      .def("__repr__", [](const TipErrors& e) {
        return "TipErrors(via_mm=" + std::string(py::repr(py::cast(e.via_mm))) +
               ", end_mm=" + std::string(py::repr(py::float_(e.end_mm))) +
               ", within_tolerances=" + (e.within_tolerances ? "True" : "False") + ")";
      });

  py::class_<SuccessTracker>(
      m, "SuccessTracker",
      "Success over a run: observe(iteration, weights) after every update records whether the "
      "noise-free mean meets the task's tolerances, and the first iteration and roll-outs "
      "(n_rollouts per iteration) at which it did. One tracker per run and thread.")
      .def(py::init<const Task&, int>(), py::arg("task"), py::arg("n_rollouts"),
           py::keep_alive<1, 2>())
      .def(
          "observe",
          [](SuccessTracker& s, int iteration, const py::object& weights) {
            const Eigen::MatrixXd w = to_matrix(weights, "weights");
            return s.observe(iteration, w);
          },
          py::arg("iteration"), py::arg("weights"),
          "The mean weights (D, M) after `iteration` updates; returns their TipErrors.")
      .def_property_readonly("first_iteration", &SuccessTracker::first_iteration,
                             "The first observed iteration that met the tolerances, or None.")
      .def_property_readonly("rollouts_to_success", &SuccessTracker::rollouts_to_success,
                             "n_rollouts times first_iteration, or None.")
      .def_property_readonly("at_end", &SuccessTracker::at_end,
                             "Whether the last observed mean meets the tolerances.")
      .def_property_readonly("last_errors", &SuccessTracker::last_errors)
      .def_property_readonly("max_via_error_curve_mm", &SuccessTracker::max_via_error_curve_mm,
                             "Per observed iteration, the largest via error, mm.")
      .def_property_readonly("end_error_curve_mm", &SuccessTracker::end_error_curve_mm,
                             "Per observed iteration, the end error, mm.");

  py::class_<TaskReport>(m, "TaskReport", "What a trajectory achieves on a Task.")
      .def_readonly("cost", &TaskReport::cost, "J of Eq. (17).")
      .def_property_readonly(
          "cost_breakdown", [](const TaskReport& r) { return to_dict(r.cost_breakdown); },
          "The parts of Eq. (17): acceleration, forcing, via, end and total.")
      .def_readonly("via_errors_mm", &TaskReport::via_errors_mm,
                    "Cartesian distance of the tip from each via point at its time, mm.")
      .def_readonly("end_error_mm", &TaskReport::end_error_mm,
                    "Cartesian distance of the tip at the last step from the end point, mm.")
      .def_readonly("via_orientation_errors_deg", &TaskReport::via_orientation_errors_deg,
                    "Orientation error at each via point, degrees; NaN where none is given.")
      .def_readonly("within_tolerances", &TaskReport::within_tolerances,
                    "Whether every error above is within the task's tolerances.")
      .def_readonly("joint_limit_violations", &TaskReport::joint_limit_violations,
                    "LimitViolation records of the position limits; [] if none.")
      .def_readonly("velocity_limit_violations", &TaskReport::velocity_limit_violations,
                    "LimitViolation records of the velocity limits; [] if none.")
      .def(
          "to_json",
          [](const TaskReport& r, std::optional<int> indent) {
            return r.to_json(indent.value_or(-1));
          },
          py::arg("indent") = py::none(), "The report as JSON text (indent None: one line).")
      .def(
          "to_dict",
          [](const TaskReport& r) {
            return py::module_::import("json").attr("loads")(r.to_json());
          },
          "The report as plain Python values (dicts, lists, floats), ready for json.dump.")
      .def("summary", &TaskReport::summary, "A few readable lines.")
      .def("__str__", &TaskReport::summary)
      .def("__repr__", [](const TaskReport& r) {
        return "TaskReport(cost=" + std::string(py::repr(py::float_(r.cost))) +
               ", end_error_mm=" + std::string(py::repr(py::float_(r.end_error_mm))) + ")";
      });

  py::class_<ToolPositions>(m, "ToolPositions",
                            "Where the actual robot's tool was, m in the task's base frame.")
      .def_property_readonly(
          "via", [](const ToolPositions& p) { return to_numpy(p.via); },
          "(V, 3): at each via point's time.")
      .def_property_readonly(
          "end", [](const ToolPositions& p) { return to_numpy(p.end); }, "(3,): at the end.");

  py::class_<ActualRobot>(
      m, "ActualRobot",
      "The robot that executes a task's roll-outs when it differs from the planning model "
      "(the task file's [robot.actual]), for one run: Task.actual_robot(seed). Its cost is the "
      "task's (the same weights and targets) on the actual robot's forward kinematics: "
      "Optimizer(task.dmp, robot.cost, ...) performs its roll-outs on the robot. Constant.")
      .def(py::init<const Task&, std::uint64_t>(), py::arg("task"), py::arg("seed"))
      .def_property_readonly("seed", &ActualRobot::seed,
                             "The seed the errors were drawn from (the file's or the run's).")
      .def_property_readonly("errors", &ActualRobot::errors, "Its CalibrationErrors.")
      .def_property_readonly("chain", &ActualRobot::chain,
                             "The perturbed KinematicChain (the task's joints and limits).")
      .def_property_readonly("cost", &ActualRobot::cost,
                             "The task's TaskSpaceCost on the actual robot's kinematics.")
      .def_property_readonly("task", &ActualRobot::task, "The task it executes.")
      .def(
          "evaluate",
          [](const ActualRobot& r, const py::object& trajectory) {
            const Trajectory movement = to_trajectory(trajectory, r.task());
            py::gil_scoped_release release;
            return r.evaluate(movement);
          },
          py::arg("trajectory"),
          "Task.evaluate on the actual robot: the TaskReport of a trajectory (N, n) with the "
          "cost and the tool's errors measured on it.")
      .def(
          "tip_errors",
          [](const ActualRobot& r, const py::object& movement) {
            return on_movement(r, movement, [&](const auto& m) { return r.tip_errors(m); });
          },
          py::arg("movement"),
          "TipErrors on the actual robot of the task's DMP with weights (D, M), or of a "
          "trajectory on the task's grid.")
      .def(
          "measure",
          [](const ActualRobot& r, const py::object& movement) {
            return on_movement(r, movement, [&](const auto& m) { return r.measure(m); });
          },
          py::arg("movement"),
          "ToolPositions: the actual tool at the via times (V, 3) and the end (3,), m, for "
          "weights (D, M) or a trajectory.")
      .def(
          "end_effector_path",
          [](const ActualRobot& r, const py::object& trajectory) {
            const py::object positions =
                py::hasattr(trajectory, "positions") ? trajectory.attr("positions") : trajectory;
            const RowMatrixXd q = to_matrix(positions, "joint positions", -1, r.task().n_joints());
            RowMatrixXd path;
            {
              py::gil_scoped_release release;
              path = r.end_effector_path(q);
            }
            return to_numpy(path);
          },
          py::arg("trajectory"),
          "The actual tool's positions (N, 3), m, along a Trajectory or joint positions (N, n).")
      .def("__repr__", [](const ActualRobot& r) {
        return "ActualRobot(task='" + r.task().name() + "', seed=" + std::to_string(r.seed()) +
               ")";
      });

  task
      // Building a task (IK of its points, the DMP fit) takes up to ~0.1 s: without the GIL.
      .def_static("from_toml", &Task::from_toml, py::arg("text"), py::arg("base_dir") = ".",
                  py::arg("source") = "task TOML", py::call_guard<py::gil_scoped_release>(),
                  "A task from the text of a task file; relative paths in it are resolved "
                  "against base_dir; source names the text in error messages.")
      .def_static(
          "from_file",
          [](const std::filesystem::path& path) { return Task::from_file(path.string()); },
          py::arg("path"), py::call_guard<py::gil_scoped_release>(),
          "A task file; relative paths in it are resolved against its folder.")
      .def_property_readonly("name", &Task::name)
      .def_property_readonly("description", &Task::description, "One line.")
      .def_property_readonly(
          "source", [](const Task& t) { return t.config().source; },
          "Where the task came from: a path, or \"preset 'NAME'\".")
      .def_property_readonly("toml", &Task::toml, "The source text of the task file.")
      .def_property_readonly("robot", &Task::robot)
      .def_property_readonly("chain", &Task::chain)
      .def_property_readonly("joint_names", &Task::joint_names, "(n) base to tip.")
      .def_property_readonly("n_joints", &Task::n_joints)
      .def_property_readonly("grid", [](const Task& t) { return t.grid(); })
      .def_property_readonly(
          "demonstration", [](const Task& t) { return t.demonstration(); },
          "The demonstration on the task's grid (N, n).")
      .def_property_readonly(
          "dmp", [](const Task& t) { return t.dmp(); },
          "A copy of the DMP fitted to the demonstration, from start_q to end_q.")
      .def_property_readonly("cost", &Task::cost,
                             "The cost it learns with: a ViaPointCost (Eq. (17), joint space) or "
                             "a TaskSpaceCost, as the file's [cost] space says.")
      .def_property_readonly(
          "cost_space", [](const Task& t) { return cost_space_name(t.cost_space()); },
          "'joint' (Eq. (17) on joint-space via points) or 'task' (via and end points for the "
          "tool).")
      .def_property_readonly("tolerances", [](const Task& t) { return t.tolerances(); },
                             "When a movement counts as a success (a copy).")
      .def_property_readonly(
          "start_q", [](const Task& t) { return to_numpy(t.start_q()); }, "(n,)")
      .def_property_readonly(
          "end_q", [](const Task& t) { return to_numpy(t.end_q()); }, "(n,)")
      .def_property_readonly(
          "start_position", [](const Task& t) { return to_numpy(t.start_position()); },
          "The tip at the start (3,), m.")
      .def_property_readonly(
          "end_position", [](const Task& t) { return to_numpy(t.end_position()); },
          "The end point (3,), m: as given, or the FK of end_q.")
      .def_property_readonly("via_points", &Task::via_points, "TaskViaPoint list, in time order.")
      .def_property_readonly("iterations", &Task::iterations)
      .def_property_readonly("repeats", &Task::repeats)
      .def_property_readonly("exploration", &Task::exploration,
                             "lambda_init, this task's default (OptimizerConfig.exploration).")
      .def_property_readonly(
          "warm_start", [](const Task& t) { return warm_start_name(t.warm_start()); },
          "Where learning starts: 'demonstration' (default), 'model' or 'kinematic' (the "
          "file's [learning] warm_start).")
      .def_property_readonly("has_actual_robot", &Task::has_actual_robot,
                             "True if the file has a [robot.actual]: a robot beside the model.")
      .def("actual_robot", &Task::actual_robot, py::arg("seed"),
           py::call_guard<py::gil_scoped_release>(),
           "The ActualRobot of a run with this seed (the file's seed, if given, wins); "
           "ValueError if the task has none.")
      .def(
          "evaluate",
          [](const Task& t, const py::object& trajectory) {
            const Trajectory movement = to_trajectory(trajectory, t);
            return t.evaluate(movement);
          },
          py::arg("trajectory"),
          "The TaskReport of a trajectory on the task's grid: a Trajectory (e.g. "
          "task.dmp.rollout(task.grid)) or any object or dict with positions, velocities, "
          "accelerations and forcing (N, n).")
      .def(
          "tip_errors",
          [](const Task& t, const py::object& movement) {
            // Weights (D, M) as an array, or a trajectory like evaluate()'s.
            if (!is_trajectory(movement)) {
              const Eigen::MatrixXd w =
                  to_matrix(movement, "weights", t.dmp().n_dofs(), t.dmp().n_basis());
              py::gil_scoped_release release;
              return t.tip_errors(w);
            }
            const Trajectory trajectory = to_trajectory(movement, t);
            py::gil_scoped_release release;
            return t.tip_errors(trajectory);
          },
          py::arg("movement"),
          "TipErrors of the movement of the task's DMP with weights (D, M), or of a trajectory "
          "on the task's grid (as evaluate() takes).")
      .def(
          "end_effector_path",
          [](const Task& t, const py::object& trajectory) {
            // A Task cannot change from Python: its FK runs without the GIL, on copied input,
            // with a KinematicsSolver (and so a KDL chain) of its own per call.
            RowMatrixXd path;
            if (py::isinstance<Trajectory>(trajectory)) {
              const Trajectory copy = trajectory.cast<Trajectory>();
              py::gil_scoped_release release;
              path = t.end_effector_path(copy);
            } else {
              const py::object positions =
                  py::hasattr(trajectory, "positions") ? trajectory.attr("positions") : trajectory;
              const RowMatrixXd q = to_matrix(positions, "joint positions", -1, t.n_joints());
              py::gil_scoped_release release;
              path = t.end_effector_path(q);
            }
            return to_numpy(path);
          },
          py::arg("trajectory"),
          "The tip's positions (N, 3), m, along a Trajectory or joint positions (N, n).")
      .def(py::pickle(
          // A task travels as its file's text (for worker processes): rebuilt on arrival, it is
          // the same task, since building one is deterministic.
          [](const Task& t) {
            require(!t.toml().empty(), "task '", t.name(),
                    "' was not built from a task file and cannot be pickled");
            return py::make_tuple(t.toml(), t.config().base_dir, t.config().source, t.name());
          },
          [](const py::tuple& state) {
            const auto text = state[0].cast<std::string>(), base_dir = state[1].cast<std::string>(),
                       source = state[2].cast<std::string>(), name = state[3].cast<std::string>();
            py::gil_scoped_release release;
            TaskConfig config = parse_task_toml(text, base_dir, source);
            config.name = name;
            return Task(config, text);
          }))
      .def("__repr__", [](const Task& t) {
        return "Task(name='" + t.name() + "', robot='" + t.robot().name() + "', cost_space='" +
               cost_space_name(t.cost_space()) +
               "', n_joints=" + std::to_string(t.n_joints()) +
               ", via_points=" + std::to_string(t.via_points().size()) + ")";
      });
}

}  // namespace pi2kcca::bindings
