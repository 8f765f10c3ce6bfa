"""A batch of independent scanning cells stepped in one process.

Each cell has its own MuJoCo model and data, built from one phantom; one hybrid
controller drives them all, so the control law's arithmetic runs once per tick
for the batch. This is the physics side the env drives: it places the probe,
tracks targets for one policy step, and reports measurements as NumPy arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rus_coach.sim.controller import ControllerConfig, HybridForcePositionController, checked_rows
from rus_coach.sim.geometry import probe_pose_from, probe_rotation
from rus_coach.sim.phantoms import Phantom
from rus_coach.sim.physics import ScannerPhysics

_HOME_SEED = np.array([0.0, 0.3, 0.0, 1.9, 0.0, 0.94, 0.0])


@dataclass(frozen=True)
class Measurements:
    """What the cells report after a step or reset, batched [B, ...]."""

    probe_pose: np.ndarray
    """[B, 6] (x, y, z, roll, pitch, yaw) of the array face in the phantom frame."""
    force: np.ndarray
    """[B] normal force from the wrist F/T sensor (N)."""
    joint_pos: np.ndarray
    """[B, 7] arm joint angles (rad)."""
    peak_force: np.ndarray
    """[B] highest force measured during the step (N)."""
    safety_violation: np.ndarray
    """[B] whether the force ceiling was exceeded during the step."""


class BatchedScanner:
    """``batch_size`` scanning cells on ``phantom``.

    Args:
        phantom: the phantom every cell scans.
        batch_size: number of cells.
        physics_timestep: physics step (s).
        controller: hybrid controller gains and limits.
        settle_time: control time (s) spent after placing the probe at a reset.
    """

    def __init__(
        self,
        phantom: Phantom,
        batch_size: int,
        physics_timestep: float = 0.002,
        controller: ControllerConfig | None = None,
        settle_time: float = 0.2,
    ) -> None:
        self.phantom = phantom
        self.cells = [ScannerPhysics(phantom, physics_timestep) for _ in range(batch_size)]
        first = self.cells[0]
        surface = np.array([0.0, 0.0, phantom.surface_z])
        self.home = first.solve_ik(surface, probe_rotation(0.0, 0.0, 0.0), _HOME_SEED, iterations=400)
        self.controller = HybridForcePositionController(self.cells, self.home, controller)
        self.settle_time = settle_time
        self._peak = np.zeros(batch_size)
        self._violation = np.zeros(batch_size, bool)

    @property
    def batch_size(self) -> int:
        return len(self.cells)

    def place(self, rows, targets: np.ndarray) -> None:
        """Put cells ``rows`` at rest in contact at ``targets`` [len(rows), 6], then settle under control.

        The face is placed where the target force would hold it (each layer's
        spring pre-compressed by force / stiffness), so settling is short.
        """
        rows = checked_rows(rows, self.batch_size)  # before any cell moves
        targets = np.asarray(targets, float).reshape(len(rows), 6)
        for row, target in zip(rows, targets):
            cell = self.cells[row]
            force = target[5]
            position = np.array([target[0], target[1], float(self.phantom.tip_height(force))])
            q = cell.solve_ik(position, probe_rotation(*target[2:5]), self.home, posture=self.home)
            cell.place(q, np.array([-force / layer.stiffness for layer in self.phantom.layers]))
        if len(rows):  # the placed cells settle together; the others stand still
            self.controller.reset(rows)
            self.controller.set_target(targets[:, :5], targets[:, 5], rows)
            self._peak[rows], self._violation[rows] = self.controller.run(self.settle_time, rows)

    def step(self, targets: np.ndarray, duration: float) -> None:
        """Track ``targets`` [B, 6] = (x, y, roll, pitch, yaw, fz) for ``duration`` seconds in every cell."""
        targets = np.asarray(targets, float).reshape(self.batch_size, 6)
        self.controller.set_target(targets[:, :5], targets[:, 5])
        self._peak, self._violation = self.controller.run(duration)

    def measure(self) -> Measurements:
        """Current measurements of every cell (peak force and violation refer to the last step/placement)."""
        for cell in self.cells:
            cell.forward()
        positions = np.stack([c.tip_position_view() for c in self.cells])
        rotations = np.stack([c.tip_rotation_flat() for c in self.cells]).reshape(-1, 3, 3)
        return Measurements(
            probe_pose=probe_pose_from(positions, rotations),  # ScannerPhysics.probe_pose, for all cells at once
            force=np.array([c.contact_force() for c in self.cells]),
            joint_pos=np.stack([c.joint_pos() for c in self.cells]),
            peak_force=self._peak.copy(),
            safety_violation=self._violation.copy(),
        )

    def get_state(self, row: int) -> dict:
        """Snapshot of one cell (physics, controller, and the peak force and violation of its last step) for
        :meth:`set_state`."""
        return {
            "physics": self.cells[row].get_state(),
            "controller": self.controller.state(row),
            "peak_force": float(self._peak[row]),
            "safety_violation": bool(self._violation[row]),
        }

    def set_state(self, row: int, state: dict) -> None:
        """Restore one cell from :meth:`get_state` (e.g. to replay a corrected trajectory)."""
        self.cells[row].set_state(state["physics"])
        self.controller.set_state(row, state["controller"])
        self._peak[row], self._violation[row] = state["peak_force"], state["safety_violation"]
