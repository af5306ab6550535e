// Warm starts from the model (pi2kcca/tasks/warm_start.hpp): argument adaptation only.
#include <pybind11/stl.h>

#include <string>

#include "numpy.hpp"
#include "pi2kcca/tasks/warm_start.hpp"

namespace pi2kcca::bindings {

void bind_warm_start(py::module_& m) {
  const WarmStartOptions defaults;

  py::class_<WarmStartResult>(m, "WarmStartResult", "What a warm start produced.")
      .def_readonly("method", &WarmStartResult::method, "'model' or 'kinematic'.")
      .def_property_readonly(
          "weights", [](const WarmStartResult& r) { return to_numpy(r.weights); },
          "The DMP weights (D, M) to start from (a copy).")
      .def_readonly("initial_cost", &WarmStartResult::initial_cost,
                    "J (the task's cost) with the demonstration's weights.")
      .def_readonly("cost", &WarmStartResult::cost, "J with `weights`.")
      .def_readonly("iterations", &WarmStartResult::iterations,
                    "Levenberg-Marquardt iterations (Jacobians); 0 for 'kinematic'.")
      .def_readonly("evaluations", &WarmStartResult::evaluations,
                    "Cost evaluations of the solver; 0 for 'kinematic'.")
      .def_readonly("status", &WarmStartResult::status, "Why it stopped, in words.")
      .def_readonly("seconds", &WarmStartResult::seconds, "Wall time of the call, s.")
      .def("__repr__", [](const WarmStartResult& r) {
        return "WarmStartResult(method='" + r.method +
               "', initial_cost=" + std::string(py::repr(py::float_(r.initial_cost))) +
               ", cost=" + std::string(py::repr(py::float_(r.cost))) +
               ", iterations=" + std::to_string(r.iterations) + ", status='" + r.status + "')";
      });

  m.def(
      "model_warm_start",
      [](const Task& task, int max_iterations, double function_tolerance,
         double parameter_tolerance, double gradient_tolerance) {
        WarmStartOptions options;
        options.max_iterations = max_iterations;
        options.function_tolerance = function_tolerance;
        options.parameter_tolerance = parameter_tolerance;
        options.gradient_tolerance = gradient_tolerance;
        py::gil_scoped_release release;
        return model_warm_start(task, options);
      },
      py::arg("task"), py::arg("max_iterations") = defaults.max_iterations,
      py::arg("function_tolerance") = defaults.function_tolerance,
      py::arg("parameter_tolerance") = defaults.parameter_tolerance,
      py::arg("gradient_tolerance") = defaults.gradient_tolerance,
      "Minimises the task's cost (Eq. (17) or the task-space cost) over the DMP weights (D, M) "
      "by Levenberg-Marquardt from the demonstration's weights, with exact derivatives. "
      "max_iterations in [1, 100000]; the tolerances (MINPACK's ftol, xtol, gtol) in [0, 1). "
      "ValueError naming a bad option.");
  m.def(
      "kinematic_warm_start",
      [](const Task& task) {
        py::gil_scoped_release release;
        return kinematic_warm_start(task);
      },
      py::arg("task"),
      "The via configurations (IK when the task was built), a piecewise minimum-jerk joint path "
      "through start, via points and end, and the DMP weights (D, M) that fit its positions "
      "best (least squares).");

  py::class_<CostResiduals>(
      m, "CostResiduals",
      "The task's cost as a sum of squared residuals, J = sum r^2, with the exact Jacobian: what "
      "model_warm_start minimises. Parameters are the weights (D, M) row by row. A workspace: "
      "one per thread.")
      .def(py::init<const Task&>(), py::arg("task"))
      .def_property_readonly("n_residuals", &CostResiduals::n_residuals)
      .def_property_readonly("n_parameters", &CostResiduals::n_parameters, "D M.")
      .def(
          "residuals",
          [](CostResiduals& p, const py::object& weights) {
            return to_numpy(p.residuals(to_matrix(weights, "weights")));
          },
          py::arg("weights"), "r(w) (n_residuals,) for weights (D, M).")
      .def(
          "jacobian",
          [](CostResiduals& p, const py::object& weights) {
            return to_numpy(p.jacobian(to_matrix(weights, "weights")));
          },
          py::arg("weights"), "dr/dw (n_residuals, D M) for weights (D, M).");
}

}  // namespace pi2kcca::bindings
