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

from dataclasses import dataclass

import mujoco
import numpy as np

from rus_coach.envs.geometry import probe_rotation
from rus_coach.envs.physics import ScannerPhysics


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
    """Tracks a probe target (x, y, roll, pitch, yaw) and a normal-force target on a physics.

    Args:
        physics: the scanning cell to drive.
        home: joint posture [7] the null-space motion returns to.
        config: gains and limits.
    """

    def __init__(self, physics: ScannerPhysics, home: np.ndarray, config: ControllerConfig | None = None) -> None:
        self.physics = physics
        self.config = config or ControllerConfig()
        self.home = np.asarray(home, float)
        substeps = round(1.0 / (self.config.control_hz * physics.timestep))
        if substeps < 1 or abs(substeps * physics.timestep * self.config.control_hz - 1.0) > 1e-6:
            raise ValueError(
                f"control_hz={self.config.control_hz} must divide the physics rate {1 / physics.timestep:g} Hz"
            )
        self.substeps = substeps
        self.dt = substeps * physics.timestep
        self._alpha = self.dt / (self.config.force_filter_tau + self.dt)
        self._damping = self.config.damping * np.eye(6)
        self._q_low, self._q_high = physics.joint_limits[:, 0].copy(), physics.joint_limits[:, 1].copy()
        self._twist = np.zeros(6)
        self._quat, self._quat_err, self._target_quat = np.zeros(4), np.zeros(4), np.zeros(4)
        self._rotvec = np.zeros(3)
        self._y_task, self._y_null = np.zeros(6), np.zeros(6)
        self._target_position = physics.tip_position()[:2]
        self._target_rotation = physics.tip_rotation()
        mujoco.mju_mat2Quat(self._target_quat, self._target_rotation.reshape(-1))
        self.target_force = 0.0
        self.reset()

    def reset(self) -> None:
        """Take the current joint angles as servo targets and the current force as filter state."""
        self.joint_targets = self.physics.joint_pos()
        self.force = self._measured = self.physics.contact_force()

    def set_target(self, pose, force: float) -> None:
        """Track ``pose`` = (x, y, roll, pitch, yaw) in the phantom frame and normal ``force`` (N)."""
        pose = np.asarray(pose, float)
        self._target_position = pose[:2].copy()
        self._target_rotation = probe_rotation(pose[2], pose[3], pose[4])
        mujoco.mju_mat2Quat(self._target_quat, self._target_rotation.reshape(-1))
        self.target_force = float(force)

    def state(self) -> dict:
        """Controller state to save beside the physics state."""
        return {"joint_targets": self.joint_targets.copy(), "force": self.force, "measured": self._measured,
                "target_position": self._target_position.copy(),
                "target_rotation": self._target_rotation.copy(), "target_force": self.target_force}

    def set_state(self, state: dict) -> None:
        """Restore a :meth:`state` snapshot."""
        self.joint_targets = state["joint_targets"].copy()
        self.force = float(state["force"])
        self._measured = float(state["measured"])
        self._target_position = state["target_position"].copy()
        self._target_rotation = state["target_rotation"].copy()
        mujoco.mju_mat2Quat(self._target_quat, self._target_rotation.reshape(-1))
        self.target_force = float(state["target_force"])

    def _orientation_error(self) -> np.ndarray:
        """Rotation vector (phantom frame) from the current tip orientation to the target."""
        mujoco.mju_mat2Quat(self._quat, self.physics.tip_rotation_flat())
        mujoco.mju_negQuat(self._quat, self._quat)
        mujoco.mju_mulQuat(self._quat_err, self._target_quat, self._quat)
        mujoco.mju_quat2Vel(self._rotvec, self._quat_err, 1.0)
        return self._rotvec

    def tick(self) -> tuple[float, bool]:
        """One control period: update joint targets, step physics.

        Returns the force measured at the end of the period (the F/T sensor is
        sampled at the control rate) and whether the ceiling was exceeded.
        """
        cfg, phys = self.config, self.physics
        self.force += self._alpha * (self._measured - self.force)
        violation = self.force > cfg.force_ceiling
        if violation:
            normal_speed = cfg.approach_speed + cfg.retract_gain * (self.force - cfg.force_ceiling)
        elif self.force < cfg.contact_threshold:
            normal_speed = -cfg.approach_speed
        else:
            normal_speed = -cfg.force_gain * (self.target_force - self.force)
            # barrier: the allowed pressing speed shrinks to zero at the ceiling
            press_limit = cfg.max_normal_speed * min(max((cfg.force_ceiling - self.force) / cfg.ceiling_band, 0.0), 1.0)
            normal_speed = min(max(normal_speed, -press_limit), cfg.max_normal_speed)
        twist = self._twist
        twist[:2] = _saturate(cfg.position_gain * (self._target_position - phys.tip_position_view()[:2]),
                              cfg.max_linear_speed)
        twist[2] = normal_speed
        twist[3:] = _saturate(cfg.orientation_gain * self._orientation_error(), cfg.max_angular_speed)
        jac = phys.tip_jacobian()
        q = phys.joint_pos()
        posture = cfg.nullspace_gain * (self.home - q)
        # Damped least squares, one factorisation for both right-hand sides:
        # dq = J^T y with (J J^T + lambda I) y = twist, plus the null-space part
        # (I - J^+ J) posture = posture - J^T (J J^T + lambda I)^-1 J posture.
        gram = jac @ jac.T + self._damping
        mujoco.mju_cholFactor(gram, 0.0)
        mujoco.mju_cholSolve(self._y_task, gram, twist)
        mujoco.mju_cholSolve(self._y_null, gram, jac @ posture)
        dq = jac.T @ (self._y_task - self._y_null) + posture
        targets = self.joint_targets + dq * self.dt
        targets = np.minimum(np.maximum(targets, q - cfg.max_target_lead), q + cfg.max_target_lead)
        self.joint_targets = np.minimum(np.maximum(targets, self._q_low), self._q_high)
        phys.set_joint_targets(self.joint_targets)
        phys.step(self.substeps)
        self._measured = phys.contact_force()
        return self._measured, bool(violation or self._measured > cfg.force_ceiling)

    def run(self, duration: float) -> tuple[float, bool]:
        """Control for ``duration`` seconds. Returns (peak measured force, any safety violation)."""
        peak, violated = 0.0, False
        for _ in range(max(1, round(duration / self.dt))):
            p, v = self.tick()
            peak, violated = max(peak, p), violated or v
        return peak, violated


def _saturate(vector: np.ndarray, limit: float) -> np.ndarray:
    """Scale ``vector`` down to norm ``limit`` if longer, keeping its direction."""
    norm = float(np.sqrt(vector @ vector))
    return vector if norm <= limit else vector * (limit / norm)
