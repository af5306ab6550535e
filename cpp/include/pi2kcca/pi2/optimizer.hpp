#pragma once
// The policy-improvement loop: one object for PI^2, PI^2-CMA (and, through the same interface,
// the KCCA variants of Section 4). It can drive a built-in task itself (step(): sample, roll
// out, cost, update, all in C++) or an external evaluator (ask() / tell()).

#include <Eigen/Core>
#include <Eigen/Cholesky>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "pi2kcca/cma/covariance_update.hpp"
#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/cost/cost.hpp"
#include "pi2kcca/dmp/dmp.hpp"
#include "pi2kcca/kcca/outer_loop.hpp"
#include "pi2kcca/pi2/pi2_update.hpp"

namespace pi2kcca {

enum class Algorithm { kPi2, kPi2Cma, kPi2Kcca, kPi2CmaKcca };

/// A scalar step size on top of the exploration covariance (docs/algorithms.md, "Step-size
/// control"): the roll-outs explore with s Sigma_d, where s (a factor of the variance) starts at
/// 1 and stays in [covariance_floor, step_size_max] (step_size_max 1 by default). The paper has
/// no such factor (kNone, the default).
enum class StepSizeControl {
  kNone,         ///< s = 1 throughout: PI^2 and PI^2-CMA as the paper writes them
  kSuccessRule,  ///< s grows when J of the mean falls below every J before, shrinks otherwise
  kAnneal,       ///< s <- step_size_decay s after every update
};

/// Which mean an update starts from (docs/algorithms.md, "Converging and holding (issue 26)").
/// tell() knows J of the mean the roll-outs were drawn around (noise_free_cost); the elitist
/// readings keep the best such mean and its J, and never let a worse one stand.
/// The default is kElitistUpdate, chosen by measurement (docs/algorithms.md, "Converging and
/// holding": lower final costs at 80 and 1,000 iterations than kAlways and kElitist, and it
/// holds what it reached); kAlways is the paper's reading (pi2kcca.paper_update() in Python,
/// `--paper-update` on the command line), bit for bit the update of earlier commits.
enum class MeanAcceptance {
  kAlways,  ///< every update is applied to the mean sampled around: Eq. (4) as written
  /// A mean worse than the best evaluated one is discarded: the next roll-outs are drawn
  /// around the best mean again (this iteration's mean update is not applied; with PI^2-CMA
  /// the covariance still learns from its roll-outs).
  kElitist,
  /// As kElitist, but this iteration's correction (from roll-outs around the worse mean) is
  /// applied to the best mean instead of being discarded.
  kElitistUpdate,
};

/// What step() tells the update as the cost-to-go S_{k,i} of Eq. (3).
enum class CostToGo {
  kPerStep,  ///< sum_{j >= i} c_{k,j}: Eq. (3) as written (the default)
  kTotal,    ///< S_{k,0} at every step: reward-weighted averaging on the total cost J
};

/// Whose costs credit each joint's update (docs/algorithms.md, "Per-joint credit (issue 14)").
enum class Credit {
  /// Every joint's update from the summed costs, the same probabilities P_{k,i} for all joints:
  /// Eqs. (3)-(5) and (7) as written (the default).
  kShared,
  /// Joint d's update from its own costs c_{k,d,i}: Eq. (3) per joint (with joint d's control
  /// cost), its own elites and probabilities (Eq. (5)), Eq. (4) and PI^2-CMA's Eq. (7) with
  /// them. Only for costs that are sums of per-joint terms (Cost::supports_per_joint()).
  kPerJoint,
};

/// "per_step", "total".
std::string cost_to_go_name(CostToGo cost_to_go);
CostToGo parse_cost_to_go(const std::string& name);

/// "shared", "per_joint".
std::string credit_name(Credit credit);
Credit parse_credit(const std::string& name);

/// "always", "elitist", "elitist_update".
std::string mean_acceptance_name(MeanAcceptance acceptance);
MeanAcceptance parse_mean_acceptance(const std::string& name);

/// "none", "success_rule", "anneal".
std::string step_size_control_name(StepSizeControl control);
StepSizeControl parse_step_size_control(const std::string& name);

/// "pi2", "pi2_cma", "pi2_kcca", "pi2_cma_kcca".
std::string algorithm_name(Algorithm algorithm);
Algorithm parse_algorithm(const std::string& name);

/// The largest exploration variance accepted (lambda_init, and each variance of an initial
/// covariance): a standard deviation of 1e6 on the forcing-term weights, far beyond any
/// movement a joint can make (the presets use 30 to 3000). Larger values gave costs near the
/// overflow of a double (J = 2.8e304 at 1e300) without a word.
constexpr double kMaxExploration = 1e12;

/// The largest step_size_max accepted: s multiplies the variance, so 1e4 is a standard
/// deviation 100 times the covariance's (a bound against a typo, not a recommendation).
constexpr double kMaxStepSize = 1e4;

struct OptimizerConfig {
  Algorithm algorithm = Algorithm::kPi2Cma;
  int n_rollouts = 10;   ///< K roll-outs per iteration
  int n_elites = 0;      ///< K_e elite roll-outs that the update uses (K_e <= K); 0 means K
  /// lambda_init of Section 3: the initial exploration covariance is lambda_init I_M per joint
  /// (PI^2 keeps it; PI^2-CMA adapts it).
  double exploration = 1.0;
  /// Optional initial covariance per joint (D matrices M x M, symmetric positive definite);
  /// replaces exploration * I when given.
  std::vector<Eigen::MatrixXd> initial_covariances;
  SoftmaxSettings softmax;
  /// Exploration noise drawn once per roll-out (default) or anew at every time step.
  bool time_varying_noise = false;
  /// R of Eq. (3) (M x M, symmetric positive semi-definite); empty means R = 0.
  Eigen::MatrixXd control_cost;
  /// PI^2-CMA: eigenvalues of the adapted covariance are kept >= this fraction of lambda_init.
  double covariance_floor = 1e-4;
  /// PI^2-CMA: eigenvalues are kept <= this multiple of lambda_init (infinity: no ceiling).
  /// Without it the covariance of a long run can grow without bound (docs/algorithms.md).
  double covariance_ceiling = 10.0;
  /// PI^2-CMA: Sigma <- (1 - c) Sigma + c Sigma_new; c = 1 is Eq. (7)'s replacement.
  double covariance_learning_rate = 0.1;
  /// PI^2-CMA: what Eq. (6) takes the outer products of.
  CovarianceSamples covariance_samples = CovarianceSamples::kExploration;
  /// Step-size control on top of either algorithm's covariance (none by default).
  StepSizeControl step_size_control = StepSizeControl::kNone;
  /// kSuccessRule: the fraction of updates after which J of the mean is below every J before
  /// it at which s stays put;
  /// log s changes by +step_size_rate (1 - target) after such an update and by
  /// -step_size_rate target after one that does not.
  double step_size_target = 0.2;
  double step_size_rate = 0.5;
  /// kAnneal: s is multiplied by this after every update (in (0, 1]).
  double step_size_decay = 0.995;
  /// The largest s (in [1, kMaxStepSize]): 1 (the default) never explores more than the
  /// covariance alone; above 1 the success rule may grow the exploration and the mean's step
  /// while J of the mean keeps improving (docs/algorithms.md, "Converging and holding").
  double step_size_max = 1.0;
  /// Whether a mean worse than the best evaluated one stands (kAlways, the paper's Eq. (4)) or
  /// the best comes back (kElitist, kElitistUpdate: the default, see MeanAcceptance). The
  /// elitist readings need noise_free_cost in every tell() (step() has it); the success rule
  /// then counts as a success a mean better than the best.
  MeanAcceptance mean_acceptance = MeanAcceptance::kElitistUpdate;
  /// step(): Eq. (3)'s cost-to-go per step (default) or the total cost at every step (as
  /// tell() of K totals does). The per-step reading converges above the minimum of J.
  CostToGo cost_to_go = CostToGo::kPerStep;
  /// Shared credit (every joint from the summed costs, the default) or per-joint credit (joint
  /// d from its own costs; needs a cost with supports_per_joint(), or tell_per_joint()). With
  /// cost_to_go kTotal joint d's S is its own total at every step. The KCCA outer loop keeps
  /// the shared update for itself (its selection by the summed total).
  Credit credit = Credit::kShared;
  /// PI^2-KCCA and PI^2-CMA-KCCA: the outer loop of Section 4.
  OuterLoopSettings kcca;
  std::uint64_t seed = 0;
};

/// What one iteration did; the history is one record per tell().
struct IterationRecord {
  double noise_free_cost;   ///< J of the mean the iteration sampled around (NaN if unknown)
  double best_cost;         ///< lowest total cost among the roll-outs
  double mean_cost;         ///< average total cost of the roll-outs
  // The outer loop (KCCA variants; independent / NaN / empty otherwise):
  KccaMode mode = KccaMode::kIndependent;  ///< the mode the next iteration explores in
  double decline_rate = std::numeric_limits<double>::quiet_NaN();  ///< T_r
  Eigen::VectorXd correlations;  ///< first canonical correlation per joint d >= 2
  bool kcca_fallback = false;    ///< a KCCA fit failed; independent exploration instead
  Eigen::VectorXd null_levels;   ///< per joint d >= 2: the gate's null level (NaN: no gate)
  Eigen::Matrix<bool, Eigen::Dynamic, 1> gate_open;  ///< per joint d >= 2: predictions used
  /// Per joint d >= 2, of this iteration's predicted roll-outs (NaN if none): the RMS shift of
  /// the exploration mean over the RMS exploration length, and the cosine between the average
  /// shift and the way back to the mean the latest fit's samples were drawn around.
  Eigen::VectorXd shift_size, shift_cosine;
  double exploration_scale = 1.0;  ///< s the next iteration explores with (step-size control)
  /// The lowest noise-free J of a mean so far, this iteration's included: J of the mean the
  /// elitist readings keep (mean_acceptance; NaN with kAlways).
  double accepted_cost = std::numeric_limits<double>::quiet_NaN();
  std::string note;
};

class Optimizer {
 public:
  /// An optimiser that drives the built-in task itself: DMP (its weights are the initial mean)
  /// and cost (Eq. (17), the task-space cost or a user's own; the optimiser keeps a copy).
  /// step() is available.
  Optimizer(const Dmp& dmp, const Cost& cost, const OptimizerConfig& config);
  /// An optimiser for an external evaluator: initial weights (D x M) and the basis matrix of
  /// the DMP on the evaluator's time grid (N x M, Dmp::basis_matrix). ask()/tell() only.
  Optimizer(const Eigen::MatrixXd& initial_weights, const RowMatrixXd& basis,
            const OptimizerConfig& config);

  const OptimizerConfig& config() const { return config_; }
  int n_dofs() const { return static_cast<int>(mean_.rows()); }
  int n_basis() const { return static_cast<int>(mean_.cols()); }
  int n_steps() const { return static_cast<int>(update_.n_steps()); }
  int n_rollouts() const { return config_.n_rollouts; }
  bool has_task() const { return static_cast<bool>(task_); }

  /// The K perturbed weight matrices of the next iteration, as M x (K D) (column k D + d), or
  /// M x (K N D) with time-varying noise (column (k N + i) D + d). Drawn once per iteration:
  /// asking again before tell() returns the same samples.
  const Eigen::MatrixXd& ask();
  /// Performs the update from the roll-outs' costs: K x N per step, or K x 1 totals (then every
  /// step sees the total, and PI^2 reduces to reward-weighted averaging). noise_free_cost is J
  /// of the current mean, recorded in the history (the KCCA variants need it). On bad input
  /// nothing changes.
  void tell(const Eigen::Ref<const RowMatrixXd>& costs,
            double noise_free_cost = std::numeric_limits<double>::quiet_NaN());
  /// tell() for credit kPerJoint: each joint's own costs, K x (D N) per step (row k, columns
  /// d N .. d N + N - 1 joint d's c_{k,d,i}: a (K, D, N) array in C order) or K x D per-joint
  /// totals (then joint d's every step sees its own total). On bad input nothing changes.
  void tell_per_joint(const Eigen::Ref<const RowMatrixXd>& costs,
                      double noise_free_cost = std::numeric_limits<double>::quiet_NaN());
  /// The end of a run: J of the current mean, which no roll-outs were drawn around (the run
  /// loop's last evaluation). With an elitist mean_acceptance the best evaluated mean comes
  /// back if this one is worse, so that a run ends at its best mean; with kAlways nothing
  /// changes. Returns J of the mean kept. Allocates nothing.
  double conclude(double noise_free_cost);
  /// One whole iteration on the built-in task, in C++. Allocates nothing.
  void step();
  /// J (the cost's total) of the current mean on the built-in task. Allocates nothing.
  double evaluate_mean();

  /// Current mean weights (D x M): the mean the next ask() samples around (with an elitist
  /// mean_acceptance the best evaluated mean, or the update's step from it).
  const Eigen::MatrixXd& mean() const { return mean_; }
  /// Current exploration covariance of joint d (M x M).
  const Eigen::MatrixXd& covariance(int d) const;
  /// The samples of the last ask() (see ask()), their deviation from the mean (same layout),
  /// and the per-step costs of the last tell() (K x N).
  const Eigen::MatrixXd& samples() const { return samples_; }
  const Eigen::MatrixXd& noise() const { return noise_; }
  /// The random part of the samples, drawn from the exploration covariance: equal to noise()
  /// except for joints d >= 2 in the KCCA prediction mode, which explore around a prediction.
  const Eigen::MatrixXd& exploration() const { return exploration_; }
  /// The KCCA outer loop's standardised deviations (s Sigma_d)^{-1/2} (sample - mean) of the
  /// last ask(), as samples() (kcca_whiten only; empty otherwise).
  const Eigen::MatrixXd& standardised() const { return standardised_; }
  /// The step size s (a factor of the variance) the next ask() explores with: the roll-outs are
  /// drawn from N(0, s Sigma_d). 1 unless step_size_control is on.
  double exploration_scale() const { return scale_; }
  /// The KCCA outer loop (KCCA variants only).
  const KccaOuterLoop* outer_loop() const { return outer_ ? &*outer_ : nullptr; }
  const RowMatrixXd& costs() const { return costs_; }
  const std::vector<IterationRecord>& history() const { return history_; }
  /// The PI^2 update of the last tell(), with shared credit; with per-joint credit it exists
  /// only for the KCCA outer loop (the shared update of the summed costs, which the outer loop
  /// selects by), and throws otherwise: see joint_update().
  const Pi2Update& last_update() const;
  /// Credit kPerJoint: joint d's own update of the last tell(), a one-joint Pi2Update (its
  /// cost_to_go() is joint d's S (K x N), elites() and probabilities() joint d's).
  const Pi2Update& joint_update(int d) const;
  /// The built-in task's roll-outs of the last step(): K roll-outs, then the mean (K + 1).
  const DmpRollout& rollouts() const;

 private:
  struct Task {
    Dmp dmp;
    std::unique_ptr<Cost> cost;
    DmpRollout rollouts;  // K + 1: the samples, then the mean
    RowMatrixXd costs;    // (K + 1) x N
    Eigen::MatrixXd weights;  // M x ((K + 1) D)
    // evaluate_mean()'s workspace: one roll-out, its costs (1 x N) and weights (M x D).
    DmpRollout mean_rollout;
    RowMatrixXd mean_costs;
    Eigen::MatrixXd mean_weights;
    RowMatrixXd totals;  // K x 1: the roll-outs' total costs (cost_to_go kTotal)
    // Credit kPerJoint: the per-joint costs (K + 1) x (D N) and the per-joint totals K x D
    // (cost_to_go kTotal); empty otherwise.
    RowMatrixXd joint_costs, joint_totals;
  };

  void initialise(const Eigen::MatrixXd& initial_weights);
  void sample();
  void update_step_size(double noise_free_cost, bool improved);
  void check_tell(double noise_free_cost) const;
  // After the mean update's corrections are known: Eq. (7), the mean, s and the history.
  void finish_tell(double noise_free_cost);
  double standard_normal();

  OptimizerConfig config_;
  bool time_varying_;
  Eigen::MatrixXd mean_;
  std::vector<Eigen::MatrixXd> covariances_;
  std::vector<Eigen::LLT<Eigen::MatrixXd>> factors_;
  Pi2Update update_;
  CovarianceUpdate covariance_update_;
  // Credit kPerJoint: one one-joint update per joint, and its inputs: joint d's noise and
  // exploration columns (M x K, or M x (K N) time-varying), its mean row (1 x M) and its
  // correction (1 x M); the per-joint costs when tell_per_joint() is given totals (K x (D N));
  // the summed costs of the outer loop's shared update (K x N) and its unused correction
  // (D x M). Empty with shared credit.
  std::vector<Pi2Update> joint_updates_;
  std::vector<Eigen::MatrixXd> joint_noise_, joint_exploration_;
  Eigen::MatrixXd joint_mean_, joint_correction_, shared_correction_;
  RowMatrixXd joint_costs_, summed_costs_;
  std::unique_ptr<Task> task_;
  std::optional<KccaOuterLoop> outer_;
  std::mt19937_64 random_;
  std::optional<double> spare_normal_;
  Eigen::MatrixXd noise_, exploration_, samples_, correction_, new_covariance_, mean_before_;
  // PI^2-CMA: the blended covariance of finish_tell() (M x M), and per joint whether
  // covariances_[d]'s eigenvalues are known to be at most the ceiling (to rounding).
  Eigen::MatrixXd blended_;
  std::vector<char> within_ceiling_;
  Eigen::VectorXd predicted_;
  Eigen::MatrixXd shift_sum_;  // D x M: sum of the predicted shifts of one sample()
  // The KCCA outer loop's standardised deviations (s Sigma_d)^{-1/2} (sample - mean), as
  // samples_ (kcca whiten only), and one prediction's standardised shift.
  Eigen::MatrixXd standardised_;
  Eigen::VectorXd standard_shift_;
  Eigen::VectorXd shift_squares_, shift_size_, shift_cosine_;
  RowMatrixXd costs_;
  Eigen::VectorXd normals_;
  bool asked_ = false;
  double scale_ = 1.0;  // s of the step-size control
  double best_noise_free_cost_ = std::numeric_limits<double>::quiet_NaN();
  // The elitist mean_acceptance: the mean of best_noise_free_cost_ (D x M), and whether the
  // mean sampled around is that best mean again (after a rejection: no new mean was tested).
  Eigen::MatrixXd best_mean_;
  bool revisiting_ = false;
  std::vector<IterationRecord> history_;
};

}  // namespace pi2kcca
