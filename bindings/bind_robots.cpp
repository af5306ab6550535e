#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <map>

#include "locking.hpp"
#include "numpy.hpp"
#include "pi2kcca/robots/calibration.hpp"
#include "pi2kcca/robots/kinematic_chain.hpp"
#include "pi2kcca/robots/kinematics_solver.hpp"
#include "pi2kcca/robots/robot_model.hpp"

namespace pi2kcca::bindings {

namespace {

const IkOptions kIkDefaults;

RowMatrixXd to_rows(const std::vector<Eigen::Vector3d>& offsets) {
  RowMatrixXd out(static_cast<Eigen::Index>(offsets.size()), 3);
  for (size_t i = 0; i < offsets.size(); ++i)
    out.row(static_cast<Eigen::Index>(i)) = offsets[i].transpose();
  return out;
}

IkTarget make_target(const py::object& position, const py::object& rotation) {
  IkTarget target;
  target.position = to_vector(position, "position", 3);
  if (!rotation.is_none()) target.rotation = to_matrix(rotation, "rotation", 3, 3);
  return target;
}

IkOptions make_options(int n_seeds, std::uint64_t seed, double position_tolerance,
                       double orientation_tolerance, int max_iterations, double rotation_weight) {
  IkOptions options;
  options.n_seeds = n_seeds;
  options.seed = seed;
  options.position_tolerance = position_tolerance;
  options.orientation_tolerance = orientation_tolerance;
  options.max_iterations = max_iterations;
  options.rotation_weight = rotation_weight;
  return options;
}

const char* const kIkDoc =
    "Inverse kinematics of the tip link. position (3,) in m in the base frame; rotation (3, 3) "
    "for a full pose target, None for position only; reference (n,) is the configuration the "
    "answer should be near (e.g. the start of the movement) and the first seed. KDL's "
    "Levenberg-Marquardt solver runs from the reference and from n_seeds random in-limit seeds "
    "(a local generator seeded by seed); answers are brought into the joint limits, and the one "
    "nearest the reference that reaches the target within position_tolerance (m) and "
    "orientation_tolerance (rad) is chosen. rotation_weight (m per rad) weighs rotation against "
    "position errors in a pose target.";

const std::string kSolveIkDoc =
    std::string(kIkDoc) + " Returns an IkResult; never raises for an unreachable target.";
const std::string kInverseKinematicsDoc =
    std::string(kIkDoc) +
    " Returns q (n,); ValueError saying how far (mm) the best attempt stayed from the target if "
    "it cannot be reached inside the limits.";

// The solver is a workspace (its own KDL chain, KDL's solvers and buffers): one lock per solver
// (locking.hpp). Solvers are independent of each other, even on one KinematicChain, so that is
// the only lock kinematics needs.
using SharedSolver = Shared<KinematicsSolver>;

// The answers of the IK entry points, converted once the GIL is held again.
IkResult ik_to_python(IkResult result) { return result; }
py::array_t<double> ik_to_python(const Eigen::VectorXd& q) { return to_numpy(q); }

// Binds an IK entry point: the target, reference and options are converted from the Python
// arguments here, then call(solver, target, reference, options) does the work, with the
// solver's lock held and the GIL released.
template <typename Class, typename Call>
void def_ik(Class& cls, const char* name, Call call, const std::string& doc) {
  cls.def(
      name,
      [call](SharedSolver& s, const py::object& position, const py::object& reference,
             const py::object& rotation, int n_seeds, std::uint64_t seed,
             double position_tolerance, double orientation_tolerance, int max_iterations,
             double rotation_weight) {
        const IkTarget target = make_target(position, rotation);
        const Eigen::VectorXd ref = to_vector(reference, "reference", s.n_joints());
        const IkOptions options = make_options(n_seeds, seed, position_tolerance,
                                               orientation_tolerance, max_iterations,
                                               rotation_weight);
        return ik_to_python(locked_without_gil(s, [&](KinematicsSolver& solver) {
          return call(solver, target, ref, options);
        }));
      },
      py::arg("position"), py::arg("reference"), py::kw_only(),
      py::arg("rotation") = py::none(), py::arg("n_seeds") = kIkDefaults.n_seeds,
      py::arg("seed") = kIkDefaults.seed,
      py::arg("position_tolerance") = kIkDefaults.position_tolerance,
      py::arg("orientation_tolerance") = kIkDefaults.orientation_tolerance,
      py::arg("max_iterations") = kIkDefaults.max_iterations,
      py::arg("rotation_weight") = kIkDefaults.rotation_weight, doc.c_str());
}

}  // namespace

void bind_robots(py::module_& m) {
  m.def("builtin_robot_names", &builtin_robot_names, "Names of the built-in robots, sorted.");
  m.def("builtin_robot_urdf", &builtin_robot_urdf, py::arg("name"),
        "The URDF text of a built-in robot (embedded in the library at build time).");

  py::class_<JointInfo>(m, "JointInfo", "One URDF joint.")
      .def_readonly("name", &JointInfo::name)
      .def_readonly("type", &JointInfo::type,
                    "'revolute', 'continuous', 'prismatic', 'fixed', 'floating' or 'planar'.")
      .def_readonly("parent_link", &JointInfo::parent_link)
      .def_readonly("child_link", &JointInfo::child_link)
      .def_readonly("lower", &JointInfo::lower, "Lower position limit, rad or m (-inf if none).")
      .def_readonly("upper", &JointInfo::upper, "Upper position limit, rad or m (+inf if none).")
      .def_readonly("velocity", &JointInfo::velocity, "Velocity limit, rad/s or m/s.")
      .def_readonly("mimic", &JointInfo::mimic)
      .def("__repr__", [](const JointInfo& j) {
        return "JointInfo(name='" + j.name + "', type='" + j.type + "')";
      });

  py::class_<RobotModel>(m, "RobotModel",
                         "A robot read from a URDF: links, joints with limits, and the KDL tree "
                         "built by pi2kcca's own converter. Constant; see KinematicChain.")
      .def_static("from_urdf_string", &RobotModel::from_urdf_string, py::arg("urdf"),
                  py::call_guard<py::gil_scoped_release>(),
                  "Parses a URDF document; ValueError 'could not parse URDF: ...' if malformed.")
      .def_static(
          "from_urdf_file",
          [](const std::filesystem::path& path) {
            return RobotModel::from_urdf_file(path.string());
          },
          py::arg("path"), py::call_guard<py::gil_scoped_release>(),
          "Reads and parses a URDF file.")
      .def_static("builtin", &RobotModel::builtin, py::arg("name"),
                  py::call_guard<py::gil_scoped_release>(),
                  "A built-in robot: 'scara' or 'sawyer' (see builtin_robot_names()).")
      .def_property_readonly("name", &RobotModel::name)
      .def_property_readonly("root_link", &RobotModel::root_link)
      .def_property_readonly("link_names", &RobotModel::link_names, "Every link, depth first.")
      .def_property_readonly("joint_names", &RobotModel::joint_names,
                             "Every joint, fixed ones too.")
      .def("has_link", &RobotModel::has_link, py::arg("link"))
      .def("joint", &RobotModel::joint, py::arg("name"), "The joint called name.")
      .def("joint_to", &RobotModel::joint_to, py::arg("link"), "The joint whose child is link.")
      .def("parent_link", &RobotModel::parent_link, py::arg("link"), "'' for the root.")
      .def("__repr__", [](const RobotModel& r) {
        return "RobotModel(name='" + r.name() +
               "', links=" + std::to_string(r.link_names().size()) + ")";
      });

  py::class_<KinematicChain>(m, "KinematicChain",
                             "The chain from base_link down to tip_link of a robot, with the "
                             "joints in fixed_joints locked at their values (rad or m). "
                             "base_link='' means the root link. Constant; see KinematicsSolver.")
      .def(py::init<const RobotModel&, const std::string&, const std::string&,
                    const std::map<std::string, double>&>(),
           py::arg("robot"), py::arg("base_link"), py::arg("tip_link"),
           py::arg("fixed_joints") = std::map<std::string, double>{})
      .def_property_readonly("robot_name", &KinematicChain::robot_name)
      .def_property_readonly("base_link", &KinematicChain::base_link)
      .def_property_readonly("tip_link", &KinematicChain::tip_link)
      .def_property_readonly("n_joints", &KinematicChain::n_joints, "n, the joints that move.")
      .def_property_readonly("joint_names", &KinematicChain::joint_names, "(n) base to tip.")
      .def_property_readonly("joint_types", &KinematicChain::joint_types,
                             "'revolute', 'continuous' or 'prismatic' per joint (n).")
      .def_property_readonly(
          "lower_limits", [](const KinematicChain& c) { return to_numpy(c.lower_limits()); },
          "Lower position limits (n,), rad or m; -inf for continuous joints.")
      .def_property_readonly(
          "upper_limits", [](const KinematicChain& c) { return to_numpy(c.upper_limits()); },
          "Upper position limits (n,), rad or m; +inf for continuous joints.")
      .def_property_readonly(
          "velocity_limits", [](const KinematicChain& c) { return to_numpy(c.velocity_limits()); },
          "Velocity limits (n,), rad/s or m/s.")
      .def_property_readonly("link_names", &KinematicChain::link_names,
                             "The links along the chain, base first, tip last.")
      .def_property_readonly("fixed_joints", &KinematicChain::fixed_joints,
                             "The locked joints and their values.")
      .def("link_index", &KinematicChain::link_index, py::arg("link"))
      .def(
          "within_limits",
          [](const KinematicChain& c, const py::object& q, double tolerance) {
            return c.within_limits(to_vector(q, "q", c.n_joints()), tolerance);
          },
          py::arg("q"), py::arg("tolerance") = 0.0,
          "True if lower - tolerance <= q <= upper + tolerance, q (n,).")
      .def("__repr__", [](const KinematicChain& c) {
        return "KinematicChain(robot='" + c.robot_name() + "', base_link='" + c.base_link() +
               "', tip_link='" + c.tip_link() + "', n_joints=" + std::to_string(c.n_joints()) + ")";
      });

  py::class_<IkResult>(m, "IkResult", "The outcome of KinematicsSolver.solve_ik.")
      .def_readonly("success", &IkResult::success,
                    "True if the target was reached inside the joint limits.")
      .def_property_readonly(
          "q", [](const IkResult& r) { return to_numpy(r.q); },
          "The chosen configuration (n,), inside the limits; on failure the "
          "best attempt.")
      .def_readonly("position_error", &IkResult::position_error, "m, at q.")
      .def_readonly("orientation_error", &IkResult::orientation_error,
                    "rad, at q (0 for a position target).")
      .def_readonly("n_solutions", &IkResult::n_solutions,
                    "Attempts that reached the target inside the limits.")
      .def_readonly("n_attempts", &IkResult::n_attempts, "Reference + seeds.")
      .def_readonly("message", &IkResult::message,
                    "On failure: why, and how far (mm) the best attempt stayed from the target.")
      .def("__repr__", [](const IkResult& r) {
        return std::string("IkResult(success=") + (r.success ? "True" : "False") +
               ", position_error=" + std::to_string(r.position_error) + ")";
      });

  py::class_<SharedSolver> solver(m, "KinematicsSolver",
                                  "FK, Jacobian and IK of a KinematicChain (a workspace: threads "
                                  "sharing one take turns, one call each; IK and positions() "
                                  "release the GIL). Positions in m, angles in rad, in the base "
                                  "frame.");
  solver.def(py::init<const KinematicChain&>(), py::arg("chain"))
      .def_property_readonly("chain", &KinematicsSolver::chain)
      .def_property_readonly("n_joints", &KinematicsSolver::n_joints)
      .def(
          "forward_kinematics",
          [](SharedSolver& s, const py::object& q, const std::string& link) {
            const Eigen::VectorXd joints = to_vector(q, "q", s.n_joints());
            return to_numpy(locked(s, [&](KinematicsSolver& solver) -> Eigen::Matrix4d {
              return solver.forward_kinematics(joints, link);
            }));
          },
          py::arg("q"), py::arg("link") = "",
          "The pose (4, 4) [R p; 0 1] of link (default: the tip) at q (n,).")
      .def(
          "position",
          [](SharedSolver& s, const py::object& q, const std::string& link) {
            const Eigen::VectorXd joints = to_vector(q, "q", s.n_joints());
            return to_numpy(locked(s, [&](KinematicsSolver& solver) -> Eigen::Vector3d {
              return solver.position(joints, link);
            }));
          },
          py::arg("q"), py::arg("link") = "", "The position (3,) of link (default: the tip).")
      .def(
          "positions",
          [](SharedSolver& s, const py::object& trajectory, const std::string& link) {
            const RowMatrixXd q = to_matrix(trajectory, "trajectory", -1, s.n_joints());
            return to_numpy(locked_without_gil(s, [&](KinematicsSolver& solver) -> RowMatrixXd {
              return solver.positions(q, link);
            }));
          },
          py::arg("trajectory"), py::arg("link") = "",
          "Positions (N, 3) of link along a joint trajectory (N, n).")
      .def(
          "jacobian",
          [](SharedSolver& s, const py::object& q, const std::string& link) {
            const Eigen::VectorXd joints = to_vector(q, "q", s.n_joints());
            return to_numpy(locked(s, [&](KinematicsSolver& solver) -> Eigen::MatrixXd {
              return solver.jacobian(joints, link);
            }));
          },
          py::arg("q"), py::arg("link") = "",
          "The Jacobian (6, n) of link at q (n,): rows vx, vy, vz, wx, wy, wz in the base frame.");
  // solve_ik and inverse_kinematics take the same arguments, converted in one place.
  def_ik(solver, "solve_ik",
         [](KinematicsSolver& s, const IkTarget& target, const Eigen::VectorXd& reference,
            const IkOptions& options) { return s.solve_ik(target, reference, options); },
         kSolveIkDoc);
  def_ik(solver, "inverse_kinematics",
         [](KinematicsSolver& s, const IkTarget& target, const Eigen::VectorXd& reference,
            const IkOptions& options) { return s.inverse_kinematics(target, reference, options); },
         kInverseKinematicsDoc);

  py::class_<CalibrationErrors>(
      m, "CalibrationErrors",
      "The errors of an actual robot against its model, for one chain (rad, m): the actual "
      "robot at commanded q is the model at q + joint_offsets, each segment's origin moved by "
      "its offset (in its parent link's frame), seen from a base moved by base_translation and "
      "base_rotation. See perturbed_chain and Task.actual_robot.")
      .def(py::init([](const py::object& joint_offsets, const py::object& segment_offsets,
                       const py::object& base_translation, const py::object& base_rotation) {
             CalibrationErrors e;
             e.joint_offsets = to_vector(joint_offsets, "joint_offsets");
             const RowMatrixXd rows = to_matrix(segment_offsets, "segment_offsets", -1, 3);
             for (Eigen::Index i = 0; i < rows.rows(); ++i)
               e.segment_offsets.push_back(rows.row(i).transpose());
             e.base_translation = to_vector(base_translation, "base_translation", 3);
             e.base_rotation = to_matrix(base_rotation, "base_rotation", 3, 3);
             return e;
           }),
           py::arg("joint_offsets"), py::arg("segment_offsets"),
           py::arg("base_translation") = to_numpy(Eigen::Vector3d::Zero().eval()),
           py::arg("base_rotation") = to_numpy(RowMatrixXd(Eigen::Matrix3d::Identity())),
           "joint_offsets (n,) rad; segment_offsets (n_segments, 3) m, one row per link after "
           "the chain's base; base_translation (3,) m; base_rotation (3, 3). Checked against a "
           "chain by perturbed_chain.")
      .def_static("zero", &CalibrationErrors::zero, py::arg("chain"), "No error, for chain.")
      .def_property_readonly(
          "joint_offsets", [](const CalibrationErrors& e) { return to_numpy(e.joint_offsets); },
          "(n,) rad; 0 for a prismatic joint.")
      .def_property_readonly(
          "segment_offsets",
          [](const CalibrationErrors& e) { return to_numpy(to_rows(e.segment_offsets)); },
          "(n_segments, 3) m, in each segment's parent link frame.")
      .def_property_readonly(
          "base_translation",
          [](const CalibrationErrors& e) { return to_numpy(e.base_translation); }, "(3,) m")
      .def_property_readonly(
          "base_rotation",
          [](const CalibrationErrors& e) { return to_numpy(RowMatrixXd(e.base_rotation)); },
          "(3, 3)")
      .def("check", &CalibrationErrors::check, py::arg("chain"),
           "ValueError naming the value if the errors do not fit chain.");
  m.def("perturbed_chain", &perturbed_chain, py::arg("nominal"), py::arg("errors"),
        "The chain of the robot with these CalibrationErrors: nominal's joints, links and "
        "limits, the perturbed geometry.");
  m.def("rotation_from_rpy",
        [](const py::object& rpy) {
          return to_numpy(RowMatrixXd(rotation_from_rpy(to_vector(rpy, "rpy", 3))));
        },
        py::arg("rpy"), "The rotation (3, 3) of URDF's rpy (3,), rad: Rz(yaw) Ry(pitch) Rx(roll).");
}

}  // namespace pi2kcca::bindings
