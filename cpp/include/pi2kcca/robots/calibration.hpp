#pragma once
// A robot that differs from its kinematic model: calibration errors and the perturbed chain.
//
// Real arms are not where their nominal kinematics say (docs/tasks.md, "A robot beside the
// model", has the published sizes): their joints read zero a little away from the model's zero,
// their link origins sit a little away from the drawing's, and the robot's base is registered
// against the world (the camera that locates a via point, say) only so well. CalibrationErrors
// holds such errors for one KinematicChain; perturbed_chain() builds the chain of the robot
// that has them, so that everything that computes on a KinematicChain (KinematicsSolver,
// TaskSpaceCost) computes on the actual robot unchanged.
//
// The actual robot's forward kinematics of a commanded configuration q is the nominal
// geometry at q + joint_offsets, with each segment's origin moved by its offset (in the frame
// of the link before it, like a URDF joint's origin xyz), seen from a base moved by the base
// transform:
//   T_actual(q) = T_base * prod_i S_i(q_i + dq_i; origin_i + d_i)
// where S_i is segment i with its joint's origin and child frame translated by d_i.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "pi2kcca/robots/kinematic_chain.hpp"

namespace pi2kcca {

/// The errors of one actual robot, for one chain. SI units: rad, m.
struct CalibrationErrors {
  /// Joint zero offsets (n, rad for a revolute joint; prismatic joints take none, 0): the
  /// actual robot at commanded q_j is the model at q_j + joint_offsets_j.
  Eigen::VectorXd joint_offsets;
  /// Each segment's origin translation (n_segments = link_names().size() - 1, m each), in the
  /// frame of its parent link: the error of the URDF origin xyz of the joint into that link.
  std::vector<Eigen::Vector3d> segment_offsets;
  /// The base transform (m and a rotation matrix): where the actual robot's base link sits in
  /// the frame the task's points are given in (the nominal base frame).
  Eigen::Vector3d base_translation = Eigen::Vector3d::Zero();
  Eigen::Matrix3d base_rotation = Eigen::Matrix3d::Identity();

  /// No error: the actual robot is the model.
  static CalibrationErrors zero(const KinematicChain& chain);
  /// Checks sizes (n joint offsets, one offset per segment), finiteness, a proper rotation and
  /// no offset on a prismatic joint; throws std::invalid_argument naming the value.
  void check(const KinematicChain& chain) const;
};

/// How to make a CalibrationErrors: each kind either given or drawn. Drawn values are
/// independent normals N(0, sd^2), per joint, per segment and axis, per base axis; a kind whose
/// value is given is not drawn (the draws of the other kinds do not change). The file keys of
/// [robot.actual] (docs/tasks.md) in SI units.
struct CalibrationSpec {
  /// Given joint zero offsets (n, rad), or else the sd (rad) of each revolute joint's offset.
  std::optional<Eigen::VectorXd> joint_offsets;
  double joint_offset_sd = 0.0;
  /// Given segment origin offsets (one per segment, m), or else the sd (m) per axis (x, y, z of
  /// the parent link's frame).
  std::optional<std::vector<Eigen::Vector3d>> segment_offsets;
  Eigen::Vector3d segment_offset_sd = Eigen::Vector3d::Zero();
  /// Given base translation (m), or else the sd (m) per axis.
  std::optional<Eigen::Vector3d> base_translation;
  Eigen::Vector3d base_translation_sd = Eigen::Vector3d::Zero();
  /// Given base rotation as roll, pitch, yaw (rad; R = Rz(yaw) Ry(pitch) Rx(roll), as URDF's
  /// rpy), or else the sd (rad) of each of the three angles.
  std::optional<Eigen::Vector3d> base_rpy;
  Eigen::Vector3d base_rpy_sd = Eigen::Vector3d::Zero();
  /// A fixed draw: this seed instead of the run's.
  std::optional<std::uint64_t> seed;

  /// The errors for `chain`, drawing what is not given from `run_seed` (the spec's own `seed`,
  /// if it has one, wins over it). The draw: a local std::mt19937_64 seeded by
  /// std::seed_seq{seed low 32 bits, seed high 32 bits, "gap"}, so that the stream differs from
  /// an optimiser's on the same run seed; standard normals by Box-Muller on 53-bit uniforms
  /// (the same on every platform), taken in a fixed order whatever is given: n joint offsets,
  /// then 3 per segment (base to tip), then 3 for the base translation, then 3 for the base
  /// rpy. Throws std::invalid_argument for given values of the wrong size, a negative or
  /// non-finite sd, or an offset on a prismatic joint.
  CalibrationErrors draw(const KinematicChain& chain, std::uint64_t run_seed) const;
};

/// The rotation of URDF's rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy);

/// The chain of the robot with `errors` (see the top of this file): the same joints, links and
/// limits as `nominal`, perturbed geometry. Throws std::invalid_argument as
/// CalibrationErrors::check.
KinematicChain perturbed_chain(const KinematicChain& nominal, const CalibrationErrors& errors);

}  // namespace pi2kcca
