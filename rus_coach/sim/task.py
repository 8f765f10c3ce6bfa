"""The scanning task: actions to probe targets, the paper's reward, termination.

Reads measurements, never steps physics (dm_control's Task role). Action space
and limits are the paper's (Implementation details): probe x, y in the phantom
plane, roll, pitch, yaw, and normal force fz.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rus_coach.sim.ground_truth import Q_MAX, ground_truth_quality
from rus_coach.sim.phantoms import Phantom

ACTION_NAMES = ("x", "y", "roll", "pitch", "yaw", "fz")
"""Order of the action / target components."""

ACTION_LIMITS = np.array(
    [
        [-0.05, 0.05],  # x (m)
        [-0.03, 0.03],  # y (m)
        [-0.2, 0.2],  # roll (rad)
        [-0.2, 0.2],  # pitch (rad)
        [-0.5, 0.5],  # yaw (rad)
        [5.0, 30.0],  # fz (N)
    ]
)
"""The paper's limits on the probe target, one row (low, high) per component."""

ACTION_MODES = ("increment", "absolute")

OBSERVATION_BOUND = 2.0
"""The proprioceptive observation (measured pose and force scaled by ACTION_LIMITS, so the limits map to -1 and +1)
is clipped to [-2, 2]: x +-0.1 m, y +-0.06 m, roll and pitch +-0.4 rad, yaw +-1 rad, fz -7.5..42.5 N. That is
twice the targets' range, beyond the 35 N force ceiling; tracking overshoot and contact transients stay inside
(|value| < 1.5 in random rollouts), so the clip only makes the bound that the specs declare true."""

NONFINITE_ACTIONS = ("raise", "zero")
"""What the env does with a NaN or infinite action component: refuse the step, or zero the component."""


@dataclass(frozen=True)
class TaskConfig:
    """How actions move the probe target, and how the task is scored."""

    action_mode: str = "increment"
    """'increment': an action in [-1, 1]^6 scales ``max_increment`` and adds it to the target;
    'absolute': the action maps linearly onto ACTION_LIMITS (-1 -> low, +1 -> high)."""
    max_increment: tuple[float, float, float, float, float, float] = (0.005, 0.003, 0.02, 0.02, 0.05, 1.25)
    """Largest per-step change of (x, y, roll, pitch, yaw, fz) in increment mode (m, rad, N)."""
    eta: float = 10.0
    """Bonus for reaching q_max in the reward r_u = eta [q == q_max] + q / q_max (paper: 10)."""
    terminate_quality: int | None = Q_MAX
    """End the episode once the ground-truth quality reaches this value (None: never)."""
    max_episode_steps: int = 50
    """Episode length limit (paper: 50 steps)."""
    nonfinite_actions: str = "raise"
    """'raise': a NaN/inf action component refuses the whole step with a ValueError and changes nothing;
    'zero': such components become 0 (no move in increment mode, mid-range in absolute mode) and the step
    reports ``action_repaired`` (a per-cell key of the TorchRL env, an ``info`` entry of the Gymnasium env)."""

    def __post_init__(self) -> None:
        if self.action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {self.action_mode!r}")
        inc = tuple(self.max_increment)
        if len(inc) != 6 or not all(isinstance(v, (int, float)) and v > 0 for v in inc):
            raise ValueError(f"max_increment must be 6 positive numbers (x, y, roll, pitch, yaw, fz), got {inc!r}")
        if not self.eta >= 0:
            raise ValueError(f"eta must be >= 0, got {self.eta!r}")
        if self.terminate_quality is not None and self.terminate_quality not in range(1, Q_MAX + 1):
            raise ValueError(f"terminate_quality must be None or an int in 1..{Q_MAX}, got {self.terminate_quality!r}")
        if not (isinstance(self.max_episode_steps, int) and self.max_episode_steps > 0):
            raise ValueError(f"max_episode_steps must be a positive int, got {self.max_episode_steps!r}")
        if self.nonfinite_actions not in NONFINITE_ACTIONS:
            raise ValueError(f"nonfinite_actions must be one of {NONFINITE_ACTIONS}, got {self.nonfinite_actions!r}")


def paper_reward(quality, eta: float = 10.0, q_max: int = Q_MAX) -> np.ndarray:
    """Eq. (2) of the paper: r_u = eta * [q == q_max] + q / q_max."""
    quality = np.asarray(quality)
    return eta * (quality == q_max) + quality / q_max


class ScanningTask:
    """Maps actions to probe targets and scores what the probe sees."""

    def __init__(self, phantom: Phantom, config: TaskConfig | None = None) -> None:
        self.phantom = phantom
        self.config = config or TaskConfig()
        self._low, self._high = ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1]
        self._increment = np.asarray(self.config.max_increment, float)

    def checked_action(self, action, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """``action`` of ``shape`` (``(..., 6)``) as a float array [B, 6] and which cells had non-finite components
        zeroed [B] (``nonfinite_actions='zero'``); a wrong shape, or a NaN/inf under 'raise', is a ValueError."""
        action = np.asarray(action, float)
        if action.shape != tuple(shape):
            raise ValueError(
                f"action has shape {action.shape}; expected {tuple(shape)}: one ({', '.join(ACTION_NAMES)}) per cell"
            )
        action = action.reshape(-1, 6)
        bad = ~np.isfinite(action)
        if not bad.any():
            return action, np.zeros(len(action), bool)
        if self.config.nonfinite_actions == "raise":
            cells = "; ".join(
                f"cell {row}: " + ", ".join(f"{ACTION_NAMES[c]}={action[row, c]}" for c in np.flatnonzero(bad[row]))
                for row in np.flatnonzero(bad.any(axis=1))
            )
            raise ValueError(
                f"action is not finite ({cells}); the step was refused and nothing changed. "
                f"Actions must be finite (values outside [-1, 1] are clipped); "
                f"nonfinite_actions='zero' zeroes such components instead"
            )
        return np.where(bad, 0.0, action), bad.any(axis=1)

    def sample_target(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Uniformly random initial targets [n, 6] within the limits (the paper's random start)."""
        return rng.uniform(self._low, self._high, size=(n, 6))

    def next_target(self, target: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Target [B, 6] after applying ``action`` [B, 6] in [-1, 1] (clipped to the limits)."""
        action = np.clip(np.asarray(action, float), -1.0, 1.0)
        if self.config.action_mode == "absolute":
            new = self._low + (action + 1.0) * 0.5 * (self._high - self._low)
        else:
            new = np.asarray(target, float) + action * self._increment
        return np.clip(new, self._low, self._high)

    def quality(self, probe_pose: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Ground-truth quality [B] from measured probe poses [B, 6] (x, y, z, r, p, yw) and forces [B]."""
        return ground_truth_quality(self.phantom, probe_pose[:, [0, 1, 3, 4, 5]], force)

    def reward(self, quality: np.ndarray) -> np.ndarray:
        """Eq. (2) on ``quality`` [B]."""
        return paper_reward(quality, self.config.eta)

    def terminated(self, quality: np.ndarray) -> np.ndarray:
        """Whether each episode ends by reaching the target quality [B]."""
        if self.config.terminate_quality is None:
            return np.zeros(np.shape(quality), bool)
        return np.asarray(quality) >= self.config.terminate_quality

    def observation(self, probe_pose: np.ndarray, force: np.ndarray) -> np.ndarray:
        """Proprioceptive state [B, 6]: measured (x, y, roll, pitch, yaw, fz) scaled to about [-1, 1] (the limits map
        to -1 and +1), clipped to +-OBSERVATION_BOUND."""
        measured = np.concatenate([probe_pose[:, [0, 1, 3, 4, 5]], np.asarray(force)[:, None]], axis=-1)
        scaled = (measured - 0.5 * (self._low + self._high)) / (0.5 * (self._high - self._low))
        return np.clip(scaled, -OBSERVATION_BOUND, OBSERVATION_BOUND)
