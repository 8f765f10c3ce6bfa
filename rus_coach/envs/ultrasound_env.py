"""The batched TorchRL environment: owns the episode loop over the scanning cells.

``UltrasoundScanEnv`` steps ``batch_size`` independent cells in one process. Each
step maps the action to a probe target (task), lets the hybrid controller track
it for ``policy_dt`` seconds (physics), and scores the result with the
ground-truth quality (task). Until the quality network exists, the observation
is proprioceptive and the reward is the paper's eq. (2) on the ground truth.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from rus_coach.envs.controller import ControllerConfig
from rus_coach.envs.ground_truth import Q_MAX
from rus_coach.envs.phantoms import PHANTOMS, get_phantom
from rus_coach.envs.scanner import BatchedScanner
from rus_coach.envs.task import ScanningTask, TaskConfig


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a scanning env; ``make_env`` overrides any field by name."""

    phantom: str = "p0"
    """Phantom name: one of PHANTOMS ('p0' training, 'p1' with gel layer)."""
    batch_size: int = 1
    """Number of independent cells stepped together."""
    seed: int = 0
    """Seed of the env's single random generator (initial poses)."""
    physics_timestep: float = 0.002
    """Physics step (s): 500 Hz."""
    control_hz: float = 100.0
    """Hybrid controller rate (Hz)."""
    policy_dt: float = 0.1
    """Simulated time per env step (s)."""
    force_ceiling: float = 35.0
    """Hard force limit (N); above it the controller retracts and the step reports a violation."""
    settle_time: float = 0.2
    """Control time (s) after placing the probe at a reset."""
    task: TaskConfig = field(default_factory=TaskConfig)
    """Action mode, increments, reward and episode settings."""

    def __post_init__(self) -> None:
        if str(self.phantom).lower() not in PHANTOMS:
            raise ValueError(f"phantom must be one of {sorted(PHANTOMS)}, got {self.phantom!r}")
        if not (isinstance(self.batch_size, int) and self.batch_size >= 1):
            raise ValueError(f"batch_size must be an int >= 1, got {self.batch_size!r}")
        if not isinstance(self.seed, int):
            raise ValueError(f"seed must be an int, got {self.seed!r}")
        if not 0 < self.physics_timestep <= 0.002:
            raise ValueError(f"physics_timestep must be in (0, 0.002] s (>= 500 Hz), got {self.physics_timestep!r}")
        if not self.control_hz >= 100:
            raise ValueError(f"control_hz must be >= 100, got {self.control_hz!r}")
        ticks = self.policy_dt * self.control_hz
        if not (self.policy_dt > 0 and abs(ticks - round(ticks)) < 1e-6 and round(ticks) >= 1):
            raise ValueError(f"policy_dt must be a positive multiple of 1/control_hz, got {self.policy_dt!r}")
        if not self.force_ceiling > 30.0:
            raise ValueError(f"force_ceiling must exceed the 30 N force limit, got {self.force_ceiling!r}")
        if not self.settle_time >= 0:
            raise ValueError(f"settle_time must be >= 0, got {self.settle_time!r}")


_TASK_FIELDS = {f.name for f in fields(TaskConfig)}
_ENV_FIELDS = {f.name for f in fields(EnvConfig)} - {"task"}


def make_config(phantom: str = "p0", batch_size: int = 1, seed: int = 0, **overrides) -> EnvConfig:
    """An :class:`EnvConfig` with task fields accepted flat (``action_mode=...``, ``eta=...``)."""
    unknown = set(overrides) - _TASK_FIELDS - _ENV_FIELDS
    if unknown:
        raise ValueError(f"unknown env option(s) {sorted(unknown)}; valid: {sorted(_TASK_FIELDS | _ENV_FIELDS)}")
    task = TaskConfig(**{k: v for k, v in overrides.items() if k in _TASK_FIELDS})
    env_kw = {k: v for k, v in overrides.items() if k in _ENV_FIELDS}
    return EnvConfig(phantom=phantom, batch_size=batch_size, seed=seed, task=task, **env_kw)


class UltrasoundScanEnv(EnvBase):
    """Robotic ultrasound scanning of a bladder phantom, batched over ``config.batch_size`` cells.

    Keys (per cell): ``observation`` [6], ``probe_pose`` [6] (x, y, z, roll, pitch, yaw),
    ``force`` [1] (N), ``joint_pos`` [7], ``target_pose`` [6] (commanded x, y, roll,
    pitch, yaw, fz), ``quality_gt`` [1] (0..5), ``safety_violation`` [1]; action [6] in
    [-1, 1]; ``reward`` [1]; ``done`` / ``terminated`` / ``truncated`` [1].
    """

    batch_locked = True

    def __init__(self, config: EnvConfig | None = None) -> None:
        self.config = config or EnvConfig()
        cfg = self.config
        super().__init__(device="cpu", batch_size=torch.Size([cfg.batch_size]))
        self.phantom = get_phantom(cfg.phantom)
        self.task = ScanningTask(self.phantom, cfg.task)
        controller = ControllerConfig(control_hz=cfg.control_hz, force_ceiling=cfg.force_ceiling)
        self.scanner = BatchedScanner(self.phantom, cfg.batch_size, cfg.physics_timestep, controller,
                                      cfg.settle_time)
        self._targets = np.zeros((cfg.batch_size, 6))
        self._steps = np.zeros(cfg.batch_size, dtype=np.int64)
        self.rng = np.random.default_rng(cfg.seed)
        self._make_specs()

    # ------------------------------------------------------------------ specs
    def _make_specs(self) -> None:
        b = self.batch_size
        f32 = torch.float32
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*b, 6), dtype=f32),
            probe_pose=Unbounded(shape=(*b, 6), dtype=f32),
            force=Unbounded(shape=(*b, 1), dtype=f32),
            joint_pos=Unbounded(shape=(*b, 7), dtype=f32),
            target_pose=Unbounded(shape=(*b, 6), dtype=f32),
            quality_gt=Bounded(low=0, high=Q_MAX, shape=(*b, 1), dtype=torch.int64),
            safety_violation=Binary(n=1, shape=(*b, 1), dtype=torch.bool),
            shape=b,
        )
        self.action_spec = Bounded(low=-1.0, high=1.0, shape=(*b, 6), dtype=f32)
        self.reward_spec = Unbounded(shape=(*b, 1), dtype=f32)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*b, 1), dtype=torch.bool),
            terminated=Categorical(2, shape=(*b, 1), dtype=torch.bool),
            truncated=Categorical(2, shape=(*b, 1), dtype=torch.bool),
            shape=b,
        )

    # ------------------------------------------------------------------ loop
    def _observe(self) -> tuple[dict, np.ndarray]:
        m = self.scanner.measure()
        quality = self.task.quality(m.probe_pose, m.force)
        obs = {
            "observation": self.task.observation(m.probe_pose, m.force),
            "probe_pose": m.probe_pose,
            "force": m.force[:, None],
            "joint_pos": m.joint_pos,
            "target_pose": self._targets,
            "quality_gt": quality[:, None],
            "safety_violation": m.safety_violation[:, None],
        }
        out = {}
        for key, value in obs.items():
            dtype = self.observation_spec[key].dtype
            out[key] = torch.as_tensor(np.asarray(value), dtype=dtype).clone()
        return out, quality

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        rows = np.arange(self.config.batch_size)
        if tensordict is not None and "_reset" in tensordict.keys():
            rows = rows[tensordict.get("_reset").reshape(-1).cpu().numpy()]
        if len(rows):
            self._targets[rows] = self.task.sample_target(self.rng, len(rows))
            self._steps[rows] = 0
            self.scanner.place(rows, self._targets[rows])
        obs, _ = self._observe()
        flag = torch.zeros((*self.batch_size, 1), dtype=torch.bool)
        return TensorDict({**obs, "done": flag.clone(), "terminated": flag.clone(), "truncated": flag.clone()},
                          batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().cpu().numpy().astype(float)
        self._targets = self.task.next_target(self._targets, action)
        self.scanner.step(self._targets, self.config.policy_dt)
        self._steps += 1
        obs, quality = self._observe()
        terminated = self.task.terminated(quality)
        truncated = self._steps >= self.config.task.max_episode_steps
        reward = self.task.reward(quality)
        return TensorDict(
            {
                **obs,
                "reward": torch.as_tensor(reward, dtype=torch.float32)[:, None],
                "terminated": torch.as_tensor(terminated)[:, None],
                "truncated": torch.as_tensor(truncated & ~terminated)[:, None],
                "done": torch.as_tensor(terminated | truncated)[:, None],
            },
            batch_size=self.batch_size,
        )

    def _set_seed(self, seed: int | None) -> None:
        self.rng = np.random.default_rng(seed)

    # ------------------------------------------------------------------ helpers for later parts
    def cell_state(self, row: int) -> dict:
        """Snapshot of one cell (physics, controller, target, step count) for :meth:`restore_cell`."""
        return {**self.scanner.get_state(row), "target": self._targets[row].copy(), "steps": int(self._steps[row])}

    def restore_cell(self, row: int, state: dict) -> None:
        """Put one cell back into a :meth:`cell_state` snapshot."""
        self.scanner.set_state(row, state)
        self._targets[row] = state["target"]
        self._steps[row] = state["steps"]


def make_env(phantom: str = "p0", batch_size: int = 1, seed: int = 0, **overrides) -> UltrasoundScanEnv:
    """A batched TorchRL scanning env on ``phantom`` ('p0' or 'p1').

    ``overrides`` set any :class:`EnvConfig` or :class:`TaskConfig` field by name,
    e.g. ``make_env("p1", 16, seed=3, action_mode="absolute", policy_dt=0.2)``;
    unknown names raise ``ValueError`` listing the valid ones.
    """
    return UltrasoundScanEnv(make_config(phantom, batch_size, seed, **overrides))


def config_dict(config: EnvConfig) -> dict:
    """Plain-dict view of a config (for logging)."""
    return asdict(config)
