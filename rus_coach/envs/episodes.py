"""Episode bookkeeping shared by the TorchRL and Gymnasium envs (NumPy, batched).

Holds the scanning cells, the task, the commanded targets, step counters and the
env's single seeded random generator; turns actions into measured, scored steps.
"""

from __future__ import annotations

import numpy as np

from rus_coach.envs.controller import ControllerConfig
from rus_coach.envs.imaging import BModeSimulator
from rus_coach.envs.phantoms import get_phantom
from rus_coach.envs.scanner import BatchedScanner
from rus_coach.envs.task import ScanningTask


class ScanningEpisodes:
    """Batched episodes on a phantom, driven by a config with the ``EnvConfig`` fields."""

    def __init__(self, config) -> None:
        self.config = config
        self.phantom = get_phantom(config.phantom)
        self.task = ScanningTask(self.phantom, config.task)
        controller = ControllerConfig(control_hz=config.control_hz, force_ceiling=config.force_ceiling)
        self.scanner = BatchedScanner(self.phantom, config.batch_size, config.physics_timestep, controller,
                                      config.settle_time)
        self.targets = np.zeros((config.batch_size, 6))
        self.steps = np.zeros(config.batch_size, dtype=np.int64)
        self.rng = np.random.default_rng(config.seed)
        self.imager = BModeSimulator(self.phantom, config.image_size) if config.image_size else None

    def seed(self, seed: int | None) -> None:
        """Re-create the random generator (the only source of randomness)."""
        self.rng = np.random.default_rng(seed)

    def reset(self, rows=None) -> dict:
        """Start new episodes in ``rows`` (default all) at uniformly random targets; observe all cells."""
        rows = np.arange(self.config.batch_size) if rows is None else np.asarray(rows, dtype=np.int64)
        if len(rows):
            self.targets[rows] = self.task.sample_target(self.rng, len(rows))
            self.steps[rows] = 0
            self.scanner.place(rows, self.targets[rows])
        return self._flag_repairs(self.observe(), np.zeros(self.config.batch_size, bool))

    @property
    def repairs_actions(self) -> bool:
        """Whether non-finite action components are zeroed (and each step reports ``action_repaired``)."""
        return self.task.config.nonfinite_actions == "zero"

    def step(self, action, shape: tuple[int, ...] | None = None) -> dict:
        """Apply actions [B, 6] (given in ``shape``, default (B, 6)); returns observations plus reward, terminated,
        truncated [B] (and ``action_repaired`` [B] when non-finite components are zeroed).

        The action is checked before anything changes: a wrong shape, or a NaN/inf under
        ``nonfinite_actions='raise'``, is a ValueError that leaves every cell, counter and the generator as they were.
        """
        action, repaired = self.task.checked_action(action, shape or (self.config.batch_size, 6))
        self.targets = self.task.next_target(self.targets, action)
        self.scanner.step(self.targets, self.config.policy_dt)
        self.steps += 1
        out = self.observe()
        quality = out["quality_gt"]
        terminated = self.task.terminated(quality)
        out["reward"] = self.task.reward(quality)
        out["terminated"] = terminated
        out["truncated"] = (self.steps >= self.config.task.max_episode_steps) & ~terminated
        return self._flag_repairs(out, repaired)

    def _flag_repairs(self, out: dict, repaired: np.ndarray) -> dict:
        if self.repairs_actions:
            out["action_repaired"] = repaired
        return out

    def observe(self) -> dict:
        """Current measurements, B-mode images, proprioceptive observation and ground-truth quality [B, ...]."""
        m = self.scanner.measure()
        images = {}
        if self.imager is not None:
            images["image"] = self.imager.render(m.probe_pose[:, [0, 1, 3, 4, 5]], m.force)
        return {
            **images,
            "observation": self.task.observation(m.probe_pose, m.force),
            "probe_pose": m.probe_pose,
            "force": m.force,
            "joint_pos": m.joint_pos,
            "target_pose": self.targets.copy(),
            "quality_gt": self.task.quality(m.probe_pose, m.force),
            "safety_violation": m.safety_violation,
        }

    def cell_state(self, row: int) -> dict:
        """Snapshot of one cell (physics, controller, target, step count) for :meth:`restore_cell`."""
        return {**self.scanner.get_state(row), "target": self.targets[row].copy(), "steps": int(self.steps[row])}

    def restore_cell(self, row: int, state: dict) -> None:
        """Put one cell back into a :meth:`cell_state` snapshot."""
        self.scanner.set_state(row, state)
        self.targets[row] = state["target"]
        self.steps[row] = state["steps"]
