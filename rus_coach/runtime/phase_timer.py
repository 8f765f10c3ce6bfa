"""Wall time spent in each phase of the training loop (env collection, updates, coaching, logging, ...)."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager


class PhaseTimer:
    """Accumulates wall-clock seconds per named phase; ``totals`` continue those of a resumed run.

    Examples:
        >>> timer = PhaseTimer()
        >>> with timer("update"):
        ...     pass
        >>> list(timer.totals)
        ['update']
    """

    def __init__(self, totals: dict[str, float] | None = None) -> None:
        self.totals: dict[str, float] = {k: float(v) for k, v in (totals or {}).items()}

    @contextmanager
    def __call__(self, phase: str):
        start = time.perf_counter()
        try:
            yield
        finally:
            self.totals[phase] = self.totals.get(phase, 0.0) + time.perf_counter() - start

    def iterate(self, items: Iterable, phase: str) -> Iterator:
        """Yield from ``items``, timing each ``next`` as ``phase`` (e.g. a collector producing batches)."""
        iterator = iter(items)
        while True:
            with self(phase):
                try:
                    item = next(iterator)
                except StopIteration:
                    return
            yield item

    def shares(self) -> dict[str, float]:
        """Each phase's fraction of the timed total."""
        total = sum(self.totals.values())
        return {k: v / total for k, v in self.totals.items()} if total > 0 else {}
