#include "pi2kcca/kcca/outer_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <random>
#include <string>
#include <tuple>

namespace pi2kcca {

std::string to_string(KccaMode mode) {
  switch (mode) {
    case KccaMode::kIndependent: return "independent";
    case KccaMode::kRecord: return "record";
    case KccaMode::kPredict: return "predict";
  }
  return "?";
}

KccaSamples parse_kcca_samples(const std::string& name) {
  if (name == "time_indexed") return KccaSamples::kTimeIndexed;
  if (name == "elites") return KccaSamples::kElites;
  if (name == "buffer") return KccaSamples::kBuffer;
  fail("kcca_samples must be 'time_indexed', 'elites' or 'buffer', got '", name, "'");
}

std::string to_string(KccaSamples samples) {
  switch (samples) {
    case KccaSamples::kTimeIndexed: return "time_indexed";
    case KccaSamples::kElites: return "elites";
    case KccaSamples::kBuffer: return "buffer";
  }
  return "?";
}

KccaControl parse_kcca_control(const std::string& name) {
  if (name == "none") return KccaControl::kNone;
  if (name == "shuffled") return KccaControl::kShuffled;
  if (name == "offset") return KccaControl::kOffset;
  fail("kcca_control must be 'none', 'shuffled' or 'offset', got '", name, "'");
}

std::string to_string(KccaControl control) {
  switch (control) {
    case KccaControl::kNone: return "none";
    case KccaControl::kShuffled: return "shuffled";
    case KccaControl::kOffset: return "offset";
  }
  return "?";
}

OuterLoopSettings paper_reading() {
  OuterLoopSettings s;
  s.samples = KccaSamples::kTimeIndexed;
  s.deviations = false;
  s.gate = false;
  s.shrink = false;
  s.predicted_fraction = 1.0;
  s.joint1_cma = false;
  s.whiten = false;
  s.best = 0;
  s.buffer_iterations = 5;
  return s;
}

namespace {

// Whether KCCA's correlations change when X (or Y) is multiplied by a constant: not for the
// linear kernel, the RBF with the median-heuristic width, or a polynomial without offset (the
// ridge is relative to lambda_max, so a kernel matrix scaled as a whole changes nothing).
bool scale_free(const KernelSpec& kernel) {
  switch (kernel.type) {
    case KernelType::kLinear: return true;
    case KernelType::kRbf: return !kernel.width.has_value();
    case KernelType::kPolynomial: return kernel.offset == 0.0;
  }
  return false;
}

double root_mean_square(const RowMatrixXd& a) {
  return std::sqrt(a.squaredNorm() / static_cast<double>(a.size()));
}

// The null level for samples of RMS scale_x, scale_y (1 for a scale-free kernel).
double null_level(int n, int p, int q, const KccaOptions& options, double quantile,
                  double scale_x, double scale_y) {
  using Key = std::tuple<int, int, int, int, double, int, double, double, int, double, double,
                         double>;
  static std::mutex mutex;
  static std::map<Key, double> memo;
  const Key key{n, p, q, static_cast<int>(options.kernel.type),
                options.kernel.width.value_or(-1.0), options.kernel.degree,
                options.kernel.offset, options.regularisation, options.n_components, quantile,
                scale_x, scale_y};
  {
    const std::lock_guard<std::mutex> lock(mutex);
    const auto found = memo.find(key);
    if (found != memo.end()) return found->second;
  }
  // Independent draws from a fixed generator: the level is a function of the key alone, the
  // same on every run, thread and platform (mt19937_64 is specified exactly; the normals are
  // Box-Muller on 53-bit uniforms, as the optimiser draws them).
  std::mt19937_64 random(0x6b636361u);  // "kcca"
  const auto normal = [&random]() {
    constexpr double kScale = 1.0 / 9007199254740992.0;
    const double u1 = ((random() >> 11) + 1.0) * kScale;
    const double u2 = (random() >> 11) * kScale;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  };
  RowMatrixXd x(n, p), y(n, q);
  std::vector<double> rho;
  Kcca kcca(options);
  for (int t = 0; t < kNullPermutations; ++t) {
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = scale_x * normal();
    for (Eigen::Index i = 0; i < y.size(); ++i) y.data()[i] = scale_y * normal();
    try {
      kcca.fit(x, y);
      rho.push_back(kcca.n_components() > 0 ? kcca.correlations()[0] : 0.0);
    } catch (const NumericalError&) {
      // an unlucky draw; the level comes from the others
    }
  }
  require(!rho.empty(), "the KCCA gate's null level could not be computed for n = ", n,
          " samples of ", p, " and ", q, " columns: every fit failed");
  std::sort(rho.begin(), rho.end());
  // The empirical quantile, as the smallest value with at least that share at or below it
  // (quantile is in (0, 1), checked by both callers, so the ceiling is at least 1).
  const size_t index = std::min(
      rho.size() - 1,
      static_cast<size_t>(std::ceil(quantile * static_cast<double>(rho.size()))) - 1);
  const double level = rho[index];
  const std::lock_guard<std::mutex> lock(mutex);
  memo.emplace(key, level);
  return level;
}

}  // namespace

double null_correlation_level(int n, int p, int q, const KccaOptions& options, double quantile) {
  require(n >= 2 && p >= 1 && q >= 1, "null_correlation_level needs n >= 2 samples and p, q >= "
          "1 columns, got n = ", n, ", p = ", p, ", q = ", q);
  require(std::isfinite(quantile) && quantile > 0.0 && quantile < 1.0,
          "kcca_gate_quantile must be in (0, 1), got ", quantile);
  static_cast<void>(Kcca(options));  // validates the options
  return null_level(n, p, q, options, quantile, 1.0, 1.0);
}

KccaOuterLoop::KccaOuterLoop(int n_dofs, int n_basis, int n_elites, int n_steps,
                             const OuterLoopSettings& settings)
    : n_dofs_(n_dofs), n_basis_(n_basis), settings_(settings),
      previous_cost_(std::numeric_limits<double>::quiet_NaN()) {
  require(n_dofs >= 2, "the KCCA variants need at least two joints, got ", n_dofs);
  require_finite(settings.t_max, "kcca_t_max");
  require_finite(settings.t_min, "kcca_t_min");
  require(settings.t_min <= settings.t_max, "kcca_t_min (", settings.t_min,
          ") must not exceed kcca_t_max (", settings.t_max, ")");
  require(settings.buffer_iterations >= 1, "kcca_buffer_iterations must be >= 1, got ",
          settings.buffer_iterations);
  require(settings.time_stride >= 1, "kcca_time_stride must be >= 1, got ",
          settings.time_stride);
  require(std::isfinite(settings.gate_quantile) && settings.gate_quantile > 0.0 &&
              settings.gate_quantile < 1.0,
          "kcca_gate_quantile must be in (0, 1), got ", settings.gate_quantile);
  require(std::isfinite(settings.predicted_fraction) && settings.predicted_fraction > 0.0 &&
              settings.predicted_fraction <= 1.0,
          "kcca_predicted_fraction must be in (0, 1], got ", settings.predicted_fraction);
  // The most samples a fit will see (record() builds these sets). A centred kernel matrix of
  // n samples has rank at most n - 1, so more components than that can never be fitted.
  require(settings.best >= 0, "kcca_best must be >= 0 (0: every elite), got ", settings.best);
  const int time_rows = (n_steps + settings.time_stride - 1) / settings.time_stride;
  const int per_iteration = settings.best > 0 ? std::min(settings.best, n_elites) : n_elites;
  const int most = settings.samples == KccaSamples::kTimeIndexed ? time_rows
                   : settings.samples == KccaSamples::kElites   ? per_iteration
                                                                : settings.buffer_iterations * per_iteration;
  const std::string source =
      settings.samples == KccaSamples::kTimeIndexed
          ? "every " + std::to_string(settings.time_stride) + "th of " + std::to_string(n_steps) +
                " steps (kcca_samples = 'time_indexed')"
      : settings.samples == KccaSamples::kElites
          ? std::to_string(per_iteration) + " elites (kcca_samples = 'elites')"
          : std::to_string(settings.buffer_iterations) + " iterations x " +
                std::to_string(per_iteration) + " elites (kcca_samples = 'buffer')";
  require(settings.kcca.n_components < most, "kcca_components = ", settings.kcca.n_components,
          " needs at least ", settings.kcca.n_components + 1, " samples per KCCA fit, but the "
          "outer loop fits on at most ", most, ": ", source, "; use at most ", most - 1,
          ", or 0 for all the data support");
  // A fit holds about eight n x n matrices for n samples (the kernel matrices, raw and
  // centred, and their eigendecompositions; kcca.cpp): refuse what cannot fit in memory
  // before the first iteration (a 1,000,000-step task has 40,000 time-indexed samples).
  const double n = most;
  require_workspace(64.0 * n * n,
                    "a KCCA fit on " + std::to_string(most) + " samples (" + source +
                        (settings.samples == KccaSamples::kTimeIndexed
                             ? "; a larger kcca_time_stride gives fewer)"
                             : "; fewer elites or buffer iterations give fewer)"));
  // Validates the kernel and regularisation now rather than at the first fit.
  fits_.assign(n_dofs - 1, Kcca(settings.kcca));
  workspaces_.resize(n_dofs - 1);
  const int capacity = settings.buffer_iterations * per_iteration;
  if (settings.samples == KccaSamples::kBuffer)
    buffer_.assign(n_dofs, RowMatrixXd::Zero(capacity, n_basis));
  x_.resize(n_basis);
  y_.resize(n_basis);
  null_levels_ = Eigen::VectorXd::Constant(n_dofs - 1, std::numeric_limits<double>::quiet_NaN());
  gate_open_ = Eigen::Matrix<bool, Eigen::Dynamic, 1>::Constant(n_dofs - 1, true);
  offsets_.assign(n_dofs, Eigen::RowVectorXd::Zero(n_basis));
  recorded_mean_ = Eigen::MatrixXd::Zero(n_dofs, n_basis);
}

OuterLoopRecord KccaOuterLoop::observe(double noise_free_cost, const Eigen::MatrixXd& mean_before,
                                       const Eigen::MatrixXd& samples, const Pi2Update& update,
                                       const Eigen::MatrixXd& standardised) {
  require(!whitened() || (standardised.rows() == samples.rows() &&
                          standardised.cols() == samples.cols()),
          "the outer loop with kcca_whiten needs the samples' standardised deviations");
  require(std::isfinite(noise_free_cost), "the KCCA variants need the noise-free cost J of each "
                                          "iteration (tell(..., noise_free_cost)), got ",
          noise_free_cost);
  OuterLoopRecord out;
  // T_r between J^{p-1} and J^p (Section 4.2); undefined at the first iteration.
  out.decline_rate = std::isnan(previous_cost_) || previous_cost_ == 0.0
                         ? std::numeric_limits<double>::quiet_NaN()
                         : (previous_cost_ - noise_free_cost) / std::abs(previous_cost_);
  previous_cost_ = noise_free_cost;
  if (out.decline_rate > settings_.t_max)
    mode_ = KccaMode::kRecord;
  else if (out.decline_rate < settings_.t_min)
    mode_ = KccaMode::kPredict;
  // (between the thresholds, and at the first iteration, the mode is kept)

  if (mode_ == KccaMode::kRecord && !record(mean_before, samples, update, standardised, out)) {
    mode_ = KccaMode::kIndependent;  // this iteration's patterns could not be learned
    out.fallback = true;
  }
  if (mode_ == KccaMode::kPredict && !fitted_) {
    mode_ = KccaMode::kIndependent;
    out.note = "no patterns recorded yet: exploring independently";
  }
  out.mode = mode_;
  out.correlations = Eigen::VectorXd::Constant(n_dofs_ - 1, std::numeric_limits<double>::quiet_NaN());
  if (fitted_ && settings_.control != KccaControl::kOffset)
    for (int d = 1; d < n_dofs_; ++d)
      if (fits_[d - 1].n_components() > 0) out.correlations[d - 1] = fits_[d - 1].correlations()[0];
  out.null_levels = null_levels_;
  out.gate_open = gate_open_;
  return out;
}

bool KccaOuterLoop::record(const Eigen::MatrixXd& mean_before, const Eigen::MatrixXd& samples,
                           const Pi2Update& update, const Eigen::MatrixXd& standardised,
                           OuterLoopRecord& out) {
  const int D = n_dofs_, M = n_basis_;
  // The sample sets of this iteration, one (n x M) matrix per joint.
  std::vector<RowMatrixXd> sets(D);
  const std::vector<int>& elites = update.elites();
  if (settings_.samples == KccaSamples::kTimeIndexed) {
    // The corrected weight vectors w_d + dw_{d,i} (Table 1), dw_{d,i} = c_{d,i} p_i (Eq. (4)).
    const int steps = update.n_steps(), stride = settings_.time_stride;
    const int rows = (steps + stride - 1) / stride;
    for (int d = 0; d < D; ++d) {
      sets[d].resize(rows, M);
      for (int r = 0; r < rows; ++r) {
        const int i = r * stride;
        sets[d].row(r) = update.step_coefficients()(i, d) * update.projector().row(i);
        if (!settings_.deviations) sets[d].row(r) += mean_before.row(d);
      }
    }
  } else {
    // The best roll-outs of the iteration (the elites are best first).
    const int all = static_cast<int>(elites.size());
    const int n = settings_.best > 0 ? std::min(settings_.best, all) : all;
    for (int d = 0; d < D; ++d) {
      sets[d].resize(n, M);
      for (int e = 0; e < n; ++e) {
        if (whitened()) {
          sets[d].row(e) = standardised.col(elites[e] * D + d).transpose();
          continue;
        }
        sets[d].row(e) = samples.col(elites[e] * D + d).transpose();
        if (settings_.deviations) sets[d].row(e) -= mean_before.row(d);
      }
    }
    if (settings_.samples == KccaSamples::kBuffer) {
      const int capacity = static_cast<int>(buffer_[0].rows());
      for (int e = 0; e < n; ++e) {
        for (int d = 0; d < D; ++d) buffer_[d].row(buffer_next_) = sets[d].row(e);
        buffer_next_ = (buffer_next_ + 1) % capacity;
        buffer_rows_ = std::min(buffer_rows_ + 1, capacity);
      }
      for (int d = 0; d < D; ++d) sets[d] = buffer_[d].topRows(buffer_rows_);
    }
  }
  recorded_mean_ = mean_before;
  if (settings_.control == KccaControl::kOffset) {
    // The control without KCCA: joint d's shift is its window's mean sample, whatever joint 1
    // does.
    for (int d = 1; d < D; ++d) offsets_[d] = sets[d].colwise().mean();
    fitted_ = true;
    return true;
  }
  if (settings_.control == KccaControl::kShuffled) {
    // Mismatched pairs: joint 1's sample r against joint d's sample r + 1 (of another roll-out,
    // or another iteration): the same marginal sets, without their pairing.
    for (int d = 1; d < D; ++d) {
      const RowMatrixXd first = sets[d].topRows(1);
      const Eigen::Index n = sets[d].rows();
      sets[d].topRows(n - 1) = sets[d].bottomRows(n - 1).eval();
      sets[d].bottomRows(1) = first;
    }
  }
  // Eq. (16) between joint 1 and every joint d >= 2. All fits or none: a failure keeps the
  // previous patterns.
  std::vector<Kcca> fitted = fits_;
  try {
    for (int d = 1; d < D; ++d) fitted[d - 1].fit(sets[0], sets[d]);
  } catch (const std::exception& error) {
    out.note = std::string("KCCA fit failed, exploring independently: ") + error.what();
    return false;
  }
  fits_ = std::move(fitted);
  for (int d = 1; d < D; ++d) workspaces_[d - 1] = fits_[d - 1].make_workspace();
  fitted_ = true;
  if (settings_.gate) {
    // The gate: joint d's pattern is used only if its first canonical correlation stands
    // above what independent samples of the same n, dimensions, kernel and regularisation
    // reach (rho_1 of unrelated sets is far from 0 with few samples in many dimensions).
    const KccaOptions& options = settings_.kcca;
    const bool free = scale_free(options.kernel);
    const double scale_x = free ? 1.0 : root_mean_square(sets[0]);
    for (int d = 1; d < D; ++d) {
      const double scale_y = free ? 1.0 : root_mean_square(sets[d]);
      null_levels_[d - 1] = null_level(static_cast<int>(sets[0].rows()), M, M, options,
                                       settings_.gate_quantile, scale_x, scale_y);
      const Kcca& fit = fits_[d - 1];
      gate_open_[d - 1] = fit.n_components() > 0 && fit.correlations()[0] > null_levels_[d - 1];
    }
  }
  return true;
}

void KccaOuterLoop::predict(int d, const Eigen::Ref<const Eigen::VectorXd>& joint1_sample,
                            const Eigen::MatrixXd& mean, Eigen::Ref<Eigen::VectorXd> out) {
  // Section 4.2, last paragraph: joint 1's sample gives joint d's through the recorded pattern.
  if (settings_.control == KccaControl::kOffset) {
    out = offsets_[d].transpose();
    if (settings_.deviations && !whitened()) out += mean.row(d).transpose();
    return;
  }
  x_ = joint1_sample.transpose();
  if (whitened()) {
    fits_[d - 1].predict(x_, y_, workspaces_[d - 1]);
    if (settings_.shrink) y_ *= fits_[d - 1].correlations()[0];
    out = y_.transpose();
    return;
  }
  if (settings_.deviations) x_ -= mean.row(0);
  fits_[d - 1].predict(x_, y_, workspaces_[d - 1]);
  if (settings_.shrink) {
    // Only as much of the predicted shift as the pattern explains: rho_1 of it.
    if (!settings_.deviations) y_ -= mean.row(d);
    y_ *= fits_[d - 1].correlations()[0];
    out = y_.transpose() + mean.row(d).transpose();
    return;
  }
  out = y_.transpose();
  if (settings_.deviations) out += mean.row(d).transpose();
}

}  // namespace pi2kcca
