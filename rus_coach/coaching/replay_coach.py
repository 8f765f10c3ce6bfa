"""A coach that gives, session by session, the corrections a run logged (``corrections.jsonl``).

A coached run writes every correction it executed to its ``corrections.jsonl``.
``ReplayCoach`` reads such a file and answers each of a new run's sessions with
the same corrections in the same order, so that a coached run (by the synthetic
coach, or later by a person) can be reproduced and shared: with the same config
and seed, the replayed run is the logged run (``tests/test_replay_coach.py``).

A logged session ends where its corrections end (a person may have said
"done"); a session the logged run does not have (it was skipped there: the
person skipped it or did not answer) is skipped too. It checks that the runs
stay together: a session that ends before all of its logged corrections were
given, or logged corrections of a session step the replay has passed, stop the
run with a message saying where the two part (another config, seed or code
version). What can be known before any work is checked then, by the config
(``check_schedule``): every logged session falls on a session step of the run
(``session_steps``), no session holds more corrections than a session may give
or a point outside its trajectory, and a run folder's own file was logged under
the run's seed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rus_coach.coaching.coach import CORRECTION_GROUPS, Coach, SessionEnded, SessionSkipped


class ReplayError(ValueError):
    """A corrections file that cannot be replayed, or a run that parts from the one it replays."""


def read_corrections(path: Path) -> list[dict]:
    """The corrections of a ``corrections.jsonl``, each checked: training_step, t_c (or t_c_asked) >= 0,
    a_c six finite numbers, group one of ``CORRECTION_GROUPS``. Errors name the file and line."""
    path = Path(path)
    if not path.is_file():
        raise ReplayError(f"coaching.coach.path={str(path)!r}: no such file (a run's corrections.jsonl)")
    corrections = []
    with open(path) as lines:
        for number, line in enumerate(lines, 1):
            if not line.strip():
                continue
            where = f"{path.name}, line {number}"
            try:
                entry = json.loads(line)
            except json.JSONDecodeError as error:
                raise ReplayError(f"{where}: not JSON ({error.msg})") from None
            if not isinstance(entry, dict):
                raise ReplayError(f"{where}: expected an object with training_step, t_c, a_c, group")
            t_c = entry.get("t_c_asked", entry.get("t_c"))
            a_c = entry.get("a_c")
            for key, ok in (
                ("training_step", _int(entry.get("training_step"))),
                ("t_c", _int(t_c)),
                (
                    "a_c",
                    isinstance(a_c, list)
                    and len(a_c) == 6
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in a_c),
                ),
                ("group", entry.get("group") in CORRECTION_GROUPS),
            ):
                if not ok:
                    allowed = {
                        "training_step": "an integer >= 0",
                        "t_c": "an integer >= 0",
                        "a_c": "a list of 6 finite numbers",
                        "group": f"one of {', '.join(CORRECTION_GROUPS)}",
                    }[key]
                    raise ReplayError(f"{where}: {key} must be {allowed}")
            corrections.append(
                {
                    "training_step": entry["training_step"],
                    "t_c": t_c,
                    "a_c": [float(v) for v in a_c],
                    "group": entry["group"],
                }
            )
    if not corrections:
        raise ReplayError(f"coaching.coach.path={str(path)!r} holds no corrections")
    return corrections


def check_source(path: str | Path, run_dir: Path) -> None:
    """A replayed file must not be the run's own ``corrections.jsonl``, which the run appends to."""
    if Path(path).resolve() == (Path(run_dir) / "corrections.jsonl").resolve():
        raise ReplayError(
            f"coaching.coach.path={str(path)!r} is this run's own corrections.jsonl, which the run "
            "appends to: replay another run's file (copy it first to replay into this folder)"
        )


def session_steps(every: int, frames_per_batch: int, total_steps: int) -> list[int]:
    """The env steps at which a run has its coaching sessions: after each collection of ``frames_per_batch`` steps
    that reaches the next due step (``CoachingProgram.due``: a multiple of ``every`` counted from the last session),
    up to the ``total_steps`` the collector rounds up to whole collections; none for ``every`` 0."""
    if every <= 0:
        return []
    found, due = [], every
    for steps in range(frames_per_batch, -(-total_steps // frames_per_batch) * frames_per_batch + 1, frames_per_batch):
        if steps >= due:
            found.append(steps)
            due += every
    return found


def logged_run_config(path: str | Path) -> dict | None:
    """The config of the run that logged ``path``: its folder's ``config.yaml``, where ``path`` is a run folder's
    own ``corrections.jsonl`` (None otherwise: a file copied elsewhere, or no config beside it)."""
    path = Path(path)
    config = path.parent / "config.yaml"
    if path.name != "corrections.jsonl" or not config.is_file():
        return None
    from omegaconf import OmegaConf

    loaded = OmegaConf.to_container(OmegaConf.load(config))
    return loaded if isinstance(loaded, dict) else None


def check_schedule(
    path: str | Path,
    steps: list[int],
    *,
    schedule: str,
    seed: int,
    max_corrections: int,
    trajectory_steps: int,
) -> None:
    """Refuse, before any work, a corrections file a run cannot replay to its end: a logged session at a step that
    is not one of the run's session ``steps`` (another schedule, described by ``schedule``), sessions out of order,
    more corrections in a session than ``max_corrections``, a t_c outside the sessions' ``trajectory_steps``, or
    a file its run logged under another ``seed`` (read from the run folder's config.yaml where the file is
    one's own corrections.jsonl)."""
    where = f"coaching.coach.path={str(path)!r}"
    corrections = read_corrections(Path(path))
    logged = list(dict.fromkeys(c["training_step"] for c in corrections))
    if logged != sorted(logged) or len(logged) != len({*logged}):
        raise ReplayError(f"{where}: its sessions are not in training order (steps {', '.join(map(str, logged))})")
    missing = [step for step in logged if step not in set(steps)]
    if missing:
        shown = ", ".join(map(str, steps[:6])) + (", ..." if len(steps) > 6 else "") if steps else "none"
        raise ReplayError(
            f"{where} holds a session at step {missing[0]}, which this run ({schedule}) has no session at "
            f"(its sessions: {shown}): replay it under the schedule it was logged with"
        )
    for step in logged:
        count = sum(c["training_step"] == step for c in corrections)
        if count > max_corrections:
            raise ReplayError(
                f"{where}: its session at step {step} has {count} corrections, more than "
                f"coaching.coach.max_corrections={max_corrections} lets a session give"
            )
    late = next((c for c in corrections if c["t_c"] >= trajectory_steps), None)
    if late is not None:
        raise ReplayError(
            f"{where}: t_c={late['t_c']} at step {late['training_step']} lies outside this run's "
            f"{trajectory_steps}-step sessions (env.max_episode_steps={trajectory_steps})"
        )
    config = logged_run_config(path)
    if config is not None and config.get("seed") != seed:
        raise ReplayError(
            f"{where} was logged by a run of seed={config.get('seed')} ({Path(path).parent / 'config.yaml'}), "
            f"this run has seed={seed}: a replay is its run only under the same seed (seed={config.get('seed')})"
        )


def _int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


class ReplayCoach(Coach):
    """Gives the logged corrections of a run, session by session (``coaching.coach.kind=replay``).

    Args:
        path: the ``corrections.jsonl`` of the run to replay.

    The correction point returned is the one the logged coach gave (``t_c_asked``; files
    written before it was logged hold only the executed ``t_c``, which the session may move
    again, so that such a replay can part from its run: it then stops with a ``ReplayError``).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.corrections = read_corrections(self.path)
        self.cursor = 0
        """Index of the next correction to give."""
        self.session_step: int | None = None

    def start_session(self, training_step: int, preview=None) -> None:
        """A session begins at ``training_step``: the logged session there is given, or, where the logged run has
        none at that step (skipped there), this one is skipped."""
        if self.session_step is not None and self._at(self.session_step):
            raise ReplayError(
                f"the session at step {self.session_step} ended before all its logged corrections "
                f"were given ({self.path.name}): this run parts from the logged one"
            )
        self.session_step = None
        if self.cursor == len(self.corrections):
            raise SessionSkipped(
                f"{self.path.name} has no session at step {training_step} (its "
                f"{len(self.corrections)} corrections are all given)"
            )
        logged = self.corrections[self.cursor]["training_step"]
        if logged < training_step:
            raise ReplayError(
                f"a session at step {training_step}, but {self.path.name} has corrections at step "
                f"{logged}, which this run had no session at: replay with the logged run's config "
                "and seed"
            )
        if logged > training_step:
            raise SessionSkipped(f"{self.path.name} has no session at step {training_step} (skipped in the logged run)")
        self.session_step = training_step

    def _at(self, training_step: int) -> bool:
        return self.cursor < len(self.corrections) and self.corrections[self.cursor]["training_step"] == training_step

    def correct(self, targets: np.ndarray, quality: np.ndarray, t_c: int | None = None) -> tuple[int, np.ndarray, str]:
        if self.session_step is None or not self._at(self.session_step):
            raise SessionEnded(f"the logged session at step {self.session_step} ends here")
        entry = self.corrections[self.cursor]
        if entry["t_c"] >= len(targets):
            raise ReplayError(
                f"{self.path.name}: t_c={entry['t_c']} lies outside this session's {len(targets)}-step trajectory"
            )
        self.cursor += 1
        return entry["t_c"], np.asarray(entry["a_c"], float), entry["group"]

    def state_dict(self) -> dict:
        return {"cursor": self.cursor, "session_step": -1 if self.session_step is None else self.session_step}

    def load_state_dict(self, state: dict) -> None:
        self.cursor = int(state["cursor"])
        self.session_step = None if int(state["session_step"]) < 0 else int(state["session_step"])
