#pragma once
// Forward kinematics, Jacobian and inverse kinematics of a KinematicChain, through KDL. The solver
// is the workspace (a private copy of the KDL chain, KDL solvers and buffers); the chain it was
// made from is the constant model. One solver per thread: its methods reuse its buffers, and KDL
// writes a cache into the joints of the chain it computes on. Solvers made from one
// KinematicChain (or its copies) may be used in different threads at once.
//
// Conventions: positions in m, angles in rad, everything in the chain's base-link frame. A pose
// is a 4 x 4 homogeneous transform [R p; 0 1]. A Jacobian is 6 x n, rows (vx, vy, vz, wx, wy,
// wz): the linear velocity of the link's origin and the angular velocity of the link, both in
// the base frame, per unit joint velocity.

#include <Eigen/Core>
#include <cstdint>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <memory>
#include <optional>
#include <string>

#include "pi2kcca/common/checks.hpp"
#include "pi2kcca/robots/kinematic_chain.hpp"

namespace pi2kcca {

/// What inverse kinematics should reach, in the base frame.
struct IkTarget {
  /// Position of the tip link's origin (3), m.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Orientation of the tip link (3 x 3 rotation matrix); unset means position only.
  std::optional<Eigen::Matrix3d> rotation;
};

/// How inverse kinematics searches. The method (see docs/robots.md): KDL's Levenberg-Marquardt
/// solver (ChainIkSolverPos_LMA) from the reference configuration and from n_seeds random
/// configurations inside the limits. Position-only targets give the rotation rows zero weight,
/// which also suits redundant (Sawyer) and planar (SCARA) arms. Each answer is brought into the
/// limits (revolute joints by whole turns, then clamped) and, if clamping moved it off the
/// target, solved again with the clamped joints held, for a few rounds. An answer that reaches
/// the target is then moved towards the reference in the task's null space. Of the answers that
/// reach the target, the one nearest the reference (Euclidean norm in joint space) is returned.
struct IkOptions {
  /// The largest n_seeds and max_iterations accepted: more would make one IK call run for
  /// minutes or hours, which is a mistake rather than a request.
  static constexpr int kMaxSeeds = 10000;
  static constexpr int kMaxIterations = 100000;

  /// Random seeds besides the reference itself (in [0, kMaxSeeds]).
  int n_seeds = 16;
  /// Seed of the local std::mt19937_64 that draws them: the same seed, the same answer.
  std::uint64_t seed = 0;
  /// The target is reached when the position is within this distance (m, > 0) ...
  double position_tolerance = 1e-6;
  /// ... and, for a pose target, the orientation within this angle (rad, > 0).
  double orientation_tolerance = 1e-6;
  /// Iterations per Levenberg-Marquardt run (in [1, kMaxIterations]).
  int max_iterations = 500;
  /// Weight of the rotation error (m per rad) against the position error in a pose target (> 0).
  double rotation_weight = 1.0;
};

struct IkResult {
  /// True if some answer reached the target inside the limits.
  bool success = false;
  /// The chosen configuration (n), always inside the limits; on failure the best attempt.
  Eigen::VectorXd q;
  /// Distance of the tip from the target position at q, m.
  double position_error = 0.0;
  /// Angle between the tip's and the target orientation at q, rad (0 for a position target).
  double orientation_error = 0.0;
  /// How many of the attempts (reference + seeds) reached the target inside the limits.
  int n_solutions = 0;
  /// How many attempts were made.
  int n_attempts = 0;
  /// On failure, what went wrong and how far the best attempt stayed from the target (mm).
  std::string message;
};

class KinematicsSolver {
 public:
  explicit KinematicsSolver(const KinematicChain& chain);
  /// A copy is a new solver on the same KinematicChain, with a KDL chain of its own (copied
  /// from the KinematicChain, not from `other`, whose joints another thread may be writing).
  KinematicsSolver(const KinematicsSolver& other);
  KinematicsSolver& operator=(const KinematicsSolver& other);
  /// Moves keep the KDL solvers valid: they and the chain they reference move as one heap block.
  /// A moved-from solver may only be destroyed or assigned to.
  KinematicsSolver(KinematicsSolver&&) noexcept = default;
  KinematicsSolver& operator=(KinematicsSolver&&) noexcept = default;

  const KinematicChain& chain() const { return chain_; }
  int n_joints() const { return chain_.n_joints(); }

  /// Pose of `link` (a link of the chain; empty means the tip) at q (n): 4 x 4.
  Eigen::Matrix4d forward_kinematics(const Eigen::VectorXd& q, const std::string& link = "");
  /// Position of `link` at q (n): (3), m.
  Eigen::Vector3d position(const Eigen::VectorXd& q, const std::string& link = "");
  /// Positions of `link` along a joint trajectory (N x n): N x 3, m.
  RowMatrixXd positions(const RowMatrixXd& trajectory, const std::string& link = "");
  /// The tip's position (m) and, if `rotation` is not null, orientation at the n joint values
  /// starting at `q`: the hot path of TaskSpaceCost. No checks and no allocation; the caller
  /// makes sure that `q` points at n finite values.
  void tip_pose(const double* q, Eigen::Vector3d& position, Eigen::Matrix3d* rotation = nullptr);
  /// Geometric Jacobian of `link` at q (n): 6 x n, see the conventions above. Joints beyond the
  /// link have zero columns.
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& q, const std::string& link = "");

  /// Inverse kinematics of the tip link; never throws for an unreachable target (see
  /// IkResult::success), only for bad input. `reference` (n) is the configuration the answer
  /// should be near, e.g. the start of the movement, and the first seed.
  IkResult solve_ik(const IkTarget& target, const Eigen::VectorXd& reference,
                    const IkOptions& options = {});
  /// As solve_ik, but returns q (n) and throws std::invalid_argument with IkResult::message if
  /// the target cannot be reached inside the limits.
  Eigen::VectorXd inverse_kinematics(const IkTarget& target, const Eigen::VectorXd& reference,
                                     const IkOptions& options = {});

 private:
  // Checks q (n) and copies it into q_; returns the number of segments up to `link`.
  int prepare(const Eigen::VectorXd& q, const std::string& link, const std::string& name);
  // The pose of the first `segments` segments at q_, into frame_.
  void compute_frame(int segments);

  // This solver's own KDL chain and the KDL solvers on it. KDL solvers keep a `const Chain&`,
  // so the chain must not move while they live: the three live together on the heap, and a
  // move of the solver moves only the pointer. Members are built in order (chain first) and
  // destroyed in reverse (solvers first).
  struct Kdl {
    explicit Kdl(const KinematicChain& model)
        : chain(model.copy_kdl_chain()), fk(chain), jacobian(chain) {}
    Kdl(const Kdl&) = delete;
    Kdl& operator=(const Kdl&) = delete;

    const KDL::Chain chain;
    KDL::ChainFkSolverPos_recursive fk;
    KDL::ChainJntToJacSolver jacobian;
  };

  KinematicChain chain_;
  std::unique_ptr<Kdl> kdl_;
  KDL::JntArray q_;
  KDL::Frame frame_;
  KDL::Jacobian jacobian_;
};

}  // namespace pi2kcca
