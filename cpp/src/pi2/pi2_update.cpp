#include "pi2kcca/pi2/pi2_update.hpp"

#include "pi2kcca/common/exp_kernel.hpp"
#include "pi2kcca/common/hot_loop.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pi2kcca {

Pi2Update::Pi2Update(const RowMatrixXd& basis, int n_dofs, int n_rollouts, int n_elites,
                     const SoftmaxSettings& softmax, const Eigen::MatrixXd& control_cost)
    : basis_(basis), n_dofs_(n_dofs), n_rollouts_(n_rollouts), n_elites_(n_elites),
      softmax_(softmax), has_control_cost_(control_cost.size() > 0 && !control_cost.isZero(0.0)),
      control_cost_(control_cost) {
  const int steps = n_steps(), m_basis = n_basis();
  require(steps >= 2 && m_basis >= 2, "the basis matrix must be (N >= 2, M >= 2), got (", steps,
          ", ", m_basis, ")");
  require_finite(basis, "basis matrix");
  require(n_dofs >= 1, "n_dofs must be >= 1, got ", n_dofs);
  require(n_rollouts >= 2, "n_rollouts (K) must be >= 2, got ", n_rollouts);
  require(n_elites >= 1 && n_elites <= n_rollouts, "n_elites (K_e) must be in [1, K = ",
          n_rollouts, "], got ", n_elites);
  // Both, whichever softmax.normalise picks: a bad value is a mistake even where it is unused.
  require_finite(softmax.sharpness, "sharpness h");
  require(softmax.sharpness > 0.0, "sharpness h must be > 0, got ", softmax.sharpness);
  require_finite(softmax.lambda, "lambda");
  require(softmax.lambda > 0.0, "lambda must be > 0, got ", softmax.lambda);

  // The projection M_i = R^-1 b b^T / (b^T R^-1 b) of Eq. (4). With R positive definite its
  // metric is R^-1; with R = 0 (the default) or only semi-definite it is the Euclidean one,
  // which is also what any R = r I gives.
  Eigen::MatrixXd metric = Eigen::MatrixXd::Identity(m_basis, m_basis);
  if (control_cost.size() > 0) {
    require_shape(control_cost, m_basis, m_basis, "control cost R (M x M)");
    require_finite(control_cost, "control cost R");
    require((control_cost - control_cost.transpose()).cwiseAbs().maxCoeff() <=
                1e-12 * std::max(1.0, control_cost.cwiseAbs().maxCoeff()),
            "control cost R must be symmetric");
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(control_cost);
    const double smallest = eigen.eigenvalues().minCoeff();
    require(smallest >= -1e-12 * std::max(1.0, eigen.eigenvalues().maxCoeff()),
            "control cost R must be positive semi-definite, its smallest eigenvalue is ",
            smallest);
    if (smallest > 0.0) metric = control_cost.inverse();
  }
  projector_.resize(steps, m_basis);
  for (int i = 0; i < steps; ++i) {
    const Eigen::VectorXd b = basis.row(i).transpose();
    const Eigen::VectorXd rb = metric * b;
    const double norm = b.dot(rb);
    require(norm > 0.0, "basis row ", i, " is zero: the basis must be active at every step");
    projector_.row(i) = rb.transpose() / norm;
  }
  if (has_control_cost_) {
    r_basis_ = projector_ * control_cost;  // R symmetric: row i = (R p_i)^T
    b_r_b_ = (r_basis_.array() * projector_.array()).rowwise().sum();
  }

  // Time averaging: (N - i) with i = 0 .. N - 1, so the first step weighs most and the last 1.
  time_weights_.resize(steps);
  for (int i = 0; i < steps; ++i) time_weights_[i] = steps - i;
  time_weights_ /= time_weights_.sum();
  average_weights_.resize(steps, m_basis);
  for (int i = 0; i < steps; ++i) {
    const double x = basis.row(i).sum();  // rows of the basis matrix sum to the phase x_i
    average_weights_.row(i) = (steps - i) * basis.row(i) / x;
  }
  for (int m = 0; m < m_basis; ++m) {
    const double total = average_weights_.col(m).sum();
    require(total > 0.0, "basis function ", m, " is never active on the grid");
    average_weights_.col(m) /= total;
  }

  averaged_projector_ = average_weights_.cwiseProduct(projector_);
  basis_columns_ = basis_;

  cost_to_go_.resize(n_rollouts, steps);
  probabilities_.resize(n_elites, steps);
  elite_cost_.resize(n_elites, steps);
  lowest_.resize(steps);
  scale_.resize(steps);
  column_sum_.resize(steps);
  elites_.resize(n_elites);
  order_.resize(n_rollouts);
  elite_noise_.resize(n_elites);
  dot_operands_.resize(std::max<Eigen::Index>(n_elites, basis_.cols()));
  correction_row_.resize(basis_.cols());
  averaged_probabilities_.resize(n_elites);
  coefficients_.resize(steps, n_dofs);
}

namespace {

// The update's loops over time steps, written as plain loops over contiguous buffers so that
// they vectorise (see PI2KCCA_HOT_LOOP); Eigen would be held to SSE2 in a portable build.

// Eq. (5) over the elites, per time step i: P_{e,i} = exp(-s_i (S_{e,i} - min_e S_{e,i})) /
// sum_e (...), with s_i = h / (max_e S - min_e S) (0 when all elites cost the same: uniform P)
// or 1 / lambda. Shifting by the smallest S leaves the softmax unchanged and keeps every
// exponent <= 0, so that exp() cannot overflow and the largest term is 1 at any cost scale.
PI2KCCA_HOT_LOOP void softmax_over_elites(int elites, int steps, bool normalise, double factor,
                                          const double* __restrict cost,
                                          double* __restrict lowest, double* __restrict scale,
                                          double* __restrict sum, double* __restrict p) {
  for (int i = 0; i < steps; ++i) lowest[i] = scale[i] = cost[i];  // scale holds max S first
  for (int e = 1; e < elites; ++e) {
    const double* __restrict row = cost + static_cast<std::ptrdiff_t>(e) * steps;
    for (int i = 0; i < steps; ++i) {
      lowest[i] = row[i] < lowest[i] ? row[i] : lowest[i];
      scale[i] = row[i] > scale[i] ? row[i] : scale[i];
    }
  }
  for (int i = 0; i < steps; ++i) {
    const double range = scale[i] - lowest[i];
    scale[i] = normalise ? (range > 0.0 ? factor / range : 0.0) : factor;
    sum[i] = 0.0;
  }
  for (int e = 0; e < elites; ++e) {
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(e) * steps;
    for (int i = 0; i < steps; ++i) {
      const double value = exp_nonpositive(-(cost[row + i] - lowest[i]) * scale[i]);
      p[row + i] = value;
      sum[i] += value;
    }
  }
  // A range below h / 1.8e308 (costs-to-go within ~1e-307 of each other) makes h / range
  // infinite and 0 * inf NaN above: such steps divide by the range instead.
  for (int i = 0; i < steps; ++i) {
    if (scale[i] - scale[i] == 0.0) continue;  // finite: the usual case
    double highest = lowest[i];
    for (int e = 0; e < elites; ++e) highest = std::max(highest, cost[e * steps + i]);
    const double range = highest - lowest[i];
    sum[i] = 0.0;
    for (int e = 0; e < elites; ++e) {
      const double value = exp_nonpositive(-factor * ((cost[e * steps + i] - lowest[i]) / range));
      p[e * steps + i] = value;
      sum[i] += value;
    }
  }
  // One division per step, not per elite: a division costs as much as a dozen multiplications.
  for (int i = 0; i < steps; ++i) sum[i] = 1.0 / sum[i];
  for (int e = 0; e < elites; ++e) {
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(e) * steps;
    for (int i = 0; i < steps; ++i) p[row + i] *= sum[i];
  }
}

// c_i = sum_e P_{e,i} b_i^T eps_e for the 8 steps from i0 and G elites from e0, added to c: the
// sums over the basis functions for G elites x 8 steps stay in registers (2 G vectors).
template <int G>
[[gnu::always_inline]] inline void coefficient_block(int i0, int e0, int steps, int basis_size,
                                                     const double* __restrict basis,
                                                     const double* __restrict p,
                                                     const double* const* __restrict eps,
                                                     simd::Vec4& c0, simd::Vec4& c1) {
  simd::Vec4 s0[G] = {}, s1[G] = {};
  for (int m = 0; m < basis_size; ++m) {
    const double* column = basis + static_cast<std::ptrdiff_t>(m) * steps + i0;
    const simd::Vec4 b0 = simd::load(column), b1 = simd::load(column + 4);
    for (int g = 0; g < G; ++g) {
      s0[g] += b0 * eps[e0 + g][m];
      s1[g] += b1 * eps[e0 + g][m];
    }
  }
  for (int g = 0; g < G; ++g) {
    const double* pe = p + static_cast<std::ptrdiff_t>(e0 + g) * steps + i0;
    c0 += simd::load(pe) * s0[g];
    c1 += simd::load(pe + 4) * s1[g];
  }
}

// Eq. (4) for one joint with noise constant over the roll-out: the probability-weighted
// projection sum_e P_{e,i} M_i eps_e = p_i c_i with c_i = sum_e P_{e,i} b_i^T eps_e, for every
// step i (N x M x K_e multiply-adds). basis: N x M by columns (column m contiguous over i);
// eps[e]: elite e's M noise values. Every c_i adds in the same order (m, then e), in the blocks
// and in the last steps alike.
PI2KCCA_HOT_LOOP void projected_coefficients(int steps, int basis_size, int elites,
                                             const double* __restrict basis,
                                             const double* __restrict p,
                                             const double* const* __restrict eps,
                                             double* __restrict coefficients) {
  int i0 = 0;
  for (; i0 + 8 <= steps; i0 += 8) {
    simd::Vec4 c0 = {}, c1 = {};
    int e0 = 0;
    for (; e0 + 4 <= elites; e0 += 4)
      coefficient_block<4>(i0, e0, steps, basis_size, basis, p, eps, c0, c1);
    switch (elites - e0) {
      case 3: coefficient_block<3>(i0, e0, steps, basis_size, basis, p, eps, c0, c1); break;
      case 2: coefficient_block<2>(i0, e0, steps, basis_size, basis, p, eps, c0, c1); break;
      case 1: coefficient_block<1>(i0, e0, steps, basis_size, basis, p, eps, c0, c1); break;
      default: break;
    }
    simd::store(coefficients + i0, c0);
    simd::store(coefficients + i0 + 4, c1);
  }
  for (; i0 < steps; ++i0) {
    double c = 0.0;
    for (int e = 0; e < elites; ++e) {
      double s = 0.0;
      for (int m = 0; m < basis_size; ++m)
        s += basis[static_cast<std::ptrdiff_t>(m) * steps + i0] * eps[e][m];
      c += p[static_cast<std::ptrdiff_t>(e) * steps + i0] * s;
    }
    coefficients[i0] = c;
  }
}

// out[j] = sum_i a_i b_{j,i} for `count` vectors b_j against one a: each with eight running
// partial sums, so that the loop vectorises and the order of the additions, hence the result,
// is fixed (the same for any count); up to four at a time, whose independent sums hide each
// other's latency and share the loads of a.
PI2KCCA_HOT_LOOP void dots(int n, const double* __restrict a, const double* const* __restrict b,
                           int count, double* __restrict out) {
  constexpr int kWidth = 8, kAtOnce = 4;
  for (int j0 = 0; j0 < count; j0 += kAtOnce) {
    const int group = std::min(kAtOnce, count - j0);
    double partial[kAtOnce][kWidth] = {};
    int i0 = 0;
    for (; i0 + kWidth <= n; i0 += kWidth)
      for (int g = 0; g < kAtOnce; ++g) {
        if (g >= group) break;
        const double* __restrict bg = b[j0 + g];
        for (int w = 0; w < kWidth; ++w) partial[g][w] += a[i0 + w] * bg[i0 + w];
      }
    for (int g = 0; g < group; ++g) {
      double total = 0.0;
      for (int i = i0; i < n; ++i) total += a[i] * b[j0 + g][i];
      for (int w = 0; w < kWidth; ++w) total += partial[g][w];
      out[j0 + g] = total;
    }
  }
}

}  // namespace

void Pi2Update::compute(const Eigen::Ref<const RowMatrixXd>& costs, const Eigen::MatrixXd& mean,
                        const Eigen::Ref<const Eigen::MatrixXd>& noise, bool time_varying,
                        Eigen::MatrixXd& correction) {
  const int steps = n_steps(), m_basis = n_basis(), K = n_rollouts_, D = n_dofs_;
  require_shape(costs, K, steps, "costs (K x N)");
  require_shape(mean, D, m_basis, "mean weights (D x M)");
  require_shape(noise, m_basis, time_varying ? K * steps * D : K * D, "noise");
  // Column of eps_{k,d} (at step i when the noise varies over the roll-out).
  auto column = [&](int k, int i, int d) {
    return time_varying ? (k * steps + i) * D + d : k * D + d;
  };

  // Eq. (3): the cost-to-go, a reverse cumulative sum of the per-step costs plus the control
  // cost 0.5 (w + M_j eps)^T R (w + M_j eps). With M_j eps = c p_j, c = b_j^T eps, this is
  // w^T R w + 2 c w^T R p_j + c^2 p_j^T R p_j: O(M) per step, not O(M^2).
  if (has_control_cost_) {
    cost_to_go_ = costs;
    for (int k = 0; k < K; ++k)
      for (int d = 0; d < D; ++d) {
        const double wrw = mean.row(d) * control_cost_ * mean.row(d).transpose();
        for (int j = 0; j < steps; ++j) {
          const double c = basis_.row(j).dot(noise.col(column(k, j, d)));
          cost_to_go_(k, j) += 0.5 * (wrw + 2.0 * c * r_basis_.row(j).dot(mean.row(d)) +
                                      c * c * b_r_b_[j]);
        }
      }
  }
  // The K sums run side by side, so that each addition need not wait for the previous one.
  // Without a control cost the copy of the costs is the same pass.
  const RowMatrixXd& own = cost_to_go_;
  const auto immediate = [&](int k, int i) { return has_control_cost_ ? own(k, i) : costs(k, i); };
  for (int k = 0; k < K; ++k) cost_to_go_(k, steps - 1) = immediate(k, steps - 1);
  for (int i = steps - 2; i >= 0; --i)
    for (int k = 0; k < K; ++k) cost_to_go_(k, i) = immediate(k, i) + cost_to_go_(k, i + 1);

  // The K_e elites: the roll-outs of lowest total cost, best first (ties by index, so that the
  // selection is deterministic).
  std::iota(order_.begin(), order_.end(), 0);
  std::partial_sort(order_.begin(), order_.begin() + n_elites_, order_.end(), [&](int a, int b) {
    return cost_to_go_(a, 0) < cost_to_go_(b, 0) ||
           (cost_to_go_(a, 0) == cost_to_go_(b, 0) && a < b);
  });
  std::copy(order_.begin(), order_.begin() + n_elites_, elites_.begin());

  // Eq. (5), per time step over the elites.
  for (int e = 0; e < n_elites_; ++e) elite_cost_.row(e) = cost_to_go_.row(elites_[e]);
  softmax_over_elites(n_elites_, steps, softmax_.normalise,
                      softmax_.normalise ? softmax_.sharpness : 1.0 / softmax_.lambda,
                      elite_cost_.data(), lowest_.data(), scale_.data(), column_sum_.data(),
                      probabilities_.data());
  // Finite costs whose sums overflow (per-step costs near 1e308) give inf - inf in Eq. (5).
  if (!all_finite(probabilities_.data(), probabilities_.size()))
    fail("the costs-to-go of Eq. (3) overflow: the largest |S| is ",
         cost_to_go_.cwiseAbs().maxCoeff(), "; each roll-out's costs must sum to a finite "
         "double (below 1.8e308): scale the costs down");

  // sum_i w_i P_{e,i} with the (N - i) weights of Eq. (7), for PI^2-CMA.
  for (int e = 0; e < n_elites_; ++e) dot_operands_[e] = probabilities_.row(e).data();
  dots(steps, time_weights_.data(), dot_operands_.data(), n_elites_,
       averaged_probabilities_.data());

  // Eq. (4): M_i sum_e P_{e,i} eps_{e,d} = p_i c_{d,i} with c_{d,i} = sum_e P_{e,i} b_i^T eps_e
  // and p_i the projector row; the time average per basis function m is then
  // sum_i A_{i,m} p_{i,m} c_{d,i}, with A the averaging weights.
  for (int d = 0; d < D; ++d) {
    if (!time_varying) {
      for (int e = 0; e < n_elites_; ++e)
        elite_noise_[e] = noise.col(column(elites_[e], 0, d)).data();
      projected_coefficients(steps, m_basis, n_elites_, basis_columns_.data(),
                             probabilities_.data(), elite_noise_.data(),
                             coefficients_.col(d).data());
    } else {
      for (int i = 0; i < steps; ++i) {
        double c = 0.0;
        for (int e = 0; e < n_elites_; ++e)
          c += probabilities_(e, i) * basis_.row(i).dot(noise.col(column(elites_[e], i, d)));
        coefficients_(i, d) = c;
      }
    }
    for (int m = 0; m < m_basis; ++m) dot_operands_[m] = averaged_projector_.col(m).data();
    dots(steps, coefficients_.col(d).data(), dot_operands_.data(), m_basis,
         correction_row_.data());
    for (int m = 0; m < m_basis; ++m) correction(d, m) = correction_row_[m];
  }
}

RowMatrixXd Pi2Update::step_corrections(int d) const {
  require(d >= 0 && d < n_dofs_, "joint index must be in [0, ", n_dofs_, "), got ", d);
  return coefficients_.col(d).asDiagonal() * projector_;
}

}  // namespace pi2kcca
