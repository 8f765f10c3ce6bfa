"""Episode bookkeeping shared by the TorchRL and Gymnasium envs (NumPy, batched).

Holds the scanning cells, the task, the commanded targets, step counters and the
env's single seeded random generator; turns actions into measured, scored steps.
"""

from __future__ import annotations

import numpy as np

from rus_coach.sim.controller import ControllerConfig
from rus_coach.sim.imaging import BModeSimulator
from rus_coach.sim.phantoms import get_phantom
from rus_coach.sim.scanner import BatchedScanner
from rus_coach.sim.task import ScanningTask


class ScanningEpisodes:
    """Batched episodes on a phantom, driven by a config with the ``EnvConfig`` fields."""

    def __init__(self, config) -> None:
        self.config = config
        self.phantom = get_phantom(config.phantom)
        self.task = ScanningTask(self.phantom, config.task)
        controller = ControllerConfig(control_hz=config.control_hz, force_ceiling=config.force_ceiling)
        self.scanner = BatchedScanner(
            self.phantom, config.batch_size, config.physics_timestep, controller, config.settle_time
        )
        self.targets = np.zeros((config.batch_size, 6))
        self.steps = np.zeros(config.batch_size, dtype=np.int64)
        self.rng = np.random.default_rng(config.seed)
        self.imager = BModeSimulator(self.phantom, config.image_size) if config.image_size else None
        self._last_imaged: tuple | None = None  # (measured pose and force, images, ratings) of the last observation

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
        # the cells left alone keep their image and rating (only the placed ones are measured anew)
        observed = self.observe(reuse_unchanged=len(rows) < self.config.batch_size)
        return self._flag_repairs(observed, np.zeros(self.config.batch_size, bool))

    def resume(self, state: dict) -> dict:
        """Go on with the episodes of a :meth:`state_dict` instead of starting new ones; returns their observation
        as :meth:`reset` returns one (what a resumed run's collector starts from)."""
        self.load_state_dict(state)
        return self._flag_repairs(self.observe(reuse_unchanged=True), np.zeros(self.config.batch_size, bool))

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

    def observe(self, reuse_unchanged: bool = False) -> dict:
        """Current measurements, B-mode images, proprioceptive observation and ground-truth quality [B, ...].

        ``reuse_unchanged``: cells measured exactly as at the last observation keep its image and rating
        (what a partial reset wants: only the placed cells are imaged and scored); a step moves every cell.
        """
        m = self.scanner.measure()
        images, quality = self._imaged(m.probe_pose, m.force, reuse_unchanged)
        return {
            **({} if images is None else {"image": images}),
            "observation": self.task.observation(m.probe_pose, m.force),
            "probe_pose": m.probe_pose,
            "force": m.force,
            "joint_pos": m.joint_pos,
            "target_pose": self.targets.copy(),
            "quality_gt": quality,
            "safety_violation": m.safety_violation,
        }

    def _imaged(
        self, probe_pose: np.ndarray, force: np.ndarray, reuse_unchanged: bool
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """B-mode images [B, H, W] (None without an imager) and ground-truth ratings [B] of the measured poses.

        Both are functions of the measured pose and force alone, so with ``reuse_unchanged`` a cell measured
        exactly as at the last observation keeps its image and rating.
        """
        view = np.concatenate([probe_pose, force[:, None]], axis=1)
        last = self._last_imaged
        if not reuse_unchanged or last is None or last[0].shape != view.shape:
            rows = np.arange(len(view))
        else:
            rows = np.flatnonzero((view != last[0]).any(axis=1))
        if len(rows) == len(view):
            images = None if self.imager is None else self.imager.render(probe_pose[:, [0, 1, 3, 4, 5]], force)
            quality = self.task.quality(probe_pose, force)
        else:
            images = None if self.imager is None else last[1].copy()
            quality = last[2].copy()
            if len(rows):
                poses, forces = probe_pose[rows], force[rows]
                if images is not None:
                    images[rows] = self.imager.render(poses[:, [0, 1, 3, 4, 5]], forces)
                quality[rows] = self.task.quality(poses, forces)
        self._last_imaged = (view, None if images is None else images.copy(), quality.copy())
        return images, quality

    def cell_state(self, row: int) -> dict:
        """Snapshot of one cell (physics, controller, target, step count) for :meth:`restore_cell`."""
        return {**self.scanner.get_state(row), "target": self.targets[row].copy(), "steps": int(self.steps[row])}

    def restore_cell(self, row: int, state: dict) -> None:
        """Put one cell back into a :meth:`cell_state` snapshot."""
        self.scanner.set_state(row, state)
        self.targets[row] = state["target"]
        self.steps[row] = state["steps"]

    def state_dict(self) -> dict:
        """Every cell's snapshot, the random generator and the last observation's images and ratings: all a
        checkpoint needs to go on with the episodes under way (:meth:`load_state_dict`)."""
        last = self._last_imaged
        return {
            "cells": [self.cell_state(row) for row in range(self.config.batch_size)],
            "rng": self.rng.bit_generator.state,
            "last_imaged": None if last is None else {"view": last[0], "images": last[1], "quality": last[2]},
        }

    def load_state_dict(self, state: dict) -> None:
        """Put the episodes back into a :meth:`state_dict`; the next :meth:`observe` with ``reuse_unchanged``
        gives the observation they had (the images and ratings of cells measured as then are not recomputed)."""
        if len(state["cells"]) != self.config.batch_size:
            raise ValueError(
                f"the saved episodes have {len(state['cells'])} cells, this env has {self.config.batch_size}"
            )
        for row, cell in enumerate(state["cells"]):
            self.restore_cell(row, cell)
        self.rng.bit_generator.state = state["rng"]
        last = state["last_imaged"]
        self._last_imaged = None if last is None else (last["view"], last["images"], last["quality"])
