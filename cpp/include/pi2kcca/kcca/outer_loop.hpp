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

struct OuterLoopSettings {
  double t_max = 0.05;  ///< T_max: record above this decline rate
  double t_min = 0.01;  ///< T_min: predict below this decline rate
  KccaSamples samples = KccaSamples::kTimeIndexed;
  int buffer_iterations = 5;  ///< kBuffer: how many recorded iterations' elites are kept
  int time_stride = 25;       ///< kTimeIndexed: every s-th time step
  /// Fit and predict deviations from the mean (true), so that patterns stay valid as the mean
  /// moves, or absolute weights (false, the paper's perturbed weight vectors).
  bool deviations = false;
  KccaOptions kcca;  ///< kernel, regularisation, components
};

/// What the outer loop did in one iteration.
struct OuterLoopRecord {
  KccaMode mode = KccaMode::kIndependent;  ///< the mode the next iteration explores in
  double decline_rate = 0.0;               ///< T_r (NaN at the first iteration)
  Eigen::VectorXd correlations;            ///< first canonical correlation per joint d >= 2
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
  /// (M x (K D), column k D + d) and update the PI^2 update that used them.
  OuterLoopRecord observe(double noise_free_cost, const Eigen::MatrixXd& mean_before,
                          const Eigen::MatrixXd& samples, const Pi2Update& update);

  KccaMode mode() const { return mode_; }
  /// Whether the next iteration's joints d >= 2 explore around predictions.
  bool predicting() const { return mode_ == KccaMode::kPredict && fitted_; }
  /// The mean joint d (>= 1, 0-based) explores around, given joint 1's sample (M) and the
  /// current mean (D x M); allocates nothing.
  void predict(int d, const Eigen::Ref<const Eigen::VectorXd>& joint1_sample,
               const Eigen::MatrixXd& mean, Eigen::Ref<Eigen::VectorXd> out);
  const std::vector<Kcca>& fits() const { return fits_; }

 private:
  bool record(const Eigen::MatrixXd& mean_before, const Eigen::MatrixXd& samples,
              const Pi2Update& update, OuterLoopRecord& record);

  int n_dofs_, n_basis_;
  OuterLoopSettings settings_;
  KccaMode mode_ = KccaMode::kIndependent;
  double previous_cost_;
  bool fitted_ = false;
  std::vector<Kcca> fits_;                  // D - 1: joint 1 against joint d
  std::vector<KccaWorkspace> workspaces_;
  std::vector<RowMatrixXd> buffer_;         // D: rows are recorded samples of each joint
  int buffer_rows_ = 0, buffer_next_ = 0;
  Eigen::RowVectorXd x_, y_;                // one prediction's input and output
};

}  // namespace pi2kcca
