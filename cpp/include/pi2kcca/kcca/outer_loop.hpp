#pragma once
// The outer loop of PI^2-KCCA and PI^2-CMA-KCCA, Sections 4.2-4.3.
//
// After each iteration p the decline rate T_r = (J^{p-1} - J^p) / J^{p-1} of the noise-free
// cost decides the mode:
//   T_r > T_max          record: fit KCCA between joint 1's samples and each joint d's samples
//                        of this iteration, keeping the patterns (alpha_1, alpha_d), Eq. (16);
//   T_r < T_min          predict: joint 1 explores by vanilla PI^2, and each joint d >= 2
//                        explores around the sample predicted from joint 1's sample;
//   in between           the mode is kept.
// What "the samples" are, whether they are taken as absolute weights or as deviations from the
// mean, the thresholds and the kernel are options; docs/algorithms.md states each choice.
//
// The default is a gated reading that cannot pull the mean back (docs/algorithms.md, "The outer
// loop"): fit on the elite roll-outs' deviations from the mean they were drawn around, over a
// window of recorded iterations; predict for joint d only when its first canonical correlation
// stands above a null level (the gate_quantile of the correlations of independent samples of
// the same size, dimensions, kernel and regularisation); shrink the predicted shift by that
// correlation; and let only part of the roll-outs explore around predictions, so that selection
// arbitrates between predicted and independent exploration. paper_reading() gives the paper's
// literal reading, which reproduces the first release bit for bit.

#include <Eigen/Core>

#include <string>
#include <vector>

#include "pi2kcca/kcca/kcca.hpp"
#include "pi2kcca/pi2/pi2_update.hpp"

namespace pi2kcca {

enum class KccaMode { kIndependent = 0, kRecord = 1, kPredict = 2 };
std::string to_string(KccaMode mode);

/// What the KCCA of the record mode is fitted on.
enum class KccaSamples {
  /// The paper's N time-indexed corrected weight vectors w_d + dw_{d,i} of one iteration
  /// (every time_stride-th step).
  kTimeIndexed,
  /// The K_e elite roll-outs of this iteration.
  kElites,
  /// The elite roll-outs of the last buffer_iterations recorded iterations.
  kBuffer,
};
KccaSamples parse_kcca_samples(const std::string& name);
std::string to_string(KccaSamples samples);

/// Controls of the comparison (docs/results.md): what the outer loop would gain without a
/// relation between joint 1 and joint d.
enum class KccaControl {
  kNone,      ///< the outer loop itself
  kShuffled,  ///< KCCA fitted on mismatched pairs: joint d's samples moved by one row
  kOffset,    ///< no KCCA: joint d's shift is the mean of its window's samples
};
KccaControl parse_kcca_control(const std::string& name);
std::string to_string(KccaControl control);

struct OuterLoopSettings {
  double t_max = 0.05;  ///< T_max: record above this decline rate
  double t_min = 0.01;  ///< T_min: predict below this decline rate
  KccaSamples samples = KccaSamples::kBuffer;
  int buffer_iterations = 10;  ///< kBuffer: how many recorded iterations' samples are kept
  /// kElites, kBuffer: the best this many of each iteration's elites enter the fit (0: all
  /// K_e). With all K roll-outs, joint 1's and joint d's samples are independent draws whatever
  /// the cost: only selection by cost can relate them.
  int best = 3;
  int time_stride = 25;       ///< kTimeIndexed: every s-th time step
  /// Fit and predict deviations from the mean (true), so that patterns stay valid as the mean
  /// moves, or absolute weights (false, the paper's perturbed weight vectors).
  bool deviations = true;
  /// With deviations: fit on the deviations standardised by the exploration they were drawn
  /// from, z = (s Sigma_d)^{-1/2} eps (L_d^{-1} of the Cholesky factor), and map a predicted
  /// shift back through the current factor. The patterns then survive the covariance's
  /// adaptation, and the gate's null of standard normal samples applies.
  bool whiten = true;
  /// Predict for joint d only when its first canonical correlation exceeds the gate_quantile
  /// of the null distribution (null_correlation_level).
  bool gate = true;
  double gate_quantile = 0.95;
  /// Shift joint d's exploration mean by rho_1 times the predicted deviation, not all of it.
  bool shrink = true;
  /// The fraction of the K roll-outs (the first ceil(f K)) whose joints d >= 2 explore around
  /// predictions; the others explore independently.
  double predicted_fraction = 0.5;
  /// PI^2-CMA-KCCA: joint 1 adapts its covariance as the others do (true), or keeps PI^2's
  /// fixed one (false, Section 4.3's "as for 1st DOF, a vanilla PI^2 is employed").
  bool joint1_cma = true;
  KccaControl control = KccaControl::kNone;
  KccaOptions kcca;  ///< kernel, regularisation, components
};

/// The paper's literal reading of Sections 4.2-4.3, the first release's defaults: time-indexed
/// absolute samples, no gate, no shrinking, every roll-out predicted, joint 1 on vanilla PI^2.
OuterLoopSettings paper_reading();

/// The gate_quantile of the first canonical correlation between independent standard normal
/// sample sets X (n x p) and Y (n x q) under the given KCCA options, from
/// kNullPermutations fits on draws of a fixed generator: a function of its arguments alone
/// (memoised, thread-safe). The RBF width of the median heuristic makes the level independent
/// of the samples' scale.
double null_correlation_level(int n, int p, int q, const KccaOptions& options, double quantile);
constexpr int kNullPermutations = 50;

/// What the outer loop did in one iteration.
struct OuterLoopRecord {
  KccaMode mode = KccaMode::kIndependent;  ///< the mode the next iteration explores in
  double decline_rate = 0.0;               ///< T_r (NaN at the first iteration)
  Eigen::VectorXd correlations;            ///< first canonical correlation per joint d >= 2
  Eigen::VectorXd null_levels;             ///< the gate's null level per joint d >= 2 (NaN: no gate)
  Eigen::Matrix<bool, Eigen::Dynamic, 1> gate_open;  ///< per joint d >= 2: predictions used
  bool fallback = false;                   ///< a fit failed: independent exploration instead
  std::string note;                        ///< why, when something did not go as planned
};

class KccaOuterLoop {
 public:
  /// n_steps: the roll-outs' time steps (the time-indexed samples are every time_stride-th).
  /// Refuses kcca.n_components beyond what the sample sets can support, which would make every
  /// fit fail and the run explore independently throughout.
  KccaOuterLoop(int n_dofs, int n_basis, int n_elites, int n_steps,
                const OuterLoopSettings& settings);

  /// Section 4.2, after the update of iteration p: J^p is the noise-free cost of the mean the
  /// iteration sampled around (mean_before, D x M), samples its roll-outs' weights
  /// (M x (K D), column k D + d) and update the PI^2 update that used them. With whiten,
  /// standardised holds the samples' standardised deviations (same layout).
  OuterLoopRecord observe(double noise_free_cost, const Eigen::MatrixXd& mean_before,
                          const Eigen::MatrixXd& samples, const Pi2Update& update,
                          const Eigen::MatrixXd& standardised = Eigen::MatrixXd());

  KccaMode mode() const { return mode_; }
  /// Whether the next iteration's joints d >= 2 explore around predictions.
  bool predicting() const { return mode_ == KccaMode::kPredict && fitted_; }
  /// Whether joint d (>= 1, 0-based) explores around predictions while predicting(): its gate
  /// is open (always, without a gate).
  bool predicts(int d) const { return gate_open_[d - 1]; }
  /// The mean joint d (>= 1, 0-based) explores around, given joint 1's sample (M) and the
  /// current mean (D x M); allocates nothing. With whiten, joint1_sample is joint 1's
  /// standardised deviation and out the standardised shift of joint d (mean unused): the
  /// caller maps it back through joint d's factor.
  void predict(int d, const Eigen::Ref<const Eigen::VectorXd>& joint1_sample,
               const Eigen::MatrixXd& mean, Eigen::Ref<Eigen::VectorXd> out);
  const std::vector<Kcca>& fits() const { return fits_; }
  const OuterLoopSettings& settings() const { return settings_; }
  /// Whether fits and predictions are in standardised deviations (whiten, with deviations of
  /// sampled roll-outs: time-indexed corrections are not drawn from the exploration).
  bool whitened() const {
    return settings_.whiten && settings_.deviations && settings_.samples != KccaSamples::kTimeIndexed;
  }
  /// The mean (D x M) the samples of the latest successful fit were drawn around.
  const Eigen::MatrixXd& recorded_mean() const { return recorded_mean_; }

 private:
  bool record(const Eigen::MatrixXd& mean_before, const Eigen::MatrixXd& samples,
              const Pi2Update& update, const Eigen::MatrixXd& standardised,
              OuterLoopRecord& record);


  int n_dofs_, n_basis_;
  OuterLoopSettings settings_;
  KccaMode mode_ = KccaMode::kIndependent;
  double previous_cost_;
  bool fitted_ = false;
  std::vector<Kcca> fits_;                  // D - 1: joint 1 against joint d
  std::vector<KccaWorkspace> workspaces_;
  Eigen::VectorXd null_levels_;             // D - 1: the gate's level at the latest fit
  Eigen::Matrix<bool, Eigen::Dynamic, 1> gate_open_;  // D - 1
  std::vector<Eigen::RowVectorXd> offsets_;  // D: kOffset, the window's mean sample per joint
  Eigen::MatrixXd recorded_mean_;
  std::vector<RowMatrixXd> buffer_;         // D: rows are recorded samples of each joint
  int buffer_rows_ = 0, buffer_next_ = 0;
  Eigen::RowVectorXd x_, y_;                // one prediction's input and output
};

}  // namespace pi2kcca
