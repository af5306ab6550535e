#include "pi2kcca/kcca/outer_loop.hpp"

#include <cmath>
#include <limits>
#include <string>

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
  // The most samples a fit will see (record() builds these sets). A centred kernel matrix of
  // n samples has rank at most n - 1, so more components than that can never be fitted.
  const int time_rows = (n_steps + settings.time_stride - 1) / settings.time_stride;
  const int most = settings.samples == KccaSamples::kTimeIndexed ? time_rows
                   : settings.samples == KccaSamples::kElites   ? n_elites
                                                                : settings.buffer_iterations * n_elites;
  const std::string source =
      settings.samples == KccaSamples::kTimeIndexed
          ? "every " + std::to_string(settings.time_stride) + "th of " + std::to_string(n_steps) +
                " steps (kcca_samples = 'time_indexed')"
      : settings.samples == KccaSamples::kElites
          ? std::to_string(n_elites) + " elites (kcca_samples = 'elites')"
          : std::to_string(settings.buffer_iterations) + " iterations x " +
                std::to_string(n_elites) + " elites (kcca_samples = 'buffer')";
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
  const int capacity = settings.buffer_iterations * n_elites;
  if (settings.samples == KccaSamples::kBuffer)
    buffer_.assign(n_dofs, RowMatrixXd::Zero(capacity, n_basis));
  x_.resize(n_basis);
  y_.resize(n_basis);
}

OuterLoopRecord KccaOuterLoop::observe(double noise_free_cost, const Eigen::MatrixXd& mean_before,
                                       const Eigen::MatrixXd& samples, const Pi2Update& update) {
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

  if (mode_ == KccaMode::kRecord && !record(mean_before, samples, update, out)) {
    mode_ = KccaMode::kIndependent;  // this iteration's patterns could not be learned
    out.fallback = true;
  }
  if (mode_ == KccaMode::kPredict && !fitted_) {
    mode_ = KccaMode::kIndependent;
    out.note = "no patterns recorded yet: exploring independently";
  }
  out.mode = mode_;
  out.correlations = Eigen::VectorXd::Constant(n_dofs_ - 1, std::numeric_limits<double>::quiet_NaN());
  if (fitted_)
    for (int d = 1; d < n_dofs_; ++d)
      if (fits_[d - 1].n_components() > 0) out.correlations[d - 1] = fits_[d - 1].correlations()[0];
  return out;
}

bool KccaOuterLoop::record(const Eigen::MatrixXd& mean_before, const Eigen::MatrixXd& samples,
                           const Pi2Update& update, OuterLoopRecord& out) {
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
    const int n = static_cast<int>(elites.size());
    for (int d = 0; d < D; ++d) {
      sets[d].resize(n, M);
      for (int e = 0; e < n; ++e) {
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
  return true;
}

void KccaOuterLoop::predict(int d, const Eigen::Ref<const Eigen::VectorXd>& joint1_sample,
                            const Eigen::MatrixXd& mean, Eigen::Ref<Eigen::VectorXd> out) {
  // Section 4.2, last paragraph: joint 1's sample gives joint d's through the recorded pattern.
  x_ = joint1_sample.transpose();
  if (settings_.deviations) x_ -= mean.row(0);
  fits_[d - 1].predict(x_, y_, workspaces_[d - 1]);
  out = y_.transpose();
  if (settings_.deviations) out += mean.row(d).transpose();
}

}  // namespace pi2kcca
