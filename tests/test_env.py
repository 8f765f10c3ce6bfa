import gymnasium as gym
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from rus_coach.sim import ACTION_LIMITS, PHANTOMS, get_phantom, paper_reward
from rus_coach.envs import GYM_IDS, make_env


def gt_env(*args, **kwargs):
    """The simulator alone: proprioceptive state and eq. (2) on the ground-truth quality."""
    return make_env(*args, state="ground_truth", reward_source="ground_truth", **kwargs)


@pytest.mark.parametrize("phantom", sorted(PHANTOMS))
@pytest.mark.parametrize("action_mode", ["increment", "absolute"])
def test_check_env_specs(phantom, action_mode):
    check_env_specs(gt_env(phantom, batch_size=3, seed=0, action_mode=action_mode))


def _rollout(seed, steps=20, phantom="p0"):
    env = gt_env(phantom, batch_size=2, seed=seed)
    torch.manual_seed(123)  # the random policy's actions; the env has its own generator
    return env.rollout(steps, break_when_any_done=False)


def test_same_seed_gives_identical_rollouts():
    a, b = _rollout(7), _rollout(7)
    for key in [("next", "probe_pose"), ("next", "force"), ("next", "reward"), ("next", "quality_gt"), "joint_pos"]:
        assert torch.equal(a[key], b[key]), key


def test_different_seeds_give_different_starts():
    starts = [gt_env("p0", batch_size=2, seed=s).reset()["target_pose"] for s in (0, 1)]
    assert not torch.allclose(starts[0], starts[1])


def test_starts_are_random_poses_in_contact_within_limits():
    env = gt_env("p1", batch_size=8, seed=3)
    td = env.reset()
    target = td["target_pose"].numpy()
    assert np.all(target >= ACTION_LIMITS[:, 0]) and np.all(target <= ACTION_LIMITS[:, 1])
    assert torch.all(td["force"] > 3.0)
    assert np.allclose(td["probe_pose"].numpy()[:, [0, 1]], target[:, :2], atol=0.002)


@pytest.mark.parametrize("phantom", sorted(PHANTOMS))
def test_thousand_random_steps_no_nan_and_force_under_ceiling(phantom):
    env = gt_env(phantom, batch_size=4, seed=5, action_mode="absolute")
    rollout = env.rollout(250, break_when_any_done=False)
    for key, value in rollout.items(include_nested=True, leaves_only=True):
        if value.is_floating_point():
            assert torch.isfinite(value).all(), key
    assert rollout["next", "force"].max() <= 1.1 * env.config.force_ceiling


def test_reward_is_eq2_on_ground_truth_quality():
    rollout = _rollout(1, steps=15)
    quality = rollout["next", "quality_gt"].numpy()
    assert np.allclose(rollout["next", "reward"].numpy(), paper_reward(quality, eta=10.0), atol=1e-6)
    assert paper_reward(5) == pytest.approx(11.0) and paper_reward(0) == 0.0


def test_absolute_action_maps_onto_the_limits():
    env = gt_env("p0", batch_size=2, seed=0, action_mode="absolute")
    env.reset()
    action = torch.tensor([[-1.0] * 6, [1.0] * 6])
    out = env.step(TensorDict({"action": action}, batch_size=[2]))
    target = out["next", "target_pose"].numpy()
    assert np.allclose(target[0], ACTION_LIMITS[:, 0], atol=1e-6)
    assert np.allclose(target[1], ACTION_LIMITS[:, 1], atol=1e-6)


def test_increment_action_is_clipped_to_the_limits():
    env = gt_env("p0", batch_size=1, seed=0)
    td = env.reset()
    for _ in range(30):
        td = env.step(td.set("action", torch.ones(1, 6)))["next"]
    assert np.allclose(td["target_pose"].numpy()[0], ACTION_LIMITS[:, 1])


def test_episode_terminates_at_max_quality():
    optimum = get_phantom("p0").optimal_pose
    action = 2 * (optimum - ACTION_LIMITS[:, 0]) / (ACTION_LIMITS[:, 1] - ACTION_LIMITS[:, 0]) - 1
    env = gt_env("p0", batch_size=1, seed=0, action_mode="absolute")
    td = env.reset()
    for _ in range(20):  # the probe travels to the optimum under the controller's speed limits
        td = env.step(td.set("action", torch.tensor(action, dtype=torch.float32)[None]))["next"]
        if td["done"].item():
            break
    assert td["quality_gt"].item() == 5
    assert td["terminated"].item() and not td["truncated"].item()
    assert td["reward"].item() == pytest.approx(11.0)


def test_episode_truncates_after_max_steps():
    env = gt_env("p0", batch_size=1, seed=0, max_episode_steps=5, terminate_quality=None)
    rollout = env.rollout(10)
    assert rollout.shape[-1] == 5
    assert rollout["next", "truncated"][0, -1].item() and not rollout["next", "terminated"].any()


def test_partial_reset_only_resets_requested_rows():
    env = gt_env("p0", batch_size=3, seed=0)
    td = env.reset()
    td = env.step(td.set("action", torch.zeros(3, 6)))["next"]
    before = td["target_pose"].clone()
    reset = env.reset(td.clone().set("_reset", torch.tensor([[False], [True], [False]])))
    after = reset["target_pose"]
    assert torch.equal(after[[0, 2]], before[[0, 2]])
    assert not torch.allclose(after[1], before[1])
    assert env.episodes.steps.tolist() == [1, 0, 1]


def test_rollout_with_auto_reset_runs_past_episode_ends():
    env = gt_env("p0", batch_size=2, seed=0, max_episode_steps=4)
    rollout = env.rollout(10, break_when_any_done=False)
    assert rollout.shape == (2, 10)
    assert rollout["next", "done"].sum() >= 4


def test_unknown_option_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown env option.*valid"):
        gt_env("p0", action_scale=2)
    with pytest.raises(ValueError, match=r"phantom must be a Phantom or one of \['p0', 'p1'\]"):
        gt_env("p9")
    with pytest.raises(ValueError, match="action_mode"):
        gt_env("p0", action_mode="relative")
    with pytest.raises(ValueError, match="batch_size"):
        gt_env("p0", batch_size=0)


@pytest.mark.parametrize("phantom", sorted(PHANTOMS))
def test_gymnasium_env_is_registered_and_valid(phantom):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(GYM_IDS[phantom], state="ground_truth", reward_source="ground_truth")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=4)
    assert obs.shape == (6,) and 0 <= info["quality_gt"] <= 5
    obs2, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert np.isfinite(obs2).all() and reward == pytest.approx(paper_reward(info["quality_gt"]))


def test_gymnasium_env_matches_torchrl_env_for_the_same_seed():
    gym_env = gym.make(GYM_IDS["p0"], state="ground_truth", reward_source="ground_truth").unwrapped
    obs, _ = gym_env.reset(seed=11)
    torch_env = gt_env("p0", batch_size=1, seed=11)
    assert np.allclose(obs, torch_env.reset()["observation"].numpy()[0], atol=1e-6)


def test_set_seed_reproduces_the_start():
    env = gt_env("p0", batch_size=2, seed=0)
    env.set_seed(42)
    first = env.reset()["target_pose"]
    env.set_seed(42)
    assert torch.equal(env.reset()["target_pose"], first)


def test_image_observation_matches_the_imaging_simulator():
    from rus_coach.sim.imaging import BModeSimulator

    env = gt_env("p1", batch_size=2, seed=0, image_size=64)
    td = env.reset()
    assert td["image"].shape == (2, 1, 64, 64) and td["image"].dtype == torch.uint8
    pose = td["probe_pose"].double().numpy()[:, [0, 1, 3, 4, 5]]
    force = td["force"].double().numpy()[:, 0]
    expected = BModeSimulator("p1", 64).render(pose, force)
    # the env renders from the float64 measurements; float32 rounding may move a few pixels
    assert np.mean(np.abs(td["image"][:, 0].numpy().astype(int) - expected.astype(int)) > 2) < 0.01


def test_image_size_zero_leaves_images_out():
    env = gt_env("p0", batch_size=1, image_size=0)
    assert "image" not in env.reset().keys()
    with pytest.raises(ValueError, match="image_size"):
        gt_env("p0", image_size=8)


@pytest.mark.parametrize("state, reward_source", [("quality_features", "predicted"), ("ground_truth", "ground_truth")])
def test_snapshot_restore_and_rng_state_replay_a_cell_exactly(state, reward_source):
    """The env's own API works the same on the plain env and through the quality transform."""
    env = make_env("p1", batch_size=2, seed=4, state=state, reward_source=reward_source)
    env.reset()
    snapshot, rng = env.snapshot(1), env.rng_state()
    actions = torch.rand(5, 2, 6, generator=torch.Generator().manual_seed(0)) * 2 - 1

    def run():
        return torch.stack([env.step(TensorDict({"action": a}, [2]))["next", "observation"] for a in actions])

    first = run()
    env.restore(snapshot, 1)
    second = run()
    assert torch.equal(first[:, 1], second[:, 1])  # cell 1 replays exactly
    env.set_rng_state(rng)
    again = env.reset()["observation"]
    env.set_rng_state(rng)
    assert torch.equal(env.reset()["observation"], again)  # the same generator state draws the same starts
    assert env.physics(0).probe_pose().shape == (6,)


@pytest.mark.parametrize("image_size", [0, 32])
def test_a_partial_reset_keeps_the_other_cells_observations_and_follows_a_restore(image_size):
    env = make_env(
        "p0", batch_size=3, seed=1, state="ground_truth", reward_source="ground_truth", image_size=image_size
    )
    td = env.reset()
    start = env.snapshot(0)
    for _ in range(3):
        td = env.rand_step(td)["next"]
    reset = torch.tensor([[False], [True], [False]])
    out = env._reset(td.clone().set("_reset", reset))  # the env's own output, before TorchRL's merge
    keys = ["observation", "probe_pose", "force", "quality_gt"] + (["image"] if image_size else [])
    for key in keys:
        assert torch.equal(out[key][[0, 2]], td[key][[0, 2]]), key
    # a cell put back into an earlier state is observed anew, not taken from the last observation
    env.restore(start, 0)
    out = env._reset(td.clone().set("_reset", torch.tensor([[False], [False], [True]])))
    expected = env._to_tensordict(env.episodes.observe())  # every cell computed from its current state
    assert not torch.equal(expected["probe_pose"][0], td["probe_pose"][0])
    for key in keys:
        assert torch.equal(out[key][0], expected[key][0]), key
