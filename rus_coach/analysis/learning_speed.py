"""How soon a run learnt to scan, from its learning-speed evaluations (``eval_curve.csv``; issue 40, item 1).

The curve is the evaluated HQIs per trial (ground truth, ``n_hqi_gt``) against env steps, from step 0 to the
run's end. Its reference is the scripted sonographer's HQIs per trial under the same protocol
(``scripted_n_hqi_gt``, the same in every row):

- ``steps_to_50`` / ``steps_to_80``: the env steps at which the curve first reaches 50 % / 80 % of the reference,
  interpolated linearly between the two evaluations around the crossing; a run that never reaches it is
  *censored*: its figure is its last evaluated step, and ``censored_50`` / ``censored_80`` say so (a lower bound,
  not a value).
- ``auc``: the area under the curve (trapezoids) over the steps it spans, in HQIs per trial: the mean level over
  the run, higher for a run that learnt sooner.

A coached run's figures add what the coach gave (issue 40, item 3), from ``coaching.csv``'s cumulative
``effort_*`` columns (``rus_coach.coaching.program.EFFORT``): ``effort``, its totals at the run's end, and
``corrections_to_50`` / ``corrections_to_80``, the corrections the coach had given by the step of the crossing
(the curve against effort, not env steps; None where the crossing is censored).
"""

from __future__ import annotations

import numpy as np

from rus_coach.analysis import records

FRACTIONS = (0.5, 0.8)
"""Shares of the scripted sonographer's HQIs per trial whose first crossing is reported."""


def steps_to(steps: np.ndarray, hqi: np.ndarray, target: float) -> tuple[float, bool]:
    """(env steps at which ``hqi`` first reaches ``target``, censored): interpolated between the evaluations
    around the crossing; (the last step, True) where it never does."""
    reached = np.flatnonzero(hqi >= target)
    if reached.size == 0:
        return float(steps[-1]), True
    i = int(reached[0])
    if i == 0:
        return float(steps[0]), False
    s0, s1, h0, h1 = steps[i - 1], steps[i], hqi[i - 1], hqi[i]
    return float(s0 + (target - h0) / (h1 - h0) * (s1 - s0)), False


def figures(rows: list[dict]) -> dict:
    """The learning-speed figures of one run's ``eval_curve.csv`` rows (``records.eval_curve``)."""
    if len(rows) < 2:
        raise ValueError(f"a learning curve needs at least two evaluations, got {len(rows)}")
    steps, hqi = records.column(rows, "n_hqi_gt")
    if np.any(np.diff(steps) <= 0):
        raise ValueError(f"eval_curve rows must be in increasing env steps, got {steps.tolist()}")
    reference = float(rows[0]["scripted_n_hqi_gt"])
    result = {"scripted_n_hqi_gt": reference, "evaluations": len(rows), "last_step": int(steps[-1])}
    for fraction in FRACTIONS:
        key = round(fraction * 100)
        result[f"steps_to_{key}"], result[f"censored_{key}"] = steps_to(steps, hqi, fraction * reference)
    result["auc"] = float(np.trapezoid(hqi, steps) / (steps[-1] - steps[0]))
    result["final_n_hqi_gt"] = float(hqi[-1])
    return result


def effort_at(coaching_rows: list[dict], steps) -> dict[str, np.ndarray]:
    """The coach's cumulative effort (each ``effort_*`` column of ``coaching.csv``, without the prefix) the actor
    evaluated at each of ``steps`` could have learnt from: that logged by the last session before the step (a
    session at an evaluation's step runs just before it, after that step's updates), 0 before the first."""
    steps = np.asarray(steps, float)
    names = [key for key in (coaching_rows[0] if coaching_rows else {}) if key.startswith("effort_")]
    session_steps = np.array([float(row["env_steps"]) for row in coaching_rows])
    last = np.searchsorted(session_steps, steps, side="left") - 1  # -1: before the first session
    effort = {}
    for name in names:
        given = np.array([0.0] + [float(row.get(name) or "nan") for row in coaching_rows])  # "": not counted then
        effort[name.removeprefix("effort_")] = given[last + 1]
    return effort


def learning_speed(run: records.Run) -> dict | None:
    """:func:`figures` of ``run``'s learning-speed evaluations, with the coach's effort where the run was coached
    (see the module docstring); None for a run recorded without (at least two of) them."""
    rows = records.eval_curve(run)
    if len(rows) < 2:
        return None
    result = figures(rows)
    coaching = records.coaching(run)
    if coaching and "effort_corrections" in coaching[0]:  # coaching.csv from before the effort count: no figures
        last = coaching[-1]  # the totals: every session of the run
        result["effort"] = {key.removeprefix("effort_"): float(last[key]) for key in last if key.startswith("effort_")}
        for fraction in FRACTIONS:
            key = round(fraction * 100)
            at = effort_at(coaching, [result[f"steps_to_{key}"]])["corrections"][0]
            result[f"corrections_to_{key}"] = None if result[f"censored_{key}"] else float(at)
    return result
