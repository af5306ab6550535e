#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include "locking.hpp"
#include "numpy.hpp"
#include "pi2kcca/cma/covariance_update.hpp"
#include "pi2kcca/kcca/outer_loop.hpp"
#include "pi2kcca/pi2/optimizer.hpp"

namespace pi2kcca::bindings {

namespace {

// Keyword arguments of the Optimizer constructors go to its config, by name.
OptimizerConfig make_config(const py::object& config, const py::kwargs& options) {
  if (!config.is_none() && !py::isinstance<OptimizerConfig>(config))
    throw py::type_error(
        "config must be an OptimizerConfig or None, got " +
        std::string(py::repr(config)).substr(0, 80) + " (" +
        std::string(py::str(py::type::of(config).attr("__name__"))) +
        "); options may also be given by name: Optimizer(dmp, cost, n_rollouts=5), or "
        "Optimizer(dmp, cost, **options) for a dict");
  py::object result = config.is_none() ? py::cast(OptimizerConfig{})
                                       : py::cast(config.cast<OptimizerConfig>());
  for (const auto& [key, value] : options) {
    const std::string name = py::str(key);
    if (!py::hasattr(result, name.c_str()) || name.rfind("_", 0) == 0)
      fail("unknown optimiser option '", name, "'; see help(pi2kcca.OptimizerConfig)");
    try {
      py::setattr(result, name.c_str(), value);
    } catch (py::error_already_set& error) {
      // pybind11's own TypeError names neither the option nor what it takes.
      if (!error.matches(PyExc_TypeError)) throw;
      throw py::type_error("optimiser option '" + name + "' cannot be " +
                           std::string(py::repr(value)) + " (" +
                           std::string(py::str(py::type::of(value).attr("__name__"))) +
                           "): wrong type, or out of range; see help(pi2kcca.OptimizerConfig)");
    }
  }
  return result.cast<OptimizerConfig>();
}

// samples()/noise() as (K, D, M) or, with time-varying noise, (K, N, D, M): the memory of the
// M x (K [N] D) column-major matrix is already in that C order.
py::array_t<double> as_batch(const Optimizer& o, const Eigen::MatrixXd& m) {
  std::vector<py::ssize_t> shape{o.n_rollouts()};
  if (o.config().time_varying_noise) shape.push_back(o.n_steps());
  shape.push_back(o.n_dofs());
  shape.push_back(o.n_basis());
  py::array_t<double> out(shape);
  std::copy(m.data(), m.data() + m.size(), out.mutable_data());
  return out;
}

// Shared<Optimizer>: one lock per optimiser (locking.hpp). Threads sharing an optimiser take
// turns, one call each (step() from two threads is the same as two steps from one); for
// reproducible results each thread should have its own, seeded optimiser.
using SharedOptimizer = Shared<Optimizer>;

// Getters of the optimiser's state: a copy of get(optimizer) read with its lock held, then made
// a numpy array (state_array) or a batch of the layout of ask() (state_batch).
template <typename Get>
auto state_array(Get get) {
  return [get](SharedOptimizer& o) {
    return to_numpy(locked(o, [&](Optimizer& opt) { return get(opt); }));
  };
}

template <typename Get>
auto state_batch(Get get) {
  return [get](SharedOptimizer& o) {
    const Eigen::MatrixXd m = locked(o, [&](Optimizer& opt) { return get(opt); });
    return as_batch(o, m);
  };
}

// Credit 'per_joint': one matrix per joint's update (get(joint_update(d)), rows x cols) as a
// (D, rows, cols) array, read with the lock held.
template <typename Get>
py::object per_joint_stack(SharedOptimizer& o, Get get) {
  const int dofs = o.n_dofs();
  const std::vector<RowMatrixXd> parts = locked(o, [&](Optimizer& opt) {
    std::vector<RowMatrixXd> out;
    for (int d = 0; d < dofs; ++d) out.push_back(get(opt.joint_update(d)));
    return out;
  });
  const py::ssize_t rows = parts[0].rows(), cols = parts[0].cols();
  py::array_t<double> out({static_cast<py::ssize_t>(dofs), rows, cols});
  for (int d = 0; d < dofs; ++d)
    Eigen::Map<RowMatrixXd>(out.mutable_data() + d * rows * cols, rows, cols) = parts[d];
  return std::move(out);
}

}  // namespace

void bind_pi2(py::module_& m) {
  py::class_<SoftmaxSettings>(m, "SoftmaxSettings");

  m.def(
      "kcca_paper_reading",
      [] {
        // The options in which the paper's literal reading of Sections 4.2-4.3 differs from
        // today's defaults, by their OptimizerConfig names (C++: paper_reading()).
        const OuterLoopSettings paper = paper_reading();
        py::dict out;
        out["kcca_samples"] = to_string(paper.samples);
        out["kcca_deviations"] = paper.deviations;
        out["kcca_gate"] = paper.gate;
        out["kcca_shrink"] = paper.shrink;
        out["kcca_predicted_fraction"] = paper.predicted_fraction;
        out["kcca_joint1_cma"] = paper.joint1_cma;
        out["kcca_whiten"] = paper.whiten;
        out["kcca_best"] = paper.best;
        out["kcca_buffer_iterations"] = paper.buffer_iterations;
        // And Eq. (4) as written, which the first release applied to every mean (the default
        // is elitist now; pi2kcca.paper_update() is this option alone).
        out["mean_acceptance"] = mean_acceptance_name(MeanAcceptance::kAlways);
        return out;
      },
      "The optimiser options of the paper's literal reading of the KCCA outer loop and of "
      "Eq. (4) (the first release's defaults, which reproduce its results bit for bit): "
      "Optimizer(dmp, cost, **pi2kcca.kcca_paper_reading()).");

  py::class_<OptimizerConfig>(m, "OptimizerConfig",
                              "Every option of the optimiser; pass them by keyword.")
      .def(py::init<>())
      .def_property(
          "algorithm", [](const OptimizerConfig& c) { return algorithm_name(c.algorithm); },
          [](OptimizerConfig& c, const std::string& name) { c.algorithm = parse_algorithm(name); },
          "'pi2', 'pi2_cma', 'pi2_kcca' or 'pi2_cma_kcca'.")
      .def_readwrite("n_rollouts", &OptimizerConfig::n_rollouts, "K roll-outs per iteration.")
      .def_readwrite("n_elites", &OptimizerConfig::n_elites, "K_e elites used by the update (0: all K).")
      .def_readwrite("exploration", &OptimizerConfig::exploration,
                     "lambda_init: the initial covariance is lambda_init I_M per joint.")
      .def_property(
          "initial_covariances",
          [](const OptimizerConfig& c) {
            py::list out;
            for (const auto& s : c.initial_covariances) out.append(to_numpy(s));
            return out;
          },
          [](OptimizerConfig& c, const py::object& value) {
            c.initial_covariances.clear();
            if (value.is_none()) return;
            const Array a = as_array(value, "initial_covariances");
            require_dims(a, "initial_covariances (D, M, M)", {-1, -1, a.ndim() == 3 ? a.shape(1) : -1});
            for (py::ssize_t d = 0; d < a.shape(0); ++d)
              c.initial_covariances.push_back(Eigen::Map<const RowMatrixXd>(
                  a.data() + d * a.shape(1) * a.shape(2), a.shape(1), a.shape(2)));
          },
          "Optional (D, M, M) initial covariances; None means exploration * I.")
      .def_property(
          "normalise_costs", [](const OptimizerConfig& c) { return c.softmax.normalise; },
          [](OptimizerConfig& c, bool v) { c.softmax.normalise = v; },
          "Eq. (5) on costs normalised to [0, 1] per step with sharpness h (True) or with "
          "lambda as written (False).")
      .def_property(
          "sharpness", [](const OptimizerConfig& c) { return c.softmax.sharpness; },
          [](OptimizerConfig& c, double v) { c.softmax.sharpness = v; }, "h of the normalised softmax.")
      .def_property(
          "lambda_", [](const OptimizerConfig& c) { return c.softmax.lambda; },
          [](OptimizerConfig& c, double v) { c.softmax.lambda = v; },
          "lambda of Eq. (5) when normalise_costs is False (lambda is a Python keyword).")
      .def_readwrite("time_varying_noise", &OptimizerConfig::time_varying_noise,
                     "Draw the exploration noise anew at every time step.")
      .def_property(
          "control_cost",
          [](const OptimizerConfig& c) -> py::object {
            if (c.control_cost.size() == 0) return py::none();
            return to_numpy(c.control_cost);
          },
          [](OptimizerConfig& c, const py::object& value) {
            c.control_cost = value.is_none() ? Eigen::MatrixXd() : Eigen::MatrixXd(to_matrix(value, "control_cost"));
          },
          "R of Eq. (3) (M, M), positive semi-definite; None means R = 0.")
      .def_readwrite("covariance_learning_rate", &OptimizerConfig::covariance_learning_rate,
                     "PI^2-CMA: Sigma <- (1 - c) Sigma + c Sigma_new (c = 1: Eq. (7) as written).")
      .def_readwrite("covariance_floor", &OptimizerConfig::covariance_floor,
                     "PI^2-CMA keeps eigenvalues >= covariance_floor * exploration.")
      .def_readwrite("covariance_ceiling", &OptimizerConfig::covariance_ceiling,
                     "PI^2-CMA keeps eigenvalues <= covariance_ceiling * exploration "
                     "(math.inf: no ceiling).")
      .def_property(
          "covariance_samples",
          [](const OptimizerConfig& c) {
            return c.covariance_samples == CovarianceSamples::kExploration ? "exploration"
                                                                           : "corrections";
          },
          [](OptimizerConfig& c, const std::string& v) {
            if (v == "exploration")
              c.covariance_samples = CovarianceSamples::kExploration;
            else if (v == "corrections")
              c.covariance_samples = CovarianceSamples::kCorrections;
            else
              fail("covariance_samples must be 'exploration' or 'corrections', got '", v, "'");
          },
          "PI^2-CMA: Eq. (6) on the exploration eps ('exploration') or on the projected "
          "corrections M_i eps ('corrections').")
      .def_property(
          "step_size_control",
          [](const OptimizerConfig& c) { return step_size_control_name(c.step_size_control); },
          [](OptimizerConfig& c, const std::string& v) {
            c.step_size_control = parse_step_size_control(v);
          },
          "A step size s on top of the covariance, roll-outs drawn from N(0, s Sigma_d), s in "
          "[covariance_floor, step_size_max]: 'none' (s = 1, the paper's), 'success_rule' (s grows after "
          "an update that brought J of the mean below every J before, shrinks otherwise) or 'anneal' (s <- "
          "step_size_decay s every update).")
      .def_property(
          "cost_to_go",
          [](const OptimizerConfig& c) { return cost_to_go_name(c.cost_to_go); },
          [](OptimizerConfig& c, const std::string& v) { c.cost_to_go = parse_cost_to_go(v); },
          "step(): S of Eq. (3) per step ('per_step', the paper's) or the roll-out's total cost "
          "at every step ('total': reward-weighted averaging on J).")
      .def_property(
          "credit", [](const OptimizerConfig& c) { return credit_name(c.credit); },
          [](OptimizerConfig& c, const std::string& v) { c.credit = parse_credit(v); },
          "Whose costs credit each joint's update: 'shared' (the summed costs for every joint, "
          "the paper's) or 'per_joint' (joint d's update from its own costs, Eqs. (3)-(5) and "
          "(7) per joint; for costs that are sums of per-joint terms, e.g. ViaPointCost; tell() "
          "then takes (K, D, N) or (K, D) costs).")
      .def_readwrite("step_size_target", &OptimizerConfig::step_size_target,
                     "success_rule: the fraction of successful updates at which s stays put, "
                     "in (0, 1).")
      .def_readwrite("step_size_rate", &OptimizerConfig::step_size_rate,
                     "success_rule: log s changes by +rate (1 - target) after an update that "
                     "lowered J, by -rate target otherwise; in (0, 10].")
      .def_readwrite("step_size_decay", &OptimizerConfig::step_size_decay,
                     "anneal: s is multiplied by this after every update, in (0, 1].")
      .def_readwrite("step_size_max", &OptimizerConfig::step_size_max,
                     "The largest step size s, in [1, 1e4]: 1 (the default) never explores "
                     "more than the covariance; above 1 success_rule may grow s while J of the "
                     "mean keeps improving.")
      .def_property(
          "mean_acceptance",
          [](const OptimizerConfig& c) { return mean_acceptance_name(c.mean_acceptance); },
          [](OptimizerConfig& c, const std::string& v) {
            c.mean_acceptance = parse_mean_acceptance(v);
          },
          "Which mean an update starts from: 'always' (the mean sampled around, the paper's), "
          "'elitist' (a mean whose noise-free J is worse than the best so far is discarded, "
          "the next roll-outs drawn around the best again) or 'elitist_update' (the update "
          "taken from the best mean instead). The elitist readings need noise_free_cost in "
          "every tell(), and end a run at its best mean (conclude()).")
      .def_property(
          "kcca_t_max", [](const OptimizerConfig& c) { return c.kcca.t_max; },
          [](OptimizerConfig& c, double v) { c.kcca.t_max = v; },
          "T_max: the outer loop records KCCA patterns when the decline rate exceeds it.")
      .def_property(
          "kcca_t_min", [](const OptimizerConfig& c) { return c.kcca.t_min; },
          [](OptimizerConfig& c, double v) { c.kcca.t_min = v; },
          "T_min: the outer loop predicts when the decline rate falls below it.")
      .def_property(
          "kcca_samples", [](const OptimizerConfig& c) { return to_string(c.kcca.samples); },
          [](OptimizerConfig& c, const std::string& v) { c.kcca.samples = parse_kcca_samples(v); },
          "What KCCA is fitted on: 'time_indexed', 'elites' or 'buffer'.")
      .def_property(
          "kcca_buffer_iterations", [](const OptimizerConfig& c) { return c.kcca.buffer_iterations; },
          [](OptimizerConfig& c, int v) { c.kcca.buffer_iterations = v; },
          "kcca_samples='buffer': how many recorded iterations' samples are kept.")
      .def_property(
          "kcca_time_stride", [](const OptimizerConfig& c) { return c.kcca.time_stride; },
          [](OptimizerConfig& c, int v) { c.kcca.time_stride = v; },
          "kcca_samples='time_indexed': every s-th time step.")
      .def_property(
          "kcca_deviations", [](const OptimizerConfig& c) { return c.kcca.deviations; },
          [](OptimizerConfig& c, bool v) { c.kcca.deviations = v; },
          "Fit deviations from the mean (True) or absolute weights (False, the paper's).")
      .def_property(
          "kcca_best", [](const OptimizerConfig& c) { return c.kcca.best; },
          [](OptimizerConfig& c, int v) { c.kcca.best = v; },
          "kcca_samples 'elites' or 'buffer': the best this many of each iteration's elites "
          "enter the fit (0: all of them, the first release's).")
      .def_property(
          "kcca_whiten", [](const OptimizerConfig& c) { return c.kcca.whiten; },
          [](OptimizerConfig& c, bool v) { c.kcca.whiten = v; },
          "With kcca_deviations and sampled roll-outs: fit on the deviations standardised by "
          "the exploration covariance they were drawn from, and map predictions back through "
          "the current one.")
      .def_property(
          "kcca_gate", [](const OptimizerConfig& c) { return c.kcca.gate; },
          [](OptimizerConfig& c, bool v) { c.kcca.gate = v; },
          "Predict for joint d only when its first canonical correlation exceeds the null "
          "level of independent samples (pi2kcca.null_correlation_level).")
      .def_property(
          "kcca_gate_quantile", [](const OptimizerConfig& c) { return c.kcca.gate_quantile; },
          [](OptimizerConfig& c, double v) { c.kcca.gate_quantile = v; },
          "The gate's null level: this quantile of the null distribution, in (0, 1).")
      .def_property(
          "kcca_shrink", [](const OptimizerConfig& c) { return c.kcca.shrink; },
          [](OptimizerConfig& c, bool v) { c.kcca.shrink = v; },
          "Shift joint d's exploration mean by rho_1 times the predicted shift (True) or all "
          "of it (False, the paper's).")
      .def_property(
          "kcca_predicted_fraction",
          [](const OptimizerConfig& c) { return c.kcca.predicted_fraction; },
          [](OptimizerConfig& c, double v) { c.kcca.predicted_fraction = v; },
          "The share of roll-outs that explore around predictions in the prediction mode, in "
          "(0, 1]; the others explore independently (1: the paper's).")
      .def_property(
          "kcca_joint1_cma", [](const OptimizerConfig& c) { return c.kcca.joint1_cma; },
          [](OptimizerConfig& c, bool v) { c.kcca.joint1_cma = v; },
          "PI^2-CMA-KCCA: joint 1 adapts its covariance too (True), or keeps PI^2's (False, "
          "the paper's Section 4.3).")
      .def_property(
          "kcca_control", [](const OptimizerConfig& c) { return to_string(c.kcca.control); },
          [](OptimizerConfig& c, const std::string& v) { c.kcca.control = parse_kcca_control(v); },
          "A control of the comparison: 'none' (the outer loop), 'shuffled' (KCCA on "
          "mismatched pairs) or 'offset' (joint d shifted by its window's mean sample, no "
          "KCCA).")
      .def_property(
          "kcca_kernel", [](const OptimizerConfig& c) { return to_string(c.kcca.kcca.kernel.type); },
          [](OptimizerConfig& c, const std::string& v) {
            c.kcca.kcca.kernel.type = parse_kernel_type(v);
          },
          "'rbf', 'polynomial' or 'linear'.")
      .def_property(
          "kcca_width", [](const OptimizerConfig& c) { return c.kcca.kcca.kernel.width; },
          [](OptimizerConfig& c, std::optional<double> v) { c.kcca.kcca.kernel.width = v; },
          "RBF width; None means the median heuristic.")
      .def_property(
          "kcca_degree", [](const OptimizerConfig& c) { return c.kcca.kcca.kernel.degree; },
          [](OptimizerConfig& c, int v) { c.kcca.kcca.kernel.degree = v; })
      .def_property(
          "kcca_offset", [](const OptimizerConfig& c) { return c.kcca.kcca.kernel.offset; },
          [](OptimizerConfig& c, double v) { c.kcca.kcca.kernel.offset = v; })
      .def_property(
          "kcca_regularisation", [](const OptimizerConfig& c) { return c.kcca.kcca.regularisation; },
          [](OptimizerConfig& c, double v) { c.kcca.kcca.regularisation = v; })
      .def_property(
          "kcca_components", [](const OptimizerConfig& c) { return c.kcca.kcca.n_components; },
          [](OptimizerConfig& c, int v) { c.kcca.kcca.n_components = v; },
          "Canonical components kept (0: all with a correlation above 1e-8).")
      .def_readwrite("seed", &OptimizerConfig::seed)
      .def("__repr__", [](const OptimizerConfig& c) {
        return "OptimizerConfig(algorithm='" + algorithm_name(c.algorithm) +
               "', n_rollouts=" + std::to_string(c.n_rollouts) +
               ", n_elites=" + std::to_string(c.n_elites) + ", exploration=" +
               std::to_string(c.exploration) + ", seed=" + std::to_string(c.seed) + ")";
      });

  py::class_<SharedOptimizer>(
      m, "Optimizer",
      "PI^2 / PI^2-CMA policy improvement. Optimizer(dmp, cost, **options) drives the built-in "
      "task with step(); Optimizer.external(weights, basis, **options) serves an external "
      "evaluator through ask()/tell(). Long calls release the GIL; threads sharing one "
      "optimiser take turns (each call is atomic).")
      .def(py::init([](const Dmp& dmp, const Cost& cost, const py::object& config,
                       const py::kwargs& options) {
             return std::make_unique<SharedOptimizer>(dmp, cost, make_config(config, options));
           }),
           py::arg("dmp"), py::arg("cost"), py::arg("config") = py::none())
      .def_static(
          "external",
          [](const py::object& weights, const py::object& basis, const py::object& config,
             const py::kwargs& options) {
            const RowMatrixXd b = to_matrix(basis, "basis");
            const Eigen::MatrixXd w = to_matrix(weights, "initial_weights", -1, b.cols());
            return std::make_unique<SharedOptimizer>(w, b, make_config(config, options));
          },
          py::arg("initial_weights"), py::arg("basis"), py::arg("config") = py::none(),
          "initial_weights (D, M); basis: Dmp.basis_matrix(grid) (N, M).")
      // A copy: a view would let Python change the options of a live optimiser (its buffers
      // are sized by them).
      .def_property_readonly("config", [](const SharedOptimizer& o) { return o.config(); },
                             "A copy of the options in use.")
      .def_property_readonly("algorithm", [](const SharedOptimizer& o) {
        return algorithm_name(o.config().algorithm);
      })
      .def_property_readonly("n_dofs", &Optimizer::n_dofs)
      .def_property_readonly("n_basis", &Optimizer::n_basis)
      .def_property_readonly("n_steps", &Optimizer::n_steps)
      .def_property_readonly("n_rollouts", &Optimizer::n_rollouts)
      .def_property_readonly("has_task", &Optimizer::has_task)
      .def(
          "ask",
          [](SharedOptimizer& o) {
            const Eigen::MatrixXd samples =
                locked(o, [](Optimizer& opt) -> Eigen::MatrixXd { return opt.ask(); });
            return as_batch(o, samples);
          },
          "The K perturbed weight matrices (K, D, M), or (K, N, D, M) with time-varying noise.")
      .def(
          "tell",
          [](SharedOptimizer& o, const py::object& costs, std::optional<double> noise_free_cost) {
            const Array a = as_array(costs, "costs");
            const double j = noise_free_cost.value_or(std::numeric_limits<double>::quiet_NaN());
            const py::ssize_t K = o.n_rollouts(), D = o.n_dofs(), N = o.n_steps();
            auto shape = [&] {
              std::string text = "(";
              for (py::ssize_t i = 0; i < a.ndim(); ++i)
                text += (i ? ", " : "") + std::to_string(a.shape(i));
              return text + (a.ndim() == 1 ? ",)" : ")");
            };
            RowMatrixXd c;
            if (o.config().credit == Credit::kPerJoint) {
              // (K, D, N) in C order is the K x (D N) matrix of Optimizer::tell_per_joint.
              const bool per_step = a.ndim() == 3 && a.shape(0) == K && a.shape(1) == D &&
                                    a.shape(2) == N;
              const bool totals = a.ndim() == 2 && a.shape(0) == K && a.shape(1) == D;
              if (!per_step && !totals)
                fail("costs with credit 'per_joint' must be (K, D, N) = (", K, ", ", D, ", ", N,
                     ") per joint and step or (K, D) = (", K, ", ", D,
                     ") per-joint totals, got shape ", shape());
              c = Eigen::Map<const RowMatrixXd>(a.data(), K, per_step ? D * N : D);
              locked_without_gil(o, [&](Optimizer& opt) { opt.tell_per_joint(c, j); });
              return;
            }
            if (a.ndim() == 3)
              fail("costs must have shape (K, N) = (", K, ", ", N, ") per time step or (K,) = (",
                   K, ",) totals, got ", shape(), "; (K, D, N) per-joint costs need credit "
                   "'per_joint'");
            if (a.ndim() == 1)
              c = Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
            else
              c = to_matrix(costs, "costs");
            locked_without_gil(o, [&](Optimizer& opt) { opt.tell(c, j); });
          },
          py::arg("costs"), py::arg("noise_free_cost") = py::none(),
          "costs: (K, N) per time step or (K,) totals; with credit 'per_joint' (K, D, N) per "
          "joint and step or (K, D) per-joint totals. noise_free_cost: J of the current mean.")
      .def(
          "step",
          [](SharedOptimizer& o) { locked_without_gil(o, [](Optimizer& opt) { opt.step(); }); },
          "One whole iteration on the built-in task, in C++ (the GIL is released).")
      .def(
          "run",
          [](SharedOptimizer& o, int iterations, const py::object& callback) {
            require(iterations >= 0, "iterations must be >= 0, got ", iterations);
            // Checked before the first step, which would otherwise have run already.
            if (!callback.is_none() && !PyCallable_Check(callback.ptr()))
              throw py::type_error(
                  "callback must be None or callable as callback(iteration, optimizer), got " +
                  std::string(py::repr(callback)).substr(0, 80) + " (" +
                  std::string(py::str(py::type::of(callback).attr("__name__"))) + ")");
            for (int p = 0; p < iterations; ++p) {
              // The lock is held for one step at a time: the callback may use the optimiser.
              locked_without_gil(o, [](Optimizer& opt) { opt.step(); });
              // Ctrl-C stops a long run between steps (KeyboardInterrupt), as in Python code.
              if (PyErr_CheckSignals() != 0) throw py::error_already_set();
              if (!callback.is_none() && callback(p, py::cast(&o)).equal(py::bool_(false))) break;
            }
          },
          py::arg("iterations"), py::arg("callback") = py::none(),
          "Runs iterations of step() (the GIL is released during each); callback(iteration, "
          "optimizer) after each (return False to stop).")
      .def(
          "evaluate_mean",
          [](SharedOptimizer& o) {
            return locked_without_gil(o, [](Optimizer& opt) { return opt.evaluate_mean(); });
          },
          "J (Eq. (17)) of the current mean.")
      .def(
          "conclude",
          [](SharedOptimizer& o, double noise_free_cost) {
            return locked(o, [&](Optimizer& opt) { return opt.conclude(noise_free_cost); });
          },
          py::arg("noise_free_cost"),
          "The end of a run: J of the current mean (which no roll-outs were drawn around). With "
          "an elitist mean_acceptance the best evaluated mean comes back if this one is worse; "
          "with 'always' nothing changes. Returns J of the mean kept.")
      .def_property_readonly(
          "exploration_scale",
          [](SharedOptimizer& o) {
            return locked(o, [](Optimizer& opt) { return opt.exploration_scale(); });
          },
          "s, the step size the next ask() explores with (roll-outs from N(0, s Sigma_d)); 1 "
          "unless step_size_control is on.")
      // Read-only copies (issue 27): `optimizer.mean[0, 0] = 1e9` changed a copy and nothing
      // else; now it raises numpy's "assignment destination is read-only".
      .def_property_readonly(
          "mean",
          [](SharedOptimizer& o) {
            return read_only(to_numpy(locked(o, [](Optimizer& opt) { return opt.mean(); })));
          },
          "Mean weights (D, M): a read-only copy (the optimiser changes only through tell() "
          "and step()).")
      .def_property_readonly(
          "covariances",
          [](SharedOptimizer& o) {
            const int dofs = o.n_dofs(), basis = o.n_basis();
            const std::vector<Eigen::MatrixXd> sigma = locked(o, [&](Optimizer& opt) {
              std::vector<Eigen::MatrixXd> out;
              for (int d = 0; d < dofs; ++d) out.push_back(opt.covariance(d));
              return out;
            });
            py::array_t<double> out({dofs, basis, basis});
            for (int d = 0; d < dofs; ++d)
              Eigen::Map<RowMatrixXd>(out.mutable_data() + d * basis * basis, basis, basis) =
                  sigma[d];
            return read_only(out);
          },
          "Exploration covariance per joint (D, M, M): a read-only copy.")
      .def_property_readonly("samples",
                             state_batch([](const Optimizer& o) { return o.samples(); }))
      .def_property_readonly("noise", state_batch([](const Optimizer& o) { return o.noise(); }),
                             "The samples' deviations from the mean, same shape as ask().")
      .def_property_readonly(
          "exploration", state_batch([](const Optimizer& o) { return o.exploration(); }),
          "The random part of the samples (drawn from the covariances); differs from noise "
          "only for joints d >= 2 in the KCCA prediction mode.")
      .def_property_readonly("costs", state_array([](const Optimizer& o) { return o.costs(); }),
                             "Per-step costs of the last tell() (K, N).")
      .def_property_readonly(
          "cost_to_go",
          [](SharedOptimizer& o) -> py::object {
            if (o.config().credit == Credit::kShared)
              return to_numpy(locked(o, [](Optimizer& opt) -> RowMatrixXd {
                return opt.last_update().cost_to_go();
              }));
            return per_joint_stack(o, [](const Pi2Update& u) { return u.cost_to_go(); });
          },
          "S of Eq. (3) of the last update (K, N); with credit 'per_joint' each joint's own "
          "(D, K, N).")
      .def_property_readonly(
          "elites",
          [](SharedOptimizer& o) -> py::object {
            if (o.config().credit == Credit::kShared)
              return py::cast(locked(o, [](Optimizer& opt) { return opt.last_update().elites(); }));
            const int dofs = o.n_dofs();
            return py::cast(locked(o, [&](Optimizer& opt) {
              std::vector<std::vector<int>> out;
              for (int d = 0; d < dofs; ++d) out.push_back(opt.joint_update(d).elites());
              return out;
            }));
          },
          "The roll-outs of the last update's elites, best first (K_e); with credit "
          "'per_joint' one list per joint, by the joint's own total.")
      .def_property_readonly(
          "probabilities",
          [](SharedOptimizer& o) -> py::object {
            if (o.config().credit == Credit::kShared)
              return to_numpy(locked(o, [](Optimizer& opt) -> RowMatrixXd {
                return opt.last_update().probabilities();
              }));
            return per_joint_stack(o, [](const Pi2Update& u) { return u.probabilities(); });
          },
          "P of Eq. (5) of the last update, elites x steps (K_e, N); with credit 'per_joint' "
          "each joint's own (D, K_e, N), row e of joint d for roll-out elites[d][e].")
      .def_property_readonly(
          "last_noise_free_cost",
          [](SharedOptimizer& o) {
            return locked(o, [](Optimizer& opt) {
              return opt.history().empty() ? std::numeric_limits<double>::quiet_NaN()
                                           : opt.history().back().noise_free_cost;
            });
          },
          "J of the mean the last iteration sampled around (history's last noise_free_cost, "
          "without copying the history; NaN before the first).")
      .def_property_readonly(
          "history",
          [](SharedOptimizer& o) {
            const std::vector<IterationRecord> h =
                locked(o, [](Optimizer& opt) { return opt.history(); });
            const bool outer = o.outer_loop() != nullptr;  // fixed at construction
            Eigen::VectorXd noise_free(h.size()), best(h.size()), mean(h.size());
            for (size_t p = 0; p < h.size(); ++p) {
              noise_free[p] = h[p].noise_free_cost;
              best[p] = h[p].best_cost;
              mean[p] = h[p].mean_cost;
            }
            py::dict out;
            out["noise_free_cost"] = to_numpy(noise_free);
            out["best_cost"] = to_numpy(best);
            out["mean_cost"] = to_numpy(mean);
            if (o.config().step_size_control != StepSizeControl::kNone) {
              Eigen::VectorXd scale(h.size());
              for (size_t p = 0; p < h.size(); ++p) scale[p] = h[p].exploration_scale;
              out["exploration_scale"] = to_numpy(scale);
            }
            if (o.config().mean_acceptance != MeanAcceptance::kAlways) {
              Eigen::VectorXd accepted(h.size());
              for (size_t p = 0; p < h.size(); ++p) accepted[p] = h[p].accepted_cost;
              out["accepted_cost"] = to_numpy(accepted);
            }
            if (outer) {
              Eigen::VectorXd decline(h.size());
              RowMatrixXd correlations(h.size(), o.n_dofs() - 1);
              py::list modes, fallback, notes;
              for (size_t p = 0; p < h.size(); ++p) {
                decline[p] = h[p].decline_rate;
                correlations.row(p) = h[p].correlations.transpose();
                modes.append(to_string(h[p].mode));
                fallback.append(h[p].kcca_fallback);
                notes.append(h[p].note);
              }
              out["mode"] = modes;
              out["decline_rate"] = to_numpy(decline);
              out["correlations"] = to_numpy(correlations);
              out["kcca_fallback"] = fallback;
              out["note"] = notes;
              const int joints = o.n_dofs() - 1;
              RowMatrixXd levels(h.size(), joints), size(h.size(), joints),
                  cosine(h.size(), joints);
              py::array_t<bool> open({static_cast<py::ssize_t>(h.size()),
                                      static_cast<py::ssize_t>(joints)});
              auto gate = open.mutable_unchecked<2>();
              for (size_t p = 0; p < h.size(); ++p) {
                levels.row(p) = h[p].null_levels.transpose();
                size.row(p) = h[p].shift_size.transpose();
                cosine.row(p) = h[p].shift_cosine.transpose();
                for (int d = 0; d < joints; ++d) gate(p, d) = h[p].gate_open[d];
              }
              out["null_levels"] = to_numpy(levels);
              out["gate_open"] = open;
              out["shift_size"] = to_numpy(size);
              out["shift_cosine"] = to_numpy(cosine);
            }
            return out;
          },
          "Per iteration: noise_free_cost (J of the mean sampled around), best_cost, mean_cost; "
          "with step-size control exploration_scale (s after the update); with an elitist "
          "mean_acceptance accepted_cost (the lowest noise-free J so far: the kept mean's); "
          "with the KCCA variants also mode (the mode the next iteration explores in), "
          "decline_rate T_r, correlations (first canonical correlation per joint d >= 2), "
          "kcca_fallback, note, and per joint d >= 2 null_levels (the gate's), gate_open, "
          "shift_size (RMS shift of the predicted roll-outs' exploration mean over the RMS "
          "exploration length) and shift_cosine (of the average shift with the way back to the "
          "latest fit's mean; NaN where nothing was predicted).");
}

void bind_cma(py::module_& m) {
  m.def(
      "floor_eigenvalues",
      [](const py::object& matrix, double floor) {
        return to_numpy(floor_eigenvalues(to_matrix(matrix, "matrix"), floor));
      },
      py::arg("matrix"), py::arg("floor"),
      "A symmetric matrix with its eigenvalues raised to at least floor.");
}

}  // namespace pi2kcca::bindings
