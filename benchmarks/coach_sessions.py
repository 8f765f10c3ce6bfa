"""How often does a coaching session end at a high-quality image? The synthetic coach on an untrained robot.

    python benchmarks/coach_sessions.py [--sessions 40] [--phantom p0] [--seed 0] [--json OUT.json]

Each session is ``rus_coach.coaching.session.run_session`` as training runs it (the
default coach and its knobs, ``coaching.coach.*``), on a batch-1 scanning env with
the paper's state and reward, from a fresh random start, for a freshly initialised
actor (the robot before any training: the hardest case for the coach). Reported:
the share of sessions whose executed corrected trajectory reaches q >= 4 (the
paper's end of coaching), corrections per session, and the share of the preferred
segments' rows rated q >= 4.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from timing import check_paths, parse_args, write_results

from rus_coach.coaching.config import CoachSection
from rus_coach.coaching.program import make_coach
from rus_coach.coaching.session import run_session
from rus_coach.config import AgentSection
from rus_coach.sim import HQI, PHANTOMS
from rus_coach.losses.sac import make_sac_models
from rus_coach.envs import make_env


TABLE = (
    "| phantom | sessions | reach q >= 4 | corrections per session | preferred rows q >= 4 |\n|---|---|---|---|---|",
    "| {phantom} | {sessions} | {share_reaching_hqi:.0%} | {corrections_per_session:.2f} | {segment_hqi_share:.0%} |",
)
"""The printed table's header, and the format of its rows (one result of ``measure`` each)."""


def measure(phantom: str, sessions: int, seed: int) -> dict:
    """Sessions on ``phantom`` with the default coach; per-session outcomes and their summary."""
    torch.manual_seed(seed)
    env = make_env(phantom, batch_size=1, seed=seed, terminate_quality=None)
    actor, _ = make_sac_models(env, AgentSection())
    coach_config = CoachSection()
    coach = make_coach(coach_config, env, seed, run_dir=None)  # training's coach (a synthetic one reads no run folder)
    outcomes = []
    for step in range(sessions):
        result = run_session(
            env, actor, coach, training_step=step, mu=coach_config.mu, max_corrections=coach_config.max_corrections
        )
        segment = result.preferred_segment()["next", "quality_gt"].reshape(-1)
        outcomes.append(
            {
                "reached_hqi": result.corrections[-1].quality_after >= HQI,
                "corrections": len(result.corrections),
                "quality_before": result.corrections[0].quality_before,
                "quality_after": result.corrections[-1].quality_after,
                "segment_rows": len(segment),
                "segment_hqi_rows": int((segment >= HQI).sum()),
            }
        )
    reached = np.array([o["reached_hqi"] for o in outcomes])
    rows = sum(o["segment_rows"] for o in outcomes)
    return {
        "phantom": phantom,
        "sessions": sessions,
        "seed": seed,
        "share_reaching_hqi": float(reached.mean()),
        "corrections_per_session": float(np.mean([o["corrections"] for o in outcomes])),
        "segment_hqi_share": sum(o["segment_hqi_rows"] for o in outcomes) / max(rows, 1),
        "outcomes": outcomes,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=40)
    parser.add_argument("--phantom", default="p0", choices=sorted(PHANTOMS) + ["all"])
    parser.add_argument("--seed", type=int, default=0)
    args = parse_args(parser, json=True)
    if args.sessions < 1:
        parser.error(f"--sessions must be >= 1, got {args.sessions}")
    check_paths(parser, args.json)
    phantoms = sorted(PHANTOMS) if args.phantom == "all" else [args.phantom]
    results = [measure(phantom, args.sessions, args.seed) for phantom in phantoms]
    header, row = TABLE
    print("\n".join([header, *(row.format(**r) for r in results)]))
    write_results(args.json, results=results)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
