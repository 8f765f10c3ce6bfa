"""One run's pilot figures from its records: training reward per window, critic-loss extremes, HQI figures.

The reward is ``metrics.csv``'s ``normalized_avg_reward`` (eq. 2 of the collected steps over 1 + eta), averaged
per ``WINDOW`` env steps; the critic loss is ``loss_qvalue`` of the regular updates, a run-away once it exceeds
``RUNAWAY_LOSS``; the HQI figures come from an evaluation (by default the 50-trial one,
``eval_<phantom>_50trials.json``), where the run has it.
"""

from __future__ import annotations

import numpy as np

from rus_coach.analysis import records

WINDOW = 10000
"""Env steps per training-reward window."""
RUNAWAY_LOSS = 100.0
"""A critic loss above this is a run-away (the uncoached pilot runs' figures: benchmarks/results/pilot_50k)."""


def reward_windows(steps: np.ndarray, reward: np.ndarray, window: int = WINDOW) -> list[float]:
    """Mean reward per window (0, window], (window, 2 window], ... up to the last logged step."""
    return [float(reward[(steps > lo) & (steps <= lo + window)].mean()) for lo in range(0, int(steps.max()), window)]


def hqi_figures(run: records.Run, phantom: str = "p0", **which) -> dict:
    """HQIs per trial, trials with an HQI, trials and the mean first HQI step (ground truth) of an evaluation."""
    n_hqi = records.trials(run, phantom, "n_hqi_gt", **which)
    return {
        "hqi_per_trial": float(n_hqi.mean()),
        "trials_with_hqi": int((n_hqi > 0).sum()),
        "trials": len(n_hqi),
        "first_hqi_step": float(records.trials(run, phantom, "first_hqi_step_gt", **which).mean()),
    }


def summarise_run(run: records.Run, phantom: str = "p0", trials: int | None = 50) -> dict:
    """Reward per window, critic-loss extremes and (where evaluated so) the HQI figures of one run."""
    rows = records.metrics(run)
    steps, reward = records.column(rows, "normalized_avg_reward")
    losses = list(zip(*records.column(rows, "loss_qvalue"))) if "loss_qvalue" in rows[0] else []
    summary = {
        "run": str(run),
        "env_steps": int(steps.max()),
        "reward_windows": reward_windows(steps, reward),
        "max_critic_loss": max((float(v) for _, v in losses), default=float("nan")),
        "critic_loss_over_100_from": next((int(s) for s, v in losses if v > RUNAWAY_LOSS), None),
    }
    if records.has_evaluation(run, phantom, trials=trials):
        summary.update(hqi_figures(run, phantom, trials=trials))
    return summary
