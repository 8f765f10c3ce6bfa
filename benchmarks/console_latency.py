"""Coaching console latency: what a person waits for, with the answer itself taking no time.

    python benchmarks/console_latency.py [--sessions 5] [--steps 50] [--out benchmarks/results]

A scripted person (a websocket client in a thread) coaches ``--sessions`` sessions
of the paper's env (batch 1, ``--steps`` steps per rollout) through a ``ConsoleServer``
and a ``HumanCoach``: per session a preview, a correction, then done. Measured, per
answer: the round trip from the coach publishing a rollout to the person's answer
reaching it (encoding the frames, the websocket both ways, the person fetching every
frame; the answers that follow no preview); the time to fetch all
of a rollout's frames over HTTP; and a preview's wait (the correction executed from
the session's start, its frames encoded and sent). Medians and maxima; writes
``<out>/console_latency.json``. A page's own rendering is timed by the browser test
(``tests/test_console_browser.py`` prints it).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import threading
import time

import rus_coach.runtime.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

import aiohttp
import torch

from rus_coach.coaching.console.server import ConsoleServer
from rus_coach.coaching.human_coach import HumanCoach
from rus_coach.coaching.session import run_session
from rus_coach.envs import make_env

from timing import finish, parse_args


def person(server: ConsoleServer, sessions: int, timings: dict) -> threading.Thread:
    """Per rollout: fetch its frames, then preview, apply, done; times the frames and the previews' waits."""

    async def run():
        base = f"http://127.0.0.1:{server.port}"
        async with aiohttp.ClientSession() as client:
            async with client.ws_connect(f"{base}/ws?token={server.token}") as socket:
                done = 0
                while done < sessions:
                    message = await socket.receive_json()
                    if message.get("type") != "rollout":
                        continue
                    start = time.perf_counter()
                    for k in range(message["frames"]):
                        async with client.get(f"{base}/frame/{k}.png?token={server.token}") as response:
                            await response.read()
                    timings["frames_s"].append(time.perf_counter() - start)
                    answer = {
                        "t_c": message["steps"] // 2,
                        "a_c": [0.0, 0.0, 0.0, 0.0, 0.0, 2.0],
                        "session": message["session"],
                    }
                    if message["focus"] is None:  # the session's first rollout: preview, then apply
                        start = time.perf_counter()
                        await socket.send_str(json.dumps({"type": "preview", **answer}))
                        while (await socket.receive_json()).get("type") != "preview":
                            pass
                        timings["preview_s"].append(time.perf_counter() - start)
                        await socket.send_str(json.dumps({"type": "correct", **answer}))
                    else:
                        await socket.send_str(json.dumps({"type": "done", "session": message["session"]}))
                        done += 1

    thread = threading.Thread(target=lambda: asyncio.run(run()), daemon=True)
    thread.start()
    return thread


def main() -> None:
    parser = argparse.ArgumentParser(description="Coaching console latency with an instant scripted person")
    parser.add_argument("--sessions", type=int, default=5, help="coaching sessions (>= 1)")
    parser.add_argument("--steps", type=int, default=50, help="steps per rollout (>= 2)")
    args = parse_args(parser, out="the JSON")
    if args.sessions < 1 or args.steps < 2:
        parser.error(f"--sessions must be >= 1 and --steps >= 2, got {args.sessions}, {args.steps}")
    env = make_env("p0", batch_size=1, seed=0)
    server = ConsoleServer()
    timings = {"frames_s": [], "preview_s": []}
    coach = HumanCoach(server, timeout_s=120, announce=lambda text: None)
    try:
        helper = person(server, args.sessions, timings)
        for k in range(args.sessions):
            run_session(
                env,
                lambda td: td.set("action", torch.zeros(1, 6)),
                coach,
                training_step=k,
                mu=1.0,
                max_corrections=3,
                steps=args.steps,
            )
        helper.join(timeout=120)
    finally:
        server.close()

    def summary(values: list[float]) -> dict:
        return {"median_ms": 1e3 * statistics.median(values), "max_ms": 1e3 * max(values), "n": len(values)}

    # per session two answers: a correction after a preview, then done; the round trip of the second has no preview
    result = {
        "round_trip": summary(coach.round_trip_s[1::2]),
        "rollout_frames": summary(timings["frames_s"]),
        "preview": summary(timings["preview_s"]),
        "sessions": args.sessions,
        "steps": args.steps,
        "torch_threads": torch.get_num_threads(),
    }
    finish(result, args.out, "console_latency.json")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
