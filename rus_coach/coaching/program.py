"""Coaching inside training (Algorithm 1): sessions, the coach buffer R^c, eq. 6 and the expert policy.

The training loop talks to coaching through one plug-in object with a few
members, so that it holds no coaching branch and a user's own coaching is one
class: ``make_loss`` (what coaching adds to the SAC loss), ``attach_replay`` and
``stored`` (R and the transitions that enter it), ``sac_batch`` (how a sampled SAC batch changes),
``coaching_steps`` (its extra gradient steps), ``due``/``session`` (what happens
after a collection) and ``state_dict``/``load_state_dict``. ``NoCoaching`` is
the plug-in of a plain SAC run (eq. 2): every member a no-op.

``CoachingProgram`` owns everything coaching adds to a SAC run: a batch-1
coaching env (same phantom, its own seed), the synthetic coach, the coach
replay buffer, the reward model (coach-state bank and learned weights) and the
approximate expert policy that ``CoachedSACLoss`` pulls the actor towards.
It runs a session when one is due, relabels sampled batches with the combined
reward once coaching has started, and draws coach batches for the coaching
gradient steps (or mixes coach rows into every SAC batch). With
``coaching.reward.cache`` it keeps r_c of every transition of the
training buffer R (``attach_replay``, ``stored``): r_c changes only when a
session changes the coach-state bank, so it is recomputed for all of R then,
not for each of the ~200k sampled batches.

Coaching draws from random streams of its own (``coaching_seeds``, spawned from the run's seed): the coach's
noise, the session env's starts, pi_hat's fits, the reward model's bank, and, for what draws from torch's global
generator (the policy's actions in a session, R^c's sampler, networks built for coaching), a torch generator
state of its own, swapped in for the call and saved after it (``own_stream``). So a coached arm's training
stream is the uncoached arm's of the same seed until coach data first enters an update.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import TensorDictReplayBuffer

from rus_coach.storage.checkpoint import buffer_contents, restore_buffer
from rus_coach.coaching.coach import Coach, SessionSkipped, SyntheticCoach
from rus_coach.coaching.config import COACH_KINDS
from rus_coach.coaching.console.server import ConsoleServer
from rus_coach.coaching.expert_policy import fit_expert_policy
from rus_coach.coaching.human_coach import HumanCoach, RobotView
from rus_coach.coaching.replay_coach import ReplayCoach, check_source
from rus_coach.coaching.reward import TERMS, CoachReward
from rus_coach.coaching.session import run_session
from rus_coach.quality.state import reward_rating
from rus_coach.coaching.config import CoachingConfig
from rus_coach.sim.ground_truth import HQI
from rus_coach.sim.task import Q_MAX
from rus_coach.storage.replay_storage import GatherStorage
from rus_coach.losses import CoachedSACLoss
from rus_coach.losses.sac import make_loss

NOT_STORED = ("image", "joint_pos", "target_pose", "safety_violation", "action_repaired", "collector", "loc", "scale")
"""Per-step keys the updates never read, kept out of the replay buffers (without a ``keys`` list)."""


EFFORT = ("sessions", "skipped", "corrections", "rows", "answer_s")
"""What the coach has given so far, logged as ``effort_*`` in every ``coaching.csv`` row: sessions held and
skipped, corrections, rows added to R^c (corrected steps, counted as added even where a full R^c drops old
ones), and seconds the coach took to answer (a person's time at the console; the synthetic coach's and a
replay's own time, near 0)."""


STREAMS = ("coach", "session_env", "expert", "reward", "torch")
"""Coaching's random streams: the synthetic coach's noise, the session env's starts, pi_hat's fits, the reward
model's bank, and what draws from torch's global generator (``CoachingProgram.own_stream``)."""


def coaching_seeds(seed: int) -> dict[str, int]:
    """The seed of each of coaching's ``STREAMS``, spawned from the run's ``seed`` by NumPy's ``SeedSequence``
    (hashed children, not ``seed + k``, so that no stream is another run's training seed)."""
    children = np.random.SeedSequence(seed).spawn(len(STREAMS))
    return {name: int(child.generate_state(1)[0]) for name, child in zip(STREAMS, children)}


def make_coach(section, env, seed: int, run_dir: Path) -> Coach:
    """The coach of ``coaching.coach`` (``kind``: ``COACH_KINDS``): the synthetic sonographer, a person at the
    coaching console (its server started here), or a replay of a run's ``corrections.jsonl`` (not the run's own:
    it is written to as the run goes)."""
    if section.kind == "synthetic":
        return SyntheticCoach(
            env.phantom,
            noise=section.noise,
            bias=section.bias,
            max_magnitude=section.max_magnitude,
            reaction_delay=section.reaction_delay,
            seed=seed,
        )
    if section.kind == "replay":
        check_source(section.path, run_dir)
        return ReplayCoach(section.path)
    if section.kind == "human":
        server = ConsoleServer(section.host, section.port)
        log.info("coaching console: %s", server.url)
        return HumanCoach(
            server,
            section.timeout_s,
            section.max_magnitude,
            announce=lambda text: (print(text, flush=True), log.info(text)),
            robot_view=RobotView(env.physics(0)),
        )
    raise ValueError(f"coaching.coach.kind={section.kind!r}: expected one of {', '.join(COACH_KINDS)}")


log = logging.getLogger(__name__)

SESSION_PARTS = ("rollouts", "fit", "caches", "judge")
"""A session's parts, each timed in ``coaching.csv`` as ``coach_<part>_s`` (they sum to ``coach_session_s``): the
rollouts (robot and corrections), the reward-weight and expert fits, the corrections' log and the per-row caches
(r_c and eq. (6) of R, eq. (6) and pi_hat of R^c), pi_hat's short evaluation."""

IS_COACH = "is_coach"
REWARD_U = ("next", "reward_u")
GROUND_TRUTH = ("next", "quality_gt")


def replay_keys(loss) -> list:
    """The keys a replay row keeps: what the loss reads (its ``in_keys``), the ground-truth rating of the next
    image (the coach's bank, the coach buffer's HQI share and the value diagnostics read it); ``storable``
    adds eq. (2)'s reward ``reward_u`` (eq. 6 relabels from it) and ``is_coach``."""
    return list(dict.fromkeys([key for key in loss.in_keys if key != IS_COACH] + [GROUND_TRUTH]))


def storable(batch: TensorDict, is_coach: bool, keys: list | None = None) -> TensorDict:
    """Flattened transitions for a replay buffer: ``keys`` (``replay_keys``; without them everything but
    images and actuation details), ``reward_u`` kept beside the reward, ``is_coach`` set."""
    flat = batch.reshape(-1)
    if keys is None:
        flat = flat.exclude(*NOT_STORED, *[("next", k) for k in NOT_STORED])
    else:
        flat = flat.select(*keys)
    flat.set(REWARD_U, flat.get(("next", "reward")).clone())
    flat.set(IS_COACH, torch.full((flat.shape[0], 1), is_coach, dtype=torch.bool))
    return flat


class NoCoaching:
    """The coaching plug-in of a run without coaching: plain SAC on eq. (2), every member a no-op."""

    sessions = 0
    wall_s = 0.0
    expert = None
    """No approximate expert policy without coaching."""

    def make_loss(self, actor, qvalue, agent, optim):
        """The SAC loss and its target updater (``rus_coach.losses.sac.make_loss``)."""
        return make_loss(actor, qvalue, agent, optim)

    def effort(self) -> dict[str, float]:
        """No coach, no effort."""
        return {}

    def attach_replay(self, replay: TensorDictReplayBuffer) -> None:
        """Nothing to keep about R."""

    def stored(self, indices: torch.Tensor, transitions: TensorDict) -> None:
        """Nothing to keep about new transitions of R."""

    def sac_batch(self, sample: TensorDict) -> TensorDict:
        """A batch from R, unchanged."""
        return sample

    def coaching_steps(self) -> Iterator[TensorDict]:
        """No extra gradient steps."""
        return iter(())

    def due(self, env_steps: int) -> bool:
        return False

    def close(self) -> None:
        """Nothing held."""

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict) -> None:
        pass


class CoachingProgram:
    """Coaching state and steps of one training run (the coaching plug-in of a coached run).

    Args:
        config: the coaching config (``every > 0``).
        make_coaching_env: builds the batch-1 env used for coaching sessions.
        expert_policy: the approximate expert policy (a frozen copy of the actor's architecture).
        run_dir: where ``corrections.jsonl`` is written.
        seed: the run's seed, from which coaching's own streams are spawned (``coaching_seeds``).
        terminate_quality: the training task's termination rating, applied to the coach data
            (the coaching env itself never terminates, so the corrected trajectory runs its course).
        judge_expert: runs a short form of the evaluation protocol for a policy and returns its result
            (``rus_coach.evaluate.evaluate_policy``'s): pi_hat is judged on its own after each session
            (None: not judged).
    """

    def __init__(
        self,
        config: CoachingConfig,
        make_coaching_env,
        expert_policy,
        run_dir: Path,
        seed: int,
        terminate_quality: int | None = Q_MAX,
        judge_expert=None,
    ) -> None:
        self.config = config
        self.seeds = coaching_seeds(seed)
        self.torch_rng = torch.Generator().manual_seed(self.seeds["torch"]).get_state()
        self.env = make_coaching_env()
        coach, update = config.coach, config.update
        self.coach = make_coach(coach, self.env, self.seeds["coach"], Path(run_dir))
        self.buffer = TensorDictReplayBuffer(
            storage=GatherStorage(update.buffer_size), batch_size=update.rows if self.mixes else update.batch_size
        )
        self.reward = CoachReward(
            seed=self.seeds["reward"],
            width=config.reward.width,
            max_aux_weight=config.reward.max_aux_weight,
            coach_term=config.reward.coach_term,
        )
        self.expert = expert_policy
        self.corrections_path = Path(run_dir) / "corrections.jsonl"
        self.next_session = config.every
        self.sessions = 0
        self.skipped = 0
        """Sessions the coach skipped (or left unanswered), logged in coaching.csv."""
        self.wall_s = 0.0
        self.corrections = 0  # the coach's effort so far (EFFORT, with sessions and skipped)
        self.rows_added = 0
        self.answer_s = 0.0
        self.seed = seed
        self.terminate_quality = terminate_quality
        self.judge_expert = judge_expert
        self.replay = None
        self.stored_keys: list | None = None  # set with the loss (make_loss): what R^c's rows keep
        self.replay_coach_reward = torch.zeros(0)  # r_c per row of R, valid from the first session on
        self.replay_relabelled = torch.zeros(0)  # eq. (6) per row of R, for the reward weights in _relabelled_with
        self._relabelled_with: torch.Tensor | None = None  # the reward logits replay_relabelled was computed with
        self.coach_relabelled = torch.zeros(0)  # eq. (6) per row of R^c, for the reward weights and bank of the
        self._coach_relabelled_with: torch.Tensor | None = None  # last session (these logits)
        self.policy_kl = None  # the loss's KL term (make_loss): how it evaluates pi_hat, and its key names
        self.kl_open = True  # coaching.update.kl_gate: whether the KL pulls (pi_hat judged at least the actor's match)
        self.coach_policy_rows: tuple[torch.Tensor, torch.Tensor] | None = None  # pi_hat's (loc, scale) per R^c row

    @contextmanager
    def own_stream(self):
        """Coaching's draws from torch's global generator inside come from its own stream (``torch_rng``); the
        training stream is put back afterwards, as if nothing had been drawn."""
        with torch.random.fork_rng(devices=[]):
            torch.set_rng_state(self.torch_rng)
            try:
                yield
            finally:
                self.torch_rng = torch.get_rng_state()

    def effort(self) -> dict[str, float]:
        """The coach's effort so far, as ``coaching.csv``'s ``effort_*`` columns (``EFFORT``)."""
        given = (self.sessions, self.skipped, self.corrections, self.rows_added, self.answer_s)
        return {f"effort_{name}": value for name, value in zip(EFFORT, given)}

    @property
    def mixes(self) -> bool:
        """Whether R^c rows join the regular SAC batches (``update.mode=mixed``) instead of coaching steps."""
        return self.config.update.mode == "mixed"

    @property
    def started(self) -> bool:
        """Whether a session has happened (from then on the combined reward applies)."""
        return self.sessions > 0

    def due(self, env_steps: int) -> bool:
        return env_steps >= self.next_session

    def make_loss(self, actor, qvalue, agent, optim):
        """SAC plus the KL pull towards the approximate expert policy on coach samples (eq. 7)."""
        loss, updater = make_loss(
            actor,
            qvalue,
            agent,
            optim,
            loss_class=CoachedSACLoss,
            coach_policy=self.expert,
            kl_coef=self.config.update.kl_coef,
            bc_coef=self.config.update.bc_coef,
        )
        self.stored_keys = replay_keys(loss)  # R^c keeps what R keeps
        self.policy_kl = loss.policy_kl
        return loss, updater

    def sac_batch(self, sample: TensorDict) -> TensorDict:
        """A batch from R as a SAC update sees it: eq. (6) once coaching has started and, under
        ``update.mode=mixed``, ``update.rows`` rows of R^c appended (their r_c computed, R's read from its cache).
        The KL pulls on the rows marked ``is_coach``: R^c's."""
        coach_rows = self.coach_batch() if self.mixes and self.started else None
        if coach_rows is not None and self.config.update.replace_rows:  # RLPD: the batch keeps its size
            sample = sample[: len(sample) - len(coach_rows)]
        sample = self.relabel(sample, from_replay=True)
        if coach_rows is not None:
            sample = torch.cat([sample, self._relabel_coach_rows(coach_rows)])
        return sample

    def coaching_steps(self) -> Iterator[TensorDict]:
        """Algorithm 1's coaching gradient steps on R^c once it holds data (none under ``update.mode=mixed``):
        their batches, drawn one at a time, after the previous step."""
        if not self.started or self.mixes:
            return
        for _ in range(self.config.update.steps):
            yield self._with_coach_policy(self._relabel_coach_rows(self.coach_batch()))

    def session(self, policy, env_steps: int) -> dict[str, float]:
        """Run one coaching session and refit the reward weights and the expert policy (drawing from coaching's
        own streams); returns log values."""
        with self.own_stream():
            return self._session(policy, env_steps)

    def _session(self, policy, env_steps: int) -> dict[str, float]:
        start = time.perf_counter()
        try:
            result = run_session(
                self.env,
                policy,
                self.coach,
                training_step=env_steps,
                mu=self.config.coach.mu,
                max_corrections=self.config.coach.max_corrections,
                steps=self.env.config.task.max_episode_steps,
                terminate_quality=self.terminate_quality,
            )
        except SessionSkipped as reason:  # no coach data: the next session comes at the usual step
            self.skipped += 1
            self.next_session += self.config.every
            elapsed = time.perf_counter() - start
            self.wall_s += elapsed
            self.answer_s += reason.answer_s
            log.warning("coaching session at step %d skipped: %s", env_steps, reason)
            return {
                "coach_sessions": self.sessions,
                "coach_skipped": self.skipped,
                "coach_session_s": elapsed,
                "coach_answer_s": reason.answer_s,
                **self.effort(),
            }
        rollouts_done = time.perf_counter()
        segment = storable(result.preferred_segment(), is_coach=True, keys=self.stored_keys)
        coach_data = segment  # what goes into R^c (coaching.update.coach_data)
        if self.config.update.coach_data == "to_hqi":
            whole = result.coach_transitions[: result.segment[1]]
            coach_data = storable(whole, is_coach=True, keys=self.stored_keys)
        # R^c's per-row caches describe its rows as they were: invalid from here until refreshed below (also if the
        # session fails before that, or the new rows overwrite old ones in a full buffer)
        self._coach_relabelled_with, self.coach_policy_rows = None, None
        self.buffer.extend(coach_data)
        penalty = self.config.reward.intervention_penalty
        if penalty:  # RLIF: the robot's own step where the coach first stepped in, its reward lowered
            t_c = result.corrections[0].t_c
            step = result.robot_transitions[t_c : t_c + 1].clone()
            if self.terminate_quality is not None:  # ended where the training task would have ended it
                terminal = reward_rating(step) >= self.terminate_quality
                for name in ("terminated", "done"):
                    step["next", name] = step["next", name] | terminal
            intervened = storable(step, is_coach=False, keys=self.stored_keys)
            # eq. (6) reads the lowered r_u: where r_u <= the penalty (no contact, rating 1), r_c is gated off too
            intervened.set(REWARD_U, intervened.get(REWARD_U) - penalty)
            self.buffer.extend(intervened)
        # the coach judges by the image: ground-truth ratings pick the states it led the robot to
        self.reward.add_segment(segment.get(("next", "observation")), segment.get(("next", "quality_gt")))
        robot_data = storable(result.robot_segment(), is_coach=False, keys=self.stored_keys)
        self.reward.add_preference(self._terms(segment), self._terms(robot_data))
        likelihood = self.reward.fit_weights()
        margin = self.reward.margin(self._terms(segment), self._terms(robot_data))
        stored = self.buffer[: len(self.buffer)]
        stored = stored[stored.get(IS_COACH).reshape(-1)]  # the coach's rows (not RLIF's penalty rows)
        nll = fit_expert_policy(
            self.expert,
            stored["observation"],
            stored["action"],
            steps=self.config.expert.fit_steps,
            seed=self.seeds["expert"] + self.sessions,
            action_edge=self.config.expert.action_edge,
        )
        fitted = time.perf_counter()
        with open(self.corrections_path, "a") as f:
            for correction in result.corrections:
                f.write(json.dumps(asdict(correction)) + "\n")
        self.sessions += 1
        self.next_session += self.config.every
        self.corrections += len(result.corrections)
        self.rows_added += len(coach_data)
        self.answer_s += result.answer_s
        self._refresh_replay_coach_reward()
        self._refresh_coach_relabelled()
        self._refresh_coach_policy()
        cached = time.perf_counter()
        judged = {}
        if self.judge_expert is not None:  # does pi_hat itself scan? (it is what the KL pulls the actor to)
            judged = {"expert_hqi_per_trial": self.judge_expert(self.expert)["mean"]["n_hqi_gt"]}
            if self.config.update.kl_gate:  # the KL pulls only towards a pi_hat that scans at least as the actor
                judged["actor_hqi_per_trial"] = self.judge_expert(policy)["mean"]["n_hqi_gt"]
                self.set_kl_gate(judged["expert_hqi_per_trial"] >= judged["actor_hqi_per_trial"])
                judged["kl_gate_open"] = float(self.kl_open)
        end = time.perf_counter()
        elapsed = end - start
        marks = (start, rollouts_done, fitted, cached, end)  # where the session's time went: SESSION_PARTS
        parts = {f"coach_{part}_s": marks[i + 1] - marks[i] for i, part in enumerate(SESSION_PARTS)}
        self.wall_s += elapsed
        weights = self.reward.weights
        return {
            "coach_sessions": self.sessions,
            "coach_corrections": len(result.corrections),
            "coach_quality_before": result.corrections[0].quality_before,
            "coach_quality_after": result.corrections[-1].quality_after,
            "coach_segment_steps": len(coach_data),
            "coach_buffer_rows": len(stored),
            "coach_buffer_hqi_share": float((stored.get(("next", "quality_gt")) >= HQI).float().mean()),
            "coach_preference_loglik": likelihood,
            "coach_preference_margin": margin,
            "coach_bank_states": len(self.reward.bank),
            "coach_reward_sigma": self.reward.sigma,
            "expert_nll": nll,
            **judged,
            "coach_session_s": elapsed,
            **parts,
            "coach_answer_s": result.answer_s,
            **{f"w_{name[2:]}": float(w) for name, w in zip(TERMS, weights)},
            **self.effort(),
        }

    def set_kl_gate(self, open_: bool) -> None:
        """Open (the KL at ``update.kl_coef``) or close (at 0) the gate of ``update.kl_gate``."""
        self.kl_open = bool(open_)
        if self.policy_kl is not None:
            self.policy_kl.kl_coef = self.config.update.kl_coef if self.kl_open else 0.0

    def _terms(self, data: TensorDict, coach_reward: torch.Tensor | None = None) -> torch.Tensor:
        return self.reward.terms(
            data.get(("next", "reward_u")), data.get(("next", "observation")), data.get("action"), coach_reward
        )

    def relabel(self, sample: TensorDict, from_replay: bool = False) -> TensorDict:
        """Eq. (6) reward on a sampled batch once coaching has started (eq. 2 before).

        A batch drawn from R (``from_replay``, its ``index`` into R) reads r_c from the per-row
        cache when there is one; other batches compute it (R^c's batches read their own per-row cache of
        eq. (6) first: ``_relabel_coach_rows``).
        """
        if self.started:
            cached = None
            if self._caching and from_replay:
                index = sample.get("index")
                if self._relabelled_with is not None and torch.equal(self._relabelled_with, self.reward.logits):
                    # eq. (6) of these rows under the current weights, as computed per batch (combined is row by row)
                    sample.set(("next", "reward"), self.replay_relabelled[index].unsqueeze(-1))
                    return sample
                cached = self.replay_coach_reward[index]
            sample.set(("next", "reward"), self.reward.combined(self._terms(sample, cached)))
        return sample

    def _relabel_coach_rows(self, sample: TensorDict) -> TensorDict:
        """Eq. (6) on a batch from R^c (its ``index`` into R^c): read from the per-row cache where it was computed
        with the current weights (``coaching.reward.cache``), else computed on the batch (``relabel``)."""
        if (
            self.config.reward.cache
            and self._coach_relabelled_with is not None
            and torch.equal(self._coach_relabelled_with, self.reward.logits)
        ):
            sample.set(("next", "reward"), self.coach_relabelled[sample.get("index")].unsqueeze(-1))
            return sample
        return self.relabel(sample)

    def _refresh_coach_relabelled(self, chunk: int = 8192) -> None:
        """Eq. (6) of every row of R^c under the current bank and weights (after a session, or a resume): R^c's
        rows, the bank and the weights change only in sessions, so its batches read it until the next one."""
        if not self.config.reward.cache or not self.started or not len(self.buffer):
            return
        self.coach_relabelled = self._combined_by_chunks(self.buffer[: len(self.buffer)], chunk=chunk)
        self._coach_relabelled_with = self.reward.logits.detach().clone()

    def _refresh_coach_policy(self, chunk: int = 8192) -> None:
        """pi_hat's pre-tanh (loc, scale) on every row of R^c, as the loss's KL term evaluates it (after each fit,
        or a resume): pi_hat and R^c's rows change only in sessions, so the coaching steps' batches carry it until
        the next one (``coaching.expert.cache``)."""
        self.coach_policy_rows = None
        if not self.config.expert.cache or self.mixes or self.policy_kl is None or not len(self.buffer):
            return  # (under update.mode=mixed no coaching step reads it)
        rows = self.buffer[: len(self.buffer)]
        parts = [self.policy_kl.coach_loc_scale(rows[start : start + chunk]) for start in range(0, len(rows), chunk)]
        self.coach_policy_rows = (torch.cat([loc for loc, _ in parts]), torch.cat([scale for _, scale in parts]))

    def _with_coach_policy(self, sample: TensorDict) -> TensorDict:
        """A coaching step's batch from R^c (its ``index`` into R^c) with pi_hat's (loc, scale) on its rows, read from
        the per-row cache where there is one for R^c as it is (else the loss evaluates pi_hat on the batch)."""
        if self.coach_policy_rows is not None and len(self.coach_policy_rows[0]) == len(self.buffer):
            index, keys = sample.get("index"), self.policy_kl.tensor_keys
            sample.set(keys.coach_loc, self.coach_policy_rows[0][index])
            sample.set(keys.coach_scale, self.coach_policy_rows[1][index])
        return sample

    def _combined_by_chunks(
        self, rows: TensorDict, coach_reward: torch.Tensor | None = None, chunk: int = 8192
    ) -> torch.Tensor:
        """Eq. (6) [N] of each row of ``rows``, ``chunk`` rows at a time, with their r_c given per row in
        ``coach_reward`` (R's cache) or computed against the bank (R^c's rows)."""
        values = torch.empty(len(rows))
        for start in range(0, len(rows), chunk):
            part = slice(start, min(start + chunk, len(rows)))
            terms = self._terms(rows[part], None if coach_reward is None else coach_reward[part])
            values[part] = self.reward.combined(terms)[:, 0]
        return values

    @property
    def _caching(self) -> bool:
        return self.replay is not None and self.config.reward.cache

    def attach_replay(self, replay: TensorDictReplayBuffer) -> None:
        """The training buffer R whose rows' r_c and eq. (6) reward are cached (with ``coaching.reward.cache``)."""
        self.replay = replay
        self.replay_coach_reward = torch.zeros(replay.storage.max_size)
        self.replay_relabelled = torch.zeros(replay.storage.max_size)
        self._relabelled_with = None

    def stored(self, indices: torch.Tensor, transitions: TensorDict) -> None:
        """r_c and eq. (6) of transitions just written to R at ``indices`` (nothing to do before the first session)."""
        if self._caching and self.started:
            r_c = self.reward.coach_reward(
                transitions.get(("next", "observation")), transitions.get(("next", "reward_u"))
            )
            self.replay_coach_reward[indices] = r_c
            if self._relabelled_with is not None and torch.equal(self._relabelled_with, self.reward.logits):
                self.replay_relabelled[indices] = self.reward.combined(self._terms(transitions, r_c))[:, 0]
            else:  # the weights moved without a refresh: batches compute eq. (6) themselves until the next one
                self._relabelled_with = None

    def _refresh_replay_coach_reward(self, chunk: int = 8192) -> None:
        """Recompute r_c of every row of R (after the bank changed), then eq. (6) of every row."""
        if not self._caching or not len(self.replay):
            return
        rows = self.replay[: len(self.replay)]
        features, reward_u = rows.get(("next", "observation")), rows.get(("next", "reward_u"))  # views, no copies
        for start in range(0, len(features), chunk):
            part = slice(start, min(start + chunk, len(features)))
            self.replay_coach_reward[part] = self.reward.coach_reward(features[part], reward_u[part])
        self._refresh_replay_relabelled(rows, chunk)

    def _refresh_replay_relabelled(self, rows: TensorDict, chunk: int = 8192) -> None:
        """Eq. (6) of every row of R from its cached r_c under the current reward weights (after they or r_c
        changed: a session, a resume); relabel reads it while the weights stay these."""
        self.replay_relabelled[: len(rows)] = self._combined_by_chunks(rows, self.replay_coach_reward, chunk)
        self._relabelled_with = self.reward.logits.detach().clone()

    def cut_corrections(self) -> None:
        """Cut ``corrections.jsonl`` back to the sessions this program has held (a resumed run holds the sessions of
        its checkpoint: those after it are held again, and must not stand twice). A session's corrections are
        written at its end, each with the session's step, and every later session's step is at least
        ``next_session``; the file is rewritten atomically, so a kill leaves it whole, cut or not."""
        if not self.corrections_path.is_file():
            return
        lines = self.corrections_path.read_text().splitlines(keepends=True)
        kept = [  # a line without its newline is a write a kill cut short
            line for line in lines if line.endswith("\n") and json.loads(line)["training_step"] < self.next_session
        ]
        if len(kept) < len(lines):
            tmp = self.corrections_path.with_name(self.corrections_path.name + ".tmp")
            tmp.write_text("".join(kept))
            tmp.replace(self.corrections_path)
            log.info("corrections.jsonl cut back to the checkpoint: %d of %d lines kept", len(kept), len(lines))

    def _logged_corrections(self) -> int:
        """The corrections ``corrections.jsonl`` holds (after ``cut_corrections``)."""
        if not self.corrections_path.is_file():
            return 0
        return len(self.corrections_path.read_text().splitlines())

    def close(self) -> None:
        """Training is over: the coach releases what it holds (a person's console, its renderer)."""
        self.coach.close()

    def coach_batch(self) -> TensorDict | None:
        """A batch from R^c (None while it is empty): ``update.batch_size`` rows for a coaching
        gradient step, or ``update.rows`` to join an R batch under ``update.mode=mixed``."""
        if not len(self.buffer):
            return None
        with self.own_stream():  # R^c's sampler draws from coaching's stream, not training's
            return self.buffer.sample()

    def state_dict(self) -> dict:
        return {
            "buffer": buffer_contents(self.buffer),
            "reward": self.reward.state_dict(),
            "next_session": self.next_session,
            "sessions": self.sessions,
            "skipped": self.skipped,
            "wall_s": self.wall_s,
            "effort": {"corrections": self.corrections, "rows": self.rows_added, "answer_s": self.answer_s},
            "coach": self.coach.state_dict(),
            "env_rng": self.env.rng_state(),
            "torch_rng": self.torch_rng,
            "kl_open": self.kl_open,
            "expert": self.expert.state_dict(),
            # the cache is saved, not recomputed on resume, so that a resumed run is the same run
            "replay_coach_reward": self.replay_coach_reward[: len(self.replay)].clone()
            if self._caching
            else torch.zeros(0),
        }

    def load_state_dict(self, state: dict) -> None:
        restore_buffer(self.buffer, state["buffer"], self.stored_keys)
        self.reward.load_state_dict(state["reward"])
        self.next_session, self.sessions = int(state["next_session"]), int(state["sessions"])
        self.cut_corrections()
        self.skipped = int(state.get("skipped", 0))
        self.wall_s = float(state["wall_s"])
        if "effort" in state:
            effort = state["effort"]
            self.corrections, self.rows_added = int(effort["corrections"]), int(effort["rows"])
            self.answer_s = float(effort["answer_s"])
        else:  # checkpoints before the effort was counted: what the kept records still tell
            self.corrections = self._logged_corrections()
            self.rows_added = len(self.buffer)
            log.warning(
                "this checkpoint predates the coach's effort count: effort_corrections is recounted from "
                "corrections.jsonl, effort_rows from R^c's rows (%d; a lower bound where R^c was full) and "
                "effort_answer_s counts from this resume",
                self.rows_added,
            )
        if "coach" in state:
            self.coach.load_state_dict(state["coach"])
        else:  # checkpoints before the coach kinds: the synthetic coach's random state
            self.coach.load_state_dict({"rng": state["coach_rng"]})
        self.env.set_rng_state(state["env_rng"])
        if "torch_rng" in state:  # checkpoints before coaching's own streams drew from training's
            self.torch_rng = state["torch_rng"]
        self.set_kl_gate(state.get("kl_open", True))
        self.expert.load_state_dict(state["expert"])
        if self._caching:
            cached = state["replay_coach_reward"]
            self.replay_coach_reward[: len(cached)] = cached
            if self.started and len(self.replay):  # eq. (6) per row follows from the saved r_c and weights
                self._refresh_replay_relabelled(self.replay[: len(self.replay)])
        self._refresh_coach_relabelled()  # from the restored R^c, bank and weights: what the session computed
        self._refresh_coach_policy()  # from the restored R^c and pi_hat: the same
