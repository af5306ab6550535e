#pragma once
// Input validation shared by every module. Bad input throws std::invalid_argument (ValueError
// in Python) with a message that names the value and what was expected.

#include <Eigen/Core>

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace pi2kcca {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace detail {
// Numbers in messages are written in their shortest exact form: 2.9, not 2.8999999999999999.
template <typename Part>
void append(std::ostringstream& out, const Part& part) {
  if constexpr (std::is_floating_point_v<Part>) {
    char buffer[32];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, static_cast<double>(part));
    out.write(buffer, result.ptr - buffer);
  } else {
    out << part;
  }
}
}  // namespace detail

/// Builds a message from streamable parts: fail("dt must be > 0, got ", dt).
template <typename... Parts>
[[noreturn]] void fail(const Parts&... parts) {
  std::ostringstream out;
  (detail::append(out, parts), ...);
  throw std::invalid_argument(out.str());
}

template <typename... Parts>
void require(bool condition, const Parts&... parts) {
  if (!condition) fail(parts...);
}

/// Whether all n doubles from `data` are finite: a vectorised pass (checks.cpp), for the checks
/// on every iteration's costs and probabilities.
bool all_finite(const double* data, std::ptrdiff_t n);

/// Throws unless every entry of `m` is finite; names the first bad entry.
template <typename Derived>
void require_finite(const Eigen::DenseBase<Derived>& m, const std::string& name) {
  if constexpr (bool(Derived::Flags & Eigen::DirectAccessBit) &&
                std::is_same_v<typename Derived::Scalar, double>) {
    const Derived& d = m.derived();  // contiguous storage: the fast pass first
    if (d.innerStride() == 1 && d.outerStride() == d.innerSize() &&
        all_finite(d.data(), d.size()))
      return;
  }
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      if (!std::isfinite(m(r, c)))
        fail(name, " must be finite, but entry (", r, ", ", c, ") is ", m(r, c));
}

inline void require_finite(double value, const std::string& name) {
  if (!std::isfinite(value)) fail(name, " must be finite, got ", value);
}

template <typename Derived>
void require_shape(const Eigen::DenseBase<Derived>& m, Eigen::Index rows, Eigen::Index cols,
                   const std::string& name) {
  if (m.rows() != rows || m.cols() != cols)
    fail(name, " must have shape (", rows, ", ", cols, "), got (", m.rows(), ", ", m.cols(), ")");
}

template <typename Derived>
void require_size(const Eigen::DenseBase<Derived>& v, Eigen::Index size, const std::string& name) {
  if (v.size() != size) fail(name, " must have ", size, " entries, got ", v.size());
}

/// A vector as a person would write it, "(0.3, 1.2, 0)": 6 significant digits, for messages
/// about values that need not be read back to the last bit.
template <typename Derived>
std::string format_vector(const Eigen::DenseBase<Derived>& v) {
  std::ostringstream out;
  out.precision(6);
  out << "(";
  for (Eigen::Index i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
  out << ")";
  return out.str();
}

/// Throws std::invalid_argument unless `r` is a finite rotation matrix (orthonormal to 1e-6,
/// determinant +1): "<name> must be a rotation matrix (orthonormal, determinant +1)".
void require_rotation(const Eigen::Matrix3d& r, const std::string& name);

/// The most memory one object of pi2kcca allocates for its buffers (a DmpRollout, an Optimizer):
/// 16 GiB, or half of this machine's physical memory if that is less. Sizes beyond it are a
/// mistake (a batch of a billion roll-outs), refused before anything is allocated.
double max_workspace_bytes();

/// Throws std::invalid_argument if `bytes` (computed in double, so that it cannot overflow) is
/// more than max_workspace_bytes(): "<what> needs 36 GB of buffers; at most 12 GB ...".
void require_workspace(double bytes, const std::string& what);

}  // namespace pi2kcca
