"""Replay sampling: ms per SAC batch with every per-step key stored vs the keys the update reads, and those
keys read by ``GatherStorage`` (the training default) instead of TorchRL's ``LazyTensorStorage``.

    python benchmarks/replay_sampling.py [--rows 20480] [--rounds 15] [--out benchmarks/results]

Fills two buffers of the training default's size (200k rows, batch 256) with the
same rollout of the paper's env (8 cells): one stores what ``storable`` kept
before issue 20 (everything but images and actuation details), the others
``replay_keys`` of the default loss, on TorchRL's storage and on ``GatherStorage``.
Rounds of 50 draws from each in turn; medians.
Writes ``<out>/replay_sampling.json``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import rus_coach.runtime.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from rus_coach.coaching.program import replay_keys, storable
from rus_coach.config import TrainConfig
from rus_coach.storage.replay_storage import GatherStorage
from rus_coach.run import make_train_env
from rus_coach.losses.sac import make_loss, make_sac_models

from timing import finish, parse_args


def main() -> None:
    parser = argparse.ArgumentParser(description="Replay sampling time, every key vs the keys the update reads")
    parser.add_argument("--rows", type=int, default=20480, help="rows in each buffer (a multiple of 512)")
    parser.add_argument("--rounds", type=int, default=15, help="rounds of 50 draws from each buffer in turn")
    args = parse_args(parser, out="the JSON")
    if args.rows < 512 or args.rows % 512 or args.rounds < 1:
        parser.error(f"--rows must be a positive multiple of 512 and --rounds >= 1, got {args.rows}, {args.rounds}")
    cfg = TrainConfig()
    torch.manual_seed(0)
    env = make_train_env(cfg)
    rollout = env.rollout(64, break_when_any_done=False)  # 8 cells x 64 steps = 512 rows
    actor, qvalue = make_sac_models(env, cfg.agent)
    loss, _ = make_loss(actor, qvalue, cfg.agent, cfg.optim)
    variants = {
        "every_key": (None, LazyTensorStorage),
        "replay_keys": (replay_keys(loss), LazyTensorStorage),
        "replay_keys_gathered": (replay_keys(loss), GatherStorage),
    }
    buffers, rows = {}, {}
    for name, (keys, storage) in variants.items():
        buffer = TensorDictReplayBuffer(
            storage=storage(cfg.replay_buffer.size), batch_size=cfg.replay_buffer.batch_size
        )
        stored = storable(rollout, is_coach=False, keys=keys)
        for _ in range(args.rows // 512):
            buffer.extend(stored)
        buffer.sample()
        buffers[name] = buffer
        rows[name] = {
            "keys": len(list(stored.keys(True, True))),
            "bytes_per_row": sum(v[0].numel() * v.element_size() for v in stored.values(True, True)),
        }
    times = {name: [] for name in buffers}
    for _ in range(args.rounds):
        for name, buffer in buffers.items():
            start = time.perf_counter()
            for _ in range(50):
                buffer.sample()
            times[name].append((time.perf_counter() - start) / 50 * 1e3)
    result = {name: {**rows[name], "sample_ms": statistics.median(times[name])} for name in buffers}
    result["replay_keys_over_every_key"] = statistics.median(
        a / b for a, b in zip(times["replay_keys"], times["every_key"])
    )
    result["gathered_over_replay_keys"] = statistics.median(
        a / b for a, b in zip(times["replay_keys_gathered"], times["replay_keys"])
    )
    result.update(
        rows_per_buffer=args.rows,
        batch_size=cfg.replay_buffer.batch_size,
        rounds=args.rounds,
        torch_threads=torch.get_num_threads(),
    )
    finish(result, args.out, "replay_sampling.json")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
