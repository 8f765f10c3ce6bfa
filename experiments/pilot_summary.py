"""The pilot tables' figures from run records (no checkpoint needed).

    python experiments/pilot_summary.py RUN_DIR [RUN_DIR ...]
    python experiments/pilot_summary.py --compare A_RUN,A_RUN,... B_RUN,B_RUN,... [--permutations 9999]
        [--plot OUT.png --labels A_NAME B_NAME]

Per run (a ``python -m rus_coach.train`` directory), from ``metrics.csv``: the mean
normalised training reward per 10k-step window, the maximum critic loss
(``loss_qvalue`` of the regular updates) and the first logged step where it exceeds
100 (a run-away); and from ``eval_p0_50trials.json``
(``python -m rus_coach.evaluate checkpoint=RUN trials=50 out=RUN/eval_p0_50trials.json``),
where present, the HQI per trial, the trials with an HQI and the mean first HQI step.
``--phantom p1`` reads ``eval_p1_50trials.json`` instead (``... env=p1 trials=50
out=RUN/eval_p1_50trials.json``), the unseen phantom. The figures are
:func:`rus_coach.analysis.summary.summarise_run`'s.

``--compare A B`` compares two groups of runs, one run per seed, on their 50-trial evaluations with seeds as
the unit (:mod:`rus_coach.analysis.compare`): an exact one-sided permutation test on the seed means that A has
more HQIs and an earlier first HQI than B, a seed-bootstrap CI of the difference, and the trials pooled over
seeds beside them (not tested). ``--plot`` draws the two groups' training reward (per 10k-step window, each
run and the group mean) and their 50-trial HQI figures per seed. This is how
``benchmarks/results/pilot_50k/README.md``'s comparisons were computed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rus_coach.analysis import records
from rus_coach.analysis.compare import compare
from rus_coach.analysis.summary import WINDOW, summarise_run


def _has_metrics(run: records.Run) -> bool:
    try:
        records.metrics(run)
    except FileNotFoundError:
        return False
    return True


def plot_comparison(
    group_a: list[records.Run], group_b: list[records.Run], labels: tuple[str, str], out: Path, comparison: dict
) -> None:
    """Training reward per 10k window and 50-trial HQI figures per run, the two groups side by side.

    ``comparison``: ``compare``'s result for the two groups (its pooled means are the dashed lines).
    """
    phantom = comparison["phantom"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (curve, hqi, first) = plt.subplots(1, 3, figsize=(13, 3.8), gridspec_kw={"width_ratios": [2, 1, 1]})
    for index, (group, label, colour, offset) in enumerate(
        ((group_a, labels[0], "tab:blue", -0.15), (group_b, labels[1], "tab:grey", 0.15))
    ):
        summaries = [summarise_run(run, phantom) for run in group]
        windows = np.array([s["reward_windows"] for s in summaries])
        centres = (np.arange(windows.shape[1]) + 0.5) * WINDOW / 1000
        for row in windows:
            curve.plot(centres, row, color=colour, alpha=0.3, lw=1)
        curve.plot(centres, windows.mean(0), color=colour, lw=2.5, marker="o", label=f"{label} (mean of {len(group)})")
        seeds = np.arange(len(group))
        hqi.scatter(seeds + offset, [s["hqi_per_trial"] for s in summaries], color=colour)
        first.scatter(seeds + offset, [s["first_hqi_step"] for s in summaries], color=colour)
        hqi.axhline(comparison["n_hqi_gt"]["pooled_mean"][index], color=colour, ls="--", lw=1)
        first.axhline(comparison["first_hqi_step_gt"]["pooled_mean"][index], color=colour, ls="--", lw=1)
    curve.set(xlabel="env steps (k)", ylabel="normalised training reward", title="training reward per 10k steps")
    curve.legend(fontsize=8)
    hqi.set(
        xlabel="run (seed order)", ylabel="HQIs per trial", title=f"{phantom.upper()} HQIs, 50 trials (dashed: pooled)"
    )
    first.set(xlabel="run (seed order)", ylabel="step", title=f"{phantom.upper()} first HQI step (51: none)")
    for axis in (hqi, first):
        axis.set_xticks(np.arange(max(len(group_a), len(group_b))))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "runs",
        nargs="*",
        type=Path,
        help="run directories holding metrics.csv, or RECORD/runs/<arm>/seed<k> of a packed record",
    )
    parser.add_argument(
        "--compare",
        nargs=2,
        metavar=("A_RUNS", "B_RUNS"),
        help="two comma-separated groups of runs with eval_<phantom>_50trials.json",
    )
    parser.add_argument(
        "--phantom",
        choices=("p0", "p1"),
        default="p0",
        help="whose 50-trial evaluation to read: eval_<phantom>_50trials.json",
    )
    parser.add_argument(
        "--permutations",
        type=int,
        default=9999,
        help="resamples of the permutation test (exact when the seed assignments are fewer) and of the bootstrap",
    )
    parser.add_argument("--plot", type=Path, help="with --compare: write the two groups' figure to this .png")
    parser.add_argument(
        "--labels", nargs=2, default=("A", "B"), metavar=("A_NAME", "B_NAME"), help="the groups' names in the figure"
    )
    args = parser.parse_args(argv)
    if not args.runs and not args.compare:
        parser.error("give run directories, or --compare A_RUNS B_RUNS")
    if args.plot is not None and (not args.compare or args.plot.suffix != ".png"):
        parser.error(f"--plot needs --compare and a .png path, got {args.plot}")
    if args.permutations < 1:
        parser.error(f"--permutations must be >= 1, got {args.permutations}")
    runs = [records.run_at(run) for run in args.runs]  # a run folder, or a run of a packed record
    groups = [[records.run_at(p) for p in group.split(",") if p] for group in args.compare or []]
    missing = [str(r) for r in runs if not _has_metrics(r)]
    missing += [str(r) for group in groups for r in group if not records.has_evaluation(r, args.phantom, trials=50)]
    if missing:
        parser.error(f"missing metrics.csv / eval_{args.phantom}_50trials.json in: {', '.join(missing)}")
    for run in runs:
        print(json.dumps(summarise_run(run, args.phantom)))
    if groups:
        comparison = compare(*groups, args.phantom, resamples=args.permutations)
        print(json.dumps(comparison))
        if args.plot is not None:
            plot_comparison(*groups, tuple(args.labels), args.plot, comparison)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
