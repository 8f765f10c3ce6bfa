"""How a command ends: as Python ends it, less the last collections over objects nothing will use again."""

from __future__ import annotations

import atexit
import gc


def freeze_at_exit() -> None:
    """Call first in a command's ``__main__``: once every other exit handler has run (wandb's, logging's flush, ...),
    ``gc.freeze()`` moves every tracked object to the permanent generation, so the interpreter's teardown does not
    walk torch's, tensordict's and torchrl's import-time objects (torch._dynamo, sympy) once more. The exit status,
    the handlers and the flushed files are Python's own; on a tiny run, that teardown takes longer than the
    training (``benchmarks/results/process_exit.json``)."""
    atexit.register(gc.freeze)  # registered first, so it runs last (atexit runs its handlers last in, first out)
