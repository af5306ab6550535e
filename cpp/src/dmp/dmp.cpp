#include "pi2kcca/dmp/dmp.hpp"

#include "pi2kcca/common/hot_loop.hpp"

#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace pi2kcca {

namespace {

constexpr double kNegligibleActivation = 1e-100;

// Bounds on the gains that keep every roll-out finite. alpha_y and beta_y enter Eq. (1) as the
// stiffness alpha_y beta_y / tau^2 and damping alpha_y / tau of the transformation system; up to
// 1e6 each (the paper uses 25 and 6.25) its exact discretisation stays finite, while 1e100
// overflows it. alpha_x sets the last centre exp(-alpha_x): beyond 100 the widths of the last
// basis functions (about its gap) square to less than the smallest double, and the activations
// become 0 / 0.
constexpr double kMaxGain = 1e6;
constexpr double kMaxAlphaX = 100.0;

// Centres equally spaced in time over [0, tau], mapped to phase: c_i = exp(-alpha_x t_i / tau).
// Widths make neighbours intersect at height `overlap`: exp(-(gap/2)^2 / (2 sigma^2)) = overlap.
void lay_out_basis(int n_basis, double alpha_x, double overlap, Eigen::VectorXd& centres,
                   Eigen::VectorXd& widths) {
  centres.resize(n_basis);
  widths.resize(n_basis);
  for (int i = 0; i < n_basis; ++i)
    centres[i] = std::exp(-alpha_x * static_cast<double>(i) / (n_basis - 1));
  const double denominator = 2.0 * std::sqrt(-2.0 * std::log(overlap));
  for (int i = 0; i < n_basis; ++i) {
    const double gap = i + 1 < n_basis ? centres[i] - centres[i + 1] : centres[i - 1] - centres[i];
    widths[i] = gap / denominator;
  }
}

}  // namespace

Dmp::Dmp(const Eigen::VectorXd& y0, const Eigen::VectorXd& goal, double tau,
         const DmpConfig& config)
    : y0_(y0), goal_(goal), tau_(tau), alpha_y_(config.alpha_y),
      beta_y_(config.beta_y ? *config.beta_y : config.alpha_y / 4.0), alpha_x_(config.alpha_x) {
  require(config.n_basis >= 2, "n_basis (M) must be >= 2, got ", config.n_basis);
  require(config.basis_overlap > 0.0 && config.basis_overlap < 1.0,
          "basis_overlap must be in (0, 1), got ", config.basis_overlap);
  require(config.alpha_x > 0.0 && config.alpha_x <= kMaxAlphaX, "alpha_x must be in (0, ",
          kMaxAlphaX, "], got ", config.alpha_x);
  // Sizes in double first, before anything is allocated: a billion basis functions, or a million
  // joints times 10,000, is a mistake, not a request for 16 GB.
  require_workspace(8.0 * (2.0 + static_cast<double>(y0.size())) * config.n_basis,
                    "a Dmp of n_basis " + std::to_string(config.n_basis) + " (M) x " +
                        std::to_string(y0.size()) + " joints");
  lay_out_basis(config.n_basis, config.alpha_x, config.basis_overlap, centres_, widths_);
  weights_ = Eigen::MatrixXd::Zero(y0.size(), config.n_basis);
  validate();
}

Dmp::Dmp(const Eigen::VectorXd& y0, const Eigen::VectorXd& goal, double tau, double alpha_y,
         double beta_y, double alpha_x, const Eigen::VectorXd& centres,
         const Eigen::VectorXd& widths, const Eigen::MatrixXd& weights)
    : y0_(y0), goal_(goal), tau_(tau), alpha_y_(alpha_y), beta_y_(beta_y), alpha_x_(alpha_x),
      centres_(centres), widths_(widths), weights_(weights) {
  validate();
}

void Dmp::validate() const {
  require(y0_.size() >= 1, "y0 must have at least one joint");
  require_size(goal_, y0_.size(), "goal");
  require_finite(y0_, "y0");
  require_finite(goal_, "goal");
  require_finite(tau_, "tau");
  require(tau_ > 0.0, "tau must be > 0 s, got ", tau_);
  // Eq. (1) divides by tau and tau^2 and scales the forcing term by g - y0: each must stay a
  // finite double, or every roll-out would be inf or NaN.
  require(std::isfinite(1.0 / (tau_ * tau_)), "tau = ", tau_,
          " s is too small: 1 / tau^2 overflows a double");
  for (Eigen::Index d = 0; d < y0_.size(); ++d)
    require(std::isfinite(goal_[d] - y0_[d]), "goal - y0 of joint ", d,
            " overflows a double: y0 = ", y0_[d], ", goal = ", goal_[d]);
  // The comparisons are false for NaN, so NaN is refused too.
  require(alpha_y_ > 0.0 && alpha_y_ <= kMaxGain, "alpha_y must be in (0, ", kMaxGain, "], got ",
          alpha_y_);
  require(beta_y_ > 0.0 && beta_y_ <= kMaxGain, "beta_y must be in (0, ", kMaxGain, "], got ",
          beta_y_);
  require(alpha_x_ > 0.0 && alpha_x_ <= kMaxAlphaX, "alpha_x must be in (0, ", kMaxAlphaX,
          "], got ", alpha_x_);
  require(centres_.size() >= 2, "n_basis (M) must be >= 2, got ", centres_.size());
  require_size(widths_, centres_.size(), "widths");
  require_finite(centres_, "centres");
  require_finite(widths_, "widths");
  require((widths_.array() > 0.0).all(), "basis widths must all be > 0");
  require_shape(weights_, y0_.size(), centres_.size(), "weights (D x M)");
  require_finite(weights_, "weights");
}

void Dmp::set_weights(const Eigen::MatrixXd& weights) {
  require_shape(weights, n_dofs(), n_basis(), "weights (D x M)");
  require_finite(weights, "weights");
  weights_ = weights;
}

Eigen::VectorXd Dmp::forcing_scale() const {
  Eigen::VectorXd scale = goal_ - y0_;
  for (Eigen::Index d = 0; d < scale.size(); ++d)
    if (std::abs(scale[d]) <= kStillJointTolerance) scale[d] = 0.0;
  return scale;
}

double Dmp::phase(double t) const { return std::exp(-alpha_x_ * t / tau_); }

Eigen::VectorXd Dmp::normalised_basis(double x) const {
  Eigen::ArrayXd psi =
      (-(x - centres_.array()).square() / (2.0 * widths_.array().square())).exp();
  const double total = psi.sum();
  // Far outside the centres every activation underflows; the forcing term is then zero.
  if (!(total > 0.0)) return Eigen::VectorXd::Zero(n_basis());
  // Activations below 1e-100 are set to zero: they change nothing measurable, but as subnormal
  // numbers they would slow every product with the basis by two orders of magnitude.
  return (psi / total > kNegligibleActivation).select(psi / total, 0.0).matrix();
}

RowMatrixXd Dmp::basis_matrix(const TimeGrid& grid) const {
  RowMatrixXd basis(grid.n_steps(), n_basis());
  for (int n = 0; n < grid.n_steps(); ++n) {
    const double x = phase(grid.time(n));
    basis.row(n) = x * normalised_basis(x).transpose();
  }
  return basis;
}

Trajectory Dmp::rollout(const TimeGrid& grid) const { return rollout(weights_, grid); }

Trajectory Dmp::rollout(const Eigen::MatrixXd& weights, const TimeGrid& grid) const {
  require_shape(weights, n_dofs(), n_basis(), "weights (D x M)");
  require_finite(weights, "weights");
  DmpRollout roller(*this, grid, 1);
  // A (D x M) matrix transposed is the M x D layout that run() takes for K = 1.
  const Eigen::MatrixXd columns = weights.transpose();
  roller.run(columns);
  // Finite weights, start and goal can still overflow on the way (weights near 1e308, or a
  // stiff system over a long grid). The batched roll-outs of the optimiser leave this check to
  // the costs, which every non-finite roll-out makes non-finite.
  for (const RowMatrixXd* part : {&roller.positions(), &roller.velocities(),
                                  &roller.accelerations(), &roller.forcing()})
    if (!all_finite(part->data(), part->size()))  // the maxima only for the message
      fail("the roll-out overflows a double (largest |weight| ", weights.cwiseAbs().maxCoeff(),
           ", y0 and goal up to ", std::max(y0_.cwiseAbs().maxCoeff(), goal_.cwiseAbs().maxCoeff()),
           "): scale the weights or the movement down");
  Trajectory out;
  out.times = Eigen::VectorXd::LinSpaced(grid.n_steps(), 0.0, grid.time(grid.n_steps() - 1));
  out.positions = roller.positions();
  out.velocities = roller.velocities();
  out.accelerations = roller.accelerations();
  out.forcing = roller.forcing();
  return out;
}

DmpRollout::DmpRollout(const Dmp& dmp, const TimeGrid& grid, int batch_size)
    : grid_(grid), batch_size_(batch_size), n_dofs_(dmp.n_dofs()) {
  require(batch_size >= 1, "batch_size (K) must be >= 1, got ", batch_size);
  const int steps = grid.n_steps();
  // Sizes in double first: K D overflowed an int (a segfault) for K near 1e9.
  const double wide = static_cast<double>(batch_size) * n_dofs_;
  require_workspace(8.0 * wide * (4.0 * steps + dmp.n_basis() + 5.0),
                    "a DmpRollout of batch_size " + std::to_string(batch_size) + " (K) x " +
                        std::to_string(n_dofs_) + " joints x " + std::to_string(steps) +
                        " steps");
  const int columns = batch_size * n_dofs_;
  basis_ = dmp.basis_matrix(grid);

  const Eigen::VectorXd scale = dmp.forcing_scale();
  const double tau2 = dmp.tau() * dmp.tau();
  goal_.resize(columns);
  e0_.resize(columns);
  force_scale_.resize(columns);
  for (int k = 0; k < batch_size; ++k)
    for (int d = 0; d < n_dofs_; ++d) {
      goal_[k * n_dofs_ + d] = dmp.goal()[d];
      e0_[k * n_dofs_ + d] = dmp.y0()[d] - dmp.goal()[d];
      force_scale_[k * n_dofs_ + d] = scale[d] / tau2;
    }

  // Eq. (1) in the error e = y - g:  ydd = -(alpha_y beta_y / tau^2) e - (alpha_y / tau) yd + a_f.
  stiffness_ = dmp.alpha_y() * dmp.beta_y() / tau2;
  damping_ = dmp.alpha_y() / dmp.tau();
  // Exact discretisation with the forcing term linear between grid points (first-order hold):
  // the exponential of Van Loan's augmented matrix [[A, B, 0], [0, 0, 1/dt], [0, 0, 0]] dt holds
  // Phi = exp(A dt), G0 = int_0^dt exp(A s) B ds and G1 = int_0^dt exp(A (dt - s)) B s/dt ds, and
  // [e, v]_{n+1} = Phi [e, v]_n + (G0 - G1) a_f,n + G1 a_f,n+1.
  Eigen::Matrix4d augmented = Eigen::Matrix4d::Zero();
  augmented(0, 1) = 1.0;
  augmented(1, 0) = -stiffness_;
  augmented(1, 1) = -damping_;
  augmented(1, 2) = 1.0;
  augmented(2, 3) = 1.0 / grid.dt();
  const Eigen::Matrix4d step = (augmented * grid.dt()).exp();
  phi00_ = step(0, 0);
  phi01_ = step(0, 1);
  phi10_ = step(1, 0);
  phi11_ = step(1, 1);
  hold0_ = {step(0, 2) - step(0, 3), step(1, 2) - step(1, 3)};
  hold1_ = {step(0, 3), step(1, 3)};

  scaled_weights_.resize(basis_.cols(), columns);
  y_.resize(steps, columns);
  yd_.resize(steps, columns);
  ydd_.resize(steps, columns);
  af_.resize(steps, columns);
  state_e_.resize(columns);
  state_v_.resize(columns);
}

namespace {

struct StepCoefficients {
  double phi00, phi01, phi10, phi11, hold0_e, hold0_v, hold1_e, hold1_v, stiffness, damping;
};

// Loads and stores of four neighbouring columns, or of the last `lanes` < 4 columns (the others
// zero and never stored). Every column takes the same vector operations, so that a column gives
// the same bits in any batch: a batch of K roll-outs matches K single roll-outs exactly.
struct FullBlock {
  [[gnu::always_inline]] simd::Vec4 load(const double* p) const { return simd::load(p); }
  [[gnu::always_inline]] void store(double* p, simd::Vec4 x) const { simd::store(p, x); }
};
template <int Lanes>
struct PartialBlock {  // the lane count is a constant, so that these compile to a few moves
  [[gnu::always_inline]] simd::Vec4 load(const double* p) const {
    simd::Vec4 x = {0.0, 0.0, 0.0, 0.0};
    for (int l = 0; l < Lanes; ++l) x[l] = p[l];
    return x;
  }
  [[gnu::always_inline]] void store(double* p, simd::Vec4 x) const {
    for (int l = 0; l < Lanes; ++l) p[l] = x[l];
  }
};

// G blocks of columns from column j through steps n_begin .. n_end - 1 of `steps`, their state
// e, v and a_f in registers (taken from state_e, state_v and row n_begin of af when n_begin > 0,
// and left there when n_end < steps); the first G - 1 blocks are full, the last is `last` (full
// or partial). At each step
// n it records y, yd, ydd, then (unless n is the last step) forms a_f at n + 1 from the basis
// row and the scaled weights, a_f = sum_i psi_i w_i with the terms added in the order of the
// basis functions, and takes the exact step of the spring-damper. The G blocks are independent
// chains, which hides the latency of each step's dependence on the last.
template <int G, class Last>
[[gnu::always_inline]] inline void integrate_columns(
    const Last& last, const StepCoefficients& c, int steps, int n_begin, int n_end,
    int basis_size, int columns, int j, const double* __restrict basis,
    const double* __restrict weights, const double* __restrict goal,
    const double* __restrict e0, double* __restrict y, double* __restrict yd,
    double* __restrict ydd, double* __restrict af, double* __restrict state_e,
    double* __restrict state_v) {
  using simd::Vec4;
  // Block q of the group starts at column j + 4 q.
  const auto load = [&](int q, const double* p) __attribute__((always_inline)) {
    return q + 1 == G ? last.load(p + j + 4 * q) : FullBlock{}.load(p + j + 4 * q);
  };
  const auto store = [&](int q, double* p, Vec4 x) __attribute__((always_inline)) {
    if (q + 1 == G) last.store(p + j + 4 * q, x); else FullBlock{}.store(p + j + 4 * q, x);
  };
  Vec4 g[G], e[G], v[G], af_now[G], af_next[G];
  const auto forcing = [&](int n, Vec4* out) __attribute__((always_inline)) {
    const double* __restrict b = basis + static_cast<std::ptrdiff_t>(n) * basis_size;
#pragma GCC unroll 4
    for (int q = 0; q < G; ++q) out[q] = b[0] * load(q, weights);
    for (int i = 1; i < basis_size; ++i) {
      const double* __restrict w = weights + static_cast<std::ptrdiff_t>(i) * columns;
#pragma GCC unroll 4
      for (int q = 0; q < G; ++q) out[q] = out[q] + b[i] * load(q, w);
    }
  };
  const std::ptrdiff_t first_row = static_cast<std::ptrdiff_t>(n_begin) * columns;
#pragma GCC unroll 4
  for (int q = 0; q < G; ++q) {
    g[q] = load(q, goal);
    e[q] = n_begin == 0 ? load(q, e0) : load(q, state_e);
    v[q] = n_begin == 0 ? Vec4{0.0, 0.0, 0.0, 0.0} : load(q, state_v);
  }
  // Without weights (time-varying weights) the forcing rows are already in af; after the first
  // span of steps, so is the row this span starts at (the previous span stored it).
  if (weights == nullptr || n_begin > 0) {
#pragma GCC unroll 4
    for (int q = 0; q < G; ++q) af_now[q] = load(q, af + first_row);
  } else {
    forcing(0, af_now);
#pragma GCC unroll 4
    for (int q = 0; q < G; ++q) store(q, af, af_now[q]);
  }
  for (int n = n_begin;; ++n) {
    const std::ptrdiff_t row = static_cast<std::ptrdiff_t>(n) * columns;
#pragma GCC unroll 4
    for (int q = 0; q < G; ++q) {
      store(q, y + row, e[q] + g[q]);
      store(q, yd + row, v[q]);
      store(q, ydd + row, af_now[q] - c.stiffness * e[q] - c.damping * v[q]);
    }
    if (n + 1 == steps) break;
    if (weights == nullptr) {
#pragma GCC unroll 4
      for (int q = 0; q < G; ++q) af_next[q] = load(q, af + row + columns);
    } else {
      forcing(n + 1, af_next);
#pragma GCC unroll 4
      for (int q = 0; q < G; ++q) store(q, af + row + columns, af_next[q]);
    }
#pragma GCC unroll 4
    for (int q = 0; q < G; ++q) {
      const Vec4 e_next = c.phi00 * e[q] + c.phi01 * v[q] + c.hold0_e * af_now[q] +
                          c.hold1_e * af_next[q];
      v[q] = c.phi10 * e[q] + c.phi11 * v[q] + c.hold0_v * af_now[q] + c.hold1_v * af_next[q];
      e[q] = e_next;
      af_now[q] = af_next[q];
    }
    if (n + 1 == n_end) {  // the span ends before the movement does: keep the state for the next
#pragma GCC unroll 4
      for (int q = 0; q < G; ++q) {
        store(q, state_e, e[q]);
        store(q, state_v, v[q]);
      }
      break;
    }
  }
}

// The hot loop of every rollout (see PI2KCCA_HOT_LOOP). The columns go in blocks of four (the
// last columns % 4 as a partial block with the same vector operations, so that a column gives
// the same bits in any batch), and the blocks in groups of up to kGroup. The steps go in spans:
// every group through one span, then every group through the next. A group walking all N steps
// alone strides through 4 N rows of K D doubles, and from K = 100 to K = 200 (D = 3) the cost
// per roll-out doubled (issue 16, item 21): at K D = 600 those rows span 2,300 pages, more than
// a core's TLB holds (likely the cause; this VM exposes no counters to confirm it). A span
// touches about kSpanBytes. The state carried between spans is stored as doubles, exactly, so
// the spans change no bit of the result. The buffers never overlap (__restrict).
PI2KCCA_HOT_LOOP void integrate(const StepCoefficients c, int steps, int basis_size, int columns,
                                const double* __restrict basis,
                                const double* __restrict weights, const double* __restrict goal,
                                const double* __restrict e0, double* __restrict y,
                                double* __restrict yd, double* __restrict ydd,
                                double* __restrict af, double* __restrict state_e,
                                double* __restrict state_v) {
  constexpr int kGroup = 3;  // 3 x 5 vectors of state: what 16 AVX2 registers hold
  constexpr std::ptrdiff_t kSpanBytes = 256 * 1024, kMinSpan = 16;
  const std::ptrdiff_t row_bytes = 4 * 8 * static_cast<std::ptrdiff_t>(std::max(columns, 1));
  const int span = static_cast<int>(std::max(kMinSpan, kSpanBytes / row_bytes));
  const int lanes = columns % 4;
  for (int n_begin = 0; n_begin < steps; n_begin += span) {
    const int n_end = n_begin + std::min(span, steps - n_begin);
    int blocks = (columns + 3) / 4, j = 0;
    for (; blocks > kGroup; blocks -= kGroup, j += 4 * kGroup)
      integrate_columns<kGroup>(FullBlock{}, c, steps, n_begin, n_end, basis_size, columns, j,
                                basis, weights, goal, e0, y, yd, ydd, af, state_e, state_v);
    // The last group: 1 to kGroup blocks, the last of them full or with 1 to 3 columns.
    const auto group = [&](auto size, const auto& last) __attribute__((always_inline)) {
      integrate_columns<decltype(size)::value>(last, c, steps, n_begin, n_end, basis_size,
                                               columns, j, basis, weights, goal, e0, y, yd, ydd,
                                               af, state_e, state_v);
    };
    const auto with_last = [&](auto size) __attribute__((always_inline)) {
      switch (lanes) {
        case 0: return group(size, FullBlock{});
        case 1: return group(size, PartialBlock<1>{});
        case 2: return group(size, PartialBlock<2>{});
        default: return group(size, PartialBlock<3>{});
      }
    };
    switch (blocks) {
      case 0: break;  // no columns
      case 1: with_last(std::integral_constant<int, 1>{}); break;
      case 2: with_last(std::integral_constant<int, 2>{}); break;
      default: with_last(std::integral_constant<int, 3>{}); break;
    }
  }
}

}  // namespace

void DmpRollout::run(const Eigen::Ref<const Eigen::MatrixXd>& weights) {
  const int columns = batch_size_ * n_dofs_;
  if (weights.rows() != n_basis() || weights.cols() != columns)
    fail("weights must have shape (M, K D) = (", n_basis(), ", ", columns, "), got (",
         weights.rows(), ", ", weights.cols(), ")");
  // a_f = (g - y0) / tau^2 * x Psi(x) w / sum Psi(x): the scale is folded into the weights,
  // stored row-major (M x KD) so that the hot loop reads each basis function's row contiguously.
  for (int i = 0; i < n_basis(); ++i)
    for (int j = 0; j < columns; ++j) scaled_weights_(i, j) = weights(i, j) * force_scale_[j];
  const StepCoefficients c{phi00_,     phi01_,     phi10_,     phi11_,     hold0_[0],
                           hold0_[1],  hold1_[0],  hold1_[1],  stiffness_, damping_};
  integrate(c, n_steps(), n_basis(), columns, basis_.data(), scaled_weights_.data(), goal_.data(),
            e0_.data(), y_.data(), yd_.data(), ydd_.data(), af_.data(), state_e_.data(),
            state_v_.data());
  has_run_ = true;
}

void DmpRollout::fail_before_run(const char* name) {
  throw std::logic_error(std::string("DmpRollout.") + name +
                         " before any roll-out: call run(weights) (or run_time_varying) first; "
                         "until then the buffers hold only zeros");
}

void DmpRollout::run_time_varying(const Eigen::Ref<const Eigen::MatrixXd>& weights) {
  const int columns = batch_size_ * n_dofs_, steps = n_steps(), M = n_basis();
  if (weights.rows() != M || weights.cols() != columns * steps)
    fail("time-varying weights must have shape (M, K N D) = (", M, ", ", columns * steps,
         "), got (", weights.rows(), ", ", weights.cols(), ")");
  for (int k = 0; k < batch_size_; ++k)
    for (int n = 0; n < steps; ++n)
      for (int d = 0; d < n_dofs_; ++d) {
        const int j = k * n_dofs_ + d;
        af_(n, j) = force_scale_[j] * basis_.row(n).dot(weights.col((k * steps + n) * n_dofs_ + d));
      }
  const StepCoefficients c{phi00_,     phi01_,     phi10_,     phi11_,     hold0_[0],
                           hold0_[1],  hold1_[0],  hold1_[1],  stiffness_, damping_};
  integrate(c, steps, M, columns, basis_.data(), nullptr, goal_.data(), e0_.data(),
            y_.data(), yd_.data(), ydd_.data(), af_.data(), state_e_.data(), state_v_.data());
  has_run_ = true;
}

}  // namespace pi2kcca
