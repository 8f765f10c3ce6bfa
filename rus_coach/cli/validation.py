"""How config sections check their values: one error naming the key, the value and what is allowed.

Shared by ``rus_coach/config.py`` and the sections a part of the project owns
(``rus_coach/coaching/config.py``), so that every bad value reads the same way
and stops a run in ``__post_init__``, before any work starts.
"""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration value outside what is allowed."""


def require(condition: bool, key: str, value, allowed: str) -> None:
    """Raise :class:`ConfigError` naming ``key=value`` and ``allowed`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(f"{key}={value!r} is not allowed: {allowed}")


def positive_int(key: str, value, minimum: int = 1) -> None:
    """``value`` must be an integer (not a bool) >= ``minimum``."""
    require(
        isinstance(value, int) and not isinstance(value, bool) and value >= minimum,
        key,
        value,
        f"an integer >= {minimum}",
    )


def positive_number(key: str, value) -> None:
    """``value`` must be a number (not a bool) > 0."""
    require(isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0, key, value, "a number > 0")


def boolean(key: str, value) -> None:
    """``value`` must be true or false."""
    require(isinstance(value, bool), key, value, "true or false")


SEED_MAX = 2**32 - 1
"""The largest seed: NumPy's legacy seeding (``np.random.seed``, which a run calls) takes 0..2**32 - 1."""


def seed(key: str, value) -> None:
    """``value`` must be a seed: an integer in 0..:data:`SEED_MAX`."""
    require(
        isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= SEED_MAX,
        key,
        value,
        f"an integer in 0..{SEED_MAX} (2**32 - 1)",
    )


def torch_devices() -> list[str]:
    """The devices this torch can run on (``cpu``, then ``cuda``/``cuda:N`` and ``mps`` where present). Imports
    torch: call it where a device is checked, not where a config is read."""
    import torch

    found = ["cpu"]
    if torch.cuda.is_available():
        found += ["cuda"] + [f"cuda:{index}" for index in range(torch.cuda.device_count())]
    mps = getattr(torch.backends, "mps", None)
    if mps is not None and mps.is_available():
        found.append("mps")
    return found


def torch_device(key: str, value) -> None:
    """``value`` must name a device this torch has (:func:`torch_devices`). ``cpu`` is taken without importing
    torch; any other name imports it."""
    if value in ("cpu", "cpu:0"):
        return
    require(isinstance(value, str) and bool(value), key, value, "a torch device name, e.g. cpu")
    available = torch_devices()
    import torch

    try:
        device = torch.device(value)
    except (RuntimeError, TypeError, ValueError):
        device = None
    if device is not None and device.type == "cuda":
        ok = torch.cuda.is_available() and (device.index or 0) < torch.cuda.device_count()
    elif device is not None and device.type in ("cpu", "mps"):
        ok = device.type in available and not device.index
    else:
        ok = False
    if not ok:
        build = f"torch {torch.__version__}" + ("" if torch.backends.cuda.is_built() else ", built without CUDA")
        require(False, key, value, f"a device this torch has: {', '.join(available)} ({build})")
