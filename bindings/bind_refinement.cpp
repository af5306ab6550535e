// Error-informed refinement (pi2kcca/tasks/refinement.hpp) and the model's optimum from given
// weights (pi2kcca/tasks/warm_start.hpp): argument adaptation only.
#include <pybind11/stl.h>

#include "numpy.hpp"
#include "pi2kcca/tasks/refinement.hpp"

namespace pi2kcca::bindings {

namespace {

WarmStartOptions solver_options(int max_iterations, double function_tolerance,
                                double parameter_tolerance, double gradient_tolerance) {
  WarmStartOptions options;
  options.max_iterations = max_iterations;
  options.function_tolerance = function_tolerance;
  options.parameter_tolerance = parameter_tolerance;
  options.gradient_tolerance = gradient_tolerance;
  return options;
}

}  // namespace

void bind_refinement(py::module_& m) {
  const WarmStartOptions solver;
  const RefinementOptions defaults;

  m.def(
      "model_optimum",
      [](const Task& task, const Cost& cost, const py::object& initial_weights,
         int max_iterations, double function_tolerance, double parameter_tolerance,
         double gradient_tolerance) {
        const Eigen::MatrixXd weights = to_matrix(initial_weights, "initial_weights");
        const WarmStartOptions options = solver_options(max_iterations, function_tolerance,
                                                        parameter_tolerance, gradient_tolerance);
        py::gil_scoped_release release;
        return model_optimum(task, cost, weights, options);
      },
      py::arg("task"), py::arg("cost"), py::arg("initial_weights"),
      py::arg("max_iterations") = solver.max_iterations,
      py::arg("function_tolerance") = solver.function_tolerance,
      py::arg("parameter_tolerance") = solver.parameter_tolerance,
      py::arg("gradient_tolerance") = solver.gradient_tolerance,
      "model_warm_start's Levenberg-Marquardt on another cost of the task's DMP and grid (a "
      "ViaPointCost or TaskSpaceCost, e.g. retargeted_cost(...)) from initial_weights (D, M). "
      "model_warm_start(task) is model_optimum(task, task.cost, task.dmp.weights).");

  m.def(
      "retargeted_cost",
      [](const Task& task, const py::object& via_targets, const py::object& end_target) {
        return TaskSpaceCost(*retargeted_cost(task, to_matrix(via_targets, "via_targets"),
                                              to_vector(end_target, "end_target", 3)));
      },
      py::arg("task"), py::arg("via_targets"), py::arg("end_target"),
      "The task's TaskSpaceCost with its tool targets moved: via positions (V, 3) and end "
      "position (3,), m; the same chain, grid, weights, via times and orientations.");

  py::class_<RefinementRecord>(m, "RefinementRecord", "One iteration of error-informed "
                               "refinement, recorded when its measurement was told.")
      .def_readonly("via_errors_mm", &RefinementRecord::via_errors_mm,
                    "The measured via errors of the executed weights, mm.")
      .def_readonly("end_error_mm", &RefinementRecord::end_error_mm, "The measured end error, mm.")
      .def_readonly("tool_cost", &RefinementRecord::tool_cost,
                    "w_via sum |e_v|^2 (+ w_end |e_end|^2 with correct_end), measured.")
      .def_readonly("accepted", &RefinementRecord::accepted,
                    "Kept as the best trial so far (False: undone, the trust radius halved).")
      .def_readonly("step", &RefinementRecord::step, "The next target move's length, m.")
      .def_readonly("trust_radius", &RefinementRecord::trust_radius, "Its limit, m.")
      .def_readonly("solver_iterations", &RefinementRecord::solver_iterations,
                    "Levenberg-Marquardt iterations of the re-solve.")
      .def_readonly("model_cost", &RefinementRecord::model_cost,
                    "The moved targets' model cost at the re-solved weights.");

  py::class_<ErrorInformedRefinement>(
      m, "ErrorInformedRefinement",
      "Error-informed refinement (docs/algorithms.md): each iteration the robot executes mean "
      "once and reports the tool's positions at the via times and the end; tell() moves the "
      "model's targets by -B^-1 (measured error), B a Broyden-corrected estimate of d measured "
      "/ d target (I at first), within a trust radius, and re-solves the model's optimum for "
      "them from the best weights so far.")
      .def(py::init([](const Task& task, const py::object& initial_weights, bool broyden,
                       bool correct_end, double trust_radius, int max_iterations,
                       double function_tolerance, double parameter_tolerance,
                       double gradient_tolerance) {
             RefinementOptions options;
             options.broyden = broyden;
             options.correct_end = correct_end;
             options.trust_radius = trust_radius;
             options.solver = solver_options(max_iterations, function_tolerance,
                                             parameter_tolerance, gradient_tolerance);
             return ErrorInformedRefinement(task, to_matrix(initial_weights, "initial_weights"),
                                            options);
           }),
           py::arg("task"), py::arg("initial_weights"), py::arg("broyden") = defaults.broyden,
           py::arg("correct_end") = defaults.correct_end,
           py::arg("trust_radius") = defaults.trust_radius,
           py::arg("max_iterations") = solver.max_iterations,
           py::arg("function_tolerance") = solver.function_tolerance,
           py::arg("parameter_tolerance") = solver.parameter_tolerance,
           py::arg("gradient_tolerance") = solver.gradient_tolerance,
           "From initial_weights (D, M) of the task's DMP; trust_radius in m (> 0).")
      .def_property_readonly(
          "mean", [](const ErrorInformedRefinement& r) { return to_numpy(r.mean()); },
          "The weights (D, M) to execute next (a copy).")
      .def(
          "tell",
          [](ErrorInformedRefinement& r, const py::object& via, const py::object& end) {
            const RowMatrixXd v = to_matrix(via, "via");
            const Eigen::VectorXd e = to_vector(end, "end", 3);
            py::gil_scoped_release release;
            r.tell(v, e);
          },
          py::arg("via"), py::arg("end"),
          "The measured tool positions of mean on the robot: via (V, 3) and end (3,), m.")
      .def_property_readonly(
          "via_targets",
          [](const ErrorInformedRefinement& r) { return to_numpy(r.via_targets()); },
          "The model's via targets now (V, 3), m.")
      .def_property_readonly(
          "end_target",
          [](const ErrorInformedRefinement& r) { return to_numpy(r.end_target()); },
          "The model's end target now (3,), m.")
      .def_property_readonly(
          "jacobian_estimate",
          [](const ErrorInformedRefinement& r) { return to_numpy(r.jacobian_estimate()); },
          "B (3 V [+ 3], square): the estimate of d measured / d target.")
      .def_property_readonly("trust_radius", &ErrorInformedRefinement::trust_radius, "m.")
      .def_property_readonly("history", &ErrorInformedRefinement::history,
                             "One RefinementRecord per tell().");
}

}  // namespace pi2kcca::bindings
