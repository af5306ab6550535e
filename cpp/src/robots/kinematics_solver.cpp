#include "pi2kcca/robots/kinematics_solver.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <kdl/chainiksolverpos_lma.hpp>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

namespace pi2kcca {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Rounds of "solve, clamp into the limits, solve again with the clamped joints held" per seed.
constexpr int kLimitRounds = 4;
// Steps that move a solution towards the reference without leaving the target.
constexpr int kPullSteps = 20;

Eigen::Matrix4d to_matrix(const KDL::Frame& frame) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = frame.M(r, c);
    m(r, 3) = frame.p(r);
  }
  return m;
}

KDL::Rotation to_kdl(const Eigen::Matrix3d& r) {
  return KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1),
                       r(2, 2));
}

void check_options(const IkOptions& o) {
  require(o.n_seeds >= 0 && o.n_seeds <= IkOptions::kMaxSeeds, "n_seeds must be in [0, ",
          IkOptions::kMaxSeeds, "], got ", o.n_seeds);
  require(o.max_iterations >= 1 && o.max_iterations <= IkOptions::kMaxIterations,
          "max_iterations must be in [1, ", IkOptions::kMaxIterations, "], got ", o.max_iterations);
  require(std::isfinite(o.position_tolerance) && o.position_tolerance > 0.0,
          "position_tolerance must be > 0 m, got ", o.position_tolerance);
  require(std::isfinite(o.orientation_tolerance) && o.orientation_tolerance > 0.0,
          "orientation_tolerance must be > 0 rad, got ", o.orientation_tolerance);
  require(std::isfinite(o.rotation_weight) && o.rotation_weight > 0.0,
          "rotation_weight must be > 0, got ", o.rotation_weight);
}

void check_target(const IkTarget& target) {
  require_finite(target.position, "target position");
  if (target.rotation) require_rotation(*target.rotation, "target rotation");
}

// Puts each revolute angle, by whole turns, inside its limits and as near the reference as it
// can, then clamps every joint into its limits; `held` marks the joints that clamping moved.
// Continuous joints are only turned towards the reference.
Eigen::VectorXd into_limits(const KinematicChain& chain, const Eigen::VectorXd& q,
                            const Eigen::VectorXd& reference, std::vector<bool>* held = nullptr) {
  Eigen::VectorXd out = q;
  const Eigen::VectorXd& lo = chain.lower_limits();
  const Eigen::VectorXd& hi = chain.upper_limits();
  if (held) held->assign(chain.n_joints(), false);
  for (int j = 0; j < chain.n_joints(); ++j) {
    double value = q[j];
    if (chain.joint_types()[j] != "prismatic") {
      // The whole turn k that brings q + 2 pi k nearest the reference, or, if that is outside
      // the limits, the one that comes nearest the limits.
      value = q[j] + 2.0 * kPi * std::round((reference[j] - q[j]) / (2.0 * kPi));
      // A reference or answer so far away (|x| >~ 1e300) that the difference overflows: no
      // whole turn helps, keep the angle as it is (and clamp it below).
      if (!std::isfinite(value)) value = q[j];
      if (value < lo[j] || value > hi[j]) {
        const double middle = std::clamp(reference[j], lo[j], hi[j]);
        const double k0 = std::round((middle - q[j]) / (2.0 * kPi));
        double best_gap = std::numeric_limits<double>::infinity();
        // Integer offsets: for |k0| >= 2^53, k0 - 2 + 1 == k0 - 2 in double and a loop over k
        // itself never ended (a reference of 1e17 rad hung solve_ik).
        for (int offset = -2; offset <= 2; ++offset) {
          const double candidate = q[j] + 2.0 * kPi * (k0 + offset);
          const double gap = std::max({lo[j] - candidate, candidate - hi[j], 0.0});
          if (gap < best_gap) {
            best_gap = gap;
            value = candidate;
          }
        }
      }
    }
    out[j] = std::clamp(value, lo[j], hi[j]);
    if (held && out[j] != value) (*held)[j] = true;
  }
  return out;
}

// The chain with the joints marked in `held` locked at their values in q.
KDL::Chain hold_joints(const KDL::Chain& chain, const std::vector<bool>& held,
                       const Eigen::VectorXd& q) {
  KDL::Chain out;
  int j = 0;
  for (unsigned int i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& segment = chain.getSegment(i);
    if (segment.getJoint().getType() == KDL::Joint::Fixed) {
      out.addSegment(segment);
      continue;
    }
    if (held[j])
      out.addSegment(KDL::Segment(segment.getName(),
                                  KDL::Joint(segment.getJoint().getName(), KDL::Joint::Fixed),
                                  segment.pose(q[j])));
    else
      out.addSegment(segment);
    ++j;
  }
  return out;
}

struct Attempt {
  Eigen::VectorXd q;
  double position_error = std::numeric_limits<double>::infinity();
  double orientation_error = std::numeric_limits<double>::infinity();
  bool reached = false;
};

// One inverse-kinematics problem: the target, the options and the KDL solvers working on it.
// `kdl` is the calling solver's own KDL chain (KDL's FK writes to the chain it runs on, so it
// must be one that no other thread computes on).
class IkSearch {
 public:
  IkSearch(const KinematicChain& chain, const KDL::Chain& kdl, const IkTarget& target,
           const Eigen::VectorXd& reference, const IkOptions& options)
      : chain_(chain),
        kdl_(kdl),
        reference_(reference),
        options_(options),
        position_only_(!target.rotation.has_value()),
        goal_(position_only_ ? KDL::Rotation::Identity() : to_kdl(*target.rotation),
              KDL::Vector(target.position[0], target.position[1], target.position[2])),
        weights_(task_weights(position_only_, options.rotation_weight)),
        // LMA stops when the weighted error norm is below eps: a tenth of what we accept, so
        // that its answers pass our own check.
        eps_(0.1 * (position_only_
                        ? options.position_tolerance
                        : std::min(options.position_tolerance,
                                   options.rotation_weight * options.orientation_tolerance))),
        lma_(kdl, weights_, eps_, options.max_iterations),
        fk_(kdl),
        jacobian_solver_(kdl),
        jacobian_(chain.n_joints()) {}

  bool position_only() const { return position_only_; }

  // Position-only: the rotation rows get zero weight, so the solver ignores orientation.
  static Eigen::Matrix<double, 6, 1> task_weights(bool position_only, double rotation_weight) {
    const double w = position_only ? 0.0 : rotation_weight;
    Eigen::Matrix<double, 6, 1> weights;
    weights << 1.0, 1.0, 1.0, w, w, w;
    return weights;
  }

  void evaluate(Attempt& attempt) {
    KDL::JntArray q(chain_.n_joints());
    q.data = attempt.q;
    KDL::Frame frame;
    fk_.JntToCart(q, frame);
    // Not KDL's Vector::Norm(): it returns 0 when the largest component is below its eps
    // (1e-6 by default), so errors under 1 um read 0 and a tighter tolerance was never enforced.
    const KDL::Vector e = frame.p - goal_.p;
    attempt.position_error = std::sqrt(e.x() * e.x() + e.y() * e.y() + e.z() * e.z());
    KDL::Vector axis;
    attempt.orientation_error =
        position_only_ ? 0.0 : (goal_.M.Inverse() * frame.M).GetRotAngle(axis);
    attempt.reached = attempt.position_error <= options_.position_tolerance &&
                      attempt.orientation_error <= options_.orientation_tolerance;
  }

  // How far an attempt is from the target, in multiples of the tolerances.
  double miss(const Attempt& a) const {
    return std::max(a.position_error / options_.position_tolerance,
                    a.orientation_error / options_.orientation_tolerance);
  }

  double distance(const Attempt& a) const { return (a.q - reference_).norm(); }

  // The answer from one seed. LMA knows no limits: its answer is brought into them; if that
  // moves it off the target, LMA runs again with the clamped joints held at their limits, and
  // then, from there, on the whole chain again, for a few rounds.
  Attempt from_seed(const Eigen::VectorXd& seed) {
    Attempt best;
    best.q = into_limits(chain_, seed, reference_);
    evaluate(best);
    Eigen::VectorXd start = best.q;
    for (int round = 0; round < kLimitRounds && !best.reached; ++round) {
      std::vector<bool> held;
      const Attempt free = consider(solve(lma_, start), best, &held);
      if (best.reached || free.q.size() == 0) break;
      const int n_held = static_cast<int>(std::count(held.begin(), held.end(), true));
      // Inside the limits and still off the target: LMA is stuck in a local minimum (or the
      // target is out of reach); another round from the same point would change nothing.
      if (n_held == 0) break;
      start = free.q;
      if (n_held == chain_.n_joints()) continue;
      const KDL::Chain reduced = hold_joints(kdl_, held, free.q);
      KDL::ChainIkSolverPos_LMA lma(reduced, weights_, eps_, options_.max_iterations);
      Eigen::VectorXd part(chain_.n_joints() - n_held);
      for (int j = 0, k = 0; j < chain_.n_joints(); ++j)
        if (!held[j]) part[k++] = free.q[j];
      const Eigen::VectorXd solved = solve(lma, part);
      if (solved.size() == 0) continue;
      Eigen::VectorXd merged = free.q;
      for (int j = 0, k = 0; j < chain_.n_joints(); ++j)
        if (!held[j]) merged[j] = solved[k++];
      const Attempt held_answer = consider(merged, best, nullptr);
      if (held_answer.q.size() > 0) start = held_answer.q;
    }
    return best;
  }

  // Moves a solution that reached the target towards the reference, along the directions in
  // which the target does not constrain the joints (the null space of the task Jacobian), and
  // back onto the target by LMA. Redundant arms (the Sawyer with a position target) and joints
  // that move nothing of the target (the SCARA's q3) so end up as near the reference as they
  // can, instead of wherever their seed left them.
  void pull_towards_reference(Attempt& attempt) {
    const int n = chain_.n_joints();
    const int rows = position_only_ ? 3 : 6;
    KDL::JntArray q(n);
    for (int step = 0; step < kPullSteps; ++step) {
      q.data = attempt.q;
      jacobian_solver_.JntToJac(q, jacobian_);
      const Eigen::MatrixXd task = jacobian_.data.topRows(rows);
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd(task, Eigen::ComputeFullV);
      const Eigen::VectorXd& sigma = svd.singularValues();
      int rank = 0;
      while (rank < sigma.size() && sigma[rank] > 1e-9 * std::max(1.0, sigma[0])) ++rank;
      const Eigen::MatrixXd null_space = svd.matrixV().rightCols(n - rank);
      const Eigen::VectorXd direction =
          null_space * (null_space.transpose() * (reference_ - attempt.q));
      if (direction.norm() < 1e-10) return;
      bool improved = false;
      for (double scale = 1.0; scale > 0.1 && !improved; scale *= 0.5) {
        const Eigen::VectorXd raw = solve(lma_, attempt.q + scale * direction);
        if (raw.size() == 0) continue;
        Attempt next;
        next.q = into_limits(chain_, raw, reference_);
        evaluate(next);
        if (next.reached && distance(next) < distance(attempt) - 1e-12) {
          attempt = next;
          improved = true;
        }
      }
      if (!improved) return;
    }
  }

  // The first LMA answer that reached the target only outside the limits, for the message.
  std::optional<Eigen::VectorXd> outside_limits;

 private:
  // LMA from `start`; empty if it diverged. Its return code is not trusted either way: callers
  // check every answer by forward kinematics.
  Eigen::VectorXd solve(KDL::ChainIkSolverPos_LMA& lma, const Eigen::VectorXd& start) const {
    KDL::JntArray q_in(start.size()), q_out(start.size());
    q_in.data = start;
    lma.CartToJnt(q_in, goal_, q_out);
    return q_out.data.allFinite() ? Eigen::VectorXd(q_out.data) : Eigen::VectorXd();
  }

  // Brings an LMA answer into the limits, keeps it in `best` if it is better, and returns it.
  Attempt consider(const Eigen::VectorXd& raw, Attempt& best, std::vector<bool>* held) {
    Attempt a;
    if (raw.size() == 0) return a;
    a.q = into_limits(chain_, raw, reference_, held);
    evaluate(a);
    if (!a.reached && !outside_limits) {
      Attempt unlimited;
      unlimited.q = raw;
      evaluate(unlimited);
      if (unlimited.reached) outside_limits = raw;
    }
    if ((a.reached && !best.reached) || (!best.reached && miss(a) < miss(best))) best = a;
    return a;
  }

  const KinematicChain& chain_;
  const KDL::Chain& kdl_;
  const Eigen::VectorXd& reference_;
  const IkOptions& options_;
  bool position_only_;
  KDL::Frame goal_;
  Eigen::Matrix<double, 6, 1> weights_;
  double eps_;
  KDL::ChainIkSolverPos_LMA lma_;
  KDL::ChainFkSolverPos_recursive fk_;
  KDL::ChainJntToJacSolver jacobian_solver_;
  KDL::Jacobian jacobian_;
};

}  // namespace

KinematicsSolver::KinematicsSolver(const KinematicChain& chain)
    : chain_(chain),
      kdl_(std::make_unique<Kdl>(chain_)),
      q_(chain_.n_joints()),
      jacobian_(chain_.n_joints()) {}

KinematicsSolver::KinematicsSolver(const KinematicsSolver& other)
    : KinematicsSolver(other.chain_) {}

KinematicsSolver& KinematicsSolver::operator=(const KinematicsSolver& other) {
  if (this != &other) *this = KinematicsSolver(other.chain_);
  return *this;
}

int KinematicsSolver::prepare(const Eigen::VectorXd& q, const std::string& link,
                              const std::string& name) {
  chain_.check_configuration(q, name);
  q_.data = q;
  return link.empty() ? static_cast<int>(chain_.link_names().size()) - 1 : chain_.link_index(link);
}

void KinematicsSolver::compute_frame(int segments) {
  // ChainFkSolverPos_recursive fails only for wrong sizes or segment numbers, which prepare()
  // has ruled out.
  const int status = kdl_->fk.JntToCart(q_, frame_, segments);
  if (status < 0) fail("KDL forward kinematics failed: ", kdl_->fk.strError(status));
  // Finite joint values can still overflow: two prismatic joints at 1e308 m, or a URDF whose
  // origins are that far out.
  bool finite = true;
  for (int r = 0; r < 3; ++r) {
    finite = finite && std::isfinite(frame_.p(r));
    for (int c = 0; c < 3; ++c) finite = finite && std::isfinite(frame_.M(r, c));
  }
  if (!finite)
    fail("forward kinematics at q = ", format_vector(q_.data),
         " gave a non-finite pose: the joint values or the robot's dimensions are too large");
}

Eigen::Matrix4d KinematicsSolver::forward_kinematics(const Eigen::VectorXd& q,
                                                     const std::string& link) {
  compute_frame(prepare(q, link, "q"));
  return to_matrix(frame_);
}

Eigen::Vector3d KinematicsSolver::position(const Eigen::VectorXd& q, const std::string& link) {
  compute_frame(prepare(q, link, "q"));
  return Eigen::Vector3d(frame_.p.x(), frame_.p.y(), frame_.p.z());
}

void KinematicsSolver::tip_pose(const double* q, Eigen::Vector3d& position,
                                Eigen::Matrix3d* rotation) {
  q_.data = Eigen::Map<const Eigen::VectorXd>(q, n_joints());
  kdl_->fk.JntToCart(q_, frame_);
  position << frame_.p.x(), frame_.p.y(), frame_.p.z();
  if (rotation)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) (*rotation)(r, c) = frame_.M(r, c);
}

RowMatrixXd KinematicsSolver::positions(const RowMatrixXd& trajectory, const std::string& link) {
  if (trajectory.cols() != n_joints())
    fail("trajectory must have ", n_joints(), " columns (joints ", join_names(chain_.joint_names()),
         "), got ", trajectory.cols());
  RowMatrixXd out(trajectory.rows(), 3);
  for (Eigen::Index n = 0; n < trajectory.rows(); ++n) {
    const Eigen::VectorXd q = trajectory.row(n).transpose();
    compute_frame(prepare(q, link, "trajectory row " + std::to_string(n)));
    out.row(n) << frame_.p.x(), frame_.p.y(), frame_.p.z();
  }
  return out;
}

Eigen::MatrixXd KinematicsSolver::jacobian(const Eigen::VectorXd& q, const std::string& link) {
  const int segments = prepare(q, link, "q");
  // The base link does not move: KDL has no segment number for it.
  if (segments == 0) return Eigen::MatrixXd::Zero(6, n_joints());
  const int status = kdl_->jacobian.JntToJac(q_, jacobian_, segments);
  if (status < 0) fail("KDL Jacobian failed: ", kdl_->jacobian.strError(status));
  if (!jacobian_.data.allFinite())
    fail("the Jacobian at q = ", format_vector(q_.data),
         " is not finite: the joint values or the robot's dimensions are too large");
  return jacobian_.data;
}

IkResult KinematicsSolver::solve_ik(const IkTarget& target, const Eigen::VectorXd& reference,
                                    const IkOptions& options) {
  check_options(options);
  check_target(target);
  chain_.check_configuration(reference, "reference");
  const int n = n_joints();
  const Eigen::VectorXd& lo = chain_.lower_limits();
  const Eigen::VectorXd& hi = chain_.upper_limits();
  IkSearch search(chain_, kdl_->chain, target, reference, options);

  // Seeds: the reference, then uniform draws inside the limits (a continuous joint draws within
  // half a turn of the reference) from a local generator, so the same seed gives the same answer.
  // Each seed is drawn when its turn comes and only the best answers are kept, so memory does
  // not grow with n_seeds.
  std::mt19937_64 random(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::VectorXd seed = reference;
  // Of the answers that reached the target, the nearest the reference (the first of equals);
  // if none did, the one that came nearest the target.
  std::optional<Attempt> nearest, closest_miss;
  IkResult result;
  for (int s = 0; s <= options.n_seeds; ++s) {
    if (s > 0)
      for (int j = 0; j < n; ++j) {
        const bool bounded = std::isfinite(lo[j]) && std::isfinite(hi[j]);
        const double a = bounded ? lo[j] : reference[j] - kPi;
        const double b = bounded ? hi[j] : reference[j] + kPi;
        seed[j] = a + (b - a) * unit(random);
      }
    Attempt attempt = search.from_seed(seed);
    ++result.n_attempts;
    if (attempt.reached) {
      search.pull_towards_reference(attempt);
      ++result.n_solutions;
      if (!nearest || search.distance(attempt) < search.distance(*nearest))
        nearest = std::move(attempt);
    } else if (!nearest) {
      const double miss = search.miss(attempt);
      const double best = closest_miss ? search.miss(*closest_miss) : miss;
      if (!closest_miss || miss < best || (std::isnan(best) && !std::isnan(miss)))
        closest_miss = std::move(attempt);
    }
  }
  result.success = nearest.has_value();
  const Attempt& chosen = nearest ? *nearest : *closest_miss;
  result.q = chosen.q;
  result.position_error = chosen.position_error;
  result.orientation_error = chosen.orientation_error;
  if (result.success) return result;

  const auto fixed3 = [](double x) {
    std::ostringstream out;
    out << std::fixed << std::setprecision(3) << x;
    return out.str();
  };
  const bool position_only = search.position_only();
  std::ostringstream message;
  message.precision(6);
  message << "inverse kinematics found no configuration inside the joint limits that puts '"
          << chain_.tip_link() << "' at " << format_vector(target.position) << " m"
          << (position_only ? "" : " with the target orientation") << ": the best of "
          << result.n_attempts << " attempts stayed " << fixed3(result.position_error * 1000.0)
          << " mm from the target position";
  if (!position_only)
    message << " and " << fixed3(result.orientation_error) << " rad from its orientation";
  message << " (tolerance " << options.position_tolerance * 1000.0 << " mm";
  if (!position_only) message << ", " << options.orientation_tolerance << " rad";
  message << ")";
  if (search.outside_limits) {
    // Name the joints that would have to leave their limits (revolute angles turned by whole
    // turns towards the middle of their range first).
    message << "; it is reachable only outside the limits:";
    for (int j = 0; j < n; ++j) {
      double value = (*search.outside_limits)[j];
      if (chain_.joint_types()[j] != "prismatic" && std::isfinite(lo[j]) && std::isfinite(hi[j]))
        value += 2.0 * kPi * std::round((0.5 * (lo[j] + hi[j]) - value) / (2.0 * kPi));
      if (value < lo[j] || value > hi[j])
        message << " " << chain_.joint_names()[j] << " = " << value << " not in [" << lo[j] << ", "
                << hi[j] << "]";
    }
  } else {
    message << "; the target is probably out of reach";
  }
  result.message = message.str();
  return result;
}

Eigen::VectorXd KinematicsSolver::inverse_kinematics(const IkTarget& target,
                                                     const Eigen::VectorXd& reference,
                                                     const IkOptions& options) {
  IkResult result = solve_ik(target, reference, options);
  if (!result.success) fail(result.message);
  return std::move(result.q);
}

}  // namespace pi2kcca
