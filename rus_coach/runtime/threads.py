"""CPU threads of torch and numba for one process: as many as the cores it has to itself.

torch and numba each start one spinning thread per core. Two runs side by side
on a 2-core machine then hold four busy threads on two cores, and every step
slows down many times over (README, "Threads and cores"). So a run takes
the cores the machine's load leaves free (at least one), a sweep job one
(``num_threads=1``), and a warning says when the machine is already busier than
its cores. Where the environment says how many (``OMP_NUM_THREADS``, as cluster
schedulers and the test suite set it), that count is kept.
"""

from __future__ import annotations

import os
import time
import warnings
from pathlib import Path


def machine_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _own_running(tasks: Path) -> int:
    """This process's threads in state R (``tasks``: ``/proc/self/task``); a thread gone meanwhile is skipped."""
    running = 0
    for stat in tasks.glob("*/stat"):
        try:
            running += stat.read_text().rsplit(")", 1)[1].split()[0] == "R"  # the state after "(name)"
        except (OSError, IndexError):
            continue
    return running


def others_running(samples: int = 5, interval_s: float = 0.01, proc: Path = Path("/proc")) -> int | None:
    """Threads running or runnable besides this process's own: the most over ``samples`` looks ``interval_s``
    apart (a job idle for a moment still counts), from ``/proc/loadavg``'s runnable count less this process's
    threads in state R; None where the OS does not say (not Linux)."""
    most = None
    for sample in range(samples):
        if sample:
            time.sleep(interval_s)
        try:
            runnable = int((proc / "loadavg").read_text().split()[3].split("/")[0])
        except (OSError, ValueError, IndexError):
            return None
        others = max(0, runnable - _own_running(proc / "self" / "task"))
        most = others if most is None else max(most, others)
    return most


def machine_load() -> float:
    """The other processes' load: runnable processes averaged over the last minute (0 where the OS does not
    say), at most the threads running besides this process's own over the next 40 ms (``others_running``).

    The average also counts this process's past work: a run started inside a Python process that has been
    busy (a benchmark, a notebook) would otherwise take its own load for somebody else's and one core less.
    """
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):
        load = 0.0
    now = others_running()
    return load if now is None else min(load, float(now))


def cores_to_itself(cores: int | None = None, load: float | None = None) -> int:
    """Cores left free by the machine's current load, at least one."""
    cores = machine_cores() if cores is None else cores
    load = machine_load() if load is None else load
    return max(1, min(cores, int(round(cores - load))))


def environment_threads() -> int | None:
    """The thread count ``OMP_NUM_THREADS`` asks for (None where it is unset or not a positive integer)."""
    value = os.environ.get("OMP_NUM_THREADS", "")
    return int(value) if value.isdigit() and int(value) > 0 else None


def use_threads(requested: int | None) -> int:
    """Set torch's and numba's thread counts: ``requested``, else ``OMP_NUM_THREADS``, else the cores this process
    has to itself.

    Warns when the machine's load already exceeds its cores: then even one thread each competes for them.
    """
    import numba
    import torch

    cores, load = machine_cores(), machine_load()
    if load > cores:
        warnings.warn(
            f"the machine's load ({load:.1f}) exceeds its {cores} cores: this run will be slow and slow "
            "the others down; run fewer jobs at a time (sweeps: num_threads=1, at most one job per core)",
            stacklevel=2,
        )
    threads = requested or environment_threads() or cores_to_itself(cores, load)
    # numba first: its OpenMP layer may reset the thread count that torch shares with it
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    torch.set_num_threads(threads)
    return threads
