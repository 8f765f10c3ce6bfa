"""Reference policies that need no learning: the scripted sonographer (the task's ceiling) and a random one.

Both are TorchRL modules (``in_keys`` -> ``action``), so the evaluation protocol
(:func:`rus_coach.evaluate.evaluate_policy`) and ``env.rollout`` run them like a
trained actor.

* :class:`ScriptedSonographer` knows the phantom's ground-truth optimum and moves
  the commanded target towards it as fast as the increments allow: what no
  image-based policy can beat.
* :class:`RandomPolicy` draws uniform actions from one seeded generator.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from rus_coach.sim.phantoms import Phantom, get_phantom
from rus_coach.sim.task import TaskConfig


def scripted_action(target_pose: np.ndarray, optimum: np.ndarray, max_increment) -> np.ndarray:
    """Increment action [B, 6] that moves the target towards ``optimum`` as fast as allowed."""
    return np.clip((optimum - np.asarray(target_pose, float)) / np.asarray(max_increment), -1.0, 1.0)


class ScriptedSonographer(TensorDictModuleBase):
    """Reads the commanded ``target_pose`` and writes the :func:`scripted_action` to ``phantom``'s optimum.

    Args:
        phantom: the phantom (or its name) whose optimum it steers to.
        max_increment: the env's per-step increments (``TaskConfig.max_increment``).
    """

    in_keys = ["target_pose"]
    out_keys = ["action"]

    def __init__(self, phantom: "Phantom | str", max_increment=TaskConfig().max_increment) -> None:
        super().__init__()
        self.optimum = get_phantom(phantom).optimal_pose
        self.max_increment = np.asarray(max_increment, float)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        target = tensordict.get("target_pose").detach().cpu().numpy()
        action = scripted_action(target, self.optimum, self.max_increment)
        tensordict.set("action", torch.as_tensor(action, dtype=torch.float32))
        return tensordict


class RandomPolicy(TensorDictModuleBase):
    """Uniform actions in [-1, 1]^6 from a generator seeded once."""

    in_keys = ["target_pose"]
    out_keys = ["action"]

    def __init__(self, seed: int = 0) -> None:
        super().__init__()
        self.generator = torch.Generator().manual_seed(seed)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        shape = tensordict.get("target_pose").shape
        action = 2.0 * torch.rand(shape, generator=self.generator) - 1.0
        tensordict.set("action", action)
        return tensordict
