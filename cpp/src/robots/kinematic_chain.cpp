#include "pi2kcca/robots/kinematic_chain.hpp"

#include <algorithm>
#include <cmath>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>

#include "pi2kcca/common/checks.hpp"

namespace pi2kcca {

namespace {

Eigen::VectorXd to_vector(const std::vector<double>& values) {
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

}  // namespace

KinematicChain::KinematicChain(const RobotModel& robot, const std::string& base_link,
                               const std::string& tip_link,
                               const std::map<std::string, double>& fixed_joints)
    : robot_name_(robot.name()), fixed_(fixed_joints) {
  const std::string base = base_link.empty() ? robot.root_link() : base_link;
  for (const auto& [role, link] : {std::pair{"base", base}, std::pair{"tip", tip_link}})
    require(robot.has_link(link), "unknown ", role, " link '", link, "' in robot '", robot.name(),
            "'; its links are: ", join_names(robot.link_names()));

  // Up from the tip to the base: KDL could also build chains that go up the tree, but a chain
  // whose joints all point from base to tip is what a task means by "base" and "tip".
  std::vector<std::string> up{tip_link};
  while (up.back() != base) {
    const std::string parent = robot.parent_link(up.back());
    require(!parent.empty(), "tip link '", tip_link, "' is not below base link '", base,
            "' in robot '", robot.name(), "'");
    up.push_back(parent);
  }
  links_.assign(up.rbegin(), up.rend());

  KDL::Chain full;
  require(robot.tree().getChain(base, tip_link, full), "KDL could not build the chain from '", base,
          "' to '", tip_link, "'");
  auto chain = std::make_shared<KDL::Chain>();
  std::vector<std::string> chain_joints;  // every movable joint on the way, locked or not
  std::vector<double> lower, upper, velocity;
  for (unsigned int i = 0; i < full.getNrOfSegments(); ++i) {
    const KDL::Segment& segment = full.getSegment(i);
    const JointInfo& joint = robot.joint_to(segment.getName());
    if (joint.type == "floating" || joint.type == "planar")
      fail("the chain from '", base, "' to '", tip_link, "' passes through joint '", joint.name,
           "' of type ", joint.type,
           ", which a kinematic chain does not support (only revolute, continuous, prismatic "
           "and fixed joints)");
    if (!joint.movable()) {
      chain->addSegment(segment);
      continue;
    }
    chain_joints.push_back(joint.name);
    const auto locked = fixed_joints.find(joint.name);
    if (locked != fixed_joints.end()) {
      // A locked joint becomes a fixed segment whose tip frame is the joint's pose at its value.
      const double value = locked->second;
      require_finite(value, "fixed_joints['" + joint.name + "']");
      require(value >= joint.lower && value <= joint.upper, "fixed joint '", joint.name,
              "' = ", value, " is outside its limits [", joint.lower, ", ", joint.upper, "]");
      chain->addSegment(KDL::Segment(segment.getName(), KDL::Joint(joint.name, KDL::Joint::Fixed),
                                     segment.pose(value)));
      continue;
    }
    require(!joint.mimic, "joint '", joint.name, "' on the chain from '", base, "' to '", tip_link,
            "' mimics another joint, which a kinematic chain does not support; lock it "
            "with fixed_joints");
    chain->addSegment(segment);
    joint_names_.push_back(joint.name);
    joint_types_.push_back(joint.type);
    lower.push_back(joint.lower);
    upper.push_back(joint.upper);
    velocity.push_back(joint.velocity);
  }
  for (const auto& [name, value] : fixed_joints)
    require(std::find(chain_joints.begin(), chain_joints.end(), name) != chain_joints.end(),
            "fixed joint '", name, "' is not a moving joint of the chain from '", base, "' to '",
            tip_link, "'; its moving joints are: ", join_names(chain_joints));
  require(!joint_names_.empty(), "the chain from '", base, "' to '", tip_link,
          "' has no joint left to move");
  kdl_ = std::move(chain);
  lower_ = to_vector(lower);
  upper_ = to_vector(upper);
  velocity_ = to_vector(velocity);
}

KinematicChain KinematicChain::with_geometry(KDL::Chain geometry) const {
  require(geometry.getNrOfSegments() == kdl_->getNrOfSegments(), "the new geometry has ",
          geometry.getNrOfSegments(), " segments, the chain from '", base_link(), "' to '",
          tip_link(), "' has ", kdl_->getNrOfSegments());
  for (unsigned int i = 0; i < geometry.getNrOfSegments(); ++i) {
    const KDL::Segment &ours = kdl_->getSegment(i), &theirs = geometry.getSegment(i);
    require(ours.getName() == theirs.getName() &&
                ours.getJoint().getName() == theirs.getJoint().getName() &&
                ours.getJoint().getType() == theirs.getJoint().getType(),
            "segment ", i + 1, " of the new geometry ('", theirs.getName(), "', joint '",
            theirs.getJoint().getName(), "' of KDL type ", theirs.getJoint().getTypeName(),
            ") is not the chain's ('", ours.getName(), "', joint '", ours.getJoint().getName(),
            "' of KDL type ", ours.getJoint().getTypeName(), ")");
  }
  KinematicChain out(*this);
  out.kdl_ = std::make_shared<const KDL::Chain>(std::move(geometry));
  return out;
}

int KinematicChain::link_index(const std::string& link) const {
  const auto it = std::find(links_.begin(), links_.end(), link);
  if (it == links_.end())
    fail("link '", link, "' is not on the chain from '", base_link(), "' to '", tip_link(),
         "'; its links are: ", join_names(links_));
  return static_cast<int>(it - links_.begin());
}

void KinematicChain::check_configuration(const Eigen::VectorXd& q, const std::string& name) const {
  if (q.size() != n_joints())
    fail(name, " must have ", n_joints(), " entries (joints ", join_names(joint_names_), "), got ",
         q.size());
  require_finite(q, name);
}

bool KinematicChain::within_limits(const Eigen::VectorXd& q, double tolerance) const {
  check_configuration(q);
  // A NaN tolerance would make every comparison false: "not within limits" for any q.
  require(!std::isnan(tolerance), "tolerance must be a number, got ", tolerance);
  return ((q - lower_).array() >= -tolerance).all() && ((upper_ - q).array() >= -tolerance).all();
}

}  // namespace pi2kcca
