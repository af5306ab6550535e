#include <pybind11/stl.h>

#include <sstream>

#include "locking.hpp"
#include "numpy.hpp"
#include "pi2kcca/cost/task_space_cost.hpp"
#include "pi2kcca/cost/via_point_cost.hpp"

namespace pi2kcca::bindings {

namespace {

// The time of a (time, position) item: pybind11's own cast error names neither the via point nor
// what it takes.
double via_time(const py::handle& value, const std::string& name) {
  if (!py::isinstance<py::str>(value) && !py::isinstance<py::bytes>(value)) {
    try {
      return value.cast<double>();
    } catch (const py::cast_error&) {  // None, a list: the message below
    }
  }
  throw py::type_error(name + " must be a (time, position) pair with a number as time, got " +
                       std::string(py::repr(value)) + " (" +
                       std::string(py::str(py::type::of(value).attr("__name__"))) +
                       ") as time");
}

std::vector<ViaPoint> to_via_points(const py::iterable& points, py::ssize_t dofs) {
  std::vector<ViaPoint> out;
  size_t index = 0;
  for (const py::handle& item : points) {
    ++index;
    const std::string name = "via point " + std::to_string(index);
    if (py::isinstance<ViaPoint>(item)) {
      out.push_back(item.cast<ViaPoint>());
      continue;
    }
    const py::sequence pair = py::reinterpret_borrow<py::sequence>(item);
    if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item) ||
        py::len(pair) != 2)
      fail(name, " must be a (time, position) pair or a ViaPoint, got ",
           std::string(py::repr(item)).substr(0, 80));
    out.push_back({via_time(pair[0], name), to_vector(pair[1], name + " position", dofs)});
  }
  return out;
}

// (time, position (3,)) or (time, position (3,), rotation (3, 3)) items, or TaskSpaceViaPoints.
std::vector<TaskSpaceViaPoint> to_tool_via_points(const py::iterable& points) {
  std::vector<TaskSpaceViaPoint> out;
  size_t index = 0;
  for (const py::handle& item : points) {
    ++index;
    const std::string name = "via point " + std::to_string(index);
    if (py::isinstance<TaskSpaceViaPoint>(item)) {
      out.push_back(item.cast<TaskSpaceViaPoint>());
      continue;
    }
    if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item))
      fail(name, " must be a (time, position) or (time, position, rotation) tuple or a "
                 "TaskSpaceViaPoint");
    const py::sequence tuple = py::reinterpret_borrow<py::sequence>(item);
    if (py::len(tuple) != 2 && py::len(tuple) != 3)
      fail(name, " must be a (time, position) or (time, position, rotation) tuple, got ",
           py::len(tuple), " entries");
    TaskSpaceViaPoint via;
    via.time = via_time(tuple[0], name);
    via.position = to_vector(tuple[1], name + " position", 3);
    if (py::len(tuple) == 3 && !tuple[2].is_none())
      via.rotation = to_matrix(tuple[2], name + " rotation", 3, 3);
    out.push_back(via);
  }
  return out;
}

}  // namespace

py::dict to_dict(const CostBreakdown& b) {
  py::dict out;
  out["acceleration"] = b.acceleration;
  out["forcing"] = b.forcing;
  out["via"] = b.via;
  out["end"] = b.end;
  out["limits"] = b.limits;
  out["total"] = b.total();
  return out;
}

void bind_cost(py::module_& m) {
  py::class_<CostWeights>(m, "CostWeights", "The weights of Eq. (17); defaults are the paper's.")
      .def(py::init([](double acceleration, double forcing, double via, double end) {
             return CostWeights{acceleration, forcing, via, end};
           }),
           py::kw_only(), py::arg("acceleration") = 1e7, py::arg("forcing") = 1.0,
           py::arg("via") = 1e11, py::arg("end") = 1e3)
      .def_readwrite("acceleration", &CostWeights::acceleration)
      .def_readwrite("forcing", &CostWeights::forcing)
      .def_readwrite("via", &CostWeights::via)
      .def_readwrite("end", &CostWeights::end)
      // (Also what the type stubs show as the default of ViaPointCost's weights.)
      .def("__repr__", [](const CostWeights& w) {
        std::ostringstream out;
        out << "CostWeights(acceleration=" << w.acceleration << ", forcing=" << w.forcing
            << ", via=" << w.via << ", end=" << w.end << ")";
        return out.str();
      });

  py::class_<ViaPoint>(m, "ViaPoint", "A joint-space via point: position (D,) at time (s).")
      .def(py::init([](double time, const py::object& position) {
             return ViaPoint{time, to_vector(position, "position")};
           }),
           py::arg("time"), py::arg("position"))
      .def_readonly("time", &ViaPoint::time)
      .def_property_readonly("position", [](const ViaPoint& v) { return to_numpy(v.position); });

  // The methods every cost has are bound once, on the base class: they are virtual in C++.
  py::class_<Cost>(m, "Cost",
                   "A per-step cost of roll-outs: ViaPointCost (Eq. (17), joint space) or "
                   "TaskSpaceCost (via and end points for the tool).")
      .def_property_readonly("n_dofs", &Cost::n_dofs)
      .def_property_readonly("n_steps", &Cost::n_steps)
      .def_property_readonly("grid", &Cost::grid)
      .def(
          "evaluate",
          [](const Cost& c, const Trajectory& t) { return to_numpy(c.evaluate(t)); },
          py::arg("trajectory"), "Per-step costs of one trajectory (N,).")
      .def(
          "evaluate_batch",
          [](const Cost& c, Shared<DmpRollout>& r) {
            RowMatrixXd costs(r.batch_size(), c.n_steps());
            locked(r, [&](const DmpRollout& rollouts) { c.evaluate(rollouts, costs); });
            return to_numpy(costs);
          },
          py::arg("rollouts"), "Per-step costs of every roll-out of a batch (K, N).")
      .def_property_readonly(
          "supports_per_joint", &Cost::supports_per_joint,
          "Whether the cost is a sum of per-joint terms that it reports per step "
          "(evaluate_per_joint; what the optimiser's credit 'per_joint' needs).")
      .def(
          "evaluate_per_joint",
          [](const Cost& c, const Trajectory& t) { return to_numpy(c.evaluate_per_joint(t)); },
          py::arg("trajectory"),
          "Per-joint per-step costs of one trajectory (D, N); summed over the joints they are "
          "evaluate()'s, to rounding. ValueError unless supports_per_joint.")
      .def(
          "evaluate_batch_per_joint",
          [](const Cost& c, Shared<DmpRollout>& r) {
            const py::ssize_t K = r.batch_size(), D = c.n_dofs(), N = c.n_steps();
            RowMatrixXd costs(K, D * N);
            locked(r, [&](const DmpRollout& rollouts) { c.evaluate_per_joint(rollouts, costs); });
            py::array_t<double> out({K, D, N});  // row k of K x (D N) is (D, N) in C order
            std::copy(costs.data(), costs.data() + costs.size(), out.mutable_data());
            return out;
          },
          py::arg("rollouts"),
          "Per-joint per-step costs of every roll-out of a batch (K, D, N): what "
          "Optimizer.tell() takes with credit 'per_joint'. ValueError unless "
          "supports_per_joint.")
      .def(
          "total", [](const Cost& c, const Trajectory& t) { return c.evaluate(t).sum(); },
          py::arg("trajectory"), "J, the cost of one trajectory.")
      .def(
          "breakdown", [](const Cost& c, const Trajectory& t) { return to_dict(c.breakdown(t)); },
          py::arg("trajectory"),
          "The cost's parts, summed over time and joints: acceleration, forcing, via, end, "
          "limits and total.");

  py::class_<ViaPointCost, Cost>(m, "ViaPointCost",
                                 "The cost of Eq. (17) on a time grid: immediate acceleration and "
                                 "forcing costs, via-point costs, terminal velocity and goal "
                                 "costs, all in joint space.")
      .def(py::init([](const TimeGrid& grid, const py::object& goal, const py::iterable& via,
                       const CostWeights& weights) {
             const Eigen::VectorXd g = to_vector(goal, "goal");
             return ViaPointCost(grid, g, to_via_points(via, g.size()), weights);
           }),
           py::arg("grid"), py::arg("goal"), py::arg("via_points") = py::list(),
           py::arg("weights") = CostWeights{},
           "goal: y_g (D,); via_points: (time, position (D,)) pairs or ViaPoint objects.")
      .def_property_readonly("goal", [](const ViaPointCost& c) { return to_numpy(c.goal()); })
      .def_property_readonly("via_points", &ViaPointCost::via_points)
      .def_property_readonly("via_steps", &ViaPointCost::via_steps)
      // A copy: a view would let Python change the weights inside a Task, which is constant
      // and may be shared by threads.
      .def_property_readonly("weights", [](const ViaPointCost& c) { return c.weights(); });

  py::class_<TaskSpaceWeights>(m, "TaskSpaceWeights",
                               "The weights of the task-space cost, SI units (docs/tasks.md).")
      .def(py::init([](double acceleration, double forcing, double via, double orientation,
                       double end, double end_velocity, double joint_limits,
                       double velocity_limits) {
             return TaskSpaceWeights{acceleration, forcing,      via,          orientation,
                                     end,          end_velocity, joint_limits, velocity_limits};
           }),
           py::kw_only(), py::arg("acceleration") = TaskSpaceWeights{}.acceleration,
           py::arg("forcing") = TaskSpaceWeights{}.forcing,
           py::arg("via") = TaskSpaceWeights{}.via,
           py::arg("orientation") = TaskSpaceWeights{}.orientation,
           py::arg("end") = TaskSpaceWeights{}.end,
           py::arg("end_velocity") = TaskSpaceWeights{}.end_velocity,
           py::arg("joint_limits") = TaskSpaceWeights{}.joint_limits,
           py::arg("velocity_limits") = TaskSpaceWeights{}.velocity_limits)
      .def_readwrite("acceleration", &TaskSpaceWeights::acceleration, "on ydd^2, as Eq. (17)")
      .def_readwrite("forcing", &TaskSpaceWeights::forcing, "on a_f^2, as Eq. (17)")
      .def_readwrite("via", &TaskSpaceWeights::via, "per m^2 of via-point distance")
      .def_readwrite("orientation", &TaskSpaceWeights::orientation,
                     "per rad^2 (small angles) of via orientation error")
      .def_readwrite("end", &TaskSpaceWeights::end, "per m^2 of end-point distance")
      .def_readwrite("end_velocity", &TaskSpaceWeights::end_velocity,
                     "per (rad/s)^2 of final joint velocity")
      .def_readwrite("joint_limits", &TaskSpaceWeights::joint_limits,
                     "per rad^2 beyond a position limit, every step (0: off)")
      .def_readwrite("velocity_limits", &TaskSpaceWeights::velocity_limits,
                     "per (rad/s)^2 beyond a velocity limit, every step (0: off)")
      .def("__repr__", [](const TaskSpaceWeights& w) {
        std::ostringstream out;
        out << "TaskSpaceWeights(acceleration=" << w.acceleration << ", forcing=" << w.forcing
            << ", via=" << w.via << ", orientation=" << w.orientation << ", end=" << w.end
            << ", end_velocity=" << w.end_velocity << ", joint_limits=" << w.joint_limits
            << ", velocity_limits=" << w.velocity_limits << ")";
        return out.str();
      });

  py::class_<TaskSpaceViaPoint>(m, "TaskSpaceViaPoint",
                                "A via point for the tool: position (3,) m at time (s), and "
                                "optionally rotation (3, 3).")
      .def(py::init([](double time, const py::object& position, const py::object& rotation) {
             TaskSpaceViaPoint via{time, to_vector(position, "position", 3), std::nullopt};
             if (!rotation.is_none()) via.rotation = to_matrix(rotation, "rotation", 3, 3);
             return via;
           }),
           py::arg("time"), py::arg("position"), py::arg("rotation") = py::none())
      .def_readonly("time", &TaskSpaceViaPoint::time)
      .def_property_readonly("position",
                             [](const TaskSpaceViaPoint& v) { return to_numpy(v.position); })
      .def_property_readonly("rotation", [](const TaskSpaceViaPoint& v) -> py::object {
        if (!v.rotation) return py::none();
        return to_numpy(RowMatrixXd(*v.rotation));
      });

  py::class_<TaskSpaceCost, Cost>(
      m, "TaskSpaceCost",
      "The task-space cost: Eq. (17)'s acceleration and forcing terms, with the via and end "
      "terms on the tool's position (and optional orientation) by forward kinematics of the "
      "chain, and optional joint-position and velocity limit penalties.")
      .def(py::init([](const KinematicChain& chain, const TimeGrid& grid,
                       const py::object& end_position, const py::iterable& via,
                       const TaskSpaceWeights& weights) {
             return TaskSpaceCost(chain, grid, to_vector(end_position, "end_position", 3),
                                  to_tool_via_points(via), weights);
           }),
           py::arg("chain"), py::arg("grid"), py::arg("end_position"),
           py::arg("via_points") = py::list(), py::arg("weights") = TaskSpaceWeights{},
           "end_position (3,) m; via_points: (time, position (3,)[, rotation (3, 3)]) tuples "
           "or TaskSpaceViaPoint objects.")
      .def_property_readonly("chain", &TaskSpaceCost::chain)
      .def_property_readonly("end_position",
                             [](const TaskSpaceCost& c) { return to_numpy(c.end_position()); })
      .def_property_readonly("via_points", &TaskSpaceCost::via_points)
      .def_property_readonly("via_steps", &TaskSpaceCost::via_steps)
      .def_property_readonly("weights", [](const TaskSpaceCost& c) { return c.weights(); });
}

}  // namespace pi2kcca::bindings
