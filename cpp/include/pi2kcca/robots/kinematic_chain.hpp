#pragma once
// The kinematic chain between a base and a tip link of a RobotModel: a constant description of
// the joints that move (names, position and velocity limits) and of the links along the way.
// Joints may be locked at fixed values (e.g. the Sawyer's right_j6, which the paper ignores), so
// that a 6-joint problem can be posed on a 7-joint arm. KinematicsSolver computes with it.

#include <Eigen/Core>
#include <kdl/chain.hpp>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pi2kcca/robots/robot_model.hpp"

namespace pi2kcca {

class KinematicChain {
 public:
  /// The chain from `base_link` down to `tip_link` (tip must lie below base in the tree; an
  /// empty base means the root link). Each joint named in `fixed_joints` is locked at its value
  /// (rad or m, inside its limits) and is not a joint of the chain. Throws std::invalid_argument
  /// for an unknown link (listing the robot's links), a tip not below the base, a floating,
  /// planar or mimic joint on the way (naming it), a fixed joint not on the chain or out of its
  /// limits, or a chain with no joint left to move.
  KinematicChain(const RobotModel& robot, const std::string& base_link, const std::string& tip_link,
                 const std::map<std::string, double>& fixed_joints = {});

  const std::string& robot_name() const { return robot_name_; }
  const std::string& base_link() const { return links_.front(); }
  const std::string& tip_link() const { return links_.back(); }
  /// n, the number of joints that move.
  int n_joints() const { return static_cast<int>(joint_names_.size()); }
  /// The moving joints, base to tip (n).
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  /// "revolute", "continuous" or "prismatic" per moving joint (n).
  const std::vector<std::string>& joint_types() const { return joint_types_; }
  /// Position limits (n) in rad or m; -inf / +inf for continuous joints.
  const Eigen::VectorXd& lower_limits() const { return lower_; }
  const Eigen::VectorXd& upper_limits() const { return upper_; }
  /// Velocity limits (n) in rad/s or m/s; +inf where the URDF gives none.
  const Eigen::VectorXd& velocity_limits() const { return velocity_; }
  /// The links along the chain, base first and tip last (n_segments + 1).
  const std::vector<std::string>& link_names() const { return links_; }
  /// The locked joints and their values.
  const std::map<std::string, double>& fixed_joints() const { return fixed_; }

  /// The position of `link` in link_names() (0 for the base); throws listing the chain's links.
  int link_index(const std::string& link) const;
  /// Checks that q has n finite entries; throws naming `name` otherwise.
  void check_configuration(const Eigen::VectorXd& q, const std::string& name = "q") const;
  /// True if lower - tolerance <= q <= upper + tolerance for every joint.
  bool within_limits(const Eigen::VectorXd& q, double tolerance = 0.0) const;

  /// A copy of the KDL chain, with locked joints folded into fixed segments, to compute on.
  /// A copy, not a reference: KDL's Joint::pose() caches its last answer inside the joint
  /// (mutable members written by a const method), so forward kinematics writes to the chain it
  /// runs on, and two threads computing on one chain race. Keep the copy alive as long as any
  /// KDL solver made on it (they hold a reference).
  KDL::Chain copy_kdl_chain() const { return *kdl_; }
  /// The number of KDL segments (link_names().size() - 1; locked joints are fixed segments).
  int n_segments() const { return static_cast<int>(links_.size()) - 1; }

  /// The same joints, links and limits on other geometry: `geometry` must have the segments of
  /// copy_kdl_chain() (same names and joint types, in order), e.g. moved by calibration errors
  /// (calibration.hpp). Throws std::invalid_argument naming the first segment that differs.
  KinematicChain with_geometry(KDL::Chain geometry) const;

 private:
  std::string robot_name_;
  // Shared by every copy of this KinematicChain, so that copies are cheap. Nothing computes on
  // it, which is what makes sharing it between threads safe: it is only ever copied (read), by
  // copy_kdl_chain(), and never passed to a KDL solver or to Segment/Joint::pose().
  std::shared_ptr<const KDL::Chain> kdl_;
  std::vector<std::string> joint_names_, joint_types_, links_;
  Eigen::VectorXd lower_, upper_, velocity_;
  std::map<std::string, double> fixed_;
};

}  // namespace pi2kcca
