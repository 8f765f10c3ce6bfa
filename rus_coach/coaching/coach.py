"""Coaches: who corrects the robot, and how (the paper's expert sonographer).

A :class:`Coach` looks at the robot's trajectory Pi^r for one episode (the
commanded probe targets, pose and force, step by step, with the image quality
seen at each step) and returns one corrective action a^c at a correction point
p^c. :class:`SyntheticCoach` is a scripted sonographer that knows the
phantom's ground-truth optimum; an interactive coach (a human at a device)
implements the same method.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np

from rus_coach.sim.ground_truth import ground_truth_score
from rus_coach.sim.phantoms import Phantom
from rus_coach.sim.task import ACTION_LIMITS

GROUPS = {"position": (0, 1), "orientation": (2, 3, 4), "force": (5,)}
"""Components a correction adjusts together: the coach moves the probe, tilts it, or presses."""
CORRECTION_GROUPS = (*GROUPS, "mixed")
"""A logged correction's ``group``: one of ``GROUPS``, or ``mixed`` (a person's correction of several)."""


class SessionSkipped(Exception):
    """Raised by a coach to skip the session (no coach data; the reason is logged). ``answer_s``: the seconds
    the coach spent on the session before skipping it (``run_session`` sets it)."""

    def __init__(self, reason: str = "", answer_s: float = 0.0) -> None:
        super().__init__(reason)
        self.answer_s = answer_s


class SessionEnded(Exception):
    """Raised by a coach to end the session with the corrections made so far."""


class UndoCorrection(Exception):
    """Raised by a coach to take the session's last correction back (its trajectory becomes the one before)."""


@dataclass
class Correction:
    """One coaching correction, as recorded and logged."""

    training_step: int
    """Env steps of training when the coaching session happened."""
    t_c: int
    """Index of the correction point p^c on the trajectory."""
    a_c: list[float]
    """Corrective action (x, y, roll, pitch, yaw, fz) in physical units."""
    group: str
    """Which group of components was corrected."""
    window: int
    """Half-window (steps) of the trajectory deformation."""
    mu: float
    """Deformation scale."""
    quality_before: int = 0
    """Best ground-truth quality of the trajectory before the correction."""
    quality_after: int = 0
    """Best ground-truth quality of the executed corrected trajectory."""
    t_c_asked: int | None = None
    """The correction point the coach gave, before the session moved it to where the controller can follow
    (``t_c``); a replay gives this one back."""
    seen: dict | None = None
    """What the coach saw when it gave the correction (a person's: the ratings along the rollout, the previews
    tried, the seconds to answer); None for the synthetic coach."""


class Coach(abc.ABC):
    """Gives a corrective action for a robot trajectory."""

    @abc.abstractmethod
    def correct(self, targets: np.ndarray, quality: np.ndarray, t_c: int | None = None) -> tuple[int, np.ndarray, str]:
        """(t_c, a^c [6], group) for a trajectory of targets [T, 6] and the qualities [T] seen along it.

        ``t_c`` given: refine at that point (a session's follow-up corrections);
        otherwise the coach picks the correction point.
        """

    def start_session(self, training_step: int, preview=None) -> None:
        """A session begins at ``training_step`` env steps of training (default: no-op). ``preview(t_c, a_c)``
        gives the rollout executing that correction on the trajectory on show would give, leaving the session as
        it was (for a coach who looks before applying)."""

    def seen(self) -> dict | None:
        """What the coach looked at for its last correction, logged with it (default: None)."""
        return None

    def end_session(self) -> None:
        """The session is over with its corrections (default: no-op)."""

    def observe(self, rollout) -> None:
        """The executed trajectory (batch-1 transitions [T, 1], images included) the next ``correct`` is about
        (a coach that looks at images keeps them; default: no-op)."""

    def close(self) -> None:
        """Release what the coach holds while training runs (a console's server and renderer; default: nothing)."""

    def state_dict(self) -> dict:
        """What a checkpoint keeps of the coach (its random state, a replay's position)."""
        return {}

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`."""


@dataclass
class SyntheticCoach(Coach):
    """A scripted sonographer that knows the optimum, imperfectly.

    At the trajectory point closest to the optimum (normalised distance), plus a
    reaction delay (later corrections of a session refine the same point), it
    corrects the most wrong group of components (position, orientation or force:
    the one whose correction would raise the ground-truth image score most) towards
    the optimum, with multiplicative Gaussian noise, a constant bias (a fraction of
    each component's half-range) and a magnitude limit (a fraction of each
    half-range).
    """

    phantom: Phantom
    noise: float = 0.1
    """Relative standard deviation of the corrective action."""
    bias: float = 0.0
    """Constant offset of every corrected component, as a fraction of its half-range."""
    max_magnitude: float = 1.0
    """Largest correction of a component, as a fraction of its half-range."""
    reaction_delay: int = 1
    """Steps between the point the coach notices and the point it corrects."""
    seed: int = 0
    """Seed of the coach's noise."""
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (self.noise >= 0 and self.max_magnitude > 0 and self.reaction_delay >= 0):
            raise ValueError("SyntheticCoach needs noise >= 0, max_magnitude > 0 and reaction_delay >= 0")
        self.rng = np.random.default_rng(self.seed)
        self._half = (ACTION_LIMITS[:, 1] - ACTION_LIMITS[:, 0]) / 2

    def state_dict(self) -> dict:
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = state["rng"]

    def correct(self, targets: np.ndarray, quality: np.ndarray, t_c: int | None = None) -> tuple[int, np.ndarray, str]:
        targets = np.asarray(targets, float)
        optimum = self.phantom.optimal_pose
        if t_c is None:
            distance = np.linalg.norm((optimum - targets) / self._half, axis=1)
            t_c = int(min(int(np.argmin(distance)) + self.reaction_delay, len(targets) - 1))
        # the group "most wrong" is the one whose correction would help the image most
        candidates = np.repeat(targets[t_c][None], len(GROUPS), axis=0)
        for row, idx in enumerate(GROUPS.values()):
            candidates[row, list(idx)] = optimum[list(idx)]
        gain = ground_truth_score(self.phantom, candidates[:, :5], candidates[:, 5]).score
        group = list(GROUPS)[int(np.argmax(gain))]
        a_c = np.zeros(6)
        for i in GROUPS[group]:
            wanted = (optimum[i] - targets[t_c, i]) * (1.0 + self.noise * self.rng.standard_normal())
            wanted += self.bias * self._half[i]
            limit = self.max_magnitude * self._half[i]
            a_c[i] = np.clip(wanted, -limit, limit)
        return t_c, a_c, group
