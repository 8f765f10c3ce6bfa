"""The batched TorchRL environment over the scanning cells.

``UltrasoundScanEnv`` steps ``batch_size`` independent cells in one process. Each
step maps the action to a probe target (task), lets the hybrid controller track
it for ``policy_dt`` seconds (physics), and scores the result with the
ground-truth quality (task); the bookkeeping lives in ``episodes.py``, shared
with the Gymnasium env. Until the quality network exists, the observation
is proprioceptive and the reward is the paper's eq. (2) on the ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from rus_coach.sim.episodes import ScanningEpisodes
from rus_coach.sim.ground_truth import Q_MAX
from rus_coach.sim.phantoms import PHANTOMS, Phantom
from rus_coach.sim.task import OBSERVATION_BOUND, TaskConfig


@dataclass(frozen=True)
class EnvConfig:
    """Everything that defines a scanning env; ``make_env`` overrides any field by name."""

    phantom: str | Phantom = "p0"
    """Phantom: a name of PHANTOMS ('p0' training, 'p1' with gel layer) or a :class:`Phantom` itself
    (e.g. ``dataclasses.replace(get_phantom('p0'), bladder=...)``)."""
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
    image_size: int = 128
    """Side (pixels) of the B-mode ``image`` observation; 0 leaves images out (faster)."""
    task: TaskConfig = field(default_factory=TaskConfig)
    """Action mode, increments, reward and episode settings."""

    def __post_init__(self) -> None:
        if not isinstance(self.phantom, Phantom) and str(self.phantom).lower() not in PHANTOMS:
            raise ValueError(f"phantom must be a Phantom or one of {sorted(PHANTOMS)}, got {self.phantom!r}")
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
        if not (isinstance(self.image_size, int) and (self.image_size == 0 or self.image_size >= 16)):
            raise ValueError(f"image_size must be 0 (no images) or an int >= 16, got {self.image_size!r}")
        if not self.settle_time >= 0:
            raise ValueError(f"settle_time must be >= 0, got {self.settle_time!r}")


_TASK_FIELDS = {f.name for f in fields(TaskConfig)}
_ENV_FIELDS = {f.name for f in fields(EnvConfig)} - {"task"}


def make_config(phantom: "str | Phantom" = "p0", batch_size: int = 1, seed: int = 0, **overrides) -> EnvConfig:
    """An :class:`EnvConfig` with task fields accepted flat (``action_mode=...``, ``eta=...``)."""
    unknown = set(overrides) - _TASK_FIELDS - _ENV_FIELDS
    if unknown:
        raise ValueError(f"unknown env option(s) {sorted(unknown)}; valid: {sorted(_TASK_FIELDS | _ENV_FIELDS)}")
    task = TaskConfig(**{k: v for k, v in overrides.items() if k in _TASK_FIELDS})
    env_kw = {k: v for k, v in overrides.items() if k in _ENV_FIELDS}
    return EnvConfig(phantom=phantom, batch_size=batch_size, seed=seed, task=task, **env_kw)


class UltrasoundScanEnv(EnvBase):
    """Robotic ultrasound scanning of a bladder phantom, batched over ``config.batch_size`` cells.

    Keys (per cell): ``observation`` [6] (measured pose and force scaled, in +-OBSERVATION_BOUND),
    ``image`` [1, H, W] uint8 B-mode (unless ``image_size=0``), ``probe_pose`` [6] (x, y, z, roll, pitch,
    yaw), ``force`` [1] (N), ``joint_pos`` [7], ``target_pose`` [6] (commanded x, y, roll, pitch, yaw, fz),
    ``quality_gt`` [1] (0..5), ``safety_violation`` [1], ``action_repaired`` [1] (only with
    ``nonfinite_actions='zero'``: whether the step's action had NaN/inf components, zeroed); action [6] in
    [-1, 1] (outside it clipped; NaN/inf refused with a ValueError by default); ``reward`` [1];
    ``done`` / ``terminated`` / ``truncated`` [1].
    """

    batch_locked = True

    def __init__(self, config: EnvConfig | None = None) -> None:
        self.config = config or EnvConfig()
        super().__init__(device="cpu", batch_size=torch.Size([self.config.batch_size]))
        self.episodes = ScanningEpisodes(self.config)
        self.phantom = self.episodes.phantom
        self.task = self.episodes.task
        self._resume_state: dict | None = None  # episodes the next full reset goes on with (continue_episodes)
        self._make_specs()

    def _make_specs(self) -> None:
        b = self.batch_size
        f32 = torch.float32
        self.observation_spec = Composite(
            observation=Bounded(low=-OBSERVATION_BOUND, high=OBSERVATION_BOUND, shape=(*b, 6), dtype=f32),
            probe_pose=Unbounded(shape=(*b, 6), dtype=f32),
            force=Unbounded(shape=(*b, 1), dtype=f32),
            joint_pos=Unbounded(shape=(*b, 7), dtype=f32),
            target_pose=Unbounded(shape=(*b, 6), dtype=f32),
            quality_gt=Bounded(low=0, high=Q_MAX, shape=(*b, 1), dtype=torch.int64),
            safety_violation=Binary(n=1, shape=(*b, 1), dtype=torch.bool),
            shape=b,
        )
        if self.episodes.repairs_actions:
            self.observation_spec["action_repaired"] = Binary(n=1, shape=(*b, 1), dtype=torch.bool)
        if self.config.image_size:
            size = self.config.image_size
            self.observation_spec["image"] = Bounded(low=0, high=255, shape=(*b, 1, size, size), dtype=torch.uint8)
        self.action_spec = Bounded(low=-1.0, high=1.0, shape=(*b, 6), dtype=f32)
        self.reward_spec = Unbounded(shape=(*b, 1), dtype=f32)
        self.done_spec = Composite(
            done=Categorical(2, shape=(*b, 1), dtype=torch.bool),
            terminated=Categorical(2, shape=(*b, 1), dtype=torch.bool),
            truncated=Categorical(2, shape=(*b, 1), dtype=torch.bool),
            shape=b,
        )
        # each output's dtype, for the per-step conversion (the specs do not change after construction)
        self._output_dtypes = {
            **{key: spec.dtype for key, spec in self.observation_spec.items()},
            **{key: spec.dtype for key, spec in self.done_spec.items()},
            "reward": self.reward_spec.dtype,
        }

    def _to_tensordict(self, values: dict) -> TensorDict:
        out = {}
        for key, value in values.items():
            value = np.asarray(value)
            if value.ndim == 1 or key == "image":
                value = value[:, None]
            out[key] = torch.as_tensor(value, dtype=self._output_dtypes[key]).clone()
        return TensorDict(out, batch_size=self.batch_size)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        rows = None
        if tensordict is not None and "_reset" in tensordict.keys():
            rows = np.flatnonzero(tensordict.get("_reset").reshape(-1).cpu().numpy())
        if self._resume_state is not None and (rows is None or len(rows) == self.config.batch_size):
            values, self._resume_state = self.episodes.resume(self._resume_state), None
        else:
            values = self.episodes.reset(rows)
        flag = np.zeros(self.config.batch_size, bool)
        return self._to_tensordict({**values, "done": flag, "terminated": flag, "truncated": flag})

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().cpu().numpy().astype(float)
        values = self.episodes.step(action)
        values["done"] = values["terminated"] | values["truncated"]
        return self._to_tensordict(values)

    def _set_seed(self, seed: int | None) -> None:
        self.episodes.seed(seed)

    # ------------------------------------------------------------------ the env's own API
    # (methods, not properties: a TransformedEnv forwards attribute reads to its base env, not writes)
    def rng_state(self) -> dict:
        """State of the env's single random generator (initial poses), for a checkpoint."""
        return self.episodes.rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        """Restore :meth:`rng_state`."""
        self.episodes.rng.bit_generator.state = state

    def episodes_state(self) -> dict:
        """The episodes under way in every cell, with the generator (``ScanningEpisodes.state_dict``), its arrays
        as tensors (a checkpoint is read with ``weights_only=True``, which loads no NumPy object)."""
        return _as_tensors(self.episodes.state_dict())

    def continue_episodes(self, state: dict) -> None:
        """Make the next reset of all cells go on with the episodes of an :meth:`episodes_state` instead of
        starting new ones: a resumed run's collector, whose first act is a reset, then continues mid-episode."""
        if len(state["cells"]) != self.config.batch_size:
            raise ValueError(
                f"the saved episodes have {len(state['cells'])} cells, this env has {self.config.batch_size}"
            )
        self._resume_state = _as_arrays(state)

    def snapshot(self, row: int = 0) -> dict:
        """Everything of cell ``row`` (physics, controller, target, step count) for :meth:`restore`."""
        return self.episodes.cell_state(row)

    def restore(self, state: dict, row: int = 0) -> None:
        """Put cell ``row`` back into a :meth:`snapshot` (e.g. to replay a corrected trajectory from its start)."""
        self.episodes.restore_cell(row, state)

    def physics(self, row: int = 0):
        """The MuJoCo physics of cell ``row`` (``ScannerPhysics``: model, data, named accessors), e.g. to render it."""
        return self.episodes.scanner.cells[row]


def _as_tensors(value):
    """``value`` with every NumPy array in its dicts and lists as a tensor (of the same dtype)."""
    if isinstance(value, dict):
        return {key: _as_tensors(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_tensors(item) for item in value]
    return torch.from_numpy(value.copy()) if isinstance(value, np.ndarray) else value


def _as_arrays(value):
    """The inverse of :func:`_as_tensors`."""
    if isinstance(value, dict):
        return {key: _as_arrays(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_arrays(item) for item in value]
    return value.numpy().copy() if isinstance(value, torch.Tensor) else value
