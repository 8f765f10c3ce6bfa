"""The paper's learning-curve figure (normalised average reward over training steps) and convergence steps.

A run's curve is the ``normalized_avg_reward`` column of its ``metrics.csv``: the
mean eq.-(2) reward of the env steps of each logging window divided by its
maximum 1 + eta (for coached runs too, so that policies are compared on the same
scale). Seeds are aligned on their common logging steps; the figure shows the
mean with a band of one standard deviation.

Convergence step (the paper gives no definition; this is ours): smooth the
seed-mean curve with a moving average over ``window`` logs; its plateau is the
mean of the smoothed curve over the last ``tail`` fraction of training. The
policy has converged if the plateau lies at least ``min_rise`` above the
smoothed curve's start, and its convergence step is the first step from which the
smoothed curve stays at or above start + ``fraction`` x (plateau - start) until
the end. Otherwise it has not converged within the run.

``plot_speed_curves`` draws a speed comparison's learning-speed evaluations
(``eval_curve.csv``) per arm, against env steps and against the coach's effort.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rus_coach.analysis import records
from rus_coach.analysis.learning_speed import effort_at
from rus_coach.analysis.table import LABELS, POLICIES

PAPER_CONVERGENCE = {"none": None, "every_20k": 150_000, "every_10k": 120_000, "every_5k": 100_000}
"""The paper's convergence steps (its Fig. 4 and text; 'none' did not converge within 200k)."""


def seed_band(run_dirs: list[records.Run]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, std) over seeds, on the logging steps all runs share."""
    curves = [records.curve(d) for d in run_dirs]
    common = curves[0][0]
    for steps, _ in curves[1:]:
        common = np.intersect1d(common, steps)
    if len(common) == 0:
        raise ValueError("the runs share no logging step")
    values = np.stack([v[np.searchsorted(s, common)] for s, v in curves])
    return common, values.mean(0), values.std(0)


def convergence_step(
    steps: np.ndarray,
    values: np.ndarray,
    *,
    window: int = 5,
    tail: float = 0.1,
    fraction: float = 0.9,
    min_rise: float = 0.05,
) -> int | None:
    """The convergence step by the module's definition; None if the curve has not converged."""
    if len(steps) != len(values) or len(steps) == 0:
        raise ValueError("convergence_step needs as many steps as values, at least one")
    window = max(1, min(window, len(values)))
    smooth = np.convolve(values, np.ones(window) / window, mode="valid")
    smooth_steps = steps[window - 1 :]
    start = smooth[0]
    plateau = smooth[-max(1, int(round(tail * len(smooth)))) :].mean()
    if plateau - start < min_rise:
        return None
    level = start + fraction * (plateau - start)
    below = np.flatnonzero(smooth < level)
    first = 0 if len(below) == 0 else below[-1] + 1
    return int(smooth_steps[first]) if first < len(smooth) else None


def plot_learning_curves(
    runs: dict[str, list[records.Run]],
    path: Path,
    *,
    title: str = "",
    step_scale: float = 1.0,
    labels: dict[str, str] | None = None,
) -> dict[str, int | None]:
    """The figure at ``path``; returns each policy's convergence step.

    ``step_scale`` maps the paper's convergence steps onto this scale (quick: 0.1) for the
    dashed markers of the paper's values; ``labels``: legend names by policy (default: the paper's).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    converged = {}
    for i, policy in enumerate(p for p in POLICIES if p in runs):
        steps, mean, std = seed_band(runs[policy])
        color = f"C{i}"
        ax.plot(steps, mean, color=color, label=f"{(labels or LABELS)[policy]} ({len(runs[policy])} seeds)")
        ax.fill_between(steps, mean - std, mean + std, color=color, alpha=0.2)
        converged[policy] = convergence_step(steps, mean)
        if converged[policy] is not None:
            ax.axvline(converged[policy], color=color, lw=1)
        if PAPER_CONVERGENCE.get(policy) is not None:
            ax.axvline(PAPER_CONVERGENCE[policy] * step_scale, color=color, lw=1, ls="--")
    ax.set_xlabel("training env steps")
    ax.set_ylabel("normalised average reward")
    ax.set_title(title or "Learning curves (solid: our convergence step; dashed: the paper's, scaled)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return converged


def plot_speed_curves(runs: dict[str, list[records.Run]], path: Path) -> Path:
    """The evaluated HQIs per trial of each arm (mean over seeds, min-max band) against env steps, and against
    the corrections the coach had given (coached arms)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (by_steps, by_effort) = plt.subplots(1, 2, figsize=(12, 4), dpi=120)
    for arm, group in runs.items():
        curves = [records.column(records.eval_curve(run), "n_hqi_gt") for run in group]
        steps = curves[0][0]
        kept = [i for i, (at, _) in enumerate(curves) if np.array_equal(at, steps)]  # seeds evaluated alike
        hqi = np.array([curves[i][1] for i in kept])
        line = by_steps.plot(steps, hqi.mean(0), label=f"{arm} ({len(kept)} seeds)")[0]
        by_steps.fill_between(steps, hqi.min(0), hqi.max(0), color=line.get_color(), alpha=0.2)
        coaching = [records.coaching(group[i]) for i in kept]
        if all(rows and "effort_corrections" in rows[0] for rows in coaching):
            effort = np.mean([effort_at(rows, steps)["corrections"] for rows in coaching], axis=0)
            by_effort.plot(effort, hqi.mean(0), label=arm, color=line.get_color())
    reference = float(records.eval_curve(next(iter(runs.values()))[0])[0]["scripted_n_hqi_gt"])
    for ax, label in ((by_steps, "env steps"), (by_effort, "corrections given (mean over seeds)")):
        ax.axhline(reference, color="k", linestyle="--", linewidth=1, label="scripted sonographer")
        ax.set_xlabel(label)
        ax.set_ylabel("HQIs per trial (learning-speed evaluation)")
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
