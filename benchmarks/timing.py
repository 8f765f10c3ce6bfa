"""Shared timing helper of the benchmarks: repeated trials, best and median rate."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def rate(run: Callable[[], None], units: float, trials: int = 3) -> tuple[float, float]:
    """(best, median) of ``units`` per second over ``trials`` calls of ``run`` (the machine is noisy)."""
    rates = []
    for _ in range(trials):
        start = time.perf_counter()
        run()
        rates.append(units / (time.perf_counter() - start))
    return max(rates), statistics.median(rates)
