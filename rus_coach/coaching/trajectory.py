"""Minimum-jerk trajectory correction (the paper's "Trajectory correction").

A coach's corrective action a^c at the point p^c of the robot's trajectory
Pi^r is propagated to a local region: Pi^c = Pi^r + mu * Pi^o(a^c), where the
offset Pi^o is a piecewise minimum-jerk trajectory with control points at
p^c and at one point on either side, ``span`` steps away (a time distance
that grows with the size of the correction, so that the controller can follow
it: see :func:`correction_span`).
Each piece is the quintic that minimises the integral of squared jerk between
its end conditions (position, velocity, acceleration), here zero offset with
zero velocity and acceleration at the window's ends and the full offset, at
rest, at p^c: a smooth bump that leaves the trajectory untouched outside the
window.
"""

from __future__ import annotations

import numpy as np

from rus_coach.sim.task import ACTION_LIMITS


def quintic_coefficients(x0, v0, a0, x1, v1, a1, duration) -> np.ndarray:
    """Coefficients k_0..k_5 [6, ...] of x(t) = sum k_i t^i meeting the end conditions at t = 0 and t = duration.

    The first three follow from the start (position, velocity, acceleration),
    the last three from the end, as in the paper.
    """
    x0, v0, a0, x1, v1, a1 = np.broadcast_arrays(*(np.asarray(v, float) for v in (x0, v0, a0, x1, v1, a1)))
    T = np.asarray(duration, float)
    if np.any(T <= 0):
        raise ValueError(f"duration must be > 0, got {duration!r}")
    k0, k1, k2 = x0, v0, a0 / 2.0
    # solve for k3, k4, k5 from x(T), x'(T), x''(T)
    dx = x1 - (k0 + k1 * T + k2 * T**2)
    dv = v1 - (k1 + 2 * k2 * T)
    da = a1 - 2 * k2
    k3 = (10 * dx - 4 * dv * T + 0.5 * da * T**2) / T**3
    k4 = (-15 * dx + 7 * dv * T - da * T**2) / T**4
    k5 = (6 * dx - 3 * dv * T + 0.5 * da * T**2) / T**5
    return np.stack([k0, k1, k2, k3, k4, k5])


def min_jerk(x0, v0, a0, x1, v1, a1, duration, t) -> np.ndarray:
    """Minimum-jerk positions at times ``t`` from (x0, v0, a0) at 0 to (x1, v1, a1) at ``duration``.

    End conditions broadcast over trailing dimensions; the result has shape
    ``t.shape + broadcast(conditions).shape``.
    """
    k = quintic_coefficients(x0, v0, a0, x1, v1, a1, duration)
    t = np.asarray(t, float)
    powers = t[..., None] ** np.arange(6)  # [..., 6]
    return np.tensordot(powers, k, axes=([-1], [0]))


PEAK_SPEED = 15.0 / 8.0
"""Peak speed of the minimum-jerk piece relative to its mean: d/ds (10 s^3 - 15 s^4 + 6 s^5) at s = 1/2."""


def correction_span(a_c, increments, mu: float = 1.0, base: int = 2) -> int:
    """Half-window (steps) of a correction: the shortest whose rising piece needs no more than one increment
    per step (at least ``base``).

    The controller moves the target by at most ``increments`` [6] per step, and the rising piece of
    ``mu * a_c`` over ``span`` steps moves fastest, ``PEAK_SPEED * mu * a_c / span`` per step, at its middle:
    a shorter span would be clipped and the executed correction would fall short of ``a_c``.
    """
    steps_needed = float(np.max(np.abs(mu * np.asarray(a_c, float)) / np.asarray(increments, float)))
    return max(base, int(np.ceil(PEAK_SPEED * steps_needed - 1e-9)))


def offset(length: int, t_c: int, a_c, span: int) -> np.ndarray:
    """Pi^o(a^c): [length, 6] piecewise minimum-jerk offset, a^c at ``t_c``, zero outside ``t_c +- span``."""
    a_c = np.asarray(a_c, float)
    if not (isinstance(t_c, (int, np.integer)) and 0 <= t_c < length):
        raise ValueError(f"t_c must be an index in [0, {length}), got {t_c!r}")
    if not (isinstance(span, (int, np.integer)) and span >= 1):
        raise ValueError(f"span must be a positive integer, got {span!r}")
    out = np.zeros((length, a_c.shape[-1]))
    zero = np.zeros_like(a_c)
    steps = np.arange(length)
    rising = (steps > t_c - span) & (steps <= t_c)
    falling = (steps > t_c) & (steps < t_c + span)
    # rising piece: from the left control point (t_c - span) to p^c; falling: from p^c to t_c + span
    out[rising] = min_jerk(zero, zero, zero, a_c, zero, zero, span, steps[rising] - (t_c - span))
    out[falling] = min_jerk(a_c, zero, zero, zero, zero, zero, span, steps[falling] - t_c)
    return out


def deform(trajectory, t_c: int, a_c, mu: float, span: int) -> np.ndarray:
    """Pi^c = Pi^r + mu * Pi^o(a^c), clipped to the workspace and force limits.

    Args:
        trajectory: [T, 6] robot waypoints (x, y, roll, pitch, yaw, fz).
        t_c: index of the correction point p^c.
        a_c: [6] corrective action in the same units.
        mu: deformation scale (> 0).
        span: half-window in steps (see :func:`correction_span`).
    """
    trajectory = np.asarray(trajectory, float)
    if trajectory.ndim != 2 or trajectory.shape[1] != 6:
        raise ValueError(f"trajectory must be [T, 6] (x, y, roll, pitch, yaw, fz), got {trajectory.shape}")
    if not mu > 0:
        raise ValueError(f"mu must be > 0, got {mu!r}")
    corrected = trajectory + mu * offset(len(trajectory), t_c, a_c, span)
    return np.clip(corrected, ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1])
