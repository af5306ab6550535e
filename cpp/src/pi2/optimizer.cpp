#include "pi2kcca/pi2/optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pi2kcca {

std::string algorithm_name(Algorithm algorithm) {
  switch (algorithm) {
    case Algorithm::kPi2: return "pi2";
    case Algorithm::kPi2Cma: return "pi2_cma";
    case Algorithm::kPi2Kcca: return "pi2_kcca";
    case Algorithm::kPi2CmaKcca: return "pi2_cma_kcca";
  }
  return "?";
}

Algorithm parse_algorithm(const std::string& name) {
  for (Algorithm a : {Algorithm::kPi2, Algorithm::kPi2Cma, Algorithm::kPi2Kcca,
                      Algorithm::kPi2CmaKcca})
    if (algorithm_name(a) == name) return a;
  fail("algorithm must be one of 'pi2', 'pi2_cma', 'pi2_kcca', 'pi2_cma_kcca', got '", name, "'");
}

std::string step_size_control_name(StepSizeControl control) {
  switch (control) {
    case StepSizeControl::kNone: return "none";
    case StepSizeControl::kSuccessRule: return "success_rule";
    case StepSizeControl::kAnneal: return "anneal";
  }
  return "?";
}

StepSizeControl parse_step_size_control(const std::string& name) {
  for (StepSizeControl c :
       {StepSizeControl::kNone, StepSizeControl::kSuccessRule, StepSizeControl::kAnneal})
    if (step_size_control_name(c) == name) return c;
  fail("step_size_control must be one of 'none', 'success_rule', 'anneal', got '", name, "'");
}

std::string mean_acceptance_name(MeanAcceptance acceptance) {
  switch (acceptance) {
    case MeanAcceptance::kAlways: return "always";
    case MeanAcceptance::kElitist: return "elitist";
    case MeanAcceptance::kElitistUpdate: return "elitist_update";
  }
  return "?";
}

MeanAcceptance parse_mean_acceptance(const std::string& name) {
  for (MeanAcceptance a :
       {MeanAcceptance::kAlways, MeanAcceptance::kElitist, MeanAcceptance::kElitistUpdate})
    if (mean_acceptance_name(a) == name) return a;
  fail("mean_acceptance must be one of 'always' (every update stands, the paper's), 'elitist' "
       "(a worse mean is discarded for the best), 'elitist_update' (the update applied to the "
       "best mean instead), got '", name, "'");
}

std::string cost_to_go_name(CostToGo cost_to_go) {
  switch (cost_to_go) {
    case CostToGo::kPerStep: return "per_step";
    case CostToGo::kTotal: return "total";
  }
  return "?";
}

CostToGo parse_cost_to_go(const std::string& name) {
  for (CostToGo c : {CostToGo::kPerStep, CostToGo::kTotal})
    if (cost_to_go_name(c) == name) return c;
  fail("cost_to_go must be 'per_step' or 'total', got '", name, "'");
}

std::string credit_name(Credit credit) {
  switch (credit) {
    case Credit::kShared: return "shared";
    case Credit::kPerJoint: return "per_joint";
  }
  return "?";
}

Credit parse_credit(const std::string& name) {
  for (Credit c : {Credit::kShared, Credit::kPerJoint})
    if (credit_name(c) == name) return c;
  fail("credit must be 'shared' (every joint from the summed costs) or 'per_joint' (each joint "
       "from its own costs), got '", name, "'");
}

namespace {

// The config with its defaults resolved (n_elites = 0 means all K roll-outs), validated.
OptimizerConfig validated(OptimizerConfig config) {
  require(config.n_rollouts >= 2, "n_rollouts (K) must be >= 2, got ", config.n_rollouts);
  if (config.n_elites == 0) config.n_elites = config.n_rollouts;
  require(config.n_elites >= 1 && config.n_elites <= config.n_rollouts,
          "n_elites (K_e) must be in [1, K = ", config.n_rollouts, "] (0 for K), got ",
          config.n_elites);
  require_finite(config.exploration, "exploration (lambda_init)");
  require(config.exploration > 0.0 && config.exploration <= kMaxExploration,
          "exploration (lambda_init) must be in (0, ", kMaxExploration, "] (a variance of the "
          "forcing-term weights; the presets use 30 to 3000), got ", config.exploration);
  require(config.covariance_learning_rate > 0.0 && config.covariance_learning_rate <= 1.0,
          "covariance_learning_rate must be in (0, 1], got ", config.covariance_learning_rate);
  require_finite(config.covariance_floor, "covariance_floor");
  require(config.covariance_floor > 0.0, "covariance_floor must be > 0, got ",
          config.covariance_floor);
  require(config.covariance_ceiling > config.covariance_floor,
          "covariance_ceiling must be > covariance_floor (", config.covariance_floor, "), got ",
          config.covariance_ceiling);
  // Checked whatever step_size_control is, as the KCCA options below.
  require(config.step_size_target > 0.0 && config.step_size_target < 1.0,
          "step_size_target must be in (0, 1) (a fraction of updates), got ",
          config.step_size_target);
  require(config.step_size_rate > 0.0 && config.step_size_rate <= 10.0,
          "step_size_rate must be in (0, 10] (a change of log s per update), got ",
          config.step_size_rate);
  require(config.step_size_decay > 0.0 && config.step_size_decay <= 1.0,
          "step_size_decay must be in (0, 1], got ", config.step_size_decay);
  require(config.step_size_max >= 1.0 && config.step_size_max <= kMaxStepSize,
          "step_size_max must be in [1, ", kMaxStepSize, "] (the largest factor s of the "
          "exploration variance; 1: never more than the covariance), got ", config.step_size_max);
  // The KCCA options are checked whatever the algorithm (PI^2 and PI^2-CMA do not use them): a
  // bad value is a mistake, and would surface only when the algorithm is changed. Kcca's
  // constructor checks the kernel and the regularisation.
  static_cast<void>(Kcca(config.kcca.kcca));
  return config;
}

// The config validated, after checking that the buffers of an optimiser of D joints, M basis
// functions and N steps (and, with a built-in task, its roll-outs) fit in memory: before any of
// them is allocated, since n_rollouts = 1e6 grew to 24 GB until the kernel killed the process.
OptimizerConfig validated(const OptimizerConfig& config, int D, int M, int N, bool task) {
  OptimizerConfig out = validated(config);
  const double K = out.n_rollouts, noise_steps = out.time_varying_noise ? N : 1.0;
  // The update's per-step costs, probabilities and projections; samples, noise and
  // exploration; and a task's 4 roll-out buffers of N x (K + 1) D and its costs and weights.
  double bytes = 8.0 * (4.0 * K * N + 2.0 * N * M + 4.0 * M * K * D * noise_steps);
  if (task) bytes += 8.0 * ((K + 1) * D * (4.0 * N + M * noise_steps) + (K + 1) * N);
  // Per-joint credit: D one-joint updates, their noise and exploration, the per-joint costs.
  if (out.credit == Credit::kPerJoint)
    bytes += 8.0 * (D * (4.0 * K * N + 2.0 * N * M) + 2.0 * M * K * D * noise_steps +
                    (2.0 * K + 1) * D * N);
  require_workspace(bytes, "an Optimizer with n_rollouts " + std::to_string(out.n_rollouts) +
                               " (K) on " + std::to_string(D) + " joints x " +
                               std::to_string(N) + " steps x " + std::to_string(M) +
                               " basis functions" +
                               (out.time_varying_noise ? " and time-varying noise" : ""));
  return out;
}

bool is_cma(Algorithm a) { return a == Algorithm::kPi2Cma || a == Algorithm::kPi2CmaKcca; }
bool is_kcca(Algorithm a) { return a == Algorithm::kPi2Kcca || a == Algorithm::kPi2CmaKcca; }

}  // namespace

Optimizer::Optimizer(const Dmp& dmp, const Cost& cost, const OptimizerConfig& config)
    : config_(validated(config, dmp.n_dofs(), dmp.n_basis(), cost.n_steps(), true)),
      time_varying_(config.time_varying_noise),
      update_(dmp.basis_matrix(cost.grid()), dmp.n_dofs(), config_.n_rollouts, config_.n_elites,
              config_.softmax, config_.control_cost),
      covariance_update_(dmp.n_basis(), cost.n_steps(), config_.n_elites),
      random_(config.seed) {
  require(cost.n_dofs() == dmp.n_dofs(), "the cost has ", cost.n_dofs(), " joints, the DMP ",
          dmp.n_dofs());
  // Per-joint credit needs each joint's own costs, which only a sum of per-joint terms has.
  require(config_.credit != Credit::kPerJoint || cost.supports_per_joint(),
          "credit 'per_joint' needs a cost that is a sum of per-joint terms (J = sum_d J_d, as "
          "Eq. (17) with joint-space via points); ", cost.name(), " is not: ",
          cost.per_joint_refusal(), ". Use credit 'shared'");
  const int K = config.n_rollouts, D = dmp.n_dofs(), M = dmp.n_basis(), N = cost.n_steps();
  task_.reset(new Task{dmp, cost.clone(), DmpRollout(dmp, cost.grid(), K + 1),
                       RowMatrixXd::Zero(K + 1, N),
                       Eigen::MatrixXd::Zero(M, (time_varying_ ? N : 1) * (K + 1) * D),
                       DmpRollout(dmp, cost.grid(), 1), RowMatrixXd::Zero(1, N),
                       Eigen::MatrixXd::Zero(M, D), RowMatrixXd::Zero(K, 1)});
  if (config_.credit == Credit::kPerJoint) {
    task_->joint_costs = RowMatrixXd::Zero(K + 1, D * N);
    task_->joint_totals = RowMatrixXd::Zero(K, D);
  }
  initialise(dmp.weights());
}

Optimizer::Optimizer(const Eigen::MatrixXd& initial_weights, const RowMatrixXd& basis,
                     const OptimizerConfig& config)
    : config_(validated(config, static_cast<int>(initial_weights.rows()),
                        static_cast<int>(basis.cols()), static_cast<int>(basis.rows()), false)),
      time_varying_(config.time_varying_noise),
      update_(basis, static_cast<int>(initial_weights.rows()), config_.n_rollouts,
              config_.n_elites, config_.softmax, config_.control_cost),
      covariance_update_(static_cast<int>(basis.cols()), static_cast<int>(basis.rows()),
                         config_.n_elites),
      random_(config.seed) {
  require(initial_weights.cols() == basis.cols(), "initial weights have ",
          initial_weights.cols(), " basis functions, the basis matrix ", basis.cols());
  initialise(initial_weights);
}

void Optimizer::initialise(const Eigen::MatrixXd& initial_weights) {
  require_finite(initial_weights, "initial weights");
  mean_ = initial_weights;
  const int D = n_dofs(), M = n_basis(), K = config_.n_rollouts, N = update_.n_steps();
  if (config_.initial_covariances.empty()) {
    covariances_.assign(D, config_.exploration * Eigen::MatrixXd::Identity(M, M));
  } else {
    require(static_cast<int>(config_.initial_covariances.size()) == D,
            "initial_covariances must hold one matrix per joint (", D, "), got ",
            config_.initial_covariances.size());
    covariances_ = config_.initial_covariances;
  }
  for (int d = 0; d < D; ++d) {
    const Eigen::MatrixXd& c = covariances_[d];
    const std::string name = "initial covariance of joint " + std::to_string(d + 1);
    require_shape(c, M, M, name + " (M x M)");
    require_finite(c, name);
    require((c - c.transpose()).cwiseAbs().maxCoeff() <= 1e-12 * c.cwiseAbs().maxCoeff(), name,
            " must be symmetric");
    require(c.diagonal().maxCoeff() <= kMaxExploration, name, " has a variance of ",
            c.diagonal().maxCoeff(), " on its diagonal; at most ", kMaxExploration,
            " is accepted (as for exploration)");
    factors_.emplace_back(c);
    require(factors_.back().info() == Eigen::Success &&
                Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(c).eigenvalues().minCoeff() > 0,
            name, " must be positive definite");
    within_ceiling_.push_back(
        !std::isfinite(config_.covariance_ceiling) ||
        !covariance_update_.exceeds(c, config_.covariance_ceiling * config_.exploration));
  }
  blended_ = Eigen::MatrixXd::Zero(M, M);
  if (is_kcca(config_.algorithm)) {
    require(!time_varying_, "the KCCA variants explore with noise constant over a roll-out; "
                            "time_varying_noise is not supported with them");
    outer_.emplace(D, M, config_.n_elites, N, config_.kcca);
  }
  standard_shift_ = Eigen::VectorXd::Zero(M);
  shift_sum_ = Eigen::MatrixXd::Zero(D, M);
  shift_squares_ = Eigen::VectorXd::Zero(D);
  shift_size_ = Eigen::VectorXd::Constant(std::max(D - 1, 0), std::numeric_limits<double>::quiet_NaN());
  shift_cosine_ = shift_size_;
  const int columns = (time_varying_ ? N : 1) * K * D;
  if (outer_ && outer_->whitened()) standardised_ = Eigen::MatrixXd::Zero(M, columns);
  noise_ = Eigen::MatrixXd::Zero(M, columns);
  exploration_ = Eigen::MatrixXd::Zero(M, columns);
  mean_before_ = mean_;
  best_mean_ = mean_;
  predicted_ = Eigen::VectorXd::Zero(M);
  samples_ = Eigen::MatrixXd::Zero(M, columns);
  correction_ = Eigen::MatrixXd::Zero(D, M);
  new_covariance_ = Eigen::MatrixXd::Zero(M, M);
  costs_ = RowMatrixXd::Zero(K, N);
  normals_ = Eigen::VectorXd::Zero(M);
  if (config_.credit == Credit::kPerJoint) {
    // One one-joint update per joint: Eqs. (3)-(5) of joint d alone are those of a one-joint
    // problem with joint d's costs, noise and control cost (the same code as shared credit).
    for (int d = 0; d < D; ++d)
      joint_updates_.emplace_back(update_.basis(), 1, K, config_.n_elites, config_.softmax,
                                  config_.control_cost);
    const int joint_columns = (time_varying_ ? N : 1) * K;
    joint_noise_.assign(D, Eigen::MatrixXd::Zero(M, joint_columns));
    joint_exploration_.assign(D, Eigen::MatrixXd::Zero(M, joint_columns));
    joint_mean_ = Eigen::MatrixXd::Zero(1, M);
    joint_correction_ = Eigen::MatrixXd::Zero(1, M);
    joint_costs_ = RowMatrixXd::Zero(K, D * N);
    if (outer_) {
      summed_costs_ = RowMatrixXd::Zero(K, N);
      shared_correction_ = Eigen::MatrixXd::Zero(D, M);
    }
  }
}

const Pi2Update& Optimizer::last_update() const {
  require(config_.credit == Credit::kShared || outer_,
          "with credit 'per_joint' each joint has an update of its own: joint_update(d)");
  return update_;
}

const Pi2Update& Optimizer::joint_update(int d) const {
  require(config_.credit == Credit::kPerJoint,
          "joint_update() needs credit 'per_joint'; with credit 'shared' every joint shares "
          "last_update()");
  require(d >= 0 && d < n_dofs(), "joint index must be in [0, ", n_dofs(), "), got ", d);
  return joint_updates_[d];
}

const Eigen::MatrixXd& Optimizer::covariance(int d) const {
  require(d >= 0 && d < n_dofs(), "joint index must be in [0, ", n_dofs(), "), got ", d);
  return covariances_[d];
}

const DmpRollout& Optimizer::rollouts() const {
  require(has_task(), "this optimiser has no built-in task (it was made for ask/tell)");
  return task_->rollouts;
}

// Box-Muller on 53-bit uniforms from the optimiser's own generator: the same sequence with
// every compiler and standard library, unlike std::normal_distribution.
double Optimizer::standard_normal() {
  if (spare_normal_) {
    const double z = *spare_normal_;
    spare_normal_.reset();
    return z;
  }
  constexpr double kScale = 1.0 / 9007199254740992.0;  // 2^-53
  const double u1 = ((random_() >> 11) + 1.0) * kScale;  // in (0, 1]
  const double u2 = (random_() >> 11) * kScale;          // in [0, 1)
  const double radius = std::sqrt(-2.0 * std::log(u1));
  constexpr double kTwoPi = 6.283185307179586;
  spare_normal_ = radius * std::sin(kTwoPi * u2);
  return radius * std::cos(kTwoPi * u2);
}

void Optimizer::sample() {
  const int D = n_dofs(), M = n_basis(), K = config_.n_rollouts;
  const int copies = time_varying_ ? update_.n_steps() : 1;
  // eps ~ N(0, Sigma_d) per joint: eps = L_d z with Sigma_d = L_d L_d^T. In the KCCA prediction
  // mode joints d >= 2 explore around the sample predicted from joint 1's (Section 4.2), which
  // is why joint 1 comes first in every roll-out.
  const bool predicting = outer_ && outer_->predicting();
  // With step-size control the roll-outs explore with s Sigma_d: eps = sqrt(s) L_d z. Without
  // it s is 1 and nothing is multiplied, so that the paper's algorithms stay bit for bit.
  const bool scaled = scale_ != 1.0;
  const double deviation = std::sqrt(scale_);
  // Only the first ceil(f K) roll-outs explore around predictions (kcca predicted_fraction);
  // the rest explore independently, and selection arbitrates between the two.
  const int n_predicted =
      predicting ? static_cast<int>(std::ceil(config_.kcca.predicted_fraction * K - 1e-9)) : 0;
  shift_sum_.setZero();
  shift_squares_.setZero();
  const bool whitened = outer_ && outer_->whitened();
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < copies; ++i)
      for (int d = 0; d < D; ++d) {
        for (int m = 0; m < M; ++m) normals_[m] = standard_normal();
        const int column = (k * copies + i) * D + d;
        exploration_.col(column).noalias() = factors_[d].matrixL() * normals_;
        if (scaled) exploration_.col(column) *= deviation;
        if (whitened) standardised_.col(column) = normals_;
        if (d > 0 && k < n_predicted && outer_->predicts(d)) {
          if (whitened) {
            // A standardised shift y from joint 1's standardised deviation: the sample is
            // mean + sqrt(s) L_d (y + z), whose standardised deviation is y + z.
            outer_->predict(d, standardised_.col((k * copies + i) * D), mean_, standard_shift_);
            standardised_.col(column) += standard_shift_;
            predicted_.noalias() = factors_[d].matrixL() * standard_shift_;
            if (scaled) predicted_ *= deviation;
            samples_.col(column) = mean_.row(d).transpose() + predicted_ + exploration_.col(column);
          } else {
            outer_->predict(d, samples_.col((k * copies + i) * D), mean_, predicted_);
            samples_.col(column) = predicted_ + exploration_.col(column);
            predicted_ -= mean_.row(d).transpose();  // the shift, for the diagnostics
          }
          shift_sum_.row(d) += predicted_.transpose();
          shift_squares_[d] += predicted_.squaredNorm();
        } else {
          samples_.col(column) = mean_.row(d).transpose() + exploration_.col(column);
        }
        noise_.col(column) = samples_.col(column) - mean_.row(d).transpose();
      }
  // Diagnostics of the predictions (Section 4.2's prediction mode): per joint d >= 2 the RMS
  // shift of the exploration mean over the RMS length of the exploration itself, and the cosine
  // between the average shift and the way back to the mean of the latest fit (near 1: the
  // prediction pulls the mean back to where the patterns were recorded).
  shift_size_.setConstant(std::numeric_limits<double>::quiet_NaN());
  shift_cosine_.setConstant(std::numeric_limits<double>::quiet_NaN());
  if (n_predicted > 0) {
    for (int d = 1; d < D; ++d) {
      if (!outer_->predicts(d)) continue;
      const double spread = scale_ * covariances_[d].trace();
      shift_size_[d - 1] = std::sqrt(shift_squares_[d] / (n_predicted * copies) / spread);
      const double back = (outer_->recorded_mean().row(d) - mean_.row(d)).norm();
      const double shift = shift_sum_.row(d).norm();
      if (back > 0.0 && shift > 0.0)
        shift_cosine_[d - 1] =
            shift_sum_.row(d).dot(outer_->recorded_mean().row(d) - mean_.row(d)) / (back * shift);
    }
  }
}

const Eigen::MatrixXd& Optimizer::ask() {
  if (!asked_) {
    sample();
    asked_ = true;
  }
  return samples_;
}

// The checks every tell() makes before it changes anything.
void Optimizer::check_tell(double noise_free_cost) const {
  require(asked_, "tell() needs the samples of a preceding ask()");
  require(!std::isinf(noise_free_cost), "noise_free_cost must be finite or NaN (unknown), got ",
          noise_free_cost);
  require(config_.step_size_control != StepSizeControl::kSuccessRule ||
              std::isfinite(noise_free_cost),
          "step_size_control 'success_rule' needs the noise-free cost J of the current mean in "
          "every tell(); pass noise_free_cost");
  require(config_.mean_acceptance == MeanAcceptance::kAlways || std::isfinite(noise_free_cost),
          "mean_acceptance '", mean_acceptance_name(config_.mean_acceptance), "'",
          config_.mean_acceptance == MeanAcceptance::kElitistUpdate ? " (the default)" : "",
          " needs the noise-free cost J of the current mean in every tell(); pass "
          "noise_free_cost (the cost of a roll-out of the mean without noise), or use "
          "mean_acceptance 'always' (the paper's Eq. (4), which needs none)");
  require(!outer_ || std::isfinite(noise_free_cost),
          "the KCCA variants need the noise-free cost J of the current mean in every tell(); "
          "pass noise_free_cost");
}

void Optimizer::tell(const Eigen::Ref<const RowMatrixXd>& costs, double noise_free_cost) {
  const int K = config_.n_rollouts, N = update_.n_steps(), D = n_dofs();
  require(config_.credit == Credit::kShared,
          "credit 'per_joint' needs each joint's own costs: tell_per_joint() with (K, D N) = (",
          K, ", ", D * N, ") per joint and step or (K, D) = (", K, ", ", D,
          ") per-joint totals; got (", costs.rows(), ", ", costs.cols(), ") summed costs");
  require(asked_, "tell() needs the samples of a preceding ask()");
  require(costs.rows() == K && (costs.cols() == N || costs.cols() == 1),
          "costs must be (K, N) = (", K, ", ", N, ") per time step or (K,) totals, got (",
          costs.rows(), ", ", costs.cols(), ")");
  require_finite(costs, "costs");
  check_tell(noise_free_cost);
  mean_before_ = mean_;
  if (costs.cols() == N) {
    update_.compute(costs, mean_, noise_, time_varying_, correction_);
  } else {  // totals: every step's cost-to-go is the total
    costs_.setZero();
    costs_.col(N - 1) = costs.col(0);
    update_.compute(costs_, mean_, noise_, time_varying_, correction_);
  }
  finish_tell(noise_free_cost);
}

void Optimizer::tell_per_joint(const Eigen::Ref<const RowMatrixXd>& costs,
                               double noise_free_cost) {
  const int K = config_.n_rollouts, N = update_.n_steps(), D = n_dofs();
  require(config_.credit == Credit::kPerJoint,
          "tell_per_joint() needs credit 'per_joint'; this optimiser's credit is 'shared': "
          "pass the summed costs, (K, N) per step or (K,) totals, to tell()");
  require(costs.rows() == K && (costs.cols() == D * N || costs.cols() == D),
          "per-joint costs must be (K, D N) = (", K, ", ", D * N,
          ") per joint and step or (K, D) = (", K, ", ", D, ") per-joint totals, got (",
          costs.rows(), ", ", costs.cols(), ")");
  require_finite(costs, "costs");
  check_tell(noise_free_cost);
  const bool totals = costs.cols() == D;
  if (totals) {
    // Joint d's every step sees its own total (cost_to_go kTotal, per joint).
    joint_costs_.setZero();
    for (int d = 0; d < D; ++d) joint_costs_.col(d * N + N - 1) = costs.col(d);
  }
  const Eigen::Ref<const RowMatrixXd> per_step =
      totals ? Eigen::Ref<const RowMatrixXd>(joint_costs_) : costs;
  // Each joint's update sees nothing but joint d's costs, noise and mean (Eqs. (3)-(5) per
  // joint); its correction is joint d's row of Eq. (4)'s. The noise columns are copied into a
  // one-joint layout (column k, or k N + i), so that the update's code is shared credit's.
  const int copies = time_varying_ ? N : 1;
  const bool cma = is_cma(config_.algorithm);
  for (int d = 0; d < D; ++d) {
    for (int c = 0; c < K * copies; ++c) joint_noise_[d].col(c) = noise_.col(c * D + d);
    if (cma)
      for (int c = 0; c < K * copies; ++c)
        joint_exploration_[d].col(c) = exploration_.col(c * D + d);
  }
  mean_before_ = mean_;
  for (int d = 0; d < D; ++d) {
    joint_mean_ = mean_.row(d);
    joint_updates_[d].compute(per_step.middleCols(d * N, N), joint_mean_, joint_noise_[d],
                              time_varying_, joint_correction_);
    correction_.row(d) = joint_correction_;
  }
  if (outer_) {
    // The outer loop keeps shared credit for itself: its selection of elites (and, with
    // kcca_samples 'time_indexed', its corrections) from the summed costs, as without
    // per-joint credit. Its correction is not applied.
    if (totals) {
      summed_costs_.setZero();
      summed_costs_.col(N - 1) = costs.rowwise().sum();
    } else {
      summed_costs_ = costs.middleCols(0, N);
      for (int d = 1; d < D; ++d) summed_costs_ += costs.middleCols(d * N, N);
    }
    update_.compute(summed_costs_, mean_, noise_, time_varying_, shared_correction_);
  }
  finish_tell(noise_free_cost);
}

void Optimizer::finish_tell(double noise_free_cost) {
  const int K = config_.n_rollouts, D = n_dofs();
  const bool per_joint = config_.credit == Credit::kPerJoint;
  if (is_cma(config_.algorithm)) {
    const double floor = config_.covariance_floor * config_.exploration;
    const double ceiling = config_.covariance_ceiling * config_.exploration;
    // The paper's reading keeps joint 1 on vanilla PI^2 (Section 4.3, last paragraph); the
    // default adapts it too, so that PI^2-CMA-KCCA with every gate closed is PI^2-CMA.
    for (int d = outer_ && !config_.kcca.joint1_cma ? 1 : 0; d < D; ++d) {
      // Eq. (7) of exploration drawn from s Sigma is s times Eq. (7) of the unscaled one: the
      // covariance learns the shape, s the size (as CMA-ES divides by its step size). Flooring
      // at s floor and dividing by s floors the unscaled matrix at floor.
      // Per-joint credit: Eq. (7) of joint d with joint d's own probabilities.
      if (per_joint)
        covariance_update_.compute(joint_updates_[d], joint_exploration_[d], time_varying_, 0,
                                   floor * scale_, config_.covariance_samples, new_covariance_);
      else
        covariance_update_.compute(update_, exploration_, time_varying_, d, floor * scale_,
                                   config_.covariance_samples, new_covariance_);
      if (scale_ != 1.0) new_covariance_ *= 1.0 / scale_;
      const double c = config_.covariance_learning_rate;
      blended_ = (1.0 - c) * covariances_[d] + c * new_covariance_;
      // Both terms have eigenvalues >= floor, so their convex combination has too: only the
      // ceiling can bind here. Where it binds and Eq. (7)'s covariance came from its low-rank
      // factor (K_e < M), that covariance is capped at the ceiling instead, exactly and in
      // O(M^2 K_e), and blended again: a convex combination of two matrices whose eigenvalues
      // are at most the ceiling has none above it either, so no M x M eigendecomposition is
      // needed (docs/algorithms.md, "Many basis functions"). Elsewhere, or before the
      // covariance is known to be within the ceiling, the blend's eigenvalues are clamped.
      if (std::isfinite(ceiling) &&
          covariance_update_.blend_exceeds(blended_, ceiling, scale_, within_ceiling_[d])) {
        if (within_ceiling_[d] && covariance_update_.cap_last(ceiling * scale_, new_covariance_)) {
          if (scale_ != 1.0) new_covariance_ *= 1.0 / scale_;
          blended_ = (1.0 - c) * covariances_[d] + c * new_covariance_;
        } else {
          covariance_update_.limit_eigenvalues(blended_, floor, ceiling,
                                               CovarianceUpdate::kCeilingBinds);
        }
      }
      within_ceiling_[d] = std::isfinite(ceiling);
      covariances_[d].swap(blended_);
      factors_[d].compute(covariances_[d]);
    }
  }
  // Whether the mean sampled around is better than every mean before it (false for the first).
  const bool improved = noise_free_cost < best_noise_free_cost_;
  const bool revisit = revisiting_;
  revisiting_ = false;
  if (config_.mean_acceptance == MeanAcceptance::kAlways) {
    mean_ += correction_;  // Eq. (4)
  } else if (revisit || !(noise_free_cost > best_noise_free_cost_)) {
    // Not worse than the best (or the best mean itself again, whatever its J on a noisy
    // robot): it is the best mean, and Eq. (4)'s step is taken from it.
    best_mean_ = mean_before_;
    mean_ += correction_;
  } else {
    // Worse than the best: back to the best mean. kElitist discards the step of the
    // roll-outs drawn around the worse mean (the next ones are drawn around the best again);
    // kElitistUpdate takes that step from the best mean.
    mean_ = best_mean_;
    if (config_.mean_acceptance == MeanAcceptance::kElitistUpdate)
      mean_ += correction_;
    else
      revisiting_ = true;
  }
  // A revisit of the best mean tests no new mean: s stays as it is.
  if (!revisit) update_step_size(noise_free_cost, improved);
  if (std::isfinite(noise_free_cost) && !(noise_free_cost >= best_noise_free_cost_))
    best_noise_free_cost_ = noise_free_cost;

  IterationRecord record;
  record.exploration_scale = scale_;
  record.noise_free_cost = noise_free_cost;
  if (config_.mean_acceptance != MeanAcceptance::kAlways)
    record.accepted_cost = best_noise_free_cost_;
  record.best_cost = std::numeric_limits<double>::infinity();
  record.mean_cost = 0.0;
  if (outer_) {
    OuterLoopRecord outer =
        outer_->observe(noise_free_cost, mean_before_, samples_, update_, standardised_);
    record.mode = outer.mode;
    record.decline_rate = outer.decline_rate;
    record.correlations = std::move(outer.correlations);
    record.kcca_fallback = outer.fallback;
    record.note = std::move(outer.note);
    record.null_levels = std::move(outer.null_levels);
    record.gate_open = std::move(outer.gate_open);
    record.shift_size = shift_size_;
    record.shift_cosine = shift_cosine_;
  }
  for (int k = 0; k < K; ++k) {
    // A roll-out's total S_{k,0}: with per-joint credit the sum of its joints' (equal to the
    // summed cost's to rounding).
    double total = 0.0;
    if (per_joint)
      for (int d = 0; d < D; ++d) total += joint_updates_[d].cost_to_go()(k, 0);
    else
      total = update_.cost_to_go()(k, 0);
    record.best_cost = std::min(record.best_cost, total);
    record.mean_cost += total / K;
  }
  history_.push_back(record);
  asked_ = false;
}

// s after an update (docs/algorithms.md, "Step-size control"); kept in [covariance_floor,
// step_size_max]: by default never more exploration than the covariance alone, and never
// collapsed below its floor. `improved`: J of the mean sampled around is below every J before.
void Optimizer::update_step_size(double noise_free_cost, bool improved) {
  switch (config_.step_size_control) {
    case StepSizeControl::kNone: return;
    case StepSizeControl::kSuccessRule: {
      // J of the mean sampled around now tells whether the updates so far have found a mean
      // better than any before (a success), as a (1+1)-ES compares its offspring with the
      // best parent. Compared with the previous J instead, a mean that wanders at the noise
      // floor succeeds half the time, and s never shrinks (measured: s stayed at 1 on
      // scara-two-via). At the target success rate the expected change of log s is 0
      // (Rechenberg's 1/5 rule at 0.2).
      if (std::isfinite(best_noise_free_cost_)) {
        const double r = config_.step_size_rate, target = config_.step_size_target;
        scale_ *= improved ? std::exp(r * (1.0 - target)) : std::exp(-r * target);
      }
      static_cast<void>(noise_free_cost);
      break;
    }
    case StepSizeControl::kAnneal: scale_ *= config_.step_size_decay; break;
  }
  scale_ = std::min(std::max(scale_, config_.covariance_floor), config_.step_size_max);
}

double Optimizer::conclude(double noise_free_cost) {
  require(!asked_, "conclude() ends a run after its last tell(); the samples of an ask() are "
                   "pending");
  require(!std::isinf(noise_free_cost), "noise_free_cost must be finite or NaN (unknown), got ",
          noise_free_cost);
  if (config_.mean_acceptance == MeanAcceptance::kAlways) return noise_free_cost;
  require(std::isfinite(noise_free_cost), "mean_acceptance '",
          mean_acceptance_name(config_.mean_acceptance),
          "' needs J of the current mean in conclude(); got ", noise_free_cost);
  // The best mean itself (after a rejection), or a mean not worse than the best: it stays.
  if (revisiting_ || !(noise_free_cost > best_noise_free_cost_)) {
    if (!(noise_free_cost >= best_noise_free_cost_)) best_noise_free_cost_ = noise_free_cost;
    best_mean_ = mean_;
    revisiting_ = true;  // the mean is the best one: a further conclude() or tell() keeps it
    return noise_free_cost;
  }
  mean_ = best_mean_;
  revisiting_ = true;
  return best_noise_free_cost_;
}

void Optimizer::step() {
  require(has_task(), "step() needs a built-in task; use ask() and tell() with an external "
                      "evaluator");
  const int K = config_.n_rollouts, D = n_dofs(), N = update_.n_steps();
  ask();
  Task& task = *task_;
  if (!time_varying_) {
    task.weights.leftCols(K * D) = samples_;
    task.weights.rightCols(D) = mean_.transpose();
    task.rollouts.run(task.weights);
  } else {
    task.weights.leftCols(K * N * D) = samples_;
    for (int i = 0; i < N; ++i) task.weights.middleCols((K * N + i) * D, D) = mean_.transpose();
    task.rollouts.run_time_varying(task.weights);
  }
  if (config_.credit == Credit::kPerJoint) {
    // Each joint's own costs; J of the mean is the sum of its joints' (evaluate_mean()'s to
    // rounding).
    task.cost->evaluate_per_joint(task.rollouts, task.joint_costs);
    if (!all_finite(task.joint_costs.data(), task.joint_costs.size()))
      require_finite(task.joint_costs, "the per-joint costs of this iteration's roll-outs (row K "
                                       "is the mean's; a roll-out overflowed a double: lower "
                                       "the exploration or the weights)");
    const double noise_free_cost = task.joint_costs.row(K).sum();
    if (config_.cost_to_go == CostToGo::kTotal) {
      for (int d = 0; d < D; ++d)
        task.joint_totals.col(d) = task.joint_costs.block(0, d * N, K, N).rowwise().sum();
      tell_per_joint(task.joint_totals, noise_free_cost);
    } else {
      tell_per_joint(task.joint_costs.topRows(K), noise_free_cost);
    }
    return;
  }
  task.cost->evaluate(task.rollouts, task.costs);
  // Finite weights can still roll out to inf (exploration near 1e154 and up): say so here, in
  // terms of the task, rather than as costs the caller never passed.
  // (The message is built only on failure: a std::string of it would allocate every step.)
  if (!all_finite(task.costs.data(), task.costs.size()))
    require_finite(task.costs, "the costs of this iteration's roll-outs (row K is the mean's; a "
                               "roll-out overflowed a double: lower the exploration or the "
                               "weights)");
  if (config_.cost_to_go == CostToGo::kTotal) {
    // Every step's cost-to-go is the roll-out's total: tell() of the K totals.
    task.totals = task.costs.topRows(K).rowwise().sum();
    tell(task.totals, task.costs.row(K).sum());
  } else {
    tell(task.costs.topRows(K), task.costs.row(K).sum());
  }
}

double Optimizer::evaluate_mean() {
  require(has_task(), "evaluate_mean() needs a built-in task");
  // The same roll-out and cost as Dmp::rollout and Cost::evaluate of a trajectory (a batch of
  // one is integrated and scored by the same code), on buffers made once.
  Task& task = *task_;
  task.mean_weights = mean_.transpose();
  task.mean_rollout.run(task.mean_weights);
  task.cost->evaluate(task.mean_rollout, task.mean_costs);
  const double total = task.mean_costs.sum();
  if (!std::isfinite(total))
    require_finite(task.mean_rollout.positions(), "the roll-out of the mean (it overflows a "
                                                  "double: scale the weights down)");
  return total;
}

}  // namespace pi2kcca
