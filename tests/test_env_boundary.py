"""What the envs accept at their boundary: action shapes, non-finite actions, Gymnasium spaces and ids."""

import subprocess
import sys
import warnings

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from rus_coach.sim import NONFINITE_ACTIONS, OBSERVATION_BOUND
from rus_coach.envs import UltrasoundScanGymEnv, make_env

NAN, INF = float("nan"), float("inf")


def gt_env(batch_size=3, seed=0, **kwargs):
    """The plain simulator, without images (the checks here do not look at them)."""
    return make_env("p0", batch_size, seed, state="ground_truth", reward_source="ground_truth", image_size=0, **kwargs)


def gt_gym_env(seed=0, **kwargs):
    return UltrasoundScanGymEnv(
        "p0", seed=seed, state="ground_truth", reward_source="ground_truth", image_size=0, **kwargs
    )


def step(env, action):
    return env.step(TensorDict({"action": torch.as_tensor(action, dtype=torch.float32)}, env.batch_size))["next"]


def bad_action():
    """Cell 0 valid, cell 1 with a NaN x, cell 2 with an infinite roll and fz."""
    action = torch.full((3, 6), 0.3)
    action[1, 0], action[2, 2], action[2, 5] = NAN, -INF, INF
    return action


def assert_same_steps(a, b):
    assert a.keys() == b.keys()
    for key in a.keys():
        assert torch.equal(a[key], b[key]), key


def test_nan_action_is_refused_and_changes_nothing():
    env, twin = gt_env(), gt_env()
    env.reset(), twin.reset()
    step(env, torch.zeros(3, 6)), step(twin, torch.zeros(3, 6))
    with pytest.raises(ValueError, match=r"not finite \(cell 1: x=nan; cell 2: roll=-inf, fz=inf\).*refused"):
        step(env, bad_action())
    assert env.episodes.steps.tolist() == twin.episodes.steps.tolist() == [1, 1, 1]
    assert np.array_equal(env.episodes.targets, twin.episodes.targets)
    assert env.rng_state() == twin.rng_state()
    valid = torch.rand(3, 6, generator=torch.Generator().manual_seed(0)) * 2 - 1
    assert_same_steps(step(env, valid), step(twin, valid))  # the next step is the one it would have been
    assert torch.equal(env.reset()["target_pose"], twin.reset()["target_pose"])  # and the generator is untouched


def test_zero_mode_zeroes_nonfinite_components_and_flags_their_cells():
    env, twin = gt_env(nonfinite_actions="zero"), gt_env(nonfinite_actions="zero")
    assert not env.reset()["action_repaired"].any()
    twin.reset()
    repaired = step(env, bad_action())
    zeroed = torch.nan_to_num(bad_action(), nan=0.0, posinf=0.0, neginf=0.0)
    expected = step(twin, zeroed)
    assert repaired["action_repaired"].view(-1).tolist() == [False, True, True]
    assert not expected["action_repaired"].any()
    assert_same_steps(repaired.exclude("action_repaired"), expected.exclude("action_repaired"))
    assert torch.isfinite(repaired["target_pose"]).all()


def test_action_repaired_is_a_key_only_when_zeroing_and_passes_check_env_specs():
    assert "action_repaired" not in gt_env().observation_spec.keys()
    env = gt_env(nonfinite_actions="zero")
    assert "action_repaired" in env.observation_spec.keys()
    check_env_specs(env)
    check_env_specs(make_env("p0", batch_size=2, seed=0, nonfinite_actions="zero"))  # through the quality network


def test_nonfinite_actions_option_lists_the_allowed_values():
    assert NONFINITE_ACTIONS == ("raise", "zero")
    with pytest.raises(ValueError, match=r"nonfinite_actions must be one of \('raise', 'zero'\), got 'clip'"):
        gt_env(nonfinite_actions="clip")


@pytest.mark.parametrize("shape", [(3, 5), (3, 7), (2, 6), (18,)])
def test_wrong_action_shape_names_the_expected_shape(shape):
    env = gt_env()
    env.reset()
    expected = (
        rf"action has shape \({', '.join(map(str, shape))},?\); expected \(3, 6\): "
        r"one \(x, y, roll, pitch, yaw, fz\) per cell"
    )
    with pytest.raises(ValueError, match=expected):
        env.episodes.step(np.zeros(shape))  # the shared check; a TensorDict cannot even hold a (2, 6) action
    if shape[0] == 3 and len(shape) == 2:
        with pytest.raises(ValueError, match=expected):
            step(env, torch.zeros(shape))
    assert env.episodes.steps.tolist() == [0, 0, 0]


@pytest.mark.parametrize("shape", [(5,), (7,), (1, 6)])
def test_gymnasium_wrong_action_shape_names_the_expected_shape(shape):
    env = gt_gym_env()
    env.reset(seed=0)
    expected = r"action has shape \(.*\); expected \(6,\): one \(x, y, roll, pitch, yaw, fz\) per cell"
    with pytest.raises(ValueError, match=expected):
        env.step(np.zeros(shape, np.float32))


def test_gymnasium_nan_action_is_refused_and_changes_nothing():
    env, twin = gt_gym_env(seed=2), gt_gym_env(seed=2)
    env.reset(), twin.reset()
    with pytest.raises(ValueError, match=r"not finite \(cell 0: pitch=nan, fz=inf\)"):
        env.step(np.array([0.1, 0.2, 0.3, NAN, 0.0, INF], np.float32))
    obs, reward, terminated, truncated, info = env.step(np.full(6, 0.5, np.float32))
    expected, expected_reward, _, _, expected_info = twin.step(np.full(6, 0.5, np.float32))
    assert np.array_equal(obs, expected) and reward == expected_reward and "action_repaired" not in info
    assert all(np.array_equal(info[key], expected_info[key]) for key in expected_info)
    assert env.episodes.rng.bit_generator.state == twin.episodes.rng.bit_generator.state


def test_gymnasium_zero_mode_reports_action_repaired_in_info():
    env, twin = gt_gym_env(nonfinite_actions="zero"), gt_gym_env(nonfinite_actions="zero")
    assert env.reset()[1]["action_repaired"] is False
    twin.reset()
    obs, reward, _, _, info = env.step(np.array([NAN, 0.5, 0.0, 0.0, -INF, 1.0]))
    expected, expected_reward, _, _, expected_info = twin.step(np.array([0.0, 0.5, 0.0, 0.0, 0.0, 1.0]))
    assert info["action_repaired"] is True and expected_info["action_repaired"] is False
    assert np.array_equal(obs, expected) and reward == expected_reward
    assert np.array_equal(info["target_pose"], expected_info["target_pose"])


def test_gymnasium_ids_work_after_importing_rus_coach_scanning():
    """The README's Gymnasium example, in a fresh interpreter: ``import rus_coach.envs`` registers the ids."""
    code = (
        "import gymnasium as gym\nimport rus_coach.envs\n"
        "env = gym.make('RUSCoach-P0-v0')\nobs, info = env.reset(seed=0)\n"
        "obs, reward, terminated, truncated, info = env.step(env.action_space.sample())\n"
        "print(env.spec.id, obs.shape, 0 <= info['quality'] <= 5)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    env_id, *_, in_range = out.stdout.split()
    assert (env_id, in_range) == ("RUSCoach-P0-v0", "True")


def check_env_warnings(env) -> list[str]:
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    return [str(w.message) for w in caught]


@pytest.mark.parametrize("reward_source", ["ground_truth", "predicted"])
def test_gymnasium_check_env_gives_no_warning_for_the_ground_truth_state(reward_source):
    env = UltrasoundScanGymEnv("p1", seed=0, state="ground_truth", reward_source=reward_source)
    assert check_env_warnings(env) == []
    assert np.all(env.observation_space.low == -OBSERVATION_BOUND)
    assert np.all(env.observation_space.high == OBSERVATION_BOUND)


def test_gymnasium_quality_features_are_bounded_below_only():
    """The network's features come out of a ReLU: >= 0 is true, no finite maximum is known, so one warning stays."""
    env = UltrasoundScanGymEnv("p0", seed=0, state="features_and_proprio")
    space, features = env.observation_space, env.scorer.feature_dim
    assert np.all(space.low[:features] == 0) and np.all(space.high[:features] == np.inf)
    assert np.all(space.low[features:] == -OBSERVATION_BOUND) and np.all(space.high[features:] == OBSERVATION_BOUND)
    (message,) = [m for m in check_env_warnings(env) if "observation" in m]
    assert "Box observation space maximum value is infinity" in message


def test_proprioceptive_observation_is_clipped_to_its_declared_bound():
    task = gt_env(batch_size=1).task
    far = np.array([[0.5, -0.5, 0.0, 1.0, -1.0, 2.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]])  # x, y, z, roll, pitch, yaw
    observation = task.observation(far, np.array([500.0, -50.0]))
    assert observation.tolist()[0] == [2.0, -2.0, 2.0, -2.0, 2.0, 2.0]
    assert observation[1, 5] == -2.0 and np.allclose(observation[1, :5], 0.0)
    assert gt_env(batch_size=1).observation_spec["observation"].space.high.max() == OBSERVATION_BOUND
