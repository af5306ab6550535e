#include <pybind11/stl.h>

#include "numpy.hpp"
#include "pi2kcca/common/time_grid.hpp"

namespace pi2kcca::bindings {

Array as_array(const py::handle& obj, const std::string& name) {
  // numpy's cast to float64 would drop the imaginary part of complex numbers (with a warning
  // only) and parse strings as numbers: refuse those kinds, naming the dtype.
  const py::array any = py::array::ensure(obj);
  if (any) {
    const char kind = any.dtype().kind();
    if (kind == 'c' || kind == 'U' || kind == 'S' || kind == 'V' || kind == 'M' || kind == 'm')
      fail(name, " must be an array of numbers, got an array of dtype ",
           std::string(py::str(any.dtype())), " (complex numbers and text are not converted)");
  }
  Array array = Array::ensure(any ? py::handle(any) : obj);  // clears the Python error on failure
  if (!array) {
    std::string text;
    try {
      text = py::repr(obj);
    } catch (const py::error_already_set&) {  // an object whose repr fails: name its type only
    }
    if (text.size() > 80) text = text.substr(0, 77) + "...";
    fail(name, " must be an array of numbers, got ", std::string(py::str(py::type::of(obj))), " ",
         text);
  }
  return array;
}

void require_dims(const Array& array, const std::string& name, std::vector<py::ssize_t> shape) {
  auto describe = [](const std::vector<py::ssize_t>& extents, bool wildcard) {
    std::string text = "(";
    for (size_t i = 0; i < extents.size(); ++i) {
      text += (wildcard && extents[i] < 0) ? "any" : std::to_string(extents[i]);
      if (i + 1 < extents.size() || extents.size() == 1) text += ", ";
    }
    if (extents.size() == 1) text.resize(text.size() - 1);
    return text + ")";
  };
  std::vector<py::ssize_t> actual(array.shape(), array.shape() + array.ndim());
  bool ok = static_cast<size_t>(array.ndim()) == shape.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || shape[i] == actual[i];
  if (!ok) fail(name, " must have shape ", describe(shape, true), ", got ", describe(actual, false));
}

Eigen::VectorXd to_vector(const py::handle& obj, const std::string& name, py::ssize_t size) {
  const Array array = as_array(obj, name);
  require_dims(array, name, {size});
  return Eigen::Map<const Eigen::VectorXd>(array.data(), array.shape(0));
}

RowMatrixXd to_matrix(const py::handle& obj, const std::string& name, py::ssize_t rows,
                      py::ssize_t cols) {
  const Array array = as_array(obj, name);
  require_dims(array, name, {rows, cols});
  return Eigen::Map<const RowMatrixXd>(array.data(), array.shape(0), array.shape(1));
}

namespace {

// Row n of the buffer holds roll-outs 0..K-1 side by side, the D values of roll-out k at
// n W + k D (W >= K D, the buffer's width); the output holds roll-out k's N rows of D in turn
// and is written in order (the buffer, a few hundred kB, stays in cache). D is a template parameter where it is small, so that each
// D-value move is a few instructions rather than a call to memmove (4 ns each: with them the
// copy took 3-4x a numpy copy of the same data).
template <int D>
void copy_batch(const double* src, py::ssize_t width, py::ssize_t steps, int batch_size,
                int n_dofs, double* dst) {
  const int dofs = D > 0 ? D : n_dofs;
  for (int k = 0; k < batch_size; ++k) {
    const double* row = src + static_cast<py::ssize_t>(k) * dofs;
    for (py::ssize_t n = 0; n < steps; ++n, row += width, dst += dofs)
      for (int d = 0; d < dofs; ++d) dst[d] = row[d];
  }
}

}  // namespace

py::array_t<double> batch_to_numpy(const RowMatrixXd& buffer, int batch_size, int n_dofs) {
  const py::ssize_t steps = buffer.rows(), width = buffer.cols();
  py::array_t<double> out({static_cast<py::ssize_t>(batch_size), steps,
                           static_cast<py::ssize_t>(n_dofs)});
  double* dst = out.mutable_data();
  const double* src = buffer.data();
  switch (n_dofs) {
    case 1: copy_batch<1>(src, width, steps, batch_size, n_dofs, dst); break;
    case 2: copy_batch<2>(src, width, steps, batch_size, n_dofs, dst); break;
    case 3: copy_batch<3>(src, width, steps, batch_size, n_dofs, dst); break;
    case 4: copy_batch<4>(src, width, steps, batch_size, n_dofs, dst); break;
    case 5: copy_batch<5>(src, width, steps, batch_size, n_dofs, dst); break;
    case 6: copy_batch<6>(src, width, steps, batch_size, n_dofs, dst); break;
    case 7: copy_batch<7>(src, width, steps, batch_size, n_dofs, dst); break;
    default: copy_batch<0>(src, width, steps, batch_size, n_dofs, dst); break;
  }
  return out;
}

void bind_common(py::module_& m) {
  py::class_<TimeGrid>(m, "TimeGrid",
                       "The time grid t_n = n dt, n = 0 .. n_steps - 1, of a movement. The "
                       "duration must be a whole number of steps.")
      .def(py::init<double, double>(), py::arg("duration"), py::arg("dt"))
      .def_property_readonly("duration", &TimeGrid::duration, "Duration in seconds.")
      .def_property_readonly("dt", &TimeGrid::dt, "Time step in seconds.")
      .def_property_readonly("n_steps", &TimeGrid::n_steps, "Number of time points N.")
      .def_property_readonly(
          "times",
          [](const TimeGrid& g) {
            Eigen::VectorXd t(g.n_steps());
            for (int n = 0; n < g.n_steps(); ++n) t[n] = g.time(n);
            return to_numpy(t);
          },
          "The grid's times (N,).")
      .def("index_of", [](const TimeGrid& g, double t) { return g.index_of(t); }, py::arg("t"),
           "The step n with t_n == t; ValueError if t is off the grid or outside the movement.")
      .def("__repr__", [](const TimeGrid& g) {
        return "TimeGrid(duration=" + std::to_string(g.duration()) +
               ", dt=" + std::to_string(g.dt()) + ")";
      });
}

}  // namespace pi2kcca::bindings
