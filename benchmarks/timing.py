"""Shared timing helpers of the benchmarks: repeated trials, best and median rate, one table per phantom and batch."""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from pathlib import Path

from rus_coach.run_logger import write_json
from rus_coach.sim.phantoms import PHANTOMS


def finish(result: dict, out: str, name: str) -> None:
    """Stamp ``result`` with the time (UTC), write it as ``out/name`` (atomically) and print it."""
    result["date"] = time.strftime("%Y-%m-%d %H:%M", time.gmtime())
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / name, result)
    print(json.dumps(result, indent=2))


def rate(run: Callable[[], None], units: float, trials: int = 3) -> tuple[float, float]:
    """(best, median) of ``units`` per second over ``trials`` calls of ``run`` (the machine is noisy)."""
    rates = []
    for _ in range(trials):
        start = time.perf_counter()
        run()
        rates.append(units / (time.perf_counter() - start))
    return max(rates), statistics.median(rates)


def rate_table(
    measure: Callable[[str, int], tuple[float, float]], batch_sizes: list[int], unit: str, key: str
) -> list[dict]:
    """Print a markdown table of ``measure(phantom, batch)`` (best, median) over every phantom and batch size;
    returns its rows (``key``: the best rate's name in them)."""
    results = []
    print(f"| phantom | batch | {unit} (best) | median |\n|---|---|---|---|")
    for phantom in sorted(PHANTOMS):
        for batch in batch_sizes:
            best, median = measure(phantom, batch)
            results.append({"phantom": phantom, "batch_size": batch, key: best, "median": median})
            print(f"| {phantom} | {batch} | {best:.0f} | {median:.0f} |")
    return results
