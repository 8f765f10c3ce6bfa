"""CoachingProgram's per-row r_c cache for the training buffer R: same rewards as computing them per batch."""

import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from rus_coach.coaching.expert_policy import make_expert_policy
from rus_coach.coaching.program import CoachingProgram
from rus_coach.coaching.config import CoachingConfig, CoachRewardSection, ExpertSection
from rus_coach.config import AgentSection, OptimSection
from rus_coach.envs import make_env
from rus_coach.losses.sac import make_sac_models

DIM = 256


def _transitions(n, generator, is_coach=False):
    return TensorDict(
        {
            "action": torch.rand(n, 6, generator=generator) * 2 - 1,
            "is_coach": torch.full((n, 1), is_coach),
            ("next", "observation"): torch.randn(n, DIM, generator=generator),
            ("next", "reward_u"): torch.rand(n, 1, generator=generator) * 11,
            ("next", "reward"): torch.zeros(n, 1),
        },
        [n],
    )


def _program(tmp_path, cache: bool):
    env = make_env("p0", batch_size=1, seed=0)
    actor, _ = make_sac_models(env, AgentSection.of_widths(16))
    program = CoachingProgram(
        CoachingConfig(every=100, reward=CoachRewardSection(cache=cache)),
        lambda: env,
        make_expert_policy(actor, min_scale=0.3),
        tmp_path,
        seed=0,
    )
    replay = TensorDictReplayBuffer(storage=LazyTensorStorage(1000), batch_size=64)
    program.attach_replay(replay)
    return program, replay


def _coach_once(program, generator):
    """What a session does to the reward model and the cache, without running one."""
    program.reward.add_segment(torch.randn(40, DIM, generator=generator), torch.full((40,), 4))
    program.reward.logits = torch.tensor([0.2, 0.5, -0.3])
    program.sessions += 1
    program._refresh_replay_coach_reward()


def test_cached_coach_reward_gives_the_per_batch_reward_on_rows_stored_before_and_after_a_session(tmp_path):
    generator = torch.Generator().manual_seed(0)
    (cached, replay), (direct, direct_replay) = _program(tmp_path / "a", True), _program(tmp_path / "b", False)
    before = _transitions(300, generator)
    for program, buffer in ((cached, replay), (direct, direct_replay)):
        program.stored(buffer.extend(before.clone()), before)
    state = generator.get_state()
    for program in (cached, direct):
        generator.set_state(state)
        _coach_once(program, generator)
    after = _transitions(200, generator)  # stored after the session: cached as they arrive
    for program, buffer in ((cached, replay), (direct, direct_replay)):
        program.stored(buffer.extend(after.clone()), after)
    assert int((cached.replay_coach_reward[:500] > 0).sum()) == 500
    sample = replay.sample()
    with_cache = cached.relabel(sample.clone(), from_replay=True)[("next", "reward")]
    per_batch = direct.relabel(sample.clone(), from_replay=True)[("next", "reward")]
    torch.testing.assert_close(with_cache, per_batch, rtol=1e-5, atol=1e-6)
    assert not torch.allclose(with_cache, sample[("next", "reward")])  # relabelled (eq. 6), not left as it was


def test_cached_eq6_reward_is_the_per_batch_reward_of_the_cached_coach_reward_bit_for_bit(tmp_path):
    """R's batches read eq. (6) per row: the value the batch would compute from the cached r_c, exactly, for rows
    stored before and after a session; with new reward weights and no refresh the batch computes it again."""
    generator = torch.Generator().manual_seed(3)
    program, replay = _program(tmp_path, True)
    before = _transitions(300, generator)
    program.stored(replay.extend(before.clone()), before)
    _coach_once(program, generator)
    after = _transitions(200, generator)
    program.stored(replay.extend(after.clone()), after)
    for _ in range(3):
        sample = replay.sample()
        per_batch = program.reward.combined(program._terms(sample, program.replay_coach_reward[sample.get("index")]))
        assert torch.equal(program.relabel(sample.clone(), from_replay=True)[("next", "reward")], per_batch)
    program.reward.logits = torch.tensor([0.2, -1.0, 1.0])  # new weights, the per-row cache not refreshed
    sample = replay.sample()
    per_batch = program.reward.combined(program._terms(sample, program.replay_coach_reward[sample.get("index")]))
    assert torch.equal(program.relabel(sample.clone(), from_replay=True)[("next", "reward")], per_batch)
    assert not torch.equal(program.replay_relabelled[sample.get("index")], per_batch[:, 0])


def test_coach_batches_compute_their_coach_reward(tmp_path):
    generator = torch.Generator().manual_seed(1)
    program, replay = _program(tmp_path, True)
    _coach_once(program, generator)
    coach_rows = _transitions(32, generator, is_coach=True).set("index", torch.zeros(32, dtype=torch.long))
    expected = program.reward.combined(program._terms(coach_rows))
    torch.testing.assert_close(program.relabel(coach_rows.clone())[("next", "reward")], expected)


def test_cache_is_restored_from_the_checkpoint_as_it_was(tmp_path):
    generator = torch.Generator().manual_seed(2)
    program, replay = _program(tmp_path / "a", True)
    rows = _transitions(100, generator)
    program.stored(replay.extend(rows), rows)
    _coach_once(program, generator)
    state = program.state_dict()
    resumed, resumed_replay = _program(tmp_path / "b", True)
    resumed_replay.extend(replay[: len(replay)].clone())
    resumed.load_state_dict(state)
    assert torch.equal(resumed.replay_coach_reward[:100], program.replay_coach_reward[:100])
    assert torch.equal(resumed.replay_relabelled[:100], program.replay_relabelled[:100])  # recomputed, the same


def test_a_coached_checkpoint_of_the_schedule_era_stops_with_the_version_that_reads_it():
    import pytest

    from rus_coach.config import ConfigError, TrainConfig, saved_config

    config = OmegaConf.to_container(OmegaConf.structured(TrainConfig()))
    del config["coaching"]
    old_uncoached = saved_config({"config": {**config, "schedule": {"every": 0, "kl_states": "coach"}}})
    assert old_uncoached.coaching.every == 0 and old_uncoached.total_steps == config["total_steps"]
    with pytest.raises(ConfigError, match="pilot-50k-records"):
        saved_config({"config": {**config, "schedule": {"every": 1000, "coach_states": "preferred"}}})
    coached = OmegaConf.to_container(OmegaConf.structured(TrainConfig(coaching=CoachingConfig(every=1000))))
    assert saved_config({"config": coached}).coaching == CoachingConfig(every=1000)


def test_a_checkpoint_of_older_code_restores_the_synthetic_coachs_random_state(tmp_path):
    program, _ = _program(tmp_path, cache=False)
    program.coach.rng.standard_normal(3)  # the coach's noise moved on
    state = program.state_dict()
    state["coach_rng"] = state.pop("coach")["rng"]  # how checkpoints before the coach kinds kept it
    (tmp_path / "b").mkdir()
    again, _ = _program(tmp_path / "b", cache=False)
    again.load_state_dict(state)
    assert again.coach.rng.standard_normal() == program.coach.rng.standard_normal()


def _coach_buffer_rows(program, generator, n=150):
    rows = _transitions(n, generator, is_coach=True)
    program.buffer.extend(rows)
    return rows


def test_coach_buffer_batches_read_eq6_per_row_as_computed_on_the_batch(tmp_path):
    """R^c's batches read eq. (6) from the per-row cache of the last session: the per-batch value to float
    rounding (r_c of the whole buffer in one go against that of 128 rows), until the weights move without a
    refresh, when the batch computes it again; with the cache off, always the per-batch value."""
    generator = torch.Generator().manual_seed(4)
    (cached, _), (direct, _) = _program(tmp_path / "a", True), _program(tmp_path / "b", False)
    state = generator.get_state()
    for program in (cached, direct):
        generator.set_state(state)
        _coach_buffer_rows(program, generator)
        _coach_once(program, generator)
        program._refresh_coach_relabelled()
    assert len(cached.coach_relabelled) == 150 and len(direct.coach_relabelled) == 0
    torch.manual_seed(0)
    sample = cached.coach_batch()
    with_cache = cached._relabel_coach_rows(sample.clone())[("next", "reward")]
    per_batch = direct._relabel_coach_rows(sample.clone())[("next", "reward")]
    torch.testing.assert_close(with_cache, per_batch, rtol=1e-5, atol=1e-6)
    assert torch.equal(with_cache[:, 0], cached.coach_relabelled[sample.get("index")])
    assert not torch.allclose(with_cache, sample[("next", "reward")])  # relabelled, not left as it was
    cached.reward.logits = torch.tensor([0.2, -1.0, 1.0])  # new weights, no refresh: the batch computes it
    recomputed = cached._relabel_coach_rows(sample.clone())[("next", "reward")]
    assert torch.equal(recomputed, cached.relabel(sample.clone())[("next", "reward")])
    assert not torch.equal(recomputed[:, 0], cached.coach_relabelled[sample.get("index")])


def test_coaching_steps_batches_come_relabelled_from_the_coach_buffer_cache(tmp_path, monkeypatch):
    """Between sessions the coaching steps' batches compute no r_c (the bank's distances): they read eq. (6)."""
    generator = torch.Generator().manual_seed(5)
    program, _ = _program(tmp_path, True)
    _coach_buffer_rows(program, generator)
    _coach_once(program, generator)
    program._refresh_coach_relabelled()

    def no_coach_reward(*args, **kwargs):
        raise AssertionError("a coaching step's batch computed r_c although R^c's rows have it cached")

    monkeypatch.setattr(program.reward, "coach_reward", no_coach_reward)
    batches = list(program.coaching_steps())
    assert len(batches) == program.config.update.steps
    for batch in batches:
        assert torch.equal(batch[("next", "reward")][:, 0], program.coach_relabelled[batch.get("index")])


def test_coach_buffer_cache_is_recomputed_on_resume_bit_for_bit(tmp_path):
    generator = torch.Generator().manual_seed(6)
    program, replay = _program(tmp_path / "a", True)
    _coach_buffer_rows(program, generator)
    _coach_once(program, generator)
    program._refresh_coach_relabelled()
    state = program.state_dict()
    resumed, _ = _program(tmp_path / "b", True)
    resumed.load_state_dict(state)
    assert torch.equal(resumed.coach_relabelled, program.coach_relabelled)
    assert torch.equal(resumed._coach_relabelled_with, program._coach_relabelled_with)


def _program_with_loss(tmp_path, cache: bool = True, with_actor: bool = False):
    """A program whose loss is made (``make_loss``: it then knows how the loss's KL term evaluates pi_hat), on a
    coaching env as training makes it (batch 1, never terminated)."""
    env = make_env("p0", batch_size=1, seed=0, terminate_quality=None)
    agent = AgentSection.of_widths(16)
    actor, qvalue = make_sac_models(env, agent)
    program = CoachingProgram(
        CoachingConfig(every=100, expert=ExpertSection(cache=cache)),
        lambda: env,
        make_expert_policy(actor, min_scale=0.3),
        tmp_path,
        seed=0,
    )
    loss, _ = program.make_loss(actor, qvalue, agent, OptimSection())
    return (program, loss, actor) if with_actor else (program, loss)


def _coach_rows_with_states(program, generator, n=150):
    rows = _transitions(n, generator, is_coach=True).update(
        {
            "observation": torch.randn(n, DIM, generator=generator),
            ("next", "done"): torch.zeros(n, 1, dtype=torch.bool),
            ("next", "terminated"): torch.zeros(n, 1, dtype=torch.bool),
            ("next", "quality_gt"): torch.randint(1, 6, (n, 1), generator=generator),
        }
    )  # the rows R^c keeps
    program.buffer.extend(rows)
    return rows


def test_coaching_steps_batches_carry_the_experts_policy_from_the_coach_buffer_cache(tmp_path):
    """After a fit, pi_hat's (loc, scale) is kept per row of R^c: each coaching step's batch carries its rows' (what
    pi_hat gives on the batch, to float rounding: the whole buffer in one go against 128 rows), and the loss's KL
    from them is its KL without them; once R^c has rows the cache lacks, or with the cache off, none is carried."""
    generator = torch.Generator().manual_seed(7)
    program, loss = _program_with_loss(tmp_path / "a")
    _coach_rows_with_states(program, generator)
    _coach_once(program, generator)
    program._refresh_coach_policy()
    batches = list(program.coaching_steps())
    assert len(batches) == program.config.update.steps
    for batch in batches:
        bare = batch.exclude("coach_loc", "coach_scale")
        loc, scale = loss.policy_kl.coach_loc_scale(bare)  # pi_hat evaluated on the batch
        torch.testing.assert_close(batch.get("coach_loc"), loc, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(batch.get("coach_scale"), scale, rtol=1e-5, atol=1e-6)
        assert torch.equal(batch.get("coach_loc"), program.coach_policy_rows[0][batch.get("index")])
        torch.testing.assert_close(loss.policy_kl.kl(batch), loss.policy_kl.kl(bare), rtol=1e-5, atol=1e-5)
    _coach_rows_with_states(program, generator, n=10)  # R^c grew, pi_hat not refitted: the loss evaluates it
    assert not any("coach_loc" in batch.keys() for batch in program.coaching_steps())
    off, _ = _program_with_loss(tmp_path / "b", cache=False)
    _coach_rows_with_states(off, generator)
    _coach_once(off, generator)
    off._refresh_coach_policy()
    assert off.coach_policy_rows is None and not any("coach_loc" in b.keys() for b in off.coaching_steps())


def test_experts_policy_cache_is_recomputed_on_resume_bit_for_bit(tmp_path):
    generator = torch.Generator().manual_seed(8)
    program, _ = _program_with_loss(tmp_path / "a")
    _coach_rows_with_states(program, generator)
    _coach_once(program, generator)
    program._refresh_coach_policy()
    resumed, _ = _program_with_loss(tmp_path / "b")
    resumed.load_state_dict(program.state_dict())
    for kept, recomputed in zip(program.coach_policy_rows, resumed.coach_policy_rows):
        assert torch.equal(kept, recomputed)


def test_a_session_leaves_the_coaching_steps_pi_hat_as_its_fit_left_it(tmp_path):
    """A real session (rollouts, corrections, the expert's fit): the coaching steps' batches then carry pi_hat's
    (loc, scale) of after the fit (the fit moves it, so a cache taken before the fit would not match)."""
    program, loss, actor = _program_with_loss(tmp_path, with_actor=True)
    torch.manual_seed(0)
    before = [p.clone() for p in program.expert.parameters()]
    row = program.session(actor, env_steps=100)
    assert row["coach_sessions"] == 1 and row["coach_caches_s"] >= 0
    assert not all(torch.equal(a, b) for a, b in zip(before, program.expert.parameters()))  # the fit moved pi_hat
    for batch in program.coaching_steps():
        loc, scale = loss.policy_kl.coach_loc_scale(batch.exclude("coach_loc", "coach_scale"))
        torch.testing.assert_close(batch.get("coach_loc"), loc, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(batch.get("coach_scale"), scale, rtol=1e-5, atol=1e-6)
