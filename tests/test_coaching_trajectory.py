import numpy as np
import pytest

from rus_coach.coaching.trajectory import correction_span, deform, min_jerk, offset, quintic_coefficients
from rus_coach.sim import ACTION_LIMITS


def _derivatives(k, t):
    powers = np.arange(6)
    pos = sum(k[i] * t**i for i in powers)
    vel = sum(i * k[i] * t ** (i - 1) for i in powers[1:])
    acc = sum(i * (i - 1) * k[i] * t ** (i - 2) for i in powers[2:])
    return pos, vel, acc


def test_quintic_meets_its_boundary_conditions():
    rng = np.random.default_rng(0)
    x0, v0, a0, x1, v1, a1 = rng.normal(size=(6, 4))
    k = quintic_coefficients(x0, v0, a0, x1, v1, a1, 2.5)
    for t, (x, v, a) in ((0.0, (x0, v0, a0)), (2.5, (x1, v1, a1))):
        pos, vel, acc = _derivatives(k, t)
        assert np.allclose(pos, x) and np.allclose(vel, v) and np.allclose(acc, a)


def test_min_jerk_broadcasts_over_trailing_dims_and_is_the_classic_profile():
    t = np.linspace(0, 1, 11)
    x = min_jerk(np.zeros(6), 0, 0, np.arange(6.0), 0, 0, 1.0, t)
    assert x.shape == (11, 6)
    s = t / 1.0
    assert np.allclose(x[:, 1], 10 * s**3 - 15 * s**4 + 6 * s**5)  # the textbook rest-to-rest curve
    with pytest.raises(ValueError, match="duration"):
        min_jerk(0, 0, 0, 1, 0, 0, 0.0, t)


def test_offset_is_zero_outside_its_window_and_the_correction_at_pc():
    a_c = np.array([0.01, -0.004, 0.05, 0.0, -0.1, 3.0])
    o = offset(30, 12, a_c, span=4)
    assert np.allclose(o[12], a_c)
    assert np.all(o[:9] == 0) and np.all(o[16:] == 0)
    assert np.all(np.abs(o[9:16]) <= np.abs(a_c) + 1e-12)
    # smooth: successive differences shrink towards both ends of the window
    assert np.allclose(o[8], 0) and np.allclose(o[16], 0)


def test_deform_adds_mu_times_the_offset_and_respects_the_limits():
    trajectory = np.tile(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 15.0]), (20, 1))
    a_c = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 4.0])
    corrected = deform(trajectory, 10, a_c, mu=0.5, span=3)
    assert np.allclose(corrected[10] - trajectory[10], 0.5 * a_c)
    assert np.allclose(corrected[:8], trajectory[:8]) and np.allclose(corrected[13:], trajectory[13:])
    pushed = deform(trajectory, 10, np.array([1.0, 1.0, 1.0, 1.0, 1.0, 100.0]), mu=1.0, span=3)
    assert np.all(pushed <= ACTION_LIMITS[:, 1]) and np.allclose(pushed[10], ACTION_LIMITS[:, 1])
    with pytest.raises(ValueError, match="mu"):
        deform(trajectory, 10, a_c, mu=0.0, span=3)
    with pytest.raises(ValueError, match="t_c"):
        deform(trajectory, 25, a_c, mu=1.0, span=3)


def test_span_grows_with_the_size_of_the_correction():
    increments = np.array([0.005, 0.003, 0.02, 0.02, 0.05, 1.25])
    spans = [correction_span(scale * increments, increments) for scale in (0.5, 2.0, 5.0)]
    assert spans[0] < spans[1] < spans[2]


INCREMENTS = np.array([0.005, 0.003, 0.02, 0.02, 0.05, 1.25])
"""The task's largest per-step change of each component (``TaskConfig.max_increment``)."""


def _executed_targets(corrected: np.ndarray, start_target: np.ndarray) -> np.ndarray:
    """What the controller is commanded when it follows ``corrected`` with clipped increment actions."""
    from rus_coach.coaching.session import actions_along

    return start_target + np.cumsum(actions_along(corrected, start_target, INCREMENTS) * INCREMENTS, axis=0)


@pytest.mark.parametrize("increments_of_correction", [1, 3, 4, 6, 8, 10])
@pytest.mark.parametrize("robot_speed", [0.0, 0.5])
def test_the_largest_corrections_arrive_within_5_percent_at_pc(increments_of_correction, robot_speed):
    """mu = 1: the commanded target reaches Pi^r + a^c at p^c (was 0.72-0.97 of a^c for 3-10 increments, clipped)."""
    from rus_coach.coaching.session import followable_correction

    centre = ACTION_LIMITS.mean(axis=1)
    half_range = (ACTION_LIMITS[:, 1] - ACTION_LIMITS[:, 0]) / 2
    for component in range(6):
        for sign in (1.0, -1.0):
            a_c = np.zeros(6)
            a_c[component] = sign * min(increments_of_correction * INCREMENTS[component], half_range[component])
            targets = np.repeat(centre[None] - 0.5 * a_c, 50, axis=0)  # room for the correction in the workspace
            drift = np.zeros(6)
            drift[component] = sign * robot_speed * INCREMENTS[component]  # the robot itself moving the same way
            targets = targets + np.arange(1, 51)[:, None] * drift * 0.2
            t_c, span, corrected = followable_correction(targets, 10, a_c, 1.0, targets[0] - drift * 0.2, INCREMENTS)
            executed = _executed_targets(corrected, targets[0] - drift * 0.2)
            arrived = (executed[t_c] - targets[t_c])[component] / a_c[component]
            assert arrived == pytest.approx(1.0, abs=0.05), (component, sign, span)
