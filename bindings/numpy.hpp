#pragma once
// Argument adaptation between numpy and Eigen: any array-like of real numbers is accepted (any
// dtype that is not complex, a string, a date or a record; any memory order: non-contiguous and
// Fortran-ordered arrays are copied to C order), and a wrong shape or type raises ValueError
// naming the argument (pybind11's own casters would raise TypeError with the whole signature
// instead).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>

#include <string>
#include <vector>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/cost/via_point_cost.hpp"

namespace pi2kcca::bindings {

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

/// np.asarray(obj, dtype=float64, order="C") with a clear error naming `name` for input that is
/// not real numbers (complex and string dtypes are refused, not cast).
Array as_array(const py::handle& obj, const std::string& name);
/// Checks the number of dimensions and, where given (>= 0), each extent.
void require_dims(const Array& array, const std::string& name, std::vector<py::ssize_t> shape);

Eigen::VectorXd to_vector(const py::handle& obj, const std::string& name, py::ssize_t size = -1);
RowMatrixXd to_matrix(const py::handle& obj, const std::string& name, py::ssize_t rows = -1,
                      py::ssize_t cols = -1);

/// A copy as a numpy array: 1-D for a column vector, 2-D (C order) otherwise.
template <typename Derived>
py::array_t<double> to_numpy(const Eigen::MatrixBase<Derived>& m) {
  if constexpr (Derived::ColsAtCompileTime == 1) {
    py::array_t<double> out(m.size());
    Eigen::Map<Eigen::VectorXd>(out.mutable_data(), m.size()) = m;
    return out;
  } else {
    py::array_t<double> out({m.rows(), m.cols()});
    Eigen::Map<RowMatrixXd>(out.mutable_data(), m.rows(), m.cols()) = m;
    return out;
  }
}
/// `array` marked read-only (numpy's flags.writeable = False): for a copy of state that
/// Python must not take for a view it can write through.
inline py::array_t<double> read_only(py::array_t<double> array) {
  array.attr("flags").attr("writeable") = false;
  return array;
}

/// Eq. (17)'s parts as a dict (acceleration, forcing, via, end, total); in bind_cost.cpp.
py::dict to_dict(const CostBreakdown& breakdown);

/// A copy of an N x (K D) row-major buffer as a (K, N, D) array.
py::array_t<double> batch_to_numpy(const RowMatrixXd& buffer, int batch_size, int n_dofs);

}  // namespace pi2kcca::bindings
