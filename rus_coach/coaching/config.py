"""The coaching config: when sessions happen, and how the coach, eq. (6), the expert and the updates behave.

``CoachingConfig`` is the ``coaching`` section of ``python -m rus_coach.train``.
Its defaults are the method as this project ships it (Algorithm 1 read
literally: SAC gradient steps on R^c with the KL of eq. 7 on coach rows);
other named recipes live in ``conf/coaching/`` (``coaching=mixed_rows``), and
how often coaching happens comes from ``conf/schedule/`` (``+schedule=every_10k``
sets ``coaching.every``). Every field validates itself before any work starts.
Choices the paper leaves open are argued in ``docs/coaching.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from rus_coach.cli.validation import boolean, positive_int, positive_number, require, seed
from rus_coach.coaching.coach import SyntheticCoach
from rus_coach.coaching.replay_coach import read_corrections
from rus_coach.sim.ground_truth import Q_MAX

ACTION_EDGE = 0.999
"""Coach actions are clamped to +-ACTION_EDGE for the expert's fit: at +-1 a tanh-Normal's density is infinite."""
MAX_AUX_WEIGHT = 1.0 / Q_MAX
"""Default bound of eq. (6)'s w_c and w_Pi: one rating step of eq. (2)."""

COACH_KINDS = ("synthetic", "human", "replay")
"""Who coaches (``coaching.coach.kind``): the scripted sonographer, a person at the coaching console, or a replay
of a run's corrections.jsonl."""

UPDATE_MODES = ("sac", "mixed")
"""How coach data reaches the SAC updates (``coaching.update.mode``)."""

COACH_DATA = ("segment", "to_hqi")
"""What of a session's executed corrected trajectory goes into R^c (``coaching.update.coach_data``): the preferred
segment (the paper's "segments of preferred trajectories") or the whole trajectory from the session's start to
the segment's end, its best image."""


@dataclass
class CoachSection:
    """The coach and its sessions (``rus_coach/coaching/coach.py``, ``replay_coach.py``, ``session.py``)."""

    kind: str = "synthetic"
    """Who coaches: ``synthetic`` (the scripted sonographer below), ``human`` (a person at the coaching console,
    ``coach=human``) or ``replay`` (the corrections of ``path``, ``coach=replay``)."""
    path: str | None = None
    """With ``kind=replay``: the corrections.jsonl of the run to replay; each of its sessions must fall on one of this
    run's (from coaching.every, collector.frames_per_batch and total_steps) and, where the file lies in its run's
    folder, beside its config.yaml, that run's seed must be this run's: both checked before any work."""
    host: str = "127.0.0.1"
    """With ``kind=human``: the interface the console listens on (127.0.0.1: this machine only)."""
    port: int = 0
    """With ``kind=human``: the console's port (0: a free one; the URL is printed when a session waits)."""
    timeout_s: float = 600.0
    """With ``kind=human``: seconds to wait for each answer before the session is skipped (and logged)."""
    max_corrections: int = 8
    """Corrections per session at most (the coach stops earlier once an HQI is reached)."""
    mu: float = 1.0
    """Deformation scale mu of Pi^c = Pi^r + mu Pi^o(a^c) (eq. 4)."""
    noise: float = SyntheticCoach.noise
    """Relative noise of the corrections."""
    bias: float = SyntheticCoach.bias
    """Constant bias of the corrections (fraction of each component's half-range)."""
    max_magnitude: float = SyntheticCoach.max_magnitude
    """Largest correction per component (fraction of its half-range)."""
    reaction_delay: int = SyntheticCoach.reaction_delay
    """Steps between noticing and correcting."""

    def __post_init__(self) -> None:
        require(self.kind in COACH_KINDS, "coaching.coach.kind", self.kind, f"one of {', '.join(COACH_KINDS)}")
        if self.kind == "replay":
            require(
                isinstance(self.path, str) and Path(self.path).is_file(),
                "coaching.coach.path",
                self.path,
                "an existing corrections.jsonl of a coached run (coach=replay replays it)",
            )
            read_corrections(Path(self.path))  # every line checked before any work starts
        else:
            require(self.path is None, "coaching.coach.path", self.path, "unset unless coaching.coach.kind=replay")
        require(
            isinstance(self.host, str) and bool(self.host.strip()),
            "coaching.coach.host",
            self.host,
            "an interface name or address, e.g. 127.0.0.1",
        )
        require(
            isinstance(self.port, int) and not isinstance(self.port, bool) and 0 <= self.port <= 65535,
            "coaching.coach.port",
            self.port,
            "an integer 0..65535 (0: a free port)",
        )
        positive_number("coaching.coach.timeout_s", self.timeout_s)
        require(
            math.isfinite(self.timeout_s),
            "coaching.coach.timeout_s",
            self.timeout_s,
            "a finite number of seconds (a long one waits long)",
        )
        positive_int("coaching.coach.max_corrections", self.max_corrections)
        positive_number("coaching.coach.mu", self.mu)
        require(
            isinstance(self.noise, (int, float)) and self.noise >= 0,
            "coaching.coach.noise",
            self.noise,
            "a number >= 0",
        )
        require(isinstance(self.bias, (int, float)), "coaching.coach.bias", self.bias, "a number")
        positive_number("coaching.coach.max_magnitude", self.max_magnitude)
        positive_int("coaching.coach.reaction_delay", self.reaction_delay, minimum=0)


@dataclass
class CoachRewardSection:
    """Eq. (6): r = r_u + w_c r_c + w_Pi r_Pi (``rus_coach/coaching/reward.py``)."""

    width: float = 1.0
    """Kernel width of r_c in coached steps (the median distance between consecutive coached states)."""
    max_aux_weight: float = MAX_AUX_WEIGHT
    """Upper bound of the learnt w_c and w_Pi (w_u = 1): one rating step of eq. 2, a "small" reward."""
    coach_term: bool = True
    """Whether eq. (6) has its r_c term (false: w_c = 0, the r_c ablation; w_Pi is still learnt)."""
    intervention_penalty: float = 0.0
    """RLIF's signal (Luo et al. 2024): the robot's own transition where the coach first stepped in (each
    session's first correction point) goes into R^c with its r_u lowered by this much (the intervention as a
    negative reward; 0: none; eq. 6's r_c, gated on r_u > 0, is then lost too where r_u <= the penalty). Those
    rows are not coach rows: no KL, BC or expert fit reads them."""
    cache: bool = True
    """Keep r_c of every transition in R, and eq. (6) of every transition in R and R^c (recomputed after each
    session, when the coach-state bank and the weights change) instead of computing them on each sampled batch:
    the same values to float rounding, faster (r_c of a batch costs its rows times the bank's states)."""

    def __post_init__(self) -> None:
        positive_number("coaching.reward.width", self.width)
        positive_number("coaching.reward.max_aux_weight", self.max_aux_weight)
        boolean("coaching.reward.coach_term", self.coach_term)
        require(
            isinstance(self.intervention_penalty, (int, float))
            and not isinstance(self.intervention_penalty, bool)
            and 0 <= self.intervention_penalty < math.inf,
            "coaching.reward.intervention_penalty",
            self.intervention_penalty,
            "a finite number >= 0 (0: no penalty rows)",
        )
        boolean("coaching.reward.cache", self.cache)


@dataclass
class ExpertSection:
    """The approximate expert policy, fitted by maximum likelihood on R^c (``expert_policy.py``)."""

    fit_steps: int = 200
    """Maximum-likelihood steps after each session (warm-started from the previous fit)."""
    action_edge: float = ACTION_EDGE
    """Coach actions are clamped to +-edge for the fit (a tanh-Normal's density is infinite at +-1)."""
    min_scale: float = 0.3
    """Floor on the expert's pre-tanh standard deviation (MLE on a few coached steps collapses it)."""
    eval_trials: int = 5
    """Trials of the short evaluation of the expert after each session (its HQIs per trial go to coaching.csv;
    0: none); the full protocol runs for it at the end of the run beside the actor."""
    eval_seed: int = 515
    """Seed of the initial poses of that short evaluation (its own: not the runs' eval seeds; 0..2**32 - 1)."""
    cache: bool = True
    """pi_hat's pre-tanh (loc, scale) kept per row of R^c from one fit to the next (both change only in sessions):
    the coaching steps' KL reads it instead of evaluating pi_hat on each batch (the same values to float rounding)."""

    def __post_init__(self) -> None:
        positive_int("coaching.expert.fit_steps", self.fit_steps)
        positive_int("coaching.expert.eval_trials", self.eval_trials, minimum=0)
        boolean("coaching.expert.cache", self.cache)
        seed("coaching.expert.eval_seed", self.eval_seed)
        require(
            isinstance(self.action_edge, (int, float)) and 0 < self.action_edge < 1,
            "coaching.expert.action_edge",
            self.action_edge,
            "a number in (0, 1)",
        )
        positive_number("coaching.expert.min_scale", self.min_scale)


@dataclass
class CoachUpdateSection:
    """How coach data reaches the SAC updates: the coach buffer R^c and the KL of eq. (7)."""

    mode: str = "sac"
    """'sac': after each collection, ``steps`` SAC gradient steps on R^c batches (critics, actor, temperature
    and the KL: Algorithm 1); 'mixed': no extra steps, ``rows`` rows of R^c join every regular SAC batch
    and the KL applies to those rows."""
    kl_coef: float = 1.0
    """Weight lambda of the KL towards the approximate expert policy (eq. 7)."""
    steps: int = 2
    """Coaching gradient steps per collection under 'sac', once R^c holds data (0: none, an ablation in which coach
    data reach training through eq. (6)'s reward weights only; said before the run starts)."""
    batch_size: int = 128
    """Transitions per coaching gradient step under 'sac'."""
    rows: int = 16
    """R^c rows appended to each SAC batch under 'mixed' (16 per 256: the share of coach rows that 'sac'
    updates on, 2 x 128 per 16 x 256)."""
    replace_rows: bool = False
    """Under 'mixed': R^c's ``rows`` replace as many of R's in each SAC batch, so the batch keeps
    ``replay_buffer.batch_size`` rows (``rows`` = half of it: RLPD's symmetric sampling); false: they are added."""
    bc_coef: float = 0.0
    """Weight of a behaviour-cloning term on coach rows (``CoachBCLoss``: -log pi_theta(a^c | s); 0: none)."""
    kl_gate: bool = False
    """Gate the KL of eq. (7) by pi_hat's measured quality: after each session, the KL pulls (at ``kl_coef``) only
    while pi_hat's short evaluation finds at least as many HQIs per trial as the actor's (needs
    ``coaching.expert.eval_trials`` > 0)."""
    coach_data: str = "segment"
    """What of a session's executed corrected trajectory goes into R^c: ``segment`` (the preferred segment) or
    ``to_hqi`` (from the session's start to the segment's end)."""
    buffer_size: int = 20000
    """Capacity of the coach replay buffer R^c."""

    def __post_init__(self) -> None:
        require(self.mode in UPDATE_MODES, "coaching.update.mode", self.mode, f"one of {list(UPDATE_MODES)}")
        require(
            isinstance(self.kl_coef, (int, float)) and self.kl_coef >= 0,
            "coaching.update.kl_coef",
            self.kl_coef,
            "a number >= 0",
        )
        positive_int("coaching.update.steps", self.steps, minimum=0)
        positive_int("coaching.update.batch_size", self.batch_size)
        positive_int("coaching.update.rows", self.rows)
        positive_int("coaching.update.buffer_size", self.buffer_size)
        boolean("coaching.update.replace_rows", self.replace_rows)
        require(
            not self.replace_rows or self.mode == "mixed",
            "coaching.update.replace_rows",
            self.replace_rows,
            "false unless coaching.update.mode=mixed (only mixed batches hold R^c rows to replace R's)",
        )
        require(
            isinstance(self.bc_coef, (int, float))
            and not isinstance(self.bc_coef, bool)
            and 0 <= self.bc_coef < math.inf,
            "coaching.update.bc_coef",
            self.bc_coef,
            "a finite number >= 0 (0: no BC term)",
        )
        boolean("coaching.update.kl_gate", self.kl_gate)
        require(
            self.coach_data in COACH_DATA, "coaching.update.coach_data", self.coach_data, f"one of {list(COACH_DATA)}"
        )


def _section(value, kind):
    """A nested section given as a mapping (``OmegaConf.to_object`` builds them; Python callers may not)."""
    return kind(**value) if isinstance(value, dict) else value


@dataclass
class CoachingConfig:
    """Coaching of a SAC run: ``every`` env steps a session (0: none, eq. 2 only) and how it teaches."""

    every: int = 0
    """Env steps between coaching sessions; 0 means no coaching (set by ``+schedule=every_10k`` etc.)."""
    coach: CoachSection = field(default_factory=CoachSection)
    """Who coaches (the synthetic sonographer, or a replay of a run's corrections: coach=replay) and the sessions."""
    reward: CoachRewardSection = field(default_factory=CoachRewardSection)
    """Eq. (6)."""
    expert: ExpertSection = field(default_factory=ExpertSection)
    """The approximate expert policy."""
    update: CoachUpdateSection = field(default_factory=CoachUpdateSection)
    """R^c and the KL term in the updates."""

    def __post_init__(self) -> None:
        positive_int("coaching.every", self.every, minimum=0)
        self.coach = _section(self.coach, CoachSection)
        self.reward = _section(self.reward, CoachRewardSection)
        self.expert = _section(self.expert, ExpertSection)
        self.update = _section(self.update, CoachUpdateSection)
        if self.update.kl_gate:
            require(
                self.expert.eval_trials > 0,
                "coaching.expert.eval_trials",
                self.expert.eval_trials,
                "> 0 with coaching.update.kl_gate=true (the gate reads pi_hat's short evaluation)",
            )
