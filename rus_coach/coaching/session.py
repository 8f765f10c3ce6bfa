"""One coaching session (Algorithm 1's "if coaching correction" branch).

The robot runs its policy for one episode from a fresh random start, giving
Pi^r. The coach corrects it; the correction becomes Pi^c = Pi^r + mu Pi^o(a^c)
(``trajectory.deform``); the env is put back into the episode's initial
state (MuJoCo state, controller, targets) and the hybrid controller tracks
Pi^c, so the robot "discovers the states observed while moving on the
expert-preferred trajectory". Corrections repeat on the executed trajectory
until it reaches a high-quality image (q >= 4) or the limit is reached, as the
paper's experts did.

The session's coach data are the *preferred segment* of the last executed
corrected trajectory (the paper stores "segments of preferred trajectories"):
from the start of the deformation window up to the best image the correction
produced within the window, with a^c_t the normalised action that moves along
Pi^c. After that point the bump of Pi^o returns to the robot's own trajectory,
i.e. moves away from the coach's target: storing it would teach the approximate
expert both directions. The segment ends earlier where the training task would
have ended the episode (``terminate_quality``), and those transitions are marked
terminated, so that TD targets on coach data mean what they mean on R. The
robot's own rollout over the same steps is the other side of the reward-weight
preference.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from rus_coach.coaching.coach import Coach, Correction, SessionEnded, SessionSkipped, UndoCorrection
from rus_coach.coaching.trajectory import correction_span, deform
from rus_coach.sim.ground_truth import HQI
from rus_coach.quality.state import reward_rating


@dataclass
class SessionResult:
    """What a coaching session produced."""

    coach_transitions: TensorDict
    """[T] transitions of the executed corrected trajectory (actions a^c_t)."""
    robot_transitions: TensorDict
    """[T] transitions of the robot's own rollout from the same start."""
    corrections: list[Correction] = field(default_factory=list)
    segment: tuple[int, int] = (0, 0)
    """[start, stop) steps of the preferred segment (see the module docstring)."""
    answer_s: float = 0.0
    """Seconds the coach took to give its answers (``Coach.correct``): a person's time at the console."""

    def preferred_segment(self) -> TensorDict:
        """The coach data: the preferred segment of the executed corrected trajectory."""
        return self.coach_transitions[self.segment[0] : self.segment[1]]

    def robot_segment(self) -> TensorDict:
        """The robot's own transitions over the same steps (the preference's other side)."""
        return self.robot_transitions[self.segment[0] : self.segment[1]]


def followable_correction(
    targets: np.ndarray, t_c: int, a_c: np.ndarray, mu: float, start_target: np.ndarray, increments: np.ndarray
) -> tuple[int, int, np.ndarray]:
    """(t_c, span, Pi^c) of a correction the controller can follow up to p^c, so that it arrives whole.

    The span starts at the shortest the bump alone allows (``correction_span``) and grows while the robot's own
    motion plus the bump would still need more than one increment per step before p^c; p^c is moved to at
    least ``span`` steps into the episode, where the whole rising piece fits. Where no span would do (the
    robot itself already moving at full speed the same way), the shortest is used.
    """
    steps = len(targets)
    first = None
    for span in range(min(correction_span(a_c, increments, mu), steps - 1), steps):
        t = int(np.clip(t_c, span, steps - 1))
        corrected = deform(targets, t, a_c, mu, span)
        first = first or (t, span, corrected)
        previous = np.vstack([start_target[None], corrected[:-1]])
        if np.max(np.abs(corrected - previous)[: t + 1] / increments) <= 1.0 + 1e-9:
            return t, span, corrected
    return first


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


def preferred_segment(quality_gt: np.ndarray, t_c: int, span: int, terminal: np.ndarray) -> tuple[int, int]:
    """[start, stop) of the approach to the best image within the window around ``t_c`` (cut at a terminal step)."""
    start, end = t_c - span, min(t_c + span, len(quality_gt) - 1)
    stop = start + int(np.argmax(quality_gt[start : end + 1])) + 1  # first best step, inclusive
    ends = np.flatnonzero(terminal[start:stop])
    return start, (start + int(ends[0]) + 1) if len(ends) else stop


def run_session(
    env,
    policy,
    coach: Coach,
    *,
    training_step: int,
    mu: float,
    max_corrections: int,
    steps: int = 50,
    terminate_quality: int | None = None,
) -> SessionResult:
    """Coach the robot once on the batch-1 ``env`` (increment actions); see the module docstring.

    ``terminate_quality``: the training task's termination rating (None: episodes are never
    terminated); it is applied to the reward source's rating (``quality``, else ``quality_gt``).

    Raises:
        SessionSkipped: the coach skipped the session (or ended it before any correction); its ``answer_s`` is
            the seconds the coach took until then.
    """
    increments = np.asarray(env.config.task.max_increment, float)
    start = env.reset()
    initial = env.snapshot(0)
    start_target = start["target_pose"][0].double().numpy()
    robot = _rollout(env, start, policy=policy, steps=steps)
    # each trajectory the session has executed, with the env's random state after it: an undo goes back one
    history = [(robot, env.rng_state())]
    corrections: list[Correction] = []
    focus = None

    def execute(asked: int, a_c: np.ndarray, base) -> tuple[int, int, TensorDict]:
        """(t_c, span, rollout) of the correction (asked, a_c) on trajectory ``base``, from the session's start."""
        targets = base["next", "target_pose"][:, 0].double().numpy()
        t_c, span, preferred = followable_correction(targets, asked, a_c, mu, start_target, increments)
        env.restore(initial, 0)
        return (
            t_c,
            span,
            _rollout(env, start, actions=actions_along(preferred, start_target, increments)[:, None], steps=steps),
        )

    def preview(asked: int, a_c) -> TensorDict:
        """What executing (asked, a_c) on the trajectory on show would give; the env's random state is kept."""
        rng = env.rng_state()
        rollout = execute(int(asked), np.asarray(a_c, float), history[-1][0])[2]
        env.set_rng_state(rng)
        return rollout

    coach.start_session(training_step, preview=preview)
    answer_s = 0.0  # the coach's effort in time: each answer's seconds, previews looked at included

    def ask(targets, quality, focus):
        """The coach's answer (``Coach.correct``), its seconds added to ``answer_s`` however it ends."""
        nonlocal answer_s
        asked_at = time.perf_counter()
        try:
            return coach.correct(targets, quality, focus)
        finally:
            answer_s += time.perf_counter() - asked_at

    while len(corrections) < max_corrections:
        executed = history[-1][0]
        targets = executed["next", "target_pose"][:, 0].double().numpy()
        quality = executed["next", "quality_gt"][:, 0, 0].numpy()
        coach.observe(executed)
        try:
            asked, a_c, group = ask(targets, quality, focus)
        except SessionSkipped as skipped:  # goes to the caller, which logs it
            skipped.answer_s = answer_s
            raise
        except SessionEnded:
            if corrections:
                break
            raise SessionSkipped("ended before any correction", answer_s=answer_s) from None
        except UndoCorrection:
            if corrections:
                corrections.pop()
                history.pop()
                env.set_rng_state(history[-1][1])
                focus = corrections[-1].t_c if corrections else None
            continue
        t_c, span, executed = execute(asked, a_c, executed)
        focus = t_c
        after = executed["next", "quality_gt"][:, 0, 0].numpy()
        corrections.append(
            Correction(
                training_step=training_step,
                t_c=t_c,
                a_c=a_c.tolist(),
                group=group,
                window=span,
                mu=mu,
                quality_before=int(quality.max()),
                quality_after=int(after.max()),
                t_c_asked=int(asked),
                seen=coach.seen(),
            )
        )
        history.append((executed, env.rng_state()))
        if after.max() >= HQI:
            break
    coach.end_session()
    executed = history[-1][0]
    executed, robot = executed.squeeze(1), robot.squeeze(1)
    terminal = np.zeros(steps, bool)
    if terminate_quality is not None:
        terminal = reward_rating(executed)[:, 0].numpy() >= terminate_quality
        for name in ("terminated", "done"):
            executed["next", name] = executed["next", name] | torch.as_tensor(terminal)[:, None]
    segment = preferred_segment(executed["next", "quality_gt"][:, 0].numpy(), focus, corrections[-1].window, terminal)
    return SessionResult(
        coach_transitions=executed, robot_transitions=robot, corrections=corrections, segment=segment, answer_s=answer_s
    )
