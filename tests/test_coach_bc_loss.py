"""CoachBCLoss: behaviour cloning of coach rows (the bc recipe's term), alone and inside CoachedSACLoss."""

import doctest

import pytest
import torch

import rus_coach.losses.coach_bc as coach_bc
from rus_coach.losses import CoachedSACLoss
from rus_coach.losses.coach_bc import CoachBCLoss
from rus_coach.testing import tiny_actor, tiny_batch, tiny_qvalue

OBS, ACT = 5, 3


def _batch(n=16, coach_rows=6):
    torch.manual_seed(0)
    return tiny_batch(n, OBS, ACT, coach_rows=coach_rows)


def _coached(bc_coef=2.0):
    torch.manual_seed(1)
    return CoachedSACLoss(
        tiny_actor(OBS, ACT), tiny_qvalue(OBS, ACT), coach_policy=tiny_actor(OBS, ACT), kl_coef=0.0, bc_coef=bc_coef
    )


def test_doctest_example_runs():
    assert doctest.testmod(coach_bc).failed == 0


def test_bc_is_the_mean_negative_log_likelihood_of_the_coach_rows_actions_only():
    torch.manual_seed(1)
    actor = tiny_actor(OBS, ACT)
    bc = CoachBCLoss(actor, bc_coef=0.5)
    batch = _batch()
    batch["action"][:6] = batch["action"][:6].clamp(-0.9, 0.9)  # inside the clamp edge: the plain log-density
    expected = -actor.get_dist(batch[:6]).log_prob(batch["action"][:6]).mean()
    out = bc(batch)
    assert float(out["coach_bc_nll"]) == pytest.approx(float(expected), rel=1e-5)
    assert float(out["loss_coach_bc"]) == pytest.approx(0.5 * float(expected), rel=1e-5)
    batch["action"][6:] = 0.0  # the other rows do not count
    assert float(bc(batch)["coach_bc_nll"]) == pytest.approx(float(expected), rel=1e-5)
    assert float(bc(_batch(coach_rows=0))["loss_coach_bc"]) == 0.0


def test_actions_at_the_bounds_give_a_finite_loss():
    batch = _batch()
    batch["action"][:6] = 1.0
    out = CoachBCLoss(tiny_actor(OBS, ACT), bc_coef=1.0)(batch)
    assert torch.isfinite(out["loss_coach_bc"])


def test_bc_gradient_reaches_only_the_coached_losss_actor():
    loss = _coached()
    loss.make_value_estimator(gamma=0.99)
    out = loss(_batch())
    assert {"loss_coach_bc", "coach_bc_nll"} <= set(out.keys()) and "loss_coach_bc" in loss.out_keys
    out["loss_coach_bc"].backward()
    actor = [p.grad for p in loss.actor_network_params.values(True, True)]
    assert any(g is not None and g.abs().sum() > 0 for g in actor)  # the parameters the actor's optimiser steps
    others = [*loss.qvalue_network_params.values(True, True), loss.log_alpha, *loss.coach_policy.parameters()]
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in others)


def test_without_bc_coef_the_coached_loss_has_no_bc_term():
    loss = _coached(bc_coef=0.0)
    loss.make_value_estimator(gamma=0.99)
    assert "loss_coach_bc" not in loss(_batch()).keys() and "loss_coach_bc" not in loss.out_keys


@pytest.mark.parametrize("bad", [0, -1.0, True, "1"])
def test_constructor_refuses_a_weight_that_is_not_positive(bad):
    with pytest.raises(ValueError, match="bc_coef must be a number > 0"):
        CoachBCLoss(tiny_actor(OBS, ACT), bc_coef=bad)
