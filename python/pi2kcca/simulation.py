"""A learned movement executed on the robot's rigid-body dynamics, in MuJoCo (docs/simulation.md).

``simulate(task, trajectory)`` tracks a trajectory on the task's grid with a controller at 1 kHz
and returns a SimulationReport: the tool's error at each via point and at the end (mm, by the
forward kinematics of the *tracked* joints, as TaskReport measures them), the peak torque per
joint against its URDF effort limit, and the velocity-limit violations of the tracked motion.
``Simulator.costs(weights)`` simulates a batch of policies at once (``mujoco.rollout``, threads)
for learning with the simulator in the loop (``learn``).

The model is MuJoCo's import of the task's URDF (inertias, damping and friction from it), with
the chain's locked joints welded at their values, no contacts unless asked, and, given an
ActualRobot (``robot``), that robot's calibration errors: pi2kcca.mujoco_model builds it. With
an actual robot the controller's feed-forward and gains come from the planning model (what the
controller knows), the tool is measured by the actual robot's kinematics (``measure``,
``tip_errors``, the cost). The controller (computed torque):

    tau = tau_ff(t) + kp (q_ref(t) - q) + kv (qd_ref(t) - qd)

tau_ff is MuJoCo's inverse dynamics (mj_inverse) of the reference at the task's grid points,
linearly interpolated between them; q_ref, qd_ref are the cubic Hermite interpolation of the
reference's positions and velocities. The PD part runs inside MuJoCo as position and velocity
actuators, so that a whole movement is one ``mujoco.rollout`` call with no Python per step.
Gains: per joint, kp = m_jj w^2 and kv = 2 zeta m_jj w, with m_jj the joint's diagonal entry
of the mass matrix at the start, w = 2 pi frequency_hz.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

import pi2kcca
from pi2kcca.mujoco_model import robot_spec

INSTALL_HINT = ("the simulation needs MuJoCo: pip install 'pi2kcca[simulation]' (or pip install "
                "mujoco)")


def _mujoco():
    try:
        import mujoco
        import mujoco.rollout
    except ImportError as error:
        raise ImportError(f"{INSTALL_HINT} ({error})") from error
    return mujoco


@dataclass(frozen=True)
class Controller:
    """The computed-torque controller's settings (docs/simulation.md). frequency_hz is the
    PD loop's natural frequency, damping_ratio its damping; timestep the physics and control
    step (s); saturate: clamp each joint's torque to its URDF effort limit (a real motor's
    behaviour) instead of applying what the controller asks and reporting the excess."""

    frequency_hz: float = 10.0
    damping_ratio: float = 1.0
    timestep: float = 0.001
    saturate: bool = False

    def __post_init__(self) -> None:
        for name in ("frequency_hz", "damping_ratio", "timestep"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"Controller {name} must be a finite number > 0, got {value!r}")
        if self.frequency_hz * self.timestep > 0.05:
            raise ValueError(f"Controller frequency_hz {self.frequency_hz} is too high for the "
                             f"timestep {self.timestep} s: frequency_hz * timestep must be <= "
                             "0.05 for a stable, accurate PD loop")


@dataclass(frozen=True)
class TorqueViolation:
    """A stretch of control steps where a joint's torque is beyond its effort limit."""

    joint: str
    joint_index: int
    unit: str  # "N m" or "N"
    start_time: float
    end_time: float
    time: float  # the worst step
    value: float  # signed torque there
    limit: float
    excess: float  # |value| - limit > 0

    def describe(self) -> str:
        where = (f"at {self.time:.6g} s" if self.start_time == self.end_time else
                 f"from {self.start_time:.6g} s to {self.end_time:.6g} s (worst "
                 f"{self.value:.6g} {self.unit} at {self.time:.6g} s)")
        return (f"{self.joint} beyond its effort limit {self.limit:.6g} {self.unit} by "
                f"{self.excess:.6g} {self.unit} {where}")

    def to_dict(self) -> dict[str, Any]:
        return {"joint": self.joint, "joint_index": self.joint_index, "unit": self.unit,
                "start_time": self.start_time, "end_time": self.end_time, "time": self.time,
                "value": self.value, "limit": self.limit, "excess": self.excess,
                "description": self.describe()}


def _violation_dict(v) -> dict[str, Any]:
    return {"joint": v.joint, "joint_index": v.joint_index, "kind": v.kind, "unit": v.unit,
            "start_time": v.start_time, "end_time": v.end_time, "time": v.time,
            "value": v.value, "limit": v.limit, "excess": v.excess,
            "description": v.describe()}


@dataclass(frozen=True)
class ToolPositions:
    """Where the tool was: at each via point's time (V, 3) and at the end (3,), m in the task's
    base frame (the fields of pi2kcca.ToolPositions, ActualRobot.measure's)."""

    via: np.ndarray
    end: np.ndarray


@dataclass
class SimulationReport:
    """What the simulated, tracked movement achieves: like TaskReport (the same via and end
    error definitions, on the tracked joints), plus torques and tracking."""

    joint_names: list[str]
    cost: float  # J of the task's cost on the tracked motion
    cost_breakdown: dict[str, float]
    via_errors_mm: list[float]
    end_error_mm: float
    within_tolerances: bool
    # The largest distance (mm) of the simulated tool from the reference's at the grid points.
    max_tracking_error_mm: float
    # The same distance at each via point's time and at the end (mm): what tracking adds to
    # the planned movement's errors.
    via_tracking_errors_mm: list[float]
    end_tracking_error_mm: float
    peak_torques: list[float]  # max |tau| per joint over every control step
    effort_limits: list[float]
    torque_units: list[str]
    torque_violations: list[TorqueViolation]
    joint_limit_violations: list[Any] = field(default_factory=list)
    velocity_limit_violations: list[Any] = field(default_factory=list)
    controller: Controller = field(default_factory=Controller)
    # What was simulated (Simulator.describe): the planning model or the actual robot, contacts.
    simulated: str = "the planning model, no contacts"
    contacts: bool = False
    # The TaskReport of the tracked motion, its tool measured on the simulated robot.
    report: Any = field(default=None, repr=False)
    # The tracked motion on the task's grid (N, n): positions, velocities, accelerations.
    positions: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    velocities: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    accelerations: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)

    @property
    def within_effort_limits(self) -> bool:
        return not self.torque_violations

    def to_dict(self) -> dict[str, Any]:
        """Plain Python values, ready for json.dump (the tracked arrays are left out)."""
        return {
            "cost": self.cost, "cost_breakdown": dict(self.cost_breakdown),
            "via_errors_mm": list(self.via_errors_mm), "end_error_mm": self.end_error_mm,
            "within_tolerances": self.within_tolerances,
            "max_tracking_error_mm": self.max_tracking_error_mm,
            "via_tracking_errors_mm": list(self.via_tracking_errors_mm),
            "end_tracking_error_mm": self.end_tracking_error_mm,
            "joints": [{"joint": n, "peak_torque": p, "effort_limit": e, "unit": u,
                        "fraction_of_limit": p / e if e > 0 else None}
                       for n, p, e, u in zip(self.joint_names, self.peak_torques,
                                             self.effort_limits, self.torque_units)],
            "within_effort_limits": self.within_effort_limits,
            "torque_violations": [v.to_dict() for v in self.torque_violations],
            "joint_limit_violations": [_violation_dict(v) for v in self.joint_limit_violations],
            "velocity_limit_violations": [_violation_dict(v)
                                          for v in self.velocity_limit_violations],
            "controller": {"kind": "computed torque (mj_inverse feed-forward + PD)",
                           "frequency_hz": self.controller.frequency_hz,
                           "damping_ratio": self.controller.damping_ratio,
                           "timestep_s": self.controller.timestep,
                           "saturate": self.controller.saturate},
            "simulated": self.simulated, "contacts": self.contacts,
        }

    def summary(self) -> str:
        lines = [(f"simulated (MuJoCo, {1 / self.controller.timestep:g} Hz computed torque; "
                  f"{self.simulated}): cost J = {self.cost:.4e}")]
        lines += [f"via point {i + 1}: {e:.3f} mm from target ({d:.3f} mm from the planned "
                  "movement's tool)"
                  for i, (e, d) in enumerate(zip(self.via_errors_mm,
                                                 self.via_tracking_errors_mm))]
        lines.append(f"end point: {self.end_error_mm:.3f} mm from target "
                     f"({self.end_tracking_error_mm:.3f} mm from the planned movement's tool)")
        lines.append(f"largest tracking error of the tool: {self.max_tracking_error_mm:.3f} mm")
        lines.append("peak torques: " + ", ".join(
            f"{n} {p:.3g}/{e:g} {u}" for n, p, e, u in zip(
                self.joint_names, self.peak_torques, self.effort_limits, self.torque_units)))
        for what, items in (("effort limits", self.torque_violations),
                            ("velocity limits", self.velocity_limit_violations),
                            ("joint limits", self.joint_limit_violations)):
            lines.append(f"{what}: " + (f"{len(items)} violation(s)" if items else
                                        "none violated"))
            lines += [f"  {v.describe()}" for v in items]
        return "\n".join(lines)

    __str__ = summary

    def __repr__(self) -> str:
        return (f"SimulationReport(cost={self.cost!r}, end_error_mm={self.end_error_mm!r}, "
                f"max_via_error_mm={max(self.via_errors_mm, default=0.0)!r}, "
                f"within_effort_limits={self.within_effort_limits!r})")


class Simulator:
    """The task's robot in MuJoCo with the computed-torque controller: build once, then
    ``simulate(trajectory)`` or ``costs(weights)`` as often as needed. threads: for batches
    (default: the CPUs, at most 8)."""

    def __init__(self, task, controller: Controller | None = None, threads: int | None = None,
                 *, robot=None, contacts: bool = False, package_paths=()):
        mujoco = _mujoco()
        self.task = task
        self.controller = controller or Controller()
        self.robot = robot
        self.contacts = bool(contacts)
        self.package_paths = tuple(str(p) for p in package_paths)
        if robot is not None and robot.task.name != task.name:
            raise ValueError(f"robot is task '{robot.task.name}''s actual robot, not task "
                             f"'{task.name}''s")
        # What measures the tool: the actual robot's kinematics, or the model's.
        self.kinematics = task if robot is None else robot
        grid = task.grid
        ratio = grid.dt / self.controller.timestep
        self.substeps = round(ratio)
        if self.substeps < 1 or abs(ratio - self.substeps) > 1e-9 * ratio:
            raise ValueError(f"the task's time step {grid.dt} s must be a whole multiple of the "
                             f"controller's timestep {self.controller.timestep} s")
        self.n_steps = grid.n_steps
        # The plant (what moves: the actual robot, if one is given) and the controller's model
        # (what the controller knows: the planning model), for the feed-forward and the gains.
        self.model = self._build_model(mujoco, robot)
        self.controller_model = self.model if robot is None else self._build_model(mujoco, None)
        self._mujoco = mujoco
        n = task.n_joints
        self.n = n
        self.threads = max(1, min(8, threads or os.cpu_count() or 1))
        self._datas = [mujoco.MjData(self.model) for _ in range(self.threads)]
        self._inverse = mujoco.MjData(self.controller_model)
        # Gains from the mass matrix's diagonal at the start configuration.
        d = self._inverse
        d.qpos[:] = task.start_q
        mujoco.mj_forward(self.controller_model, d)
        full = np.zeros((self.controller_model.nv, self.controller_model.nv))
        mujoco.mj_fullM(self.controller_model, d, full)
        w = 2 * math.pi * self.controller.frequency_hz
        self.kp = np.diag(full) * w * w
        self.kv = 2 * self.controller.damping_ratio * np.diag(full) * w
        self.model.actuator_gainprm[n:2 * n, 0] = self.kp
        self.model.actuator_biasprm[n:2 * n, 1] = -self.kp
        self.model.actuator_gainprm[2 * n:3 * n, 0] = self.kv
        self.model.actuator_biasprm[2 * n:3 * n, 2] = -self.kv
        types = list(task.chain.joint_types)
        self.torque_units = ["N" if t == "prismatic" else "N m" for t in types]

    def _build_model(self, mujoco, robot):
        task = self.task
        names = list(task.joint_names)
        spec, where = robot_spec(mujoco, task, robot, self.contacts, self.package_paths)
        spec.option.timestep = self.controller.timestep
        # Implicit in the velocity terms (damping, the velocity actuators): stable at 1 kHz.
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        # MuJoCo reads a URDF effort limit as the joint's actuator force range; it clamps
        # the sum of the joint's actuators only with saturate.
        self.effort_limits = [float(spec.joint(n).actfrcrange[1]) for n in names]
        for name in names:
            spec.joint(name).actfrclimited = (mujoco.mjtLimited.mjLIMITED_TRUE
                                              if self.controller.saturate else
                                              mujoco.mjtLimited.mjLIMITED_FALSE)
        # Three actuators per joint: the feed-forward torque, then position and velocity
        # servos (their gains are set once the mass matrix is known).
        for name in names:
            spec.add_actuator(name=f"{name}_ff", target=name,
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)
        for kind in ("kp", "kv"):
            for name in names:
                act = spec.add_actuator(name=f"{name}_{kind}", target=name,
                                        trntype=mujoco.mjtTrn.mjTRN_JOINT)
                act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
                act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        for suffix, kind in (("pos", mujoco.mjtSensor.mjSENS_JOINTPOS),
                             ("vel", mujoco.mjtSensor.mjSENS_JOINTVEL),
                             ("frc", mujoco.mjtSensor.mjSENS_JOINTACTFRC)):
            for name in names:
                spec.add_sensor(name=f"{name}_{suffix}", type=kind,
                                objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=name)
        try:
            model = spec.compile()
        except ValueError as error:
            raise ValueError(f"MuJoCo could not load {where}: {error}") from None
        moving = [model.joint(i).name for i in range(model.njnt)]
        if moving != names:
            raise ValueError(f"the MuJoCo model's joints {moving} are not the chain's {names}")
        return model

    def _effort_limits(self) -> list[float]:
        return list(self.effort_limits)

    # --- simulation ---------------------------------------------------------------------

    def _controls(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """The control inputs (nstep, 3 n) at 1 kHz of a reference on the task's grid
        (N, n each)."""
        mujoco, model, d = self._mujoco, self.controller_model, self._inverse
        N, n, r = self.n_steps, self.n, self.substeps
        tau = np.empty((N, n))
        for i in range(N):
            d.qpos[:] = q[i]
            d.qvel[:] = qd[i]
            d.qacc[:] = qdd[i]
            mujoco.mj_inverse(model, d)
            tau[i] = d.qfrc_inverse
        h = self.task.grid.dt
        s = (np.arange(r) / r)[:, None]  # the fraction of a grid interval, (r, 1)
        # Cubic Hermite basis on [0, 1], and its derivative (per unit of s).
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, \
            s**3 - s**2
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, \
            3 * s**2 - 2 * s
        q0, q1, v0, v1 = q[:-1, None], q[1:, None], qd[:-1, None], qd[1:, None]
        q_ref = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
        qd_ref = (d00 * q0 + d10 * h * v0 + d01 * q1 + d11 * h * v1) / h
        tau_ref = (1 - s) * tau[:-1, None] + s * tau[1:, None]
        controls = np.empty(((N - 1) * r + 1, 3 * n))
        controls[:-1, :n] = tau_ref.reshape(-1, n)
        controls[:-1, n:2 * n] = q_ref.reshape(-1, n)
        controls[:-1, 2 * n:] = qd_ref.reshape(-1, n)
        controls[-1] = np.concatenate([tau[-1], q[-1], qd[-1]])
        return controls

    def _run(self, references: list[tuple[np.ndarray, np.ndarray, np.ndarray]]):
        """Simulates references (q, qd, qdd on the grid); returns sensor data (B, nstep, 3 n)."""
        mujoco = self._mujoco
        controls = np.stack([self._controls(*ref) for ref in references])
        nstate = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        initial = np.zeros((len(references), nstate))
        d = self._datas[0]
        for b, (q, qd, _) in enumerate(references):
            mujoco.mj_resetData(self.model, d)
            d.qpos[:] = q[0]
            d.qvel[:] = qd[0]
            mujoco.mj_getState(self.model, d, initial[b], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        # nstep + 1: the sensors of step k are read at t_k, before it integrates, and the
        # acceleration at the last grid point needs one step beyond it.
        nstep = controls.shape[1]
        controls = np.concatenate([controls, controls[:, -1:]], axis=1)
        _, sensors = mujoco.rollout.rollout(self.model, self._datas[:max(1, min(
            self.threads, len(references)))], initial, controls, nstep=nstep + 1)
        return sensors

    def _tracked(self, sensors: np.ndarray):
        """Tracked positions, velocities, accelerations on the grid (N, n) and torques
        (nstep, n) of one roll-out's sensor data."""
        n, r, h = self.n, self.substeps, self.controller.timestep
        k = np.arange(self.n_steps) * r
        pos = sensors[k, :n]
        vel = sensors[k, n:2 * n]
        # The acceleration the integrator applied over the control step from each grid point.
        acc = (sensors[k + 1, n:2 * n] - vel) / h
        torques = sensors[:-1, 2 * n:]
        return pos, vel, acc, torques

    def _reference(self, trajectory) -> tuple[np.ndarray, ...]:
        shape = (self.n_steps, self.n)
        arrays = []
        for name in ("positions", "velocities", "accelerations"):
            value = trajectory[name] if isinstance(trajectory, dict) else getattr(
                trajectory, name, None)
            if value is None:
                raise ValueError(f"trajectory must have '{name}' {shape}")
            a = np.asarray(value, dtype=float)
            if a.shape != shape:
                raise ValueError(f"trajectory {name} must be {shape} (the task's grid x its "
                                 f"joints), got {a.shape}")
            if not np.isfinite(a).all():
                raise ValueError(f"trajectory {name} must be finite")
            arrays.append(a)
        forcing = trajectory.get("forcing") if isinstance(trajectory, dict) else getattr(
            trajectory, "forcing", None)
        f = np.zeros(shape) if forcing is None else np.asarray(forcing, dtype=float)
        if f.shape != shape:
            raise ValueError(f"trajectory forcing must be {shape}, got {f.shape}")
        return arrays[0], arrays[1], arrays[2], f

    def simulate(self, trajectory) -> SimulationReport:
        """Tracks a trajectory on the task's grid (a pi2kcca.Trajectory, or an object or dict
        with positions, velocities, accelerations (N, n) and optionally forcing, the policy's
        forcing term that Eq. (17) penalises: zeros if absent)."""
        q, qd, qdd, forcing = self._reference(trajectory)
        sensors = self._run([(q, qd, qdd)])[0]
        pos, vel, acc, torques = self._tracked(sensors)
        report = self.kinematics.evaluate({"positions": pos, "velocities": vel,
                                           "accelerations": acc, "forcing": forcing})
        # The tool (on the simulated robot) against where the commanded joints put it on the
        # same robot: what tracking adds, apart from any gap between robot and model.
        tip = self.kinematics.end_effector_path(pos)
        wanted = self.kinematics.end_effector_path(q)
        gap = 1000 * np.linalg.norm(tip - wanted, axis=1)  # mm, per grid point
        efforts = self._effort_limits()
        return SimulationReport(
            joint_names=list(self.task.joint_names), cost=report.cost,
            cost_breakdown=dict(report.cost_breakdown), via_errors_mm=list(report.via_errors_mm),
            end_error_mm=report.end_error_mm, within_tolerances=report.within_tolerances,
            max_tracking_error_mm=float(gap.max()),
            via_tracking_errors_mm=[float(gap[v.step]) for v in self.task.via_points],
            end_tracking_error_mm=float(gap[-1]),
            peak_torques=[float(x) for x in np.abs(torques).max(axis=0)],
            effort_limits=efforts, torque_units=self.torque_units,
            torque_violations=self._torque_violations(torques, efforts),
            joint_limit_violations=list(report.joint_limit_violations),
            velocity_limit_violations=list(report.velocity_limit_violations),
            controller=self.controller, simulated=self.describe(), contacts=self.contacts,
            report=report, positions=pos, velocities=vel, accelerations=acc)

    def describe(self) -> str:
        """What is simulated: the planning model or the actual robot, and the contacts."""
        robot = ("the planning model" if self.robot is None else
                 f"the task's actual robot (errors drawn from seed {self.robot.seed})")
        contacts = ("contacts between links except neighbours" if self.contacts else
                    "no contacts")
        return f"{robot}, {contacts}"

    def _torque_violations(self, torques: np.ndarray, efforts: list[float]):
        h = self.controller.timestep
        out = []
        for j, limit in enumerate(efforts):
            over = np.abs(torques[:, j]) > limit
            if limit <= 0 or not over.any():
                continue
            edges = np.flatnonzero(np.diff(np.concatenate([[0], over.astype(np.int8), [0]])))
            for start, stop in zip(edges[::2], edges[1::2]):
                worst = start + int(np.argmax(np.abs(torques[start:stop, j])))
                value = float(torques[worst, j])
                out.append(TorqueViolation(
                    self.task.joint_names[j], j, self.torque_units[j], start * h,
                    (stop - 1) * h, worst * h, value, limit, abs(value) - limit))
        return out

    def _tracked_movements(self, weights: np.ndarray) -> list[dict[str, np.ndarray]]:
        """The simulated, tracked motion (N, n arrays, with the policy's forcing) of the DMP's
        movement with each of the weights (K, D, M)."""
        w = np.asarray(weights, dtype=float)
        task = self.task
        rollout = pi2kcca.DmpRollout(task.dmp, task.grid, w.shape[0])
        rollout.run(w)
        pos, vel, acc, forcing = (rollout.positions, rollout.velocities, rollout.accelerations,
                                  rollout.forcing)
        sensors = self._run([(pos[k], vel[k], acc[k]) for k in range(w.shape[0])])
        out = []
        for k in range(w.shape[0]):
            p, v, a, _ = self._tracked(sensors[k])
            out.append({"positions": p, "velocities": v, "accelerations": a,
                        "forcing": forcing[k]})
        return out

    def costs(self, weights: np.ndarray) -> np.ndarray:
        """J of the task's cost on the simulated, tracked motion of each policy (K, D, M):
        the DMP's movement with those weights, tracked by the controller, its tool measured on
        the simulated robot. (K,)"""
        return np.array([self.kinematics.evaluate(m).cost
                         for m in self._tracked_movements(weights)])

    def tip_errors(self, weights: np.ndarray):
        """TipErrors (via_mm, end_mm, within_tolerances) of the simulated movement of the
        DMP with weights (D, M), the tool measured on the simulated robot."""
        movement = self._tracked_movements(np.asarray(weights, dtype=float)[None])[0]
        return self.kinematics.tip_errors(movement)

    def measure(self, weights: np.ndarray) -> ToolPositions:
        """Where the simulated robot's tool was at the via times and at the end (m, the task's
        frame) for the DMP's movement with weights (D, M): the forward kinematics of the
        simulated joints on the simulated robot (RobotEvaluator.measure's ToolPositions)."""
        movement = self._tracked_movements(np.asarray(weights, dtype=float)[None])[0]
        path = self.kinematics.end_effector_path(movement["positions"])
        steps = [v.step for v in self.task.via_points]
        return ToolPositions(via=path[steps].reshape(len(steps), 3), end=path[-1].copy())

def simulate(task, trajectory, controller: Controller | None = None, *, robot=None,
             contacts: bool = False, package_paths=()) -> SimulationReport:
    """The SimulationReport of a trajectory on the task's grid, tracked in MuJoCo (robot: an
    ActualRobot of the task to simulate instead of the planning model)."""
    return Simulator(task, controller, threads=1, robot=robot, contacts=contacts,
                     package_paths=package_paths).simulate(trajectory)


def simulate_run_folder(folder, task, controller: Controller | None = None, *,
                        contacts: bool = False, package_paths=()) -> SimulationReport:
    """The learned movement of a run folder (its dmp.json and run.json, as `pi2kcca run`
    writes them) for its task, simulated (`pi2kcca simulate`): on the run's actual robot (its
    record's robot_seed) where the task has one, else on the planning model."""
    import json

    folder = Path(folder)
    dmp = pi2kcca.Dmp.load(str(folder / "dmp.json"))
    if (dmp.n_dofs, dmp.n_basis) != (task.dmp.n_dofs, task.dmp.n_basis):
        raise ValueError(f"{folder / 'dmp.json'} has {dmp.n_dofs} joints and {dmp.n_basis} "
                         f"basis functions; task {task.name} has {task.dmp.n_dofs} and "
                         f"{task.dmp.n_basis}")
    seed = json.loads((folder / "run.json").read_text()).get("robot_seed")
    robot = (task.actual_robot(seed) if task.has_actual_robot and isinstance(seed, int)
             and not isinstance(seed, bool) else None)
    return simulate(task, task.dmp.rollout(task.grid, dmp.weights), controller, robot=robot,
                    contacts=contacts, package_paths=package_paths)
