"""What the critics and the coach reward make of a run's states, from its checkpoint.

    python experiments/coaching_diagnostics.py RUN_DIR [RUN_DIR ...] [--rows-per-rating 400] [--seed 0]

For each run (a ``python -m rus_coach.train`` directory with ``checkpoint.pt``),
transitions of the training buffer R are grouped by the ground-truth rating of
their next image, and for each group it reports: how many R holds, the coach
reward r_c (coached runs), the reward the updates use (eq. 2, or eq. 6 once
coaching has started), Q(s, a) (the smaller of the two critics), the soft value
of the next state V(s') = min Q_target(s', a') - alpha log pi(a' | s') with
a' ~ pi(. | s') (0 where the transition is terminal), and the mean absolute TD
error. Coached runs get the same for the coach buffer R^c. Printed as a table
and written to ``RUN_DIR/coaching_diagnostics.json``.

Used to find out why coaching did not help (issue 6): whether r_c tells good
images from bad ones, and whether the critics value the states coaching leads
to above the others (docs/coaching.md, "What the pilots showed").
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rus_coach.runtime.rendering  # noqa: E402,F401  (GL backend before mujoco)
from tensordict import TensorDict  # noqa: E402

from rus_coach.analysis.paths import portable  # noqa: E402
from rus_coach.storage.checkpoint import load_checkpoint  # noqa: E402
from rus_coach.config import saved_config  # noqa: E402
from rus_coach.sim.ground_truth import Q_MAX  # noqa: E402


def rebuild(run_dir: Path, scratch: Path):
    """The run's loss (actor, critics, targets, temperature), buffer R and coaching program (or None), from its
    checkpoint.

    The table reads the TD target of the batched form (``BatchedSACLoss.qvalues``): the default networks.
    """
    from rus_coach.coaching.program import CoachingProgram
    from rus_coach.run import Run

    payload = load_checkpoint(run_dir)
    cfg = saved_config(payload)
    cfg.logger.wandb.mode = "disabled"
    run = Run.from_config(cfg, scratch, resume=payload)
    return run.loss, run.replay, run.coaching if isinstance(run.coaching, CoachingProgram) else None


def value_table(loss, rows: TensorDict) -> dict[str, torch.Tensor]:
    """Per-row reward, Q(s, a), V(s') and |TD error| of (relabelled) transitions, by the loss's own TD(0) target."""
    with torch.no_grad():
        q_sa = loss.qvalues(rows, rows["action"], loss.qvalue_network_params)[0].min(0).values
        target = loss.td_target(rows)  # r + gamma (1 - terminated) V(s'), a' ~ pi(. | s') as in training
        reward = rows["next", "reward"].reshape(-1).float()
        terminal = rows["next", "terminated"].reshape(-1)
        soft_value = (target - reward) / loss.value_estimator.gamma  # V(s'), 0 where terminal
    return {
        "reward": reward,
        "q_sa": q_sa,
        "v_next": soft_value,
        "td_abs": (q_sa - target).abs(),
        "terminal": terminal.float(),
    }


def summarise(
    table: dict[str, torch.Tensor], rating: torch.Tensor, counts: dict[int, int], coach_reward: torch.Tensor | None
) -> list[dict]:
    out = []
    for k in range(Q_MAX + 1):
        mask = rating == k
        if not mask.any():
            continue
        row = {"rating": k, "in_buffer": counts.get(k, int(mask.sum())), "rows": int(mask.sum())}
        if coach_reward is not None:
            row["r_c"] = float(coach_reward[mask].mean())
        row.update({name: float(values[mask].mean()) for name, values in table.items()})
        out.append(row)
    return out


def diagnose(run_dir: Path, rows_per_rating: int = 400, seed: int = 0) -> dict:
    with tempfile.TemporaryDirectory() as scratch:  # the coaching program's log folder: nothing is written
        loss, replay, coaching = rebuild(run_dir, Path(scratch))
    torch.manual_seed(seed)  # the a' ~ pi(. | s') of the TD targets
    generator = torch.Generator().manual_seed(seed)
    everything = replay[: len(replay)]
    rating = everything["next", "quality_gt"].reshape(-1)
    counts = {k: int((rating == k).sum()) for k in range(Q_MAX + 1)}
    picked = torch.cat(
        [
            torch.nonzero(rating == k).flatten()[torch.randperm(counts[k], generator=generator)[:rows_per_rating]]
            for k in range(Q_MAX + 1)
        ]
    )
    rows = everything[picked].clone()
    coach_reward = None
    if coaching is not None and coaching.started:
        coach_reward = coaching.reward.coach_reward(rows["next", "observation"])
        rows = coaching.relabel(rows, from_replay=False)
    report = {
        "run": portable(str(run_dir)),
        "env_steps": len(replay),
        "alpha": float(loss.log_alpha.detach().exp()),
        "replay": summarise(value_table(loss, rows), rows["next", "quality_gt"].reshape(-1), counts, coach_reward),
    }
    if coaching is not None and len(coaching.buffer):
        coach_rows = coaching.relabel(coaching.buffer[: len(coaching.buffer)].clone())
        coach_rating = coach_rows["next", "quality_gt"].reshape(-1)
        report["coach_buffer"] = summarise(
            value_table(loss, coach_rows),
            coach_rating,
            {k: int((coach_rating == k).sum()) for k in range(Q_MAX + 1)},
            coaching.reward.coach_reward(coach_rows["next", "observation"]),
        )
        report["weights"] = dict(zip(("w_u", "w_c", "w_pi"), coaching.reward.weights.tolist()))
        report["coach_reward_sigma"] = coaching.reward.sigma
        report["coach_bank_states"] = len(coaching.reward.bank)
    return report


def print_report(report: dict) -> None:
    print(
        f"\n{report['run']}: {report['env_steps']} transitions in R, alpha {report['alpha']:.4g}"
        + (
            f", weights {report['weights']}, r_c width {report['coach_reward_sigma']:.3g}"
            if "weights" in report
            else ""
        )
    )
    for part in ("replay", "coach_buffer"):
        if part not in report:
            continue
        print(f"  {part} (by the next image's ground-truth rating)")
        keys = [k for k in report[part][0] if k not in ("rating",)]
        print("    rating " + " ".join(f"{k:>10}" for k in keys))
        for row in report[part]:
            print(
                f"    {row['rating']:>6} "
                + " ".join(f"{row[k]:>10.3f}" if isinstance(row[k], float) else f"{row[k]:>10}" for k in keys)
            )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run directories holding checkpoint.pt")
    parser.add_argument("--rows-per-rating", type=int, default=400, help="R transitions sampled per rating")
    parser.add_argument("--seed", type=int, default=0, help="seed of the row sampling and of a' ~ pi")
    args = parser.parse_args(argv)
    if args.rows_per_rating < 1:
        parser.error(f"--rows-per-rating must be >= 1, got {args.rows_per_rating}")
    missing = [str(run) for run in args.runs if not (run / "checkpoint.pt").is_file()]
    if missing:
        parser.error(f"no checkpoint.pt in: {', '.join(missing)}")
    for run in args.runs:
        report = diagnose(run, args.rows_per_rating, args.seed)
        (run / "coaching_diagnostics.json").write_text(json.dumps(report, indent=2))
        print_report(report)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
