"""Hybrid force-position control of the probe, as in Sawyer's hybrid interaction mode.

Motion is split along the phantom's surface normal (world z):

* **position / orientation** (x, y, roll, pitch, yaw): resolved-rate control; the
  pose error sets a tip twist, mapped to joint-target increments through the
  damped pseudo-inverse of the tip Jacobian. Integrating the targets against the
  *measured* error gives integral action, so friction and gravity leave no
  steady-state offset.
* **force** (fz, along the surface normal, from the wrist F/T sensor): admittance
  control; the normal velocity is proportional to the force error
  (``v = -k_f (f* - f)``), approaching at a capped speed when out of contact.
* **safety**: the pressing speed allowed falls to zero as the force nears the
  ceiling, so no target can push through it; if a disturbance still lifts the
  force above the ceiling, the controller retracts at once and reports a violation.

The joint actuators are stiff position servos with gravity compensation, run by
MuJoCo at the physics rate; this controller updates their targets at
``control_hz``. The arm's spare degree of freedom is held near a home posture in
the Jacobian's null space.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from rus_coach.sim.geometry import probe_rotation
from rus_coach.sim.physics import ScannerPhysics


@dataclass(frozen=True)
class ControllerConfig:
    """Gains and limits of the hybrid controller."""

    control_hz: float = 100.0
    """Rate (Hz) at which joint targets are updated (physics runs faster)."""
    position_gain: float = 15.0
    """Task-space gain (1/s) on the x, y position error."""
    orientation_gain: float = 15.0
    """Task-space gain (1/s) on the orientation error."""
    force_gain: float = 0.005
    """Admittance (m / (N s)): normal speed per newton of force error."""
    force_filter_tau: float = 0.01
    """Time constant (s) of the first-order filter on the measured force."""
    contact_threshold: float = 0.5
    """Measured force (N) above which the probe counts as in contact."""
    approach_speed: float = 0.02
    """Normal speed (m/s) towards the surface while out of contact."""
    max_normal_speed: float = 0.08
    """Cap (m/s) on the normal speed in contact."""
    force_ceiling: float = 35.0
    """Hard limit (N): above it the controller retracts and flags a safety violation."""
    ceiling_band: float = 10.0
    """Force band (N) below the ceiling over which the allowed pressing speed falls to zero."""
    retract_gain: float = 0.02
    """Retraction speed (m/s) per newton above the ceiling (plus ``approach_speed``)."""
    max_linear_speed: float = 0.08
    """Cap (m/s) on the commanded in-plane tip speed, so big target jumps stay gentle."""
    max_angular_speed: float = 0.6
    """Cap (rad/s) on the commanded tip angular speed."""
    nullspace_gain: float = 2.0
    """Gain (1/s) pulling the redundant joint motion towards the home posture."""
    max_target_lead: float = 0.05
    """Anti-windup: largest gap (rad) between joint targets and measured joint angles."""
    damping: float = 1e-4
    """Damping of the least-squares Jacobian inverse."""

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"ControllerConfig.{name} must be a positive number, got {value!r}")


class HybridForcePositionController:
    """Tracks probe targets (x, y, roll, pitch, yaw) and normal-force targets in a batch of cells.

    One control law for every cell: each tick reads each cell's Jacobian, joint angles and orientation
    error with MuJoCo's own calls, one cell at a time; the law (force filter, safety barrier, saturation,
    damped least squares with its 6x6 solve, anti-windup) runs compiled, once for all the cells being
    driven; then each cell gets its joint targets and steps. Methods take ``rows`` (distinct cell
    indices, default all): a reset can settle some cells while the others stand still.

    Args:
        cells: the scanning cells to drive, one row each (all at the same physics rate).
        home: joint posture [7] the null-space motion returns to.
        config: gains and limits.
    """

    def __init__(
        self, cells: Sequence[ScannerPhysics], home: np.ndarray, config: ControllerConfig | None = None
    ) -> None:
        self.cells = list(cells)
        if not self.cells:
            raise ValueError("HybridForcePositionController needs at least one cell")
        self._config = config or ControllerConfig()
        self.home = np.asarray(home, float)
        timestep = self.cells[0].timestep
        if any(cell.timestep != timestep for cell in self.cells):
            raise ValueError(f"all cells must share one physics timestep, got {[c.timestep for c in self.cells]}")
        substeps = round(1.0 / (self.config.control_hz * timestep))
        if substeps < 1 or abs(substeps * timestep * self.config.control_hz - 1.0) > 1e-6:
            raise ValueError(f"control_hz={self.config.control_hz} must divide the physics rate {1 / timestep:g} Hz")
        self.substeps = substeps
        self.dt = substeps * timestep
        self._alpha = self.dt / (self.config.force_filter_tau + self.dt)
        cfg = self.config
        self._gains = np.array(
            [
                self._alpha,
                cfg.force_ceiling,
                cfg.approach_speed,
                cfg.retract_gain,
                cfg.contact_threshold,
                cfg.force_gain,
                cfg.max_normal_speed,
                cfg.ceiling_band,
                cfg.position_gain,
                cfg.max_linear_speed,
                cfg.orientation_gain,
                cfg.max_angular_speed,
                cfg.nullspace_gain,
                self.dt,
                cfg.max_target_lead,
                cfg.damping,
            ]
        )
        limits = self.cells[0].joint_limits
        self._q_low, self._q_high = limits[:, 0].copy(), limits[:, 1].copy()
        n = len(self.cells)
        # per-cell scratch (rows [:k] used when k cells are driven)
        self._jac = np.zeros((n, 6, 7))
        self._q = np.zeros((n, 7))
        self._tip_xy = np.zeros((n, 2))
        self._rotvec = np.zeros((n, 3))
        # per-cell controller state
        self.joint_targets = np.zeros((n, 7))
        """Servo targets [B, 7] (rad) the last tick sent."""
        self.force = np.zeros(n)
        """Filtered normal force [B] (N) the law acts on."""
        self._measured = np.zeros(n)
        self._target_position = np.stack([cell.tip_position()[:2] for cell in self.cells])
        self._target_rotation = np.stack([cell.tip_rotation() for cell in self.cells])
        self._target_quat = np.zeros((n, 4))
        for row in range(n):
            mujoco.mju_mat2Quat(self._target_quat[row], self._target_rotation[row].reshape(-1))
        self.target_force = np.zeros(n)
        """Normal-force targets [B] (N)."""
        self.reset()

    @property
    def config(self) -> ControllerConfig:
        """Gains and limits (read-only: the compiled law holds them as a vector)."""
        return self._config

    @property
    def batch_size(self) -> int:
        """Number of cells driven."""
        return len(self.cells)

    def _rows(self, rows) -> tuple[slice | np.ndarray, list[ScannerPhysics]]:
        """Index (a slice for all cells, so state updates need no copies) and the cells of ``rows``."""
        if rows is None:
            return slice(None), self.cells
        rows = checked_rows(rows, len(self.cells))
        return rows, [self.cells[row] for row in rows]

    def reset(self, rows=None) -> None:
        """Take the current joint angles as servo targets and the current force as filter state."""
        index, cells = self._rows(rows)
        self.joint_targets[index] = [cell.joint_pos() for cell in cells]
        self.force[index] = self._measured[index] = [cell.contact_force() for cell in cells]

    def set_target(self, poses, forces, rows=None) -> None:
        """Track ``poses`` [k, 5] = (x, y, roll, pitch, yaw) in the phantom frame and normal ``forces`` [k] (N)
        in the cells ``rows`` (default all)."""
        index, cells = self._rows(rows)
        poses = np.asarray(poses, float).reshape(len(cells), 5)
        forces = np.asarray(forces, float).reshape(len(cells))
        if not (np.isfinite(poses).all() and np.isfinite(forces).all()):
            raise ValueError(
                f"target poses and forces must be finite, got poses {poses.tolist()} and forces "
                f"{forces.tolist()}; no target was changed"
            )
        rotations = probe_rotation(poses[:, 2], poses[:, 3], poses[:, 4])
        self._target_position[index] = poses[:, :2]
        self._target_rotation[index] = rotations
        quats = self._target_quat[index]
        for quat, rotation in zip(quats, rotations):
            mujoco.mju_mat2Quat(quat, rotation.reshape(-1))
        self._target_quat[index] = quats
        self.target_force[index] = forces

    def state(self, row: int) -> dict:
        """Controller state of cell ``row`` to save beside its physics state."""
        return {
            "joint_targets": self.joint_targets[row].copy(),
            "force": float(self.force[row]),
            "measured": float(self._measured[row]),
            "target_position": self._target_position[row].copy(),
            "target_rotation": self._target_rotation[row].copy(),
            "target_force": float(self.target_force[row]),
        }

    def set_state(self, row: int, state: dict) -> None:
        """Restore cell ``row`` from a :meth:`state` snapshot."""
        self.joint_targets[row] = state["joint_targets"]
        self.force[row] = float(state["force"])
        self._measured[row] = float(state["measured"])
        self._target_position[row] = state["target_position"]
        self._target_rotation[row] = state["target_rotation"]
        mujoco.mju_mat2Quat(self._target_quat[row], self._target_rotation[row].reshape(-1))
        self.target_force[row] = float(state["target_force"])

    def tick(self, rows=None) -> tuple[np.ndarray, np.ndarray]:
        """One control period in the cells ``rows`` (default all): update joint targets, step physics.

        Returns the forces [k] measured at the end of the period (the F/T sensor is
        sampled at the control rate) and whether each cell's ceiling was exceeded [k].
        """
        return self._tick(*self._rows(rows))

    def _tick(self, index: slice | np.ndarray, cells: list[ScannerPhysics]) -> tuple[np.ndarray, np.ndarray]:
        k = len(cells)
        jac, q, tip_xy, rotvec = self._jac[:k], self._q[:k], self._tip_xy[:k], self._rotvec[:k]
        target_quat = self._target_quat[index]
        for row, cell in enumerate(cells):
            jac[row] = cell.tip_jacobian()
            q[row] = cell.joint_pos_view()
            tip_xy[row] = cell.tip_position_view()[:2]
            cell.tip_rotation_error(target_quat[row], rotvec[row])
        force, targets = self.force[index], self.joint_targets[index]  # views for all cells, else copies
        violation = _control_law(
            force,
            self._measured[index],
            self.target_force[index],
            self._target_position[index],
            tip_xy,
            rotvec,
            jac,
            q,
            self.home,
            targets,
            self._q_low,
            self._q_high,
            self._gains,
        )
        self.force[index], self.joint_targets[index] = force, targets
        measured = np.empty(k)
        for row, cell in enumerate(cells):  # servo targets, physics, then the wrist's reading
            cell.set_joint_targets(targets[row])
            cell.step(self.substeps)
            measured[row] = cell.contact_force()
        self._measured[index] = measured
        return measured, violation | (measured > self.config.force_ceiling)

    def run(self, duration: float, rows=None) -> tuple[np.ndarray, np.ndarray]:
        """Control the cells ``rows`` (default all) for ``duration`` seconds.

        Returns each cell's peak measured force [k] and whether it had any safety violation [k].
        """
        index, cells = self._rows(rows)
        peak, violated = np.zeros(len(cells)), np.zeros(len(cells), bool)
        for _ in range(max(1, round(duration / self.dt))):
            force, violation = self._tick(index, cells)
            peak, violated = np.maximum(peak, force), violated | violation
        return peak, violated


def checked_rows(rows, n: int) -> np.ndarray:
    """``rows`` as an int array of distinct cell indices in 0..n-1; anything else is a ValueError."""
    rows = np.asarray(rows, dtype=np.int64).reshape(-1)
    if rows.size and (rows.min() < 0 or rows.max() >= n or np.unique(rows).size != rows.size):
        raise ValueError(f"rows must be distinct cell indices in 0..{n - 1}, got {rows.tolist()}")
    return rows


@njit(cache=True)
def _control_law(
    force, measured, target_force, target_xy, tip_xy, rotvec, jac, q, home, joint_targets, q_low, q_high, gains
):
    """The hybrid law for k cells, in place on ``force`` [k] (filtered) and ``joint_targets`` [k, 7].

    Inputs per cell: the force measured last tick, the force target, the target and measured (x, y), the
    orientation error as a rotation vector, the tip Jacobian [6, 7] and joint angles [7]; ``gains`` is
    :class:`HybridForcePositionController`'s ``_gains`` vector. Returns whether each cell's filtered force was
    above the ceiling.
    """
    (
        alpha,
        ceiling,
        approach,
        retract,
        threshold,
        force_gain,
        max_normal,
        band,
        position_gain,
        max_linear,
        orientation_gain,
        max_angular,
        nullspace_gain,
        dt,
        max_lead,
        damping,
    ) = (
        gains[0],
        gains[1],
        gains[2],
        gains[3],
        gains[4],
        gains[5],
        gains[6],
        gains[7],
        gains[8],
        gains[9],
        gains[10],
        gains[11],
        gains[12],
        gains[13],
        gains[14],
        gains[15],
    )
    k = force.shape[0]
    violation = np.zeros(k, dtype=np.bool_)
    twist = np.empty(6)
    posture = np.empty(7)
    gram = np.empty((6, 6))
    rhs = np.empty((6, 2))
    for i in range(k):
        f = force[i] + alpha * (measured[i] - force[i])
        force[i] = f
        if f > ceiling:
            violation[i] = True
            normal_speed = approach + retract * (f - ceiling)
        elif f < threshold:
            normal_speed = -approach
        else:
            normal_speed = -force_gain * (target_force[i] - f)
            # barrier: the allowed pressing speed shrinks to zero at the ceiling
            press_limit = max_normal * min(max((ceiling - f) / band, 0.0), 1.0)
            normal_speed = min(max(normal_speed, -press_limit), max_normal)
        twist[0] = position_gain * (target_xy[i, 0] - tip_xy[i, 0])
        twist[1] = position_gain * (target_xy[i, 1] - tip_xy[i, 1])
        twist[2] = normal_speed
        for j in range(3):
            twist[3 + j] = orientation_gain * rotvec[i, j]
        _saturate(twist[0:2], max_linear)
        _saturate(twist[3:6], max_angular)
        for j in range(7):
            posture[j] = nullspace_gain * (home[j] - q[i, j])
        # Damped least squares, one solve for both right-hand sides:
        # dq = J^T y with (J J^T + lambda I) y = twist, plus the null-space part
        # (I - J^+ J) posture = posture - J^T (J J^T + lambda I)^-1 J posture.
        J = jac[i]
        for r in range(6):
            for c in range(6):
                gram[r, c] = np.dot(J[r], J[c])
            gram[r, r] += damping
            rhs[r, 0] = twist[r]
            rhs[r, 1] = np.dot(J[r], posture)
        y = np.linalg.solve(gram, rhs)
        for j in range(7):
            dq = posture[j]
            for r in range(6):
                dq += J[r, j] * (y[r, 0] - y[r, 1])
            target = joint_targets[i, j] + dq * dt
            target = min(max(target, q[i, j] - max_lead), q[i, j] + max_lead)  # anti-windup
            joint_targets[i, j] = min(max(target, q_low[j]), q_high[j])
    return violation


@njit(cache=True)
def _saturate(vector, limit):
    """Scale ``vector`` down to norm ``limit`` in place if longer, keeping its direction."""
    norm = np.sqrt(np.dot(vector, vector))
    if norm > limit:
        vector *= limit / norm
