// Calibration errors: drawing them, and the KDL chain of the robot that has them.

#include "pi2kcca/robots/calibration.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>
#include <random>
#include <string>
#include <utility>

#include "pi2kcca/common/checks.hpp"

namespace pi2kcca {

namespace {

bool is_prismatic(const KinematicChain& chain, int joint) {
  return chain.joint_types()[joint] == "prismatic";
}

void require_sd(double sd, const std::string& name) {
  require(std::isfinite(sd) && sd >= 0.0, name, " must be a finite number >= 0, got ", sd);
}

void require_sd(const Eigen::Vector3d& sd, const std::string& name) {
  for (int a = 0; a < 3; ++a)
    require(std::isfinite(sd[a]) && sd[a] >= 0.0, name, " entry ", a + 1,
            " must be a finite number >= 0, got ", sd[a]);
}

KDL::Vector to_kdl(const Eigen::Vector3d& v) { return KDL::Vector(v[0], v[1], v[2]); }

KDL::Rotation to_kdl(const Eigen::Matrix3d& r) {
  return KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1),
                       r(2, 2));
}

}  // namespace

Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

CalibrationErrors CalibrationErrors::zero(const KinematicChain& chain) {
  CalibrationErrors errors;
  errors.joint_offsets = Eigen::VectorXd::Zero(chain.n_joints());
  errors.segment_offsets.assign(static_cast<size_t>(chain.n_segments()), Eigen::Vector3d::Zero());
  return errors;
}

void CalibrationErrors::check(const KinematicChain& chain) const {
  require(joint_offsets.size() == chain.n_joints(), "joint offsets must have ", chain.n_joints(),
          " entries, one per joint (", join_names(chain.joint_names()), "), got ",
          joint_offsets.size());
  require_finite(joint_offsets, "joint offsets");
  for (int j = 0; j < chain.n_joints(); ++j)
    require(!is_prismatic(chain, j) || joint_offsets[j] == 0.0, "joint '",
            chain.joint_names()[j], "' is prismatic: joint zero offsets are for revolute joints "
            "(give 0 for it), got ", joint_offsets[j]);
  require(static_cast<int>(segment_offsets.size()) == chain.n_segments(),
          "segment offsets must have ", chain.n_segments(),
          " entries, one per segment (the links after the base: ",
          join_names(std::vector<std::string>(chain.link_names().begin() + 1,
                                              chain.link_names().end())),
          "), got ", segment_offsets.size());
  for (size_t i = 0; i < segment_offsets.size(); ++i)
    require_finite(segment_offsets[i],
                   "segment offset " + std::to_string(i + 1) + " (link '" +
                       chain.link_names()[i + 1] + "')");
  require_finite(base_translation, "base translation");
  require_rotation(base_rotation, "base rotation");
}

CalibrationErrors CalibrationSpec::draw(const KinematicChain& chain, std::uint64_t run_seed) const {
  require_sd(joint_offset_sd, "joint offset sd");
  require_sd(segment_offset_sd, "segment offset sd");
  require_sd(base_translation_sd, "base translation sd");
  require_sd(base_rpy_sd, "base rpy sd");
  const std::uint64_t s = seed.value_or(run_seed);
  std::seed_seq sequence{static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(s >> 32),
                         0x676170u /* "gap" */};
  std::mt19937_64 random(sequence);
  // Box-Muller on 53-bit uniforms, the cosine branch: mt19937_64 and seed_seq are specified
  // exactly, so the draw is the same with every compiler and standard library (unlike
  // std::normal_distribution); the optimiser draws its normals the same way.
  const auto normal = [&random]() {
    constexpr double kScale = 1.0 / 9007199254740992.0;   // 2^-53
    const double u1 = ((random() >> 11) + 1.0) * kScale;  // in (0, 1]
    const double u2 = (random() >> 11) * kScale;          // in [0, 1)
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  };

  // Every kind is drawn, given or not, so that giving one kind leaves the others' draws alone.
  CalibrationErrors errors = CalibrationErrors::zero(chain);
  for (int j = 0; j < chain.n_joints(); ++j) {
    const double z = normal();
    if (!is_prismatic(chain, j)) errors.joint_offsets[j] = joint_offset_sd * z;
  }
  for (Eigen::Vector3d& offset : errors.segment_offsets)
    for (int a = 0; a < 3; ++a) offset[a] = segment_offset_sd[a] * normal();
  for (int a = 0; a < 3; ++a) errors.base_translation[a] = base_translation_sd[a] * normal();
  Eigen::Vector3d rpy;
  for (int a = 0; a < 3; ++a) rpy[a] = base_rpy_sd[a] * normal();

  if (joint_offsets) errors.joint_offsets = *joint_offsets;
  if (segment_offsets) errors.segment_offsets = *segment_offsets;
  if (base_translation) errors.base_translation = *base_translation;
  if (base_rpy) rpy = *base_rpy;
  require_finite(rpy, "base rpy");
  errors.base_rotation = rotation_from_rpy(rpy);
  errors.check(chain);
  return errors;
}

KinematicChain perturbed_chain(const KinematicChain& nominal, const CalibrationErrors& errors) {
  errors.check(nominal);
  const KDL::Chain chain = nominal.copy_kdl_chain();
  const KDL::Frame base(to_kdl(errors.base_rotation), to_kdl(errors.base_translation));
  KDL::Chain actual;
  int joint = 0;
  for (unsigned int i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& segment = chain.getSegment(i);
    const KDL::Joint& j = segment.getJoint();
    // The segment's frame at q = 0 (the URDF joint origin) moved by its offset in the parent's
    // frame; the first segment is also seen from the moved base.
    const KDL::Frame left = i == 0 ? base : KDL::Frame::Identity();
    const KDL::Vector shift = to_kdl(errors.segment_offsets[i]);
    KDL::Frame tip = segment.getFrameToTip();
    tip.p += shift;
    tip = left * tip;
    if (j.getType() == KDL::Joint::Fixed) {
      actual.addSegment(KDL::Segment(segment.getName(), j, tip, segment.getInertia()));
      continue;
    }
    // Our URDF converter makes every moving joint RotAxis or TransAxis with scale 1, offset 0
    // (urdf_to_kdl.cpp). The joint's origin is the segment's origin, so it moves with it; the
    // base transform moves the first joint's axis too: T_b M(q) = M'(q) T_b, where M' turns
    // (or slides) about the transformed axis.
    require(j.getType() == KDL::Joint::RotAxis || j.getType() == KDL::Joint::TransAxis,
            "joint '", j.getName(), "' has KDL type ", j.getTypeName(),
            ", which calibration errors do not support (RotAxis or TransAxis)");
    const KDL::Vector origin = left * (j.JointOrigin() + shift);
    const KDL::Vector axis = left.M * j.JointAxis();
    const double offset = errors.joint_offsets[joint++];
    // KDL keeps a segment's frame at q = 0 whatever its joint's offset (the Segment constructor
    // stores joint.pose(0)^-1 * f_tip), so the zero offset enters through the frame too: the
    // frame handed over is the unshifted segment's pose at q = offset, which makes the
    // segment's pose at q that at q + offset.
    const KDL::Segment unshifted(segment.getName(), KDL::Joint(j.getName(), origin, axis,
                                                               j.getType()),
                                 tip);
    const KDL::Joint shifted(j.getName(), origin, axis, j.getType(), 1.0, offset);
    actual.addSegment(
        KDL::Segment(segment.getName(), shifted, unshifted.pose(offset), segment.getInertia()));
  }
  return nominal.with_geometry(std::move(actual));
}

}  // namespace pi2kcca
