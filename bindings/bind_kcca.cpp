#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <string>

#include "locking.hpp"
#include "numpy.hpp"
#include "pi2kcca/kcca/kcca.hpp"
#include "pi2kcca/kcca/outer_loop.hpp"

namespace pi2kcca::bindings {

namespace {

KccaOptions make_options(const std::string& kernel, std::optional<double> width, int degree,
                         double offset, double regularisation, std::optional<int> n_components) {
  KccaOptions options;
  options.kernel.type = parse_kernel_type(kernel);
  options.kernel.width = width;
  options.kernel.degree = degree;
  options.kernel.offset = offset;
  options.regularisation = regularisation;
  if (n_components)
    require(*n_components >= 1, "n_components must be >= 1 or None, got ", *n_components);
  options.n_components = n_components ? *n_components : 0;  // 0: all the data support
  return options;
}

std::optional<double> rbf_width(const Kernel& kernel) {
  if (kernel.type() != KernelType::kRbf) return std::nullopt;
  return kernel.width();
}

const KccaOptions kDefaults;
const CanonicalRidgePredictor kDefaultPredictor;

// One lock per model (locking.hpp): a fit in one thread and a prediction in another take turns,
// so a prediction uses either the previous fit or the new one, never half of each.
using SharedKcca = Shared<Kcca>;

// A getter of the fitted state: get(model) read with the model's lock held ...
template <typename Get>
auto fitted(Get get) {
  return [get](SharedKcca& k) { return locked(k, [&](Kcca& model) { return get(model); }); };
}

// ... or, for a matrix or vector, a copy of it read so and then made a numpy array.
template <typename Get>
auto fitted_array(Get get) {
  return [get](SharedKcca& k) {
    return to_numpy(locked(k, [&](Kcca& model) { return get(model); }));
  };
}

}  // namespace

void bind_kcca(py::module_& m) {
  py::register_exception<NumericalError>(m, "NumericalError", PyExc_RuntimeError);

  m.def(
      "null_correlation_level",
      [](int n, int p, int q, double quantile, const std::string& kernel,
         std::optional<double> width, int degree, double offset, double regularisation,
         std::optional<int> n_components) {
        const KccaOptions options =
            make_options(kernel, width, degree, offset, regularisation, n_components);
        py::gil_scoped_release release;
        return null_correlation_level(n, p, q, options, quantile);
      },
      py::arg("n"), py::arg("p"), py::arg("q"), py::kw_only(), py::arg("quantile") = 0.95,
      py::arg("kernel") = "rbf", py::arg("width") = py::none(),
      py::arg("degree") = kDefaults.kernel.degree, py::arg("offset") = kDefaults.kernel.offset,
      py::arg("regularisation") = kDefaults.regularisation,
      py::arg("n_components") = py::none(),
      "The outer loop's gate level: the quantile of the first canonical correlation between "
      "independent standard normal samples X (n, p) and Y (n, q) under these Kcca options, "
      "from a fixed set of draws (the same value on every call; memoised).");

  py::class_<SharedKcca>(
      m, "Kcca",
      "Regularised kernel canonical correlation analysis (Section 4.2, Eqs. (11)-(16)) between "
      "paired samples X (n, p) and Y (n, q), with prediction of Y from new X. See "
      "docs/algorithms.md, 'KCCA (Section 4.2)', for the exact problem solved.")
      .def(py::init([](const std::string& kernel, std::optional<double> width, int degree,
                       double offset, double regularisation, std::optional<int> n_components,
                       double prediction_regularisation) {
             return std::make_unique<SharedKcca>(
                 make_options(kernel, width, degree, offset, regularisation, n_components),
                 std::make_unique<CanonicalRidgePredictor>(prediction_regularisation));
           }),
           py::kw_only(), py::arg("kernel") = "rbf", py::arg("width") = py::none(),
           py::arg("degree") = kDefaults.kernel.degree,
           py::arg("offset") = kDefaults.kernel.offset,
           py::arg("regularisation") = kDefaults.regularisation,
           py::arg("n_components") = py::none(),
           py::arg("prediction_regularisation") = kDefaultPredictor.ridge(),
           "kernel: 'rbf' exp(-|a-b|^2 / (2 width^2)), 'polynomial' (a.b + offset)^degree or "
           "'linear' a.b. width: RBF width (> 0); None means the median of the non-zero pairwise "
           "distances of each side's training samples. regularisation: r > 0, the ridge added to "
           "each centred kernel matrix is r * its largest eigenvalue; correlations are at most "
           "1 / (1 + r)^2. n_components: at most this many components (needs n >= "
           "n_components + 1); None keeps all the data support. prediction_regularisation: "
           "ridge of the pre-image regression from canonical coordinates to Y (> 0).")
      .def(
          "fit",
          [](py::object self, const py::object& x, const py::object& y) {
            SharedKcca& kcca = self.cast<SharedKcca&>();
            const RowMatrixXd xs = to_matrix(x, "X");
            const RowMatrixXd ys = to_matrix(y, "Y");
            locked_without_gil(kcca, [&](Kcca& k) { k.fit(xs, ys); });
            return self;
          },
          py::arg("X"), py::arg("Y"),
          "Fits between X (n, p) and Y (n, q), rows paired; returns self. ValueError on bad "
          "input, NumericalError (a RuntimeError) if the fit fails numerically; either way a "
          "previous fit is kept.")
      .def(
          "transform",
          [](SharedKcca& kcca, const py::object& x, const py::object& y) -> py::object {
            const RowMatrixXd xs = to_matrix(x, "X");
            if (y.is_none())
              return to_numpy(locked_without_gil(
                  kcca, [&](Kcca& k) -> Eigen::MatrixXd { return k.transform(xs); }));
            const RowMatrixXd ys = to_matrix(y, "Y");
            Eigen::MatrixXd u, v;
            locked_without_gil(kcca, [&](Kcca& k) {
              u = k.transform(xs);
              v = k.transform_y(ys);
            });
            return py::make_tuple(to_numpy(u), to_numpy(v));
          },
          py::arg("X"), py::arg("Y") = py::none(),
          "Canonical coordinates U (m, c) of X (m, p); with Y (m, q) also, the tuple (U, V). "
          "On the training samples they have zero mean and unit variance (ddof=1).")
      .def(
          "transform_y",
          [](SharedKcca& kcca, const py::object& y) {
            const RowMatrixXd ys = to_matrix(y, "Y");
            return to_numpy(locked_without_gil(
                kcca, [&](Kcca& k) -> Eigen::MatrixXd { return k.transform_y(ys); }));
          },
          py::arg("Y"), "Canonical coordinates V (m, c) of Y samples (m, q).")
      .def(
          "predict",
          [](SharedKcca& kcca, const py::object& x) -> py::object {
            const Array array = as_array(x, "X");
            if (array.ndim() == 1) {  // one sample (p,) -> (q,)
              const RowMatrixXd row =
                  Eigen::Map<const RowMatrixXd>(array.data(), 1, array.shape(0));
              const RowMatrixXd y =
                  locked(kcca, [&](Kcca& k) -> RowMatrixXd { return k.predict(row); });
              return to_numpy(Eigen::VectorXd(y.row(0).transpose()));
            }
            const RowMatrixXd xs = to_matrix(x, "X");
            return to_numpy(locked_without_gil(
                kcca, [&](Kcca& k) -> RowMatrixXd { return k.predict(xs); }));
          },
          py::arg("X"),
          "Predicted Y (m, q) for new X (m, p), or (q,) for one sample (p,): canonical "
          "coordinates of X scaled by the correlations, mapped back to Y by ridge regression on "
          "the training samples.")
      .def_property_readonly("is_fitted", fitted([](const Kcca& k) { return k.is_fitted(); }))
      .def_property_readonly("kernel",
                             [](const SharedKcca& k) { return to_string(k.options().kernel.type); })
      .def_property_readonly("width", [](const SharedKcca& k) { return k.options().kernel.width; },
                             "The requested RBF width; None means the median heuristic.")
      .def_property_readonly("degree",
                             [](const SharedKcca& k) { return k.options().kernel.degree; })
      .def_property_readonly("offset",
                             [](const SharedKcca& k) { return k.options().kernel.offset; })
      .def_property_readonly("regularisation",
                             [](const SharedKcca& k) { return k.options().regularisation; })
      .def_property_readonly("n_samples", fitted([](const Kcca& k) { return k.n_samples(); }),
                             "n of the fit (0 before).")
      .def_property_readonly("n_components",
                             fitted([](const Kcca& k) { return k.n_components(); }),
                             "c, the number of fitted components (0 before a fit).")
      .def_property_readonly("correlations",
                             fitted_array([](const Kcca& k) { return k.correlations(); }),
                             "Canonical correlations (c,), descending, in [0, 1).")
      .def_property_readonly("alpha_x", fitted_array([](const Kcca& k) { return k.alpha_x(); }),
                             "Coefficients of X's kernel expansion (n, c), Eq. (13)'s alpha_1.")
      .def_property_readonly("alpha_y", fitted_array([](const Kcca& k) { return k.alpha_y(); }),
                             "Coefficients of Y's kernel expansion (n, c), Eq. (13)'s alpha_d.")
      .def_property_readonly(
          "training_coordinates_x",
          fitted_array([](const Kcca& k) { return k.training_coordinates_x(); }),
          "Canonical coordinates of the training X (n, c).")
      .def_property_readonly(
          "training_coordinates_y",
          fitted_array([](const Kcca& k) { return k.training_coordinates_y(); }),
          "Canonical coordinates of the training Y (n, c).")
      .def_property_readonly("x_train", fitted_array([](const Kcca& k) { return k.x_train(); }),
                             "Training X (n, p).")
      .def_property_readonly("y_train", fitted_array([](const Kcca& k) { return k.y_train(); }),
                             "Training Y (n, q).")
      .def_property_readonly("width_x",
                             fitted([](const Kcca& k) { return rbf_width(k.kernel_x()); }),
                             "The RBF width used for X (None for other kernels).")
      .def_property_readonly("width_y",
                             fitted([](const Kcca& k) { return rbf_width(k.kernel_y()); }),
                             "The RBF width used for Y (None for other kernels).")
      .def_property_readonly("kappa_x", fitted([](const Kcca& k) { return k.kappa_x(); }),
                             "The ridge r * lambda_max of X's centred kernel matrix.")
      .def_property_readonly("kappa_y", fitted([](const Kcca& k) { return k.kappa_y(); }),
                             "The ridge r * lambda_max of Y's centred kernel matrix.")
      .def("__repr__", [](SharedKcca& k) {
        return locked(k, [](Kcca& x) {
          return "Kcca(kernel='" + to_string(x.options().kernel.type) +
                 "', regularisation=" + std::to_string(x.options().regularisation) +
                 ", n_components=" + std::to_string(x.n_components()) +
                 ", fitted=" + (x.is_fitted() ? "True" : "False") + ")";
        });
      });
}

}  // namespace pi2kcca::bindings
