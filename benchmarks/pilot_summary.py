"""The pilot tables' figures from run records (no checkpoint needed).

    python benchmarks/pilot_summary.py RUN_DIR [RUN_DIR ...]
    python benchmarks/pilot_summary.py --compare A_RUN,A_RUN,... B_RUN,B_RUN,... [--permutations 20000]
        [--plot OUT.png --labels A_NAME B_NAME]

Per run (a ``python -m rus_coach.train`` directory), from ``metrics.csv``: the mean
normalised training reward per 10k-step window, the maximum critic loss
(``loss_qvalue`` of the regular updates) and the first logged step where it exceeds
100 (a run-away: uncoached runs stay below 3); and from ``eval_p0_50trials.json``
(``python -m rus_coach.evaluate checkpoint=RUN trials=50 out=RUN/eval_p0_50trials.json``),
where present, the HQI per trial, the trials with an HQI and the mean first HQI step.
``--phantom p1`` reads ``eval_p1_50trials.json`` instead (``... env=p1 trials=50
out=RUN/eval_p1_50trials.json``), the unseen phantom.

``--compare A B`` pools the 50-trial evaluations of two groups of runs and gives a
one-sided permutation test (trials pooled over seeds) that A has more HQIs and an
earlier first HQI than B; ``--plot`` draws the two groups' training reward (per 10k-step window, each
run and the group mean) and their 50-trial HQI figures per seed. This is how ``benchmarks/results/pilot_50k/README.md``'s
round-3 and round-4 figures were computed.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

WINDOW = 10000
RUNAWAY_LOSS = 100.0


def _evaluation(run_dir: Path, phantom: str) -> Path:
    return run_dir / f"eval_{phantom}_50trials.json"


def summarise_run(run_dir: Path, phantom: str = "p0") -> dict:
    """Reward per window, critic-loss extremes and (if evaluated with 50 trials) the HQI figures of one run."""
    rows = list(csv.DictReader(open(run_dir / "metrics.csv")))
    steps = np.array([int(r["env_steps"]) for r in rows])
    reward = np.array([float(r["normalized_avg_reward"]) for r in rows])
    windows = [float(reward[(steps > lo) & (steps <= lo + WINDOW)].mean())
               for lo in range(0, int(steps.max()), WINDOW)]
    losses = [(int(r["env_steps"]), float(r["loss_qvalue"])) for r in rows if r.get("loss_qvalue")]
    runaway = next((step for step, value in losses if value > RUNAWAY_LOSS), None)
    summary = {"run": str(run_dir), "env_steps": int(steps.max()), "reward_windows": windows,
               "max_critic_loss": max((value for _, value in losses), default=float("nan")),
               "critic_loss_over_100_from": runaway}
    evaluation = _evaluation(run_dir, phantom)
    if evaluation.is_file():
        trials = json.loads(evaluation.read_text())["trials"]
        n_hqi = np.array(trials["n_hqi_gt"], dtype=float)
        summary.update(hqi_per_trial=float(n_hqi.mean()), trials_with_hqi=int((n_hqi > 0).sum()),
                       trials=len(n_hqi), first_hqi_step=float(np.mean(trials["first_hqi_step_gt"])))
    return summary


def pooled_trials(runs: list[Path], phantom: str = "p0") -> tuple[np.ndarray, np.ndarray]:
    """HQI counts and first HQI steps of all 50-trial evaluations of ``runs``, concatenated."""
    counts, firsts = [], []
    for run in runs:
        trials = json.loads(_evaluation(run, phantom).read_text())["trials"]
        counts += trials["n_hqi_gt"]
        firsts += trials["first_hqi_step_gt"]
    return np.array(counts, dtype=float), np.array(firsts, dtype=float)


def permutation_p(a: np.ndarray, b: np.ndarray, *, greater: bool, permutations: int = 20000,
                  seed: int = 0) -> float:
    """One-sided p that mean(a) - mean(b) is this large (``greater``) or this small by chance."""
    observed = a.mean() - b.mean()
    pooled = np.concatenate([a, b])
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(permutations):
        rng.shuffle(pooled)
        diff = pooled[:len(a)].mean() - pooled[len(a):].mean()
        hits += diff >= observed if greater else diff <= observed
    return hits / permutations


def compare(group_a: list[Path], group_b: list[Path], permutations: int, phantom: str = "p0") -> dict:
    (count_a, first_a), (count_b, first_b) = pooled_trials(group_a, phantom), pooled_trials(group_b, phantom)
    return {"a": [str(r) for r in group_a], "b": [str(r) for r in group_b], "phantom": phantom,
            "hqi_per_trial": [float(count_a.mean()), float(count_b.mean())],
            "trials_with_hqi": [int((count_a > 0).sum()), int((count_b > 0).sum())],
            "trials": [len(count_a), len(count_b)],
            "first_hqi_step": [float(first_a.mean()), float(first_b.mean())],
            "p_more_hqi": permutation_p(count_a, count_b, greater=True, permutations=permutations),
            "p_earlier_first_hqi": permutation_p(first_a, first_b, greater=False, permutations=permutations)}


def plot_comparison(group_a: list[Path], group_b: list[Path], labels: tuple[str, str], out: Path,
                    comparison: dict) -> None:
    """Training reward per 10k window and 50-trial HQI figures per run, the two groups side by side.

    ``comparison``: ``compare``'s result for the two groups (its pooled means are the dashed lines).
    """
    phantom = comparison["phantom"]
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (curve, hqi, first) = plt.subplots(1, 3, figsize=(13, 3.8), gridspec_kw={"width_ratios": [2, 1, 1]})
    for index, (group, label, colour, offset) in enumerate(((group_a, labels[0], "tab:blue", -0.15),
                                                            (group_b, labels[1], "tab:grey", 0.15))):
        summaries = [summarise_run(run, phantom) for run in group]
        windows = np.array([s["reward_windows"] for s in summaries])
        centres = (np.arange(windows.shape[1]) + 0.5) * WINDOW / 1000
        for row in windows:
            curve.plot(centres, row, color=colour, alpha=0.3, lw=1)
        curve.plot(centres, windows.mean(0), color=colour, lw=2.5, marker="o", label=f"{label} (mean of {len(group)})")
        seeds = np.arange(len(group))
        hqi.scatter(seeds + offset, [s["hqi_per_trial"] for s in summaries], color=colour)
        first.scatter(seeds + offset, [s["first_hqi_step"] for s in summaries], color=colour)
        hqi.axhline(comparison["hqi_per_trial"][index], color=colour, ls="--", lw=1)
        first.axhline(comparison["first_hqi_step"][index], color=colour, ls="--", lw=1)
    curve.set(xlabel="env steps (k)", ylabel="normalised training reward", title="training reward per 10k steps")
    curve.legend(fontsize=8)
    hqi.set(xlabel="run (seed order)", ylabel="HQIs per trial", title=f"{phantom.upper()} HQIs, 50 trials (dashed: pooled)")
    first.set(xlabel="run (seed order)", ylabel="step", title=f"{phantom.upper()} first HQI step (51: none)")
    for axis in (hqi, first):
        axis.set_xticks(np.arange(max(len(group_a), len(group_b))))
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="*", type=Path, help="run directories holding metrics.csv")
    parser.add_argument("--compare", nargs=2, metavar=("A_RUNS", "B_RUNS"),
                        help="two comma-separated groups of runs with eval_<phantom>_50trials.json")
    parser.add_argument("--phantom", choices=("p0", "p1"), default="p0",
                        help="whose 50-trial evaluation to read: eval_<phantom>_50trials.json")
    parser.add_argument("--permutations", type=int, default=20000, help="permutations of the test")
    parser.add_argument("--plot", type=Path, help="with --compare: write the two groups' figure to this .png")
    parser.add_argument("--labels", nargs=2, default=("A", "B"), metavar=("A_NAME", "B_NAME"),
                        help="the groups' names in the figure")
    args = parser.parse_args(argv)
    if not args.runs and not args.compare:
        parser.error("give run directories, or --compare A_RUNS B_RUNS")
    if args.plot is not None and (not args.compare or args.plot.suffix != ".png"):
        parser.error(f"--plot needs --compare and a .png path, got {args.plot}")
    if args.permutations < 1:
        parser.error(f"--permutations must be >= 1, got {args.permutations}")
    groups = [[Path(p) for p in group.split(",") if p] for group in args.compare or []]
    missing = [str(r) for r in args.runs if not (r / "metrics.csv").is_file()]
    missing += [str(r) for group in groups for r in group if not _evaluation(r, args.phantom).is_file()]
    if missing:
        parser.error(f"missing metrics.csv / eval_{args.phantom}_50trials.json in: {', '.join(missing)}")
    for run in args.runs:
        print(json.dumps(summarise_run(run, args.phantom)))
    if groups:
        comparison = compare(*groups, args.permutations, args.phantom)
        print(json.dumps(comparison))
        if args.plot is not None:
            plot_comparison(*groups, tuple(args.labels), args.plot, comparison)


if __name__ == "__main__":
    main()
