"""CPU threads of torch and numba for one process: as many as the cores it has to itself.

torch and numba each start one spinning thread per core. Two runs side by side
on a 2-core machine then hold four busy threads on two cores, and every step
slows down many times over (README, "Threads and cores"). So a run takes
the cores the machine's load leaves free (at least one), a sweep job one
(``num_threads=1``), and a warning says when the machine is already busier than
its cores. Where the environment says how many (``OMP_NUM_THREADS``, as cluster
schedulers and the test suite set it), that count is kept.

Load that arrives after the start (a job started beside the run, a second run
started at the same moment, a load gone again) is followed during the run: the
training loop calls ``follow_load`` once per collected batch and before each
update, which looks at the threads running besides this process's own at most
every 0.1 s (``others_now``, about 0.1 ms a look) and, when the median of the
last five looks says another count, sets torch's and numba's threads to it (at
most once a second). A count
the run was given (``num_threads=N``, ``OMP_NUM_THREADS``) is never changed, nor
one on a machine this process may use only part of (its CPU affinity), whose
other cores' threads the OS's counts do not tell apart; ``RUS_COACH_FOLLOW_LOAD=0``
keeps the count chosen at the start for the whole run (the behaviour before).

Changing the count does not change a run's numbers here: the SAC update and the
env give the same floats on one thread as on two (``tests/test_threads.py``;
``benchmarks/contention.py`` compares every measured run's ``metrics.csv``), so a
seeded run stays reproducible whatever the load does. Where that would not hold
(other sizes, another BLAS), give the run its count: a given count stays fixed.
"""

from __future__ import annotations

import logging
import os
import statistics
import time
import warnings
from collections import deque
from collections.abc import Callable
from pathlib import Path

log = logging.getLogger(__name__)
FOLLOW_VARIABLE = "RUS_COACH_FOLLOW_LOAD"
"""Environment variable: ``0`` (or ``false``, ``off``) keeps the thread count chosen at the start for the whole run."""


def machine_cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _own_running(tasks: Path) -> int:
    """This process's threads in state R (``tasks``: ``/proc/self/task``); a thread gone meanwhile is skipped."""
    running = 0
    for tid in os.listdir(tasks):
        try:
            with open(os.path.join(tasks, tid, "stat"), "rb") as f:
                stat = f.read()
        except OSError:
            continue
        state = stat.rpartition(b")")[2].split(None, 1)  # the state after "(name)", which may hold ")"
        running += bool(state) and state[0] == b"R"
    return running


def others_now(proc: Path = Path("/proc")) -> int | None:
    """Threads running or runnable right now besides this process's own: ``/proc/loadavg``'s runnable count less
    this process's threads in state R (one look, about 0.1 ms); None where the OS does not say (not Linux)."""
    try:
        with open(proc / "loadavg", "rb") as f:
            runnable = int(f.read().split()[3].split(b"/")[0])
        own = _own_running(proc / "self" / "task")
    except (OSError, ValueError, IndexError):
        return None
    return max(0, runnable - own)


def others_running(samples: int = 5, interval_s: float = 0.01, proc: Path = Path("/proc")) -> int | None:
    """Threads running or runnable besides this process's own: the most over ``samples`` looks (``others_now``)
    ``interval_s`` apart (a job idle for a moment still counts); None where the OS does not say (not Linux)."""
    most = None
    for sample in range(samples):
        if sample:
            time.sleep(interval_s)
        others = others_now(proc)
        if others is None:
            return None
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


def set_threads(threads: int) -> None:
    """torch's and numba's thread counts (numba's at most its ``NUMBA_NUM_THREADS``)."""
    import numba
    import torch

    # numba first: its OpenMP layer may reset the thread count that torch shares with it
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    torch.set_num_threads(threads)


def following_enabled() -> bool:
    """Whether ``RUS_COACH_FOLLOW_LOAD`` leaves the load to be followed during a run (the default)."""
    return os.environ.get(FOLLOW_VARIABLE, "1").strip().lower() not in ("0", "false", "off", "no")


class LoadFollower:
    """Keeps a run's thread count at the cores the machine's load leaves it, while it runs.

    Each call looks at the threads running besides this process (``sample``) if ``every_s`` has passed since the
    last look; once ``window`` looks are in and ``hold_s`` has passed since the last change, the median of the
    last ``window`` looks gives the count (``cores_to_itself``), set by ``apply`` when it differs. A median of
    looks 0.1 s apart sees a job that runs and ignores one that runs for a moment; a busy neighbour (a process,
    another run) shows in every look. A call between looks costs a clock read.
    """

    def __init__(
        self,
        threads: int,
        cores: int,
        sample: Callable[[], int | None] = others_now,
        apply: Callable[[int], None] = set_threads,
        clock: Callable[[], float] = time.monotonic,
        every_s: float = 0.1,
        window: int = 5,
        hold_s: float = 1.0,
    ) -> None:
        self.threads, self.cores = threads, cores
        self.sample, self.apply, self.clock = sample, apply, clock
        self.every_s, self.hold_s = every_s, hold_s
        self.looks: deque[int] = deque(maxlen=window)
        self.started = self.last_change = clock()
        self.next_look = self.started
        self.changes: deque[tuple[float, int]] = deque(maxlen=1000)
        """(seconds since the start, the new count) of the last 1000 changes."""
        self.switches = 0

    def __call__(self) -> int:
        """The thread count now, after a look and a change where due."""
        now = self.clock()
        if now < self.next_look:
            return self.threads
        self.next_look = now + self.every_s
        others = self.sample()
        if others is None:
            return self.threads
        self.looks.append(others)
        if len(self.looks) < self.looks.maxlen or now - self.last_change < self.hold_s:
            return self.threads
        load = statistics.median(self.looks)
        threads = cores_to_itself(self.cores, load)
        if threads != self.threads:
            self.apply(threads)
            (log.info if not self.switches else log.debug)(
                "threads: %d -> %d (%s other thread(s) running)%s",
                self.threads,
                threads,
                f"{load:g}",
                "" if self.switches else "; later changes are logged at DEBUG",
            )
            self.threads, self.last_change = threads, now
            self.switches += 1
            self.changes.append((now - self.started, threads))
        return self.threads


_follower: LoadFollower | None = None


def follow_load() -> int | None:
    """Follow the machine's load (``LoadFollower``) where ``use_threads`` chose the count from it: the training
    loop calls this once per collected batch and before each update (a call between looks costs a clock read).
    Returns the thread count now, None where the count is fixed."""
    return _follower() if _follower is not None else None


def load_follower() -> LoadFollower | None:
    """The follower of the last ``use_threads`` (None where its count is fixed): its changes, for a benchmark."""
    return _follower


def use_threads(requested: int | None) -> int:
    """Set torch's and numba's thread counts: ``requested``, else ``OMP_NUM_THREADS``, else the cores this process
    has to itself, then followed as the load changes (``follow_load``).

    Warns when the machine's load already exceeds its cores: then even one thread each competes for them.
    """
    global _follower
    cores, load = machine_cores(), machine_load()
    if load > cores:
        warnings.warn(
            f"the machine's load ({load:.1f}) exceeds its {cores} cores: this run will be slow and slow "
            "the others down; run fewer jobs at a time (sweeps: num_threads=1, at most one job per core)",
            stacklevel=2,
        )
    given = requested or environment_threads()
    threads = given or cores_to_itself(cores, load)
    set_threads(threads)
    # the OS counts the whole machine's threads: with part of it (CPU affinity) they say nothing of this one's
    whole_machine = cores == (os.cpu_count() or cores)
    _follower = LoadFollower(threads, cores) if not given and whole_machine and following_enabled() else None
    return threads
