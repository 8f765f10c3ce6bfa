import numpy as np
import pytest
import torch

from rus_coach.coaching.coach import SyntheticCoach
from rus_coach.coaching.session import actions_along, preferred_segment, run_session
from rus_coach.config import AgentSection
from rus_coach.sim import ACTION_LIMITS, get_phantom
from rus_coach.envs import make_env
from rus_coach.losses.sac import make_sac_models


def test_synthetic_coach_corrects_the_group_that_helps_most_towards_the_optimum():
    phantom = get_phantom("p0")
    optimum = phantom.optimal_pose
    targets = np.tile(optimum, (20, 1))
    targets[:, 0] = optimum[0] + 0.04  # position badly off, the rest right
    coach = SyntheticCoach(phantom, noise=0.0, reaction_delay=0)
    t_c, a_c, group = coach.correct(targets, np.ones(20, int))
    assert group == "position"
    assert a_c[0] == pytest.approx(-0.04) and np.allclose(a_c[1:], 0.0)
    limited = SyntheticCoach(phantom, noise=0.0, max_magnitude=0.2, reaction_delay=0)
    assert abs(limited.correct(targets, np.ones(20, int))[1][0]) == pytest.approx(0.2 * 0.05)


def test_actions_along_reproduce_a_reachable_trajectory():
    increments = np.array([0.005, 0.003, 0.02, 0.02, 0.05, 1.25])
    start = np.zeros(6)
    trajectory = np.cumsum(np.tile(0.5 * increments, (10, 1)), axis=0)
    actions = actions_along(trajectory, start, increments)
    assert np.allclose(actions, 0.5)
    assert np.allclose(start + np.cumsum(actions * increments, axis=0), trajectory)


def test_a_coaching_session_raises_the_ground_truth_quality_of_a_bad_trajectory():
    torch.manual_seed(0)
    env = make_env("p0", batch_size=1, seed=5, terminate_quality=None)
    actor, _ = make_sac_models(env, AgentSection.of_widths(32))
    coach = SyntheticCoach(env.base_env.phantom, seed=0)
    gains = []
    for _ in range(3):
        result = run_session(env, actor, coach, training_step=0, mu=1.0, max_corrections=8)
        robot = result.robot_transitions["next", "quality_gt"].max().item()
        coached = result.coach_transitions["next", "quality_gt"].max().item()
        gains.append(coached - robot)
        assert result.coach_transitions.shape == (50,) and len(result.corrections) >= 1
        assert all(c.quality_after >= 1 for c in result.corrections)
        # the executed corrected trajectory stays in the workspace and under the force ceiling
        targets = result.coach_transitions["next", "target_pose"].numpy()
        assert np.all(targets >= ACTION_LIMITS[:, 0] - 1e-6) and np.all(targets <= ACTION_LIMITS[:, 1] + 1e-6)
        assert result.coach_transitions["next", "force"].max() <= 1.1 * env.base_env.config.force_ceiling
    assert min(gains) >= 0 and max(gains) >= 2


def test_session_restores_the_same_start_for_robot_and_coach():
    torch.manual_seed(0)
    env = make_env("p1", batch_size=1, seed=9, terminate_quality=None)
    actor, _ = make_sac_models(env, AgentSection.of_widths(32))
    result = run_session(env, actor, SyntheticCoach(env.phantom), training_step=7, mu=1.0, max_corrections=1)
    assert torch.equal(result.robot_transitions["target_pose"][0], result.coach_transitions["target_pose"][0])
    assert torch.equal(result.robot_transitions["observation"][0], result.coach_transitions["observation"][0])
    assert result.corrections[0].training_step == 7


def test_preferred_segment_runs_from_the_window_start_to_the_best_image_within_the_window():
    quality = np.array([1, 1, 2, 3, 4, 3, 2, 5, 1, 1])
    never = np.zeros(10, bool)
    assert preferred_segment(quality, t_c=4, span=2, terminal=never) == (2, 5)  # best in [2, 6] is step 4
    assert preferred_segment(quality, t_c=5, span=2, terminal=never) == (3, 8)  # step 7 (q = 5) is in [3, 7]
    terminal = np.zeros(10, bool)
    terminal[3] = True  # the training task would have ended the episode there
    assert preferred_segment(quality, t_c=4, span=2, terminal=terminal) == (2, 4)


def test_coach_data_is_the_approach_to_the_corrected_image_and_ends_where_training_would_terminate():
    torch.manual_seed(0)
    env = make_env("p0", batch_size=1, seed=5, terminate_quality=None)
    actor, _ = make_sac_models(env, AgentSection.of_widths(32))
    coach = SyntheticCoach(env.base_env.phantom, seed=0)
    for _ in range(3):
        result = run_session(env, actor, coach, training_step=0, mu=1.0, max_corrections=8, terminate_quality=4)
        start, stop = result.segment
        last = result.corrections[-1]
        assert start == last.t_c - last.window and start < stop <= last.t_c + last.window + 1
        segment = result.preferred_segment()
        assert len(segment) == stop - start == len(result.robot_segment())
        quality = segment["next", "quality"][:, 0]
        terminated = segment["next", "terminated"][:, 0]
        # terminal exactly where the rating reaches 4, and nothing after the first terminal step
        assert torch.equal(terminated, quality >= 4) and not terminated[:-1].any()
        window = result.coach_transitions["next", "quality_gt"][start : last.t_c + last.window + 1, 0]
        assert segment["next", "quality_gt"][-1, 0] == window.max() or bool(terminated[-1])


def test_sessions_on_p0_end_at_a_high_quality_image_nine_times_in_ten():
    """The default coach with corrections that arrive whole (issue 19; 67 % of sessions before, 30 on P0)."""
    from rus_coach.coaching.config import CoachSection
    from rus_coach.coaching.program import make_coach
    from rus_coach.sim import HQI
    from rus_coach.losses.sac import make_sac_models

    torch.manual_seed(3)
    env = make_env("p0", batch_size=1, seed=3, terminate_quality=None)
    actor, _ = make_sac_models(env, AgentSection())
    knobs = CoachSection()
    coach = make_coach(knobs, env, seed=3, run_dir=None)  # training's coach (a synthetic one reads no run folder)
    reached = [
        run_session(env, actor, coach, training_step=k, mu=knobs.mu, max_corrections=knobs.max_corrections)
        .corrections[-1]
        .quality_after
        >= HQI
        for k in range(10)
    ]
    assert sum(reached) >= 9
