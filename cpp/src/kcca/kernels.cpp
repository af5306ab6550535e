#include "pi2kcca/kcca/kernels.hpp"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace pi2kcca {

namespace {

// The median of the non-zero pairwise distances of n samples, in any order (the median of a
// set does not depend on it); reorders `distances`.
double median_of_distances(std::vector<double>& distances, Eigen::Index n,
                           const std::string& name) {
  require(!distances.empty(), "all ", n, " rows of ", name,
          " are identical: the median heuristic (and KCCA) needs samples that differ");
  // Duplicates are left out so that a few repeated samples cannot make the width zero.
  const size_t mid = distances.size() / 2;
  std::nth_element(distances.begin(), distances.begin() + mid, distances.end());
  const double upper = distances[mid];
  if (distances.size() % 2 == 1) return upper;
  const double lower = *std::max_element(distances.begin(), distances.begin() + mid);
  return 0.5 * (lower + upper);
}

}  // namespace

KernelType parse_kernel_type(const std::string& name) {
  if (name == "linear") return KernelType::kLinear;
  if (name == "polynomial") return KernelType::kPolynomial;
  if (name == "rbf") return KernelType::kRbf;
  fail("kernel must be 'linear', 'polynomial' or 'rbf', got '", name, "'");
}

std::string to_string(KernelType type) {
  switch (type) {
    case KernelType::kLinear:
      return "linear";
    case KernelType::kPolynomial:
      return "polynomial";
    case KernelType::kRbf:
      return "rbf";
  }
  return "unknown";
}

Kernel::Kernel(KernelType type, double width, int degree, double offset)
    : type_(type), width_(0.0), degree_(degree), offset_(offset), half_inverse_square_width_(0.0) {
  if (type_ == KernelType::kRbf) {
    require(std::isfinite(width) && width > 0.0, "kernel width must be finite and > 0, got ",
            width);
    width_ = width;
    half_inverse_square_width_ = 0.5 / (width * width);
  }
  if (type_ == KernelType::kPolynomial) {
    require(degree >= 1, "polynomial kernel degree must be >= 1, got ", degree);
    require(std::isfinite(offset) && offset >= 0.0,
            "polynomial kernel offset must be finite and >= 0, got ", offset);
  }
}

Kernel Kernel::resolve(const KernelSpec& spec, const Eigen::Ref<const RowMatrixXd>& samples) {
  if (spec.type != KernelType::kRbf) return Kernel(spec.type, 0.0, spec.degree, spec.offset);
  if (spec.width) return Kernel(spec.type, *spec.width, spec.degree, spec.offset);
  return Kernel(spec.type, median_pairwise_distance(samples), spec.degree, spec.offset);
}

std::pair<Kernel, RowMatrixXd> Kernel::resolve_with_matrix(
    const KernelSpec& spec, const Eigen::Ref<const RowMatrixXd>& samples) {
  if (spec.type != KernelType::kRbf) {
    Kernel kernel = resolve(spec, samples);
    RowMatrixXd k = kernel.matrix(samples, samples);
    return {kernel, std::move(k)};
  }
  // Until the width is known, the strict upper triangle of k holds the squared distances
  // |s_i - s_j|^2: the very sums that median_pairwise_distance takes the square root of and
  // that operator() forms, (a - b).squaredNorm(). |s_j - s_i|^2 is |s_i - s_j|^2 to the bit
  // (each difference only changes sign), so the matrix is symmetric to the bit as well.
  const Eigen::Index n = samples.rows();
  RowMatrixXd k(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      k(i, j) = (samples.row(i) - samples.row(j)).squaredNorm();
  double width = 0.0;
  if (spec.width) {
    width = *spec.width;
  } else {
    std::vector<double> distances;
    distances.reserve(static_cast<size_t>(n * (n - 1) / 2));
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i + 1; j < n; ++j) {
        const double d = Eigen::numext::sqrt(k(i, j));  // as norm() takes it
        if (d > 0.0) distances.push_back(d);
      }
    width = median_of_distances(distances, n, "samples");
  }
  const Kernel kernel(spec.type, width, spec.degree, spec.offset);
  for (Eigen::Index i = 0; i < n; ++i) {
    // The diagonal as matrix() computes it (exp(-0 / (2 width^2)), NaN if 1 / width^2 overflows).
    k(i, i) = kernel(samples.row(i), samples.row(i));
    for (Eigen::Index j = i + 1; j < n; ++j)
      k(i, j) = k(j, i) = kernel.rbf_of_squared_distance(k(i, j));
  }
  return {kernel, std::move(k)};
}

RowMatrixXd Kernel::matrix(const Eigen::Ref<const RowMatrixXd>& a,
                           const Eigen::Ref<const RowMatrixXd>& b) const {
  require(a.cols() == b.cols(), "kernel arguments must have the same number of columns, got ",
          a.cols(), " and ", b.cols());
  RowMatrixXd k(a.rows(), b.rows());
  if (type_ != KernelType::kRbf) {
    k.noalias() = a * b.transpose();
    if (type_ == KernelType::kPolynomial)
      k = (k.array() + offset_).pow(static_cast<double>(degree_)).matrix();
    return k;
  }
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < b.rows(); ++j) k(i, j) = (*this)(a.row(i), b.row(j));
  return k;
}

double median_pairwise_distance(const Eigen::Ref<const RowMatrixXd>& samples,
                                const std::string& name) {
  const Eigen::Index n = samples.rows();
  std::vector<double> distances;
  distances.reserve(static_cast<size_t>(n * (n - 1) / 2));
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double d = (samples.row(i) - samples.row(j)).norm();
      if (d > 0.0) distances.push_back(d);
    }
  return median_of_distances(distances, n, name);
}

}  // namespace pi2kcca
