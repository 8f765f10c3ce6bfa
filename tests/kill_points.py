"""Start ``python -m rus_coach.train`` and kill it at a chosen point, as a power cut or SIGKILL would.

    python tests/kill_points.py MODULE:QUALNAME@N[+] [train overrides ...]

The N-th call of the function or method ``MODULE:QUALNAME`` ends the process with ``os._exit(KILLED)``: before
the call, or just after it returned with ``+`` (what it wrote is written, nothing after it is). ``os._exit`` runs
no cleanup (no ``finally``, no atexit, no buffered flush), as a kill leaves a run. The exact-resume tests drive a
run through a chain of such kills and compare its records with an uninterrupted run's.
"""

import os
import sys

KILLED = 86
"""The exit status of a killed run (not one Python or Hydra uses)."""


def kill_at(spec: str) -> None:
    """Replace ``MODULE:QUALNAME`` (``@N``, ``@N+``) by a wrapper that exits at its N-th call."""
    import importlib

    target, _, when = spec.partition("@")
    module_name, _, qualname = target.partition(":")
    count, after = int(when.rstrip("+")), when.endswith("+")
    owner = importlib.import_module(module_name)
    *path, name = qualname.split(".")
    for part in path:
        owner = getattr(owner, part)
    original = getattr(owner, name)
    calls = 0

    def killing(*args, **kwargs):
        nonlocal calls
        calls += 1
        if calls == count and not after:
            os._exit(KILLED)
        result = original(*args, **kwargs)
        if calls == count:
            os._exit(KILLED)
        return result

    setattr(owner, name, killing)


if __name__ == "__main__":
    from pathlib import Path

    import rus_coach

    spec, *overrides = sys.argv[1:]
    # Hydra finds conf/ beside the module only under python -m; the package's own checkout's conf/ (the one on
    # PYTHONPATH: benchmarks/known_defects.py kills other checkouts' runs with this script)
    conf = Path(rus_coach.__file__).resolve().parents[1] / "conf"
    sys.argv = ["rus_coach.train", f"--config-path={conf}", *overrides]
    import rus_coach.train  # before the patch: its imports are the modules patched

    kill_at(spec)
    rus_coach.train.main()
