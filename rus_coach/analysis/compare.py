"""Coached vs uncoached: two groups of runs (one run per seed) compared on an evaluation, seeds as the unit.

Each run's trials are reduced to its mean; the test is an exact permutation test of the difference of the two
groups' seed means (``scipy.stats.permutation_test``, independent samples: every assignment of the seed means to
the groups when there are at most ``resamples`` of them, random ones otherwise), one-sided in the direction that
favours group A (more HQIs, an earlier first HQI). The confidence interval is a seed bootstrap of the same
difference (``scipy.stats.bootstrap``, percentile, each group resampled on its own). Trials pooled over seeds are
given beside it as a secondary figure, never tested: trials of one seed are not independent draws of the policy.
"""

from __future__ import annotations

from math import comb

import numpy as np
from scipy import stats

from rus_coach.analysis import records

MEASURES = {"n_hqi_gt": "greater", "first_hqi_step_gt": "less"}
"""Per-trial key -> the alternative under which group A is better."""


def seed_means(runs: list[records.Run], phantom: str, key: str, **which) -> np.ndarray:
    """One mean per run (seed) of a per-trial column of its evaluation."""
    return np.array([records.trials(run, phantom, key, **which).mean() for run in runs])


STATISTIC_DECIMALS = 9
"""Decimals the test statistic is rounded to, so that assignments whose differences are equal in exact arithmetic
tie: scipy's tolerance is relative to the observed difference (100 eps of it), which float rounding of means
near 40 exceeds when the difference is small (an every_2500 - none p came out 39/252 instead of 40/252)."""


def _difference(a, b, axis=-1):
    return np.round(np.mean(a, axis=axis) - np.mean(b, axis=axis), STATISTIC_DECIMALS)


def _paired_difference(a, b, axis=-1):
    return np.round(np.mean(a - b, axis=axis), STATISTIC_DECIMALS)


def seed_statistics(
    a: np.ndarray,
    b: np.ndarray,
    alternative: str,
    *,
    resamples: int = 9999,
    confidence: float = 0.95,
    seed: int = 0,
    paired: bool = False,
) -> dict:
    """Difference of seed means, its permutation p (``alternative``: "greater", "less", "two-sided") and a
    bootstrap CI. ``paired``: a[i] and b[i] come from the same seed (pi_hat and the actor of one run): the test
    flips the sign of each seed's difference (2^n assignments) and the bootstrap resamples seeds whole."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if paired and (a.shape != b.shape or a.size < 2):
        raise ValueError(
            f"a paired comparison needs one value per seed in both groups and at least two seeds; "
            f"got {a.shape} and {b.shape}"
        )
    statistic = _paired_difference if paired else _difference
    assignments = 2 ** len(a) if paired else comb(len(a) + len(b), len(a))
    test = stats.permutation_test(
        (a, b),
        statistic,
        permutation_type="samples" if paired else "independent",
        alternative=alternative,
        n_resamples=resamples,
        vectorized=True,
        rng=np.random.default_rng(seed),
    )
    result = {
        "difference": float(statistic(a, b)),
        "p": float(test.pvalue),
        "exact": assignments <= resamples,
        "assignments": assignments,
    }
    if len(a) > 1 and len(b) > 1:
        ci = stats.bootstrap(
            (a, b),
            statistic,
            method="percentile",
            n_resamples=resamples,
            vectorized=True,
            paired=paired,
            confidence_level=confidence,
            rng=np.random.default_rng(seed),
        ).confidence_interval
        result["ci"] = [float(ci.low), float(ci.high)]
    else:
        result["ci"] = [float("nan"), float("nan")]
    return result


def holm(pvalues) -> list[float]:
    """Holm's step-down adjustment of ``pvalues`` (one per hypothesis of a family), in their order: the k-th
    smallest p times (m - k + 1), made monotone and capped at 1. A family's hypotheses are rejected at level alpha
    where the adjusted p < alpha, with the family-wise error rate kept at alpha (scipy has BH, not Holm)."""
    p = np.asarray(pvalues, dtype=float)
    adjusted, running = np.empty(len(p)), 0.0
    for rank, i in enumerate(np.argsort(p, kind="stable")):
        running = max(running, (len(p) - rank) * p[i])
        adjusted[i] = min(1.0, running)
    return adjusted.tolist()


def compare(
    group_a: list[records.Run],
    group_b: list[records.Run],
    phantom: str = "p0",
    *,
    trials: int | None = 50,
    resamples: int = 9999,
    seed: int = 0,
) -> dict:
    """Per measure: seed means of both groups, their mean, the test on them and the pooled-trial means."""
    which = {"trials": trials}
    result = {
        "a": [str(r) for r in group_a],
        "b": [str(r) for r in group_b],
        "phantom": phantom,
        "unit": "seed",
        "trials_per_run": trials,
    }
    for key, alternative in MEASURES.items():
        a, b = seed_means(group_a, phantom, key, **which), seed_means(group_b, phantom, key, **which)
        pooled = [
            np.concatenate([records.trials(r, phantom, key, **which) for r in group]) for group in (group_a, group_b)
        ]
        result[key] = {
            "seed_means": [a.tolist(), b.tolist()],
            "mean": [float(a.mean()), float(b.mean())],
            "alternative": alternative,
            **seed_statistics(a, b, alternative, resamples=resamples, seed=seed),
            "pooled_trials": [len(p) for p in pooled],
            "pooled_mean": [float(p.mean()) for p in pooled],
        }
        if key == "n_hqi_gt":
            result[key]["pooled_trials_with_hqi"] = [int((p > 0).sum()) for p in pooled]
    return result
