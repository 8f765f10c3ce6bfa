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
