"""One coaching session (Algorithm 1's "if coaching correction" branch).

The robot runs its policy for one episode from a fresh random start, giving
Pi^r. The coach corrects it; the correction becomes Pi^c = Pi^r + mu Pi^o(a^c)
(``trajectory.deform``); the env is put back into the episode's initial
state (MuJoCo state, controller, targets) and the hybrid controller tracks
Pi^c, so the robot "discovers the states observed while moving on the
expert-preferred trajectory". Corrections repeat on the executed trajectory
until it reaches a high-quality image (q >= 4) or the limit is reached, as the
paper's experts did. The transitions of the last executed corrected trajectory,
with a^c_t the normalised action that moves along Pi^c, are the session's
coach data; the robot's own rollout is kept for the reward-weight preference.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from rus_coach.coaching.coach import Coach, Correction
from rus_coach.coaching.trajectory import correction_span, deform

HQI = 4


@dataclass
class SessionResult:
    """What a coaching session produced."""

    coach_transitions: TensorDict
    """[T] transitions of the executed corrected trajectory (actions a^c_t)."""
    robot_transitions: TensorDict
    """[T] transitions of the robot's own rollout from the same start."""
    corrections: list[Correction] = field(default_factory=list)


def _rollout(env, start: TensorDict, actions=None, policy=None, steps: int = 50) -> TensorDict:
    """Step the (batch-1) env from ``start`` with fixed ``actions`` [T, 6] or a policy; returns [T] transitions."""
    td = step_mdp(start.clone().set("action", torch.zeros(1, 6)).set("next", start.clone()), keep_other=False)
    records = []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for t in range(steps):
            if policy is not None:
                td = policy(td)
            else:
                td.set("action", torch.as_tensor(actions[t], dtype=torch.float32).reshape(1, -1))
            td = env.step(td)
            records.append(td.clone())
            td = step_mdp(td, keep_other=False)
    return torch.stack(records, 0)


def actions_along(trajectory: np.ndarray, start_target: np.ndarray, increments: np.ndarray) -> np.ndarray:
    """Normalised increment actions [T, 6] that move the commanded target along ``trajectory`` [T, 6]."""
    previous = np.vstack([start_target[None], trajectory[:-1]])
    return np.clip((trajectory - previous) / increments, -1.0, 1.0)


def run_session(env, policy, coach: Coach, *, training_step: int, mu: float = 1.0, max_corrections: int = 8,
                steps: int = 50) -> SessionResult:
    """Coach the robot once on the batch-1 ``env`` (increment actions); see the module docstring."""
    episodes = env.base_env.episodes
    increments = np.asarray(env.base_env.config.task.max_increment, float)
    start = env.reset()
    initial = episodes.cell_state(0)
    start_target = start["target_pose"][0].double().numpy()
    robot = _rollout(env, start, policy=policy, steps=steps)
    executed = robot
    corrections: list[Correction] = []
    focus = None
    for _ in range(max_corrections):
        targets = executed["next", "target_pose"][:, 0].double().numpy()
        quality = executed["next", "quality_gt"][:, 0, 0].numpy()
        t_c, a_c, group = coach.correct(targets, quality, focus)
        span = correction_span(a_c, increments)
        # the controller moves the target by at most one increment per step: a correction
        # needs its whole rising half inside the episode to be reachable
        t_c = focus = int(np.clip(t_c, span, steps - 1))
        preferred = deform(targets, t_c, a_c, mu, span)
        episodes.restore_cell(0, initial)
        executed = _rollout(env, start, actions=actions_along(preferred, start_target, increments)[:, None],
                            steps=steps)
        after = executed["next", "quality_gt"][:, 0, 0].numpy()
        corrections.append(Correction(training_step=training_step, t_c=t_c, a_c=a_c.tolist(), group=group,
                                      window=span, mu=mu, quality_before=int(quality.max()),
                                      quality_after=int(after.max())))
        if after.max() >= HQI:
            break
    return SessionResult(coach_transitions=executed.squeeze(1), robot_transitions=robot.squeeze(1),
                         corrections=corrections)
