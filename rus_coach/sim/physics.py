"""Physics of the scanning cell: one MuJoCo model/data pair with named accessors.

Like dm_control's ``Physics``, this class only exposes the simulator state in
task terms (probe pose, wrist wrench, contact force, joints); it knows nothing
about rewards or actions. The hybrid controller (``controller.py``) drives it,
the task (``task.py``) reads it.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from rus_coach.sim.geometry import probe_pose_from
from rus_coach.sim.phantoms import Phantom
from rus_coach.sim.scene import build_mjcf, layer_joint_names

ARM_JOINTS = tuple(f"right_j{i}" for i in range(7))
"""The arm's joint names, base to wrist (Sawyer naming)."""

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class ScannerPhysics:
    """MuJoCo model and data of the arm, probe and phantom.

    Args:
        phantom: the phantom on the table.
        timestep: physics time step (s); 0.002 gives the 500 Hz the controller expects.
    """

    def __init__(self, phantom: Phantom, timestep: float = 0.002) -> None:
        if not 0 < timestep <= 0.002:
            raise ValueError(f"timestep must be in (0, 0.002] s (physics >= 500 Hz), got {timestep!r}")
        self.phantom = phantom
        self.model = mujoco.MjModel.from_xml_string(build_mjcf(phantom, timestep))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in ARM_JOINTS])
        if np.all(np.diff(self._arm_qpos) == 1):
            self._arm_qpos = slice(int(self._arm_qpos[0]), int(self._arm_qpos[-1]) + 1)
        self._arm_dof = np.array([m.jnt_dofadr[m.joint(j).id] for j in ARM_JOINTS])
        if np.all(np.diff(self._arm_dof) == 1):  # contiguous: slice views instead of gathers
            self._arm_dof = slice(int(self._arm_dof[0]), int(self._arm_dof[-1]) + 1)
        self._layer_qpos = np.array([m.jnt_qposadr[m.joint(j).id] for j in layer_joint_names(phantom)])
        self._tip = m.site("probe_tip").id
        self._ft = m.site("ft_sensor").id
        self._force_adr = m.sensor_adr[m.sensor("ft_force").id]
        self._torque_adr = m.sensor_adr[m.sensor("ft_torque").id]
        probe_body = m.body("probe").id
        self._tool_weight = m.body_subtreemass[probe_body] * -m.opt.gravity  # force the wrist carries at rest
        self._face_geom = m.geom("probe_face").id
        self.joint_limits = np.stack([m.jnt_range[m.joint(j).id] for j in ARM_JOINTS])
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._jac = np.zeros((6, 7))
        self._state = np.zeros(mujoco.mj_stateSize(m, _STATE))
        self._quat, self._quat_error = np.zeros(4), np.zeros(4)

    # ------------------------------------------------------------------ accessors
    @property
    def timestep(self) -> float:
        """Physics time step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    def joint_pos(self) -> np.ndarray:
        """Arm joint angles [7] (rad)."""
        return self.data.qpos[self._arm_qpos].copy()

    def joint_pos_view(self) -> np.ndarray:
        """:meth:`joint_pos` without a copy where the joints are contiguous (for the control loop; do not write)."""
        return self.data.qpos[self._arm_qpos]

    def posed_copy(self, joint_pos) -> mujoco.MjData:
        """A copy of the cell's state with the arm at ``joint_pos`` [7] (rad), kinematics updated: a recorded
        step, to render without touching the simulation."""
        data = copy.copy(self.data)
        data.qpos[self._arm_qpos] = np.asarray(joint_pos, float)
        mujoco.mj_kinematics(self.model, data)
        return data

    def joint_vel(self) -> np.ndarray:
        """Arm joint velocities [7] (rad/s)."""
        return self.data.qvel[self._arm_dof].copy()

    def tip_position(self) -> np.ndarray:
        """Centre of the array face [3] in the phantom frame (m)."""
        return self.data.site_xpos[self._tip].copy()

    def tip_position_view(self) -> np.ndarray:
        """Read-only view of :meth:`tip_position` without a copy (for the control loop)."""
        return self.data.site_xpos[self._tip]

    def tip_rotation_flat(self) -> np.ndarray:
        """View of the tip orientation as 9 row-major numbers (for the control loop)."""
        return self.data.site_xmat[self._tip]

    def tip_rotation(self) -> np.ndarray:
        """Orientation [3, 3] of the probe-tip frame (x lateral, y elevation, z beam)."""
        return self.data.site_xmat[self._tip].reshape(3, 3).copy()

    def tip_rotation_error(self, target_quat: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Rotation vector [3] (axis * angle, phantom frame) taking the tip's orientation to the unit quaternion
        ``target_quat``, written into ``out`` (MuJoCo's quaternion arithmetic; for the control and IK loops)."""
        mujoco.mju_mat2Quat(self._quat, self.data.site_xmat[self._tip])
        mujoco.mju_negQuat(self._quat, self._quat)
        mujoco.mju_mulQuat(self._quat_error, target_quat, self._quat)
        mujoco.mju_quat2Vel(out, self._quat_error, 1.0)
        return out

    def probe_pose(self) -> np.ndarray:
        """Probe pose [6] = (x, y, z, roll, pitch, yaw) of the face centre in the phantom frame."""
        return probe_pose_from(self.tip_position(), self.tip_rotation())

    def wrist_wrench(self) -> tuple[np.ndarray, np.ndarray]:
        """External force [3] (N) on the probe and raw wrist torque [3] (N m), phantom frame.

        Read from the wrist force-torque sensor (what the wrist applies to the
        probe), rotated into the phantom frame. The force is compensated for the
        probe's own weight, as a tool-load calibration would, so it is the force
        the surroundings (the phantom) exert on the probe; the torque is not.
        """
        rot = self.data.site_xmat[self._ft].reshape(3, 3)
        sensed = rot @ self.data.sensordata[self._force_adr : self._force_adr + 3]
        torque = rot @ self.data.sensordata[self._torque_adr : self._torque_adr + 3]
        return self._tool_weight - sensed, torque

    def contact_force(self) -> float:
        """Normal force fz (N) with which the probe presses on the phantom, along the surface normal.

        Equal to the upward reaction the phantom exerts on the probe; 0 without contact.
        """
        z = self.data.site_xmat[self._ft].tolist()[6:9]  # third row: z of the site axes in the phantom frame
        sensed = self.data.sensordata[self._force_adr : self._force_adr + 3].tolist()
        return float(self._tool_weight[2]) - (z[0] * sensed[0] + z[1] * sensed[1] + z[2] * sensed[2])

    def in_contact(self) -> bool:
        """Whether the array face touches the phantom (any active contact)."""
        d = self.data
        for i in range(d.ncon):
            if self._face_geom in (d.contact[i].geom1, d.contact[i].geom2):
                return True
        return False

    def layer_positions(self) -> np.ndarray:
        """Spring deflections [n_layers] of the phantom layers (m, negative = compressed), top first."""
        return self.data.qpos[self._layer_qpos].copy()

    def tip_jacobian(self) -> np.ndarray:
        """Jacobian [6, 7] of the face centre's (linear, angular) velocity w.r.t. the arm joints."""
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._tip)
        self._jac[:3] = self._jacp[:, self._arm_dof]
        self._jac[3:] = self._jacr[:, self._arm_dof]
        return self._jac

    # ------------------------------------------------------------------ commands & stepping
    def set_joint_targets(self, q: np.ndarray) -> None:
        """Position-servo targets [7] of the arm's joint actuators (rad)."""
        self.data.ctrl[:] = q

    def step(self, n: int = 1) -> None:
        """Advance the simulation by ``n`` physics steps."""
        mujoco.mj_step(self.model, self.data, nstep=n)

    def forward(self) -> None:
        """Recompute derived quantities (poses, sensors) for the current state."""
        mujoco.mj_forward(self.model, self.data)

    def get_state(self) -> np.ndarray:
        """Full integration state (time, qpos, qvel, ctrl, warm start...) as a flat copy."""
        mujoco.mj_getState(self.model, self.data, self._state, _STATE)
        return self._state.copy()

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state` and recompute derived quantities."""
        mujoco.mj_setState(self.model, self.data, np.asarray(state, float), _STATE)
        self.forward()

    # ------------------------------------------------------------------ placement
    def place(self, q: np.ndarray, layer_positions: np.ndarray) -> None:
        """Set arm joints and layer deflections at rest (zero velocity), servo targets on ``q``."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._arm_qpos] = q
        self.data.qpos[self._layer_qpos] = layer_positions
        self.data.ctrl[:] = q
        self.forward()

    def solve_ik(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        q_seed: np.ndarray,
        iterations: int = 100,
        tol: float = 1e-7,
        posture: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint angles placing the face centre at ``position`` with tip frame ``rotation``.

        Damped least squares on the kinematics only (the simulation state is left
        as it was); the redundant degree of freedom is pulled towards ``posture``
        (default: ``q_seed``) in the Jacobian's null space. Stays within joint limits.
        Stops when the pose is within ``tol`` and the posture pull has died out, or
        when the iteration has reached its fixed point (no joint moves by more than
        1e-12 rad: the damping leaves about a micrometre of error there), after at
        most ``iterations`` steps.
        """
        posture = np.asarray(q_seed if posture is None else posture, float)
        d, m = self.data, self.model
        saved = d.qpos.copy()
        q = np.array(q_seed, float)
        target_quat, err = np.zeros(4), np.zeros(6)
        mujoco.mju_mat2Quat(target_quat, np.asarray(rotation, float).reshape(-1))
        damping, identity = 1e-6 * np.eye(6), np.eye(7)
        low, high = self.joint_limits[:, 0], self.joint_limits[:, 1]
        for _ in range(iterations):
            d.qpos[self._arm_qpos] = q
            mujoco.mj_kinematics(m, d)
            err[:3] = position - d.site_xpos[self._tip]
            self.tip_rotation_error(target_quat, err[3:])
            mujoco.mj_comPos(m, d)
            jac = self.tip_jacobian()
            pinv = jac.T @ np.linalg.inv(jac @ jac.T + damping)
            null = (identity - pinv @ jac) @ (posture - q)
            if err @ err < tol**2 and null @ null < 1e-8:
                break
            q, previous = np.clip(q + pinv @ err + 0.5 * null, low, high), q
            if np.abs(q - previous).max() <= 1e-12:
                break
        d.qpos[:] = saved
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        return q
