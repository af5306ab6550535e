#pragma once
// Kernels for KCCA (Section 4.1-4.2): k(a, b) = phi(a)^T phi(b) for samples stored as rows.
//
//   linear      k(a, b) = a^T b
//   polynomial  k(a, b) = (a^T b + offset)^degree
//   rbf         k(a, b) = exp(-|a - b|^2 / (2 width^2))
//
// The RBF width defaults to the median heuristic: the median of the non-zero pairwise
// Euclidean distances between the training rows (docs/algorithms.md, "KCCA (Section 4.2)").

#include <Eigen/Core>

#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include "pi2kcca/common/checks.hpp"

namespace pi2kcca {

enum class KernelType { kLinear, kPolynomial, kRbf };

/// "linear", "polynomial" or "rbf"; anything else throws std::invalid_argument.
KernelType parse_kernel_type(const std::string& name);
std::string to_string(KernelType type);

/// What the user asks for; Kernel::resolve turns it into a kernel function for given samples.
struct KernelSpec {
  KernelType type = KernelType::kRbf;
  /// RBF width (> 0); unset means the median heuristic on the training samples. Other kernels
  /// ignore it.
  std::optional<double> width;
  /// Polynomial degree (>= 1).
  int degree = 2;
  /// Polynomial offset (>= 0, so that the kernel is positive semi-definite).
  double offset = 1.0;
};

/// A kernel function with every parameter fixed.
class Kernel {
 public:
  /// Validates the parameters; `width` is used by the RBF kernel only.
  Kernel(KernelType type, double width, int degree, double offset);
  /// The kernel of `spec` for these training samples (n x p): the RBF width, if unset, is the
  /// median heuristic on them.
  static Kernel resolve(const KernelSpec& spec, const Eigen::Ref<const RowMatrixXd>& samples);
  /// resolve(spec, samples) and its training matrix matrix(samples, samples) (n x n) at once,
  /// the same to the bit: the RBF kernel computes each pairwise squared distance once, for the
  /// median heuristic and the matrix both, and fills the symmetric matrix from one triangle.
  static std::pair<Kernel, RowMatrixXd> resolve_with_matrix(
      const KernelSpec& spec, const Eigen::Ref<const RowMatrixXd>& samples);

  KernelType type() const { return type_; }
  /// RBF width; 0 for the other kernels.
  double width() const { return width_; }
  int degree() const { return degree_; }
  double offset() const { return offset_; }

  /// k(a, b) for two samples of equal length.
  template <typename A, typename B>
  double operator()(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) const {
    switch (type_) {
      case KernelType::kLinear:
        return a.dot(b);
      case KernelType::kPolynomial:
        return std::pow(a.dot(b) + offset_, degree_);
      case KernelType::kRbf:
        return rbf_of_squared_distance((a - b).squaredNorm());
    }
    return 0.0;  // unreachable
  }

  /// The kernel matrix K_ij = k(a_i, b_j) between the rows of a (m x p) and b (n x p): (m x n).
  RowMatrixXd matrix(const Eigen::Ref<const RowMatrixXd>& a,
                     const Eigen::Ref<const RowMatrixXd>& b) const;

 private:
  // The RBF kernel of two samples |a - b|^2 apart: the one expression operator() and
  // resolve_with_matrix share, so that both give the same bits.
  double rbf_of_squared_distance(double squared_distance) const {
    return std::exp(-squared_distance * half_inverse_square_width_);
  }

  KernelType type_;
  double width_;
  int degree_;
  double offset_;
  double half_inverse_square_width_;  // 1 / (2 width^2), RBF only
};

/// The median of the non-zero Euclidean distances between distinct rows of `samples` (n x p);
/// throws std::invalid_argument if all rows are equal. `name` names the samples in the message.
double median_pairwise_distance(const Eigen::Ref<const RowMatrixXd>& samples,
                                const std::string& name = "samples");

}  // namespace pi2kcca
