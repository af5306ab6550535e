#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include "locking.hpp"
#include "numpy.hpp"
#include "pi2kcca/dmp/demonstration.hpp"
#include "pi2kcca/dmp/dmp.hpp"
#include "pi2kcca/dmp/dmp_io.hpp"

namespace pi2kcca::bindings {

namespace {

DmpConfig make_config(int n_basis, double alpha_y, std::optional<double> beta_y, double alpha_x,
                      double basis_overlap) {
  DmpConfig config;
  config.n_basis = n_basis;
  config.alpha_y = alpha_y;
  config.beta_y = beta_y;
  config.alpha_x = alpha_x;
  config.basis_overlap = basis_overlap;
  return config;
}

FitMethod parse_method(const std::string& method) {
  if (method == "least_squares") return FitMethod::kLeastSquares;
  if (method == "lwr") return FitMethod::kLocallyWeighted;
  fail("method must be 'least_squares' or 'lwr', got '", method, "'");
}

const DmpConfig kDefaults;

}  // namespace

void bind_dmp(py::module_& m) {
  py::class_<Trajectory>(m, "Trajectory", "A trajectory on a time grid; arrays are (N, D).")
      .def_property_readonly("times", [](const Trajectory& t) { return to_numpy(t.times); })
      .def_property_readonly("positions", [](const Trajectory& t) { return to_numpy(t.positions); })
      .def_property_readonly("velocities",
                             [](const Trajectory& t) { return to_numpy(t.velocities); })
      .def_property_readonly("accelerations",
                             [](const Trajectory& t) { return to_numpy(t.accelerations); })
      .def_property_readonly("forcing", [](const Trajectory& t) { return to_numpy(t.forcing); },
                             "a_f, the forcing term's share of the acceleration (N, D).");

  py::class_<Dmp>(m, "Dmp",
                  "A Dynamic Movement Primitive of D joints (Eq. (1)): one canonical system, M "
                  "normalised Gaussian basis functions, weights (D, M).")
      .def(py::init([](const py::object& y0, const py::object& goal, double tau, int n_basis,
                       double alpha_y, std::optional<double> beta_y, double alpha_x,
                       double basis_overlap) {
             const Eigen::VectorXd start = to_vector(y0, "y0");
             return Dmp(start, to_vector(goal, "goal", start.size()), tau,
                        make_config(n_basis, alpha_y, beta_y, alpha_x, basis_overlap));
           }),
           py::arg("y0"), py::arg("goal"), py::arg("tau"), py::kw_only(),
           py::arg("n_basis") = kDefaults.n_basis, py::arg("alpha_y") = kDefaults.alpha_y,
           py::arg("beta_y") = py::none(), py::arg("alpha_x") = kDefaults.alpha_x,
           py::arg("basis_overlap") = kDefaults.basis_overlap,
           "A DMP from y0 to goal (D,) with time constant tau and zero weights. beta_y=None "
           "means alpha_y / 4 (critically damped).")
      .def_property_readonly("n_dofs", &Dmp::n_dofs)
      .def_property_readonly("n_basis", &Dmp::n_basis)
      .def_property_readonly("y0", [](const Dmp& d) { return to_numpy(d.y0()); })
      .def_property_readonly("goal", [](const Dmp& d) { return to_numpy(d.goal()); })
      .def_property_readonly("tau", &Dmp::tau)
      .def_property_readonly("alpha_y", &Dmp::alpha_y)
      .def_property_readonly("beta_y", &Dmp::beta_y)
      .def_property_readonly("alpha_x", &Dmp::alpha_x)
      .def_property_readonly("centres", [](const Dmp& d) { return to_numpy(d.centres()); },
                             "Basis centres in phase (M,).")
      .def_property_readonly("widths", [](const Dmp& d) { return to_numpy(d.widths()); },
                             "Basis widths in phase (M,).")
      .def_property(
          "weights", [](const Dmp& d) { return to_numpy(d.weights()); },
          [](Dmp& d, const py::object& w) {
            d.set_weights(to_matrix(w, "weights", d.n_dofs(), d.n_basis()));
          },
          "Weights omega (D, M).")
      .def("forcing_scale", [](const Dmp& d) { return to_numpy(d.forcing_scale()); },
           "g - y0 per joint (D,); 0 for a joint that does not move.")
      .def("phase", &Dmp::phase, py::arg("t"), "x(t) = exp(-alpha_x t / tau).")
      .def("normalised_basis", [](const Dmp& d, double x) { return to_numpy(d.normalised_basis(x)); },
           py::arg("x"), "Psi_i(x) / sum_j Psi_j(x) (M,).")
      .def("basis_matrix", [](const Dmp& d, const TimeGrid& g) { return to_numpy(d.basis_matrix(g)); },
           py::arg("grid"), "Row n is x_n Psi(x_n) / sum Psi(x_n) (N, M).")
      .def(
          "rollout",
          [](const Dmp& d, const TimeGrid& grid, const py::object& weights) {
            // On copies, with the GIL released: another thread may set this DMP's weights.
            const Dmp dmp = d;
            if (weights.is_none()) {
              py::gil_scoped_release release;
              return dmp.rollout(grid);
            }
            const Eigen::MatrixXd w = to_matrix(weights, "weights", d.n_dofs(), d.n_basis());
            py::gil_scoped_release release;
            return dmp.rollout(w, grid);
          },
          py::arg("grid"), py::arg("weights") = py::none(),
          "Integrates Eq. (1) on the grid with the DMP's weights or others (D, M).")
      .def("to_json",
           [](const Dmp& d, const std::vector<std::string>& names) { return dmp_to_json(d, names); },
           py::arg("joint_names") = std::vector<std::string>{})
      .def_static("from_json", [](const std::string& text) { return dmp_from_json(text); },
                  py::arg("text"))
      .def(
          "save",
          [](const Dmp& d, const std::filesystem::path& path,
             const std::vector<std::string>& names) { save_dmp(d, path.string(), names); },
          py::arg("path"), py::arg("joint_names") = std::vector<std::string>{},
          "Writes the DMP as JSON, atomically (temporary file, then rename).")
      .def_static(
          "load", [](const std::filesystem::path& path) { return load_dmp(path.string()); },
          py::arg("path"))
      .def("__repr__", [](const Dmp& d) {
        return "Dmp(n_dofs=" + std::to_string(d.n_dofs()) +
               ", n_basis=" + std::to_string(d.n_basis()) + ", tau=" + std::to_string(d.tau()) +
               ")";
      });

  m.def(
      "load_dmp_joint_names",
      [](const std::filesystem::path& path) {
        std::vector<std::string> names;
        load_dmp(path.string(), &names);
        return names;
      },
      py::arg("path"), "The joint names stored with a saved DMP (empty if none).");

  // One lock per workspace (locking.hpp): threads sharing one take turns.
  using SharedRollout = Shared<DmpRollout>;
  py::class_<SharedRollout>(m, "DmpRollout",
                            "Workspace for batched, allocation-free rollouts of one DMP: K weight "
                            "matrices at once. run() releases the GIL; threads sharing one "
                            "workspace take turns (each call is atomic).")
      .def(py::init<const Dmp&, const TimeGrid&, int>(), py::arg("dmp"), py::arg("grid"),
           py::arg("batch_size"))
      .def(
          "run",
          [](SharedRollout& r, const py::object& weights) {
            const Array w = as_array(weights, "weights");
            require_dims(w, "weights (K, D, M)", {r.batch_size(), r.n_dofs(), r.n_basis()});
            // A C-ordered (K, D, M) array is the M x (K D) column-major matrix run() takes;
            // copied, since another thread may write to the caller's array once the GIL is
            // released.
            const Eigen::MatrixXd columns = Eigen::Map<const Eigen::MatrixXd>(
                w.data(), r.n_basis(), r.batch_size() * r.n_dofs());
            require_finite(columns, "weights");
            locked_without_gil(r, [&](DmpRollout& rollout) { rollout.run(columns); });
          },
          py::arg("weights"), "Integrates K weight matrices (K, D, M).")
      .def_property_readonly("batch_size", &DmpRollout::batch_size)
      .def_property_readonly("n_dofs", &DmpRollout::n_dofs)
      .def_property_readonly("n_basis", &DmpRollout::n_basis)
      .def_property_readonly("n_steps", &DmpRollout::n_steps)
      // Copied straight from the roll-out's buffer under its lock, in one pass: an
      // intermediate copy made these getters 5x a numpy copy of the same data (issue 16).
      .def_property_readonly("positions", [](SharedRollout& r) {
        return locked(r, [](DmpRollout& x) { return batch_to_numpy(x.positions(), x.batch_size(),
                                                                   x.n_dofs()); });
      }, "(K, N, D)")
      .def_property_readonly("velocities", [](SharedRollout& r) {
        return locked(r, [](DmpRollout& x) { return batch_to_numpy(x.velocities(),
                                                                   x.batch_size(), x.n_dofs()); });
      }, "(K, N, D)")
      .def_property_readonly("accelerations", [](SharedRollout& r) {
        return locked(r, [](DmpRollout& x) { return batch_to_numpy(x.accelerations(),
                                                                   x.batch_size(), x.n_dofs()); });
      }, "(K, N, D)")
      .def_property_readonly("forcing", [](SharedRollout& r) {
        return locked(r, [](DmpRollout& x) { return batch_to_numpy(x.forcing(), x.batch_size(),
                                                                   x.n_dofs()); });
      }, "a_f (K, N, D)");

  py::class_<Demonstration>(m, "Demonstration", "A demonstrated movement on a grid; (N, D).")
      .def_property_readonly("grid", [](const Demonstration& d) { return d.grid; })
      .def_property_readonly("positions", [](const Demonstration& d) { return to_numpy(d.positions); })
      .def_property_readonly("velocities",
                             [](const Demonstration& d) { return to_numpy(d.velocities); })
      .def_property_readonly("accelerations",
                             [](const Demonstration& d) { return to_numpy(d.accelerations); })
      .def_property_readonly("joint_names", [](const Demonstration& d) { return d.joint_names; })
      .def_property_readonly("n_dofs", &Demonstration::n_dofs)
      .def_property_readonly("n_steps", &Demonstration::n_steps);

  m.def(
      "minimum_jerk",
      [](const py::object& start, const py::object& goal, const TimeGrid& grid) {
        const Eigen::VectorXd s = to_vector(start, "start");
        return minimum_jerk(s, to_vector(goal, "goal", s.size()), grid);
      },
      py::arg("start"), py::arg("goal"), py::arg("grid"),
      "The minimum-jerk movement from start to goal (D,) over the grid.");
  m.def(
      "resample_demonstration",
      [](const py::object& times, const py::object& positions, double dt,
         std::vector<std::string> names) {
        const Eigen::VectorXd t = to_vector(times, "times");
        return resample_demonstration(t, to_matrix(positions, "positions", t.size()), dt,
                                      std::move(names));
      },
      py::arg("times"), py::arg("positions"), py::arg("dt"),
      py::arg("joint_names") = std::vector<std::string>{},
      "A recorded movement (times (S,), positions (S, D)) resampled to dt by a natural cubic "
      "spline.");
  m.def(
      "load_demonstration_csv",
      [](const std::filesystem::path& path, double dt) {
        return load_demonstration_csv(path.string(), dt);
      },
      py::arg("path"), py::arg("dt"),
      "Reads a CSV (a time column, one column per joint, optional header) and resamples it.");
  m.def(
      "fit_dmp",
      [](const Demonstration& demo, int n_basis, double alpha_y, std::optional<double> beta_y,
         double alpha_x, double basis_overlap, const std::string& method) {
        const DmpConfig config = make_config(n_basis, alpha_y, beta_y, alpha_x, basis_overlap);
        const FitMethod how = parse_method(method);
        py::gil_scoped_release release;  // a Demonstration cannot change from Python
        return fit_dmp(demo, config, how);
      },
      py::arg("demonstration"), py::kw_only(), py::arg("n_basis") = kDefaults.n_basis,
      py::arg("alpha_y") = kDefaults.alpha_y, py::arg("beta_y") = py::none(),
      py::arg("alpha_x") = kDefaults.alpha_x, py::arg("basis_overlap") = kDefaults.basis_overlap,
      py::arg("method") = "least_squares",
      "Learns a DMP from a demonstration by Eq. (2): method 'least_squares' or 'lwr'.");
}

}  // namespace pi2kcca::bindings
