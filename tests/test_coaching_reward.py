import copy
import math

import pytest
import torch
from tensordict import TensorDict

from rus_coach.coaching.expert_policy import fit_expert_policy, make_expert_policy
from rus_coach.coaching.reward import MAX_AUX_WEIGHT, PRIOR_FRACTION, CoachReward, smoothness_reward
from rus_coach.testing import tiny_actor


def test_coach_reward_is_high_near_coach_states_and_low_far_away():
    reward = CoachReward(width=1.0)
    coach_states = torch.randn(50, 8)
    reward.add_segment(coach_states, torch.full((50,), 4))
    near = reward.coach_reward(coach_states[:5] + 0.01)
    far = reward.coach_reward(coach_states[:5] + 100.0)
    assert torch.all(near > 0.9) and torch.all(far < 1e-3)
    assert torch.all((reward.coach_reward(torch.randn(20, 8)) >= 0) & (reward.coach_reward(torch.randn(20, 8)) <= 1))


def _approach(steps=11):
    """A preferred segment on a line in feature space: x = 0, 1, ..., 10, the image improving on the way."""
    features = torch.zeros(steps, 4)
    features[:, 0] = torch.arange(steps, dtype=torch.float32)
    return features, torch.tensor([1, 1, 1, 2, 2, 2, 3, 3, 3, 4, 5])[:steps]


def test_desired_coach_reward_grades_states_by_their_distance_to_where_coaching_led():
    reward = CoachReward(width=1.0)
    features, quality = _approach()
    reward.add_segment(features, quality)
    assert torch.equal(reward.bank, features[-1:])  # only the best image (q = 5) is kept
    assert reward.sigma == pytest.approx(1.0)  # one coached step
    r_c = reward.coach_reward(features)
    assert r_c[-1] == pytest.approx(1.0) and r_c[-2] == pytest.approx(float(torch.exp(torch.tensor(-0.5))))
    assert torch.all(r_c[1:] > r_c[:-1]) and r_c[0] < 1e-10  # the start of the approach earns nothing


def test_coach_reward_of_states_beside_the_approach_follows_the_goal_not_the_start():
    """Only where coaching led is stored: beside the bad start earns nothing, beside the goal most of r_c (the
    first version stored every state of the segment and paid both alike)."""
    features, quality = _approach()
    off_the_path = torch.zeros(2, 4)
    off_the_path[:, 0] = torch.tensor([0.0, 10.0])  # beside the start (q = 1) and beside the goal (q = 5)
    off_the_path[:, 1] = 1.0
    reward = CoachReward(width=1.0)
    reward.add_segment(features, quality)
    near_start, near_goal = reward.coach_reward(off_the_path)
    assert near_start < 1e-10 < 0.5 < near_goal


def test_add_segment_rejects_mismatched_ratings():
    with pytest.raises(ValueError, match="one rating per state"):
        CoachReward(width=1.0).add_segment(torch.zeros(3, 4), torch.zeros(2))
    with pytest.raises(ValueError, match="width > 0"):
        CoachReward(width=0.0)


def test_smoothness_penalises_large_changes():
    assert float(smoothness_reward(torch.zeros(1, 6))) == 0.0
    assert float(smoothness_reward(torch.ones(1, 6))) == -1.0


def _preferences(reward):
    """Coach trajectories beat the robot's by the coach term only."""
    torch.manual_seed(0)
    for _ in range(10):
        robot = torch.stack([torch.rand(50), torch.zeros(50), -torch.rand(50)], -1)
        coach = robot.clone()
        coach[:, 1] = 0.8  # on the coach-preferred states
        reward.add_preference(coach, robot)


def test_anchored_weight_learning_keeps_w_u_and_raises_the_coach_weight_within_its_bound():
    reward = CoachReward(width=1.0, max_aux_weight=0.2)
    _preferences(reward)
    before = reward.weights.clone()
    likelihood = reward.fit_weights()
    after = reward.weights
    assert after[0] == 1.0 and before[0] == 1.0
    assert before[1] < after[1] < 0.2 and after[1] > after[2] > 0
    assert likelihood > float(torch.nn.functional.logsigmoid(torch.zeros(())))  # better than indifference
    restored = CoachReward(width=1.0, max_aux_weight=0.2)
    restored.load_state_dict(reward.state_dict())
    assert torch.equal(restored.weights, after) and len(restored.pairs) == 10


def _sessions(reward, coach_reward_needed: bool, sessions: int = 10):
    """Pairs of 20-step trajectories: the coached one wins by r_c alone (a little less r_u), or by r_u alone."""
    generator = torch.Generator().manual_seed(0)
    for _ in range(sessions):
        robot = torch.stack(
            [
                torch.rand(20, generator=generator),
                0.2 * torch.rand(20, generator=generator),
                -0.1 * torch.rand(20, generator=generator),
            ],
            -1,
        )
        coach = robot.clone()
        if coach_reward_needed:
            coach[:, 0] -= 0.05
            coach[:, 1] += 0.5
        else:
            coach[:, 0] += 0.5
            coach[:, 1] = 0.2 * torch.rand(20, generator=generator)
        reward.add_preference(coach, robot)


def test_weights_move_off_their_prior_as_far_as_the_preferences_require():
    """Preferences only r_c explains raise w_c towards its bound, more with more sessions; preferences r_u
    explains leave it at its small prior (it used to stay near half its bound either way)."""
    prior = CoachReward(width=1.0).weights
    assert prior[1] == pytest.approx(PRIOR_FRACTION * MAX_AUX_WEIGHT)
    one, ten = CoachReward(width=1.0), CoachReward(width=1.0)
    _sessions(one, True, sessions=1)
    _sessions(ten, True, sessions=10)
    one.fit_weights()
    ten.fit_weights()
    assert 3 * prior[1] < one.weights[1] < ten.weights[1] < MAX_AUX_WEIGHT
    assert ten.weights[1] > 0.9 * MAX_AUX_WEIGHT
    explained = CoachReward(width=1.0)
    _sessions(explained, False)
    explained.fit_weights()
    assert explained.weights[1] < 1.5 * prior[1] and explained.weights[2] < 1.5 * prior[2]
    assert ten.margin(*ten.pairs[0]) > 0 and explained.margin(*explained.pairs[0]) > 0


def test_coach_reward_of_a_no_contact_state_is_zero():
    reward = CoachReward(width=1.0)
    features = torch.randn(10, 8)
    reward.add_segment(features, torch.full((10,), 4))
    in_contact = reward.coach_reward(features, reward_u=torch.full((10,), 0.8))
    lifted = reward.coach_reward(features, reward_u=torch.zeros(10))
    assert torch.all(in_contact > 0.9) and torch.all(lifted == 0)
    terms = reward.terms(torch.zeros(10), features, torch.zeros(10, 6))
    assert torch.all(terms[:, 1] == 0)


def test_combined_reward_is_the_weighted_sum_of_the_terms():
    reward = CoachReward(width=1.0)
    reward.logits = torch.tensor([0.5, 0.0, -0.5])
    terms = reward.terms(torch.tensor([1.0, 11.0]), torch.randn(2, 4), torch.zeros(2, 6))
    assert torch.allclose(reward.combined(terms)[:, 0], terms @ reward.weights)


def test_expert_policy_fit_raises_the_likelihood_of_the_coach_actions():
    torch.manual_seed(0)
    policy = tiny_actor(4, 2)
    observations = torch.randn(400, 4)
    actions = torch.tanh(observations[:, :2] * 1.5)  # a deterministic expert
    batch = TensorDict({"observation": observations}, [400])
    before = -policy.get_dist(batch).log_prob(actions.clamp(-0.999, 0.999)).mean()
    nll = fit_expert_policy(policy, observations, actions, steps=300)
    assert nll < float(before) - 0.5
    assert all(not p.requires_grad for p in policy.parameters())
    warm = copy.deepcopy(policy)
    assert fit_expert_policy(warm, observations, actions, steps=1) < float(before)  # warm start keeps the fit


def _modules_path_fit(policy, observations, actions, steps, seed=0, edge=0.999):
    """The fit written through TorchRL's modules (``get_dist``) and Adam(fused=True), step by step."""
    params = list(policy.parameters())
    for p in params:
        p.requires_grad_(True)
    optimiser = torch.optim.Adam(params, lr=1e-3, fused=True)
    generator = torch.Generator().manual_seed(seed)
    target = actions.clamp(-edge, edge)
    for _ in range(steps):
        index = torch.randint(len(target), (min(256, len(target)),), generator=generator)
        dist = policy.get_dist(TensorDict({"observation": observations[index]}, [len(index)]))
        nll = -dist.log_prob(target[index]).mean()
        optimiser.zero_grad()
        nll.backward()
        optimiser.step()
    for p in params:
        p.requires_grad_(False)
    return float(nll)


class _SplitHeadNet(torch.nn.Module):
    """A policy body that is not MLP + NormalParamExtractor: loc and scale from two Linear layers."""

    def __init__(self, obs_dim, action_dim):
        super().__init__()
        self.loc, self.log_scale = torch.nn.Linear(obs_dim, action_dim), torch.nn.Linear(obs_dim, action_dim)

    def forward(self, observation):
        return self.loc(observation), self.log_scale(observation).exp()


@pytest.mark.parametrize("form", ["actor", "own"])
def test_expert_fit_takes_the_steps_of_torchrls_modules_bit_for_bit(form):
    from tensordict.nn import TensorDictModule
    from torchrl.data import Bounded
    from torchrl.modules import ProbabilisticActor, TanhNormal

    torch.manual_seed(0)
    if form == "actor":  # the actor's form: its MLP and distribution called directly
        policy = make_expert_policy(tiny_actor(4, 2), min_scale=0.3)
    else:  # any other form goes through get_dist
        spec = Bounded(-1.0, 1.0, shape=(2,))
        policy = ProbabilisticActor(
            TensorDictModule(_SplitHeadNet(4, 2), in_keys=["observation"], out_keys=["loc", "scale"]),
            in_keys=["loc", "scale"],
            spec=spec,
            distribution_class=TanhNormal,
        ).requires_grad_(False)
    reference = copy.deepcopy(policy)
    observations, actions = torch.randn(300, 4), torch.rand(300, 2) * 2 - 1
    nll = fit_expert_policy(policy, observations, actions, steps=5, seed=3)
    assert nll == _modules_path_fit(reference, observations, actions, steps=5, seed=3)
    for fitted, expected in zip(policy.parameters(), reference.parameters()):
        assert torch.equal(fitted, expected)


def test_expert_scale_floor_keeps_the_fit_and_the_kl_finite_on_a_few_saturated_actions():
    torch.manual_seed(0)
    actor = tiny_actor(4, 2)
    observations = torch.randn(6, 4)
    actions = torch.ones(6, 2)  # a handful of full-increment corrections, as in the first sessions
    free, floored = make_expert_policy(actor, min_scale=1e-4), make_expert_policy(actor, min_scale=0.3)
    batch = TensorDict({"observation": observations}, [6])

    def scale(policy):
        return policy(batch.clone())["scale"]

    nll_free = fit_expert_policy(free, observations, actions, steps=400, lr=1e-2)
    nll_floored = fit_expert_policy(floored, observations, actions, steps=400, lr=1e-2)
    assert nll_free < nll_floored - 3  # without the floor the MLE scale collapses
    assert scale(floored).min() >= 0.3 - 1e-6
    # the actor itself is left as it was
    assert actor.module[0].module[1].scale_lb < 0.3 and all(p.requires_grad for p in actor.parameters())
    with pytest.raises(ValueError, match="min_scale"):
        make_expert_policy(actor, min_scale=0.0)


def test_expert_action_edge_keeps_the_fitted_means_off_the_action_bounds():
    torch.manual_seed(0)
    actor = tiny_actor(4, 2)
    observations = torch.randn(64, 4)
    actions = torch.ones(64, 2)  # every correction a full increment
    batch = TensorDict({"observation": observations}, [64])
    means = {}
    for edge in (0.999, 0.9):
        expert = make_expert_policy(actor, min_scale=0.3)
        fit_expert_policy(expert, observations, actions, steps=600, lr=1e-2, action_edge=edge)
        means[edge] = expert(batch.clone())["loc"]
    # the pre-tanh mean follows the clamped target: near atanh(0.9) = 1.47, not atanh(0.999) = 3.8
    assert (means[0.9] - math.atanh(0.9)).abs().max() < 0.3
    assert means[0.999].min() > 2.5
    with pytest.raises(ValueError, match="action_edge"):
        fit_expert_policy(expert, observations, actions, steps=1, action_edge=1.0)
