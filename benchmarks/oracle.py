"""The task's ceiling, and how much of it the paper's state allows before any RL.

    python benchmarks/oracle.py [--trials 10 50] [--pairs 9600] [--epochs 60] [--seed 7]
                                [--states quality_features ground_truth] [--json benchmarks/results/oracle.json]

Under the paper's evaluation protocol (``rus_coach.evaluate.evaluate_policy``:
deterministic policy, trials x 50 steps, no early termination, eval seed 2024)
on P0 and the unseen P1:

* **scripted sonographer** (``rus_coach.policies.ScriptedSonographer``): knows the
  optimum and moves towards it as fast as the increments allow; the ceiling;
* **behaviour cloning** from it: the SAC actor's own network
  (``rus_coach.losses.sac.make_sac_models``, tanh-Normal MLP) fitted by maximum
  likelihood on (state, scripted action) pairs collected on P0 from the env's
  random starts, the executed actions being the scripted ones plus Gaussian noise
  (``--action-noise``) so that the states cover the neighbourhood of the expert's
  path, the labels the clean scripted actions. With ``quality_features`` (the
  paper's state: features of the current image only) it measures what the state
  lets a policy do; with ``ground_truth`` (the measured pose and force) what an
  ideal state allows;
* **random policy** (``rus_coach.policies.RandomPolicy``): the floor.

One seed (``--seed``) drives collection, initialisation and minibatches; the
evaluation's initial poses are the protocol's (``--eval-seed``, default 2024).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase
from timing import check_paths, parse_args, run_record

from rus_coach.config import AgentSection
from rus_coach.sim import PHANTOMS
from rus_coach.envs import make_env
from rus_coach.evaluate import METRICS, evaluate_policy
from rus_coach.policies import RandomPolicy, ScriptedSonographer
from rus_coach.losses.sac import make_sac_models

STATES = ("quality_features", "ground_truth")
ACTION_EDGE = 0.999
"""Scripted actions are clamped to +-ACTION_EDGE before the tanh-Normal likelihood (finite at the bounds)."""


class NoisyExpert(TensorDictModuleBase):
    """Executes the scripted action plus Gaussian noise; records the clean one as ``expert_action``."""

    in_keys = ["target_pose"]
    out_keys = ["action", "expert_action"]

    def __init__(self, expert: ScriptedSonographer, noise: float, generator: torch.Generator) -> None:
        super().__init__()
        self.expert, self.noise, self.generator = expert, noise, generator

    def forward(self, tensordict):
        clean = self.expert(tensordict.clone(False)).get("action")
        noisy = clean + self.noise * torch.randn(clean.shape, generator=self.generator)
        tensordict.set("expert_action", clean)
        tensordict.set("action", noisy.clamp(-1.0, 1.0))
        return tensordict


def collect_pairs(
    state: str, pairs: int, noise: float, seed: int, num_envs: int = 16, quality_checkpoint: str | None = None
) -> TensorDict:
    """``pairs`` rows on P0 from the env's random starts, 50-step episodes: the ``observation``, the clean
    ``expert_action`` (the label), the ``action`` executed (noisy) and the ``target_pose`` both act on."""
    env = make_env(
        "p0",
        batch_size=num_envs,
        seed=seed,
        state=state,
        terminate_quality=None,
        max_episode_steps=50,
        quality_checkpoint=quality_checkpoint,
    )
    expert = NoisyExpert(ScriptedSonographer("p0"), noise, torch.Generator().manual_seed(seed))
    steps = -(-pairs // num_envs)
    with torch.no_grad():
        rollout = env.rollout(steps, expert, break_when_any_done=False)
    rows = rollout.reshape(-1)[:pairs]
    return TensorDict(
        {key: rows[key] for key in ("observation", "expert_action", "action", "target_pose")}, batch_size=[len(rows)]
    )


def behaviour_cloning(
    state: str,
    data: TensorDict,
    epochs: int,
    seed: int,
    batch_size: int = 256,
    lr: float = 1e-3,
    quality_checkpoint: str | None = None,
):
    """The SAC actor fitted by maximum likelihood to ``data``; returns (actor, final mean negative log-likelihood)."""
    torch.manual_seed(seed)
    env = make_env("p0", batch_size=1, seed=seed, state=state, quality_checkpoint=quality_checkpoint)  # the specs
    actor, _ = make_sac_models(env, AgentSection())
    optimiser = torch.optim.Adam(actor.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)
    target = data["expert_action"].clamp(-ACTION_EDGE, ACTION_EDGE)
    nll = float("nan")
    for _ in range(epochs):
        order = torch.randperm(len(data), generator=generator)
        total = 0.0
        for start in range(0, len(data), batch_size):
            rows = order[start : start + batch_size]
            dist = actor.get_dist(TensorDict({"observation": data["observation"][rows]}, batch_size=[len(rows)]))
            loss = -dist.log_prob(target[rows]).mean()
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            total += float(loss.detach()) * len(rows)
        nll = total / len(data)
    return actor.eval(), nll


def evaluate_all(policy, state: str, trials: list[int], eval_seed: int, quality_checkpoint: str | None = None) -> dict:
    """{phantom: {trials: summary}} under the protocol."""
    return {
        phantom: {
            str(n): evaluate_policy(
                policy, phantom, trials=n, eval_seed=eval_seed, state=state, quality_checkpoint=quality_checkpoint
            )
            for n in trials
        }
        for phantom in sorted(PHANTOMS)
    }


def table(results: dict, trials: list[int]) -> str:
    """Markdown: HQIs per trial and first HQI step per policy, phantom and trial count."""
    head = (
        "| policy | state | "
        + " | ".join(
            f"{p.upper()} HQI/trial ({n}) | {p.upper()} first HQI ({n})" for p in sorted(PHANTOMS) for n in trials
        )
        + " |"
    )
    lines = [head, "|---|---|" + "---|---|" * len(PHANTOMS) * len(trials)]
    for row in results["policies"]:
        cells = []
        for phantom in sorted(PHANTOMS):
            for n in trials:
                mean = row["evaluation"][phantom][str(n)]["mean"]
                cells += [f"{mean['n_hqi_gt']:.1f}", f"{mean['first_hqi_step_gt']:.1f}"]
        lines.append(f"| {row['policy']} | {row['state']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Scripted ceiling, behaviour cloning and random floor")
    parser.add_argument("--trials", type=int, nargs="+", default=[10, 50], help="protocol trial counts")
    parser.add_argument("--pairs", type=int, default=9600, help="(state, action) pairs for behaviour cloning")
    parser.add_argument("--action-noise", type=float, default=0.3, help="std of the executed actions' noise")
    parser.add_argument("--epochs", type=int, default=60, help="passes of the maximum-likelihood fit")
    parser.add_argument("--states", nargs="+", default=list(STATES), choices=STATES, help="states to clone on")
    parser.add_argument("--seed", type=int, default=7, help="seed of collection, initialisation and minibatches")
    parser.add_argument("--eval-seed", type=int, default=2024, help="the protocol's initial-pose seed")
    parser.add_argument(
        "--quality-checkpoint", type=Path, help="quality network of the state and reward (default: the shipped one)"
    )
    args = parse_args(parser, argv, json=True)
    if min(args.trials) < 1 or args.pairs < 256 or args.epochs < 1 or args.action_noise < 0:
        parser.error("--trials must be >= 1, --pairs >= 256, --epochs >= 1 and --action-noise >= 0")
    check_paths(parser, args.json, quality_checkpoint=args.quality_checkpoint)
    start = time.perf_counter()
    scripted = {
        p: {
            str(n): evaluate_policy(ScriptedSonographer(p), p, trials=n, eval_seed=args.eval_seed, state="ground_truth")
            for n in args.trials
        }
        for p in sorted(PHANTOMS)
    }
    rows = [{"policy": "scripted sonographer (knows the optimum)", "state": "-", "evaluation": scripted}]
    checkpoint = str(args.quality_checkpoint) if args.quality_checkpoint else None
    for state in args.states:
        data = collect_pairs(state, args.pairs, args.action_noise, args.seed, quality_checkpoint=checkpoint)
        actor, nll = behaviour_cloning(state, data, args.epochs, args.seed, quality_checkpoint=checkpoint)
        rows.append(
            {
                "policy": "behaviour cloning of the scripted sonographer",
                "state": state,
                "train_nll": nll,
                "evaluation": evaluate_all(actor, state, args.trials, args.eval_seed, checkpoint),
            }
        )
    rows.append(
        {
            "policy": "random",
            "state": "-",
            "evaluation": evaluate_all(RandomPolicy(args.seed), "ground_truth", args.trials, args.eval_seed),
        }
    )
    settings = ("pairs", "action_noise", "epochs", "seed", "eval_seed")
    seconds = time.perf_counter() - start
    results = run_record(__file__, argv, args, settings, metrics=list(METRICS), seconds=seconds, policies=rows)
    print(table(results, args.trials))
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
