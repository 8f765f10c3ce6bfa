import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from rus_coach.sim import ground_truth_quality, paper_reward
from rus_coach.envs import make_env
from rus_coach.quality.dataset import generate_dataset
from rus_coach.quality.model import QualityNet, QualityNetConfig
from rus_coach.quality.model import (
    CovarianceRowConv,
    PairMaxPool2d,
    PointwiseConv2d,
    SecondOrderAttention,
    matrix_sqrt_newton_schulz,
)
from rus_coach.quality.pretrained import load_pretrained, pretrained_path
from rus_coach.quality.state import REWARD_SOURCES, STATES, QualityState

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def small_p0():
    return generate_dataset("p0", 400, seed=123)


def test_dataset_is_stratified_and_labelled_by_the_ground_truth(small_p0):
    labels = small_p0["labels"]
    assert small_p0["images"].shape == (400, 1, 128, 128) and small_p0["images"].dtype == torch.uint8
    assert torch.bincount(labels, minlength=6).tolist() == [0, 80, 80, 80, 80, 80]
    q = ground_truth_quality("p0", small_p0["poses"].double().numpy(), small_p0["forces"].double().numpy())
    assert np.mean(q == labels.numpy()) > 0.99  # float32 storage may move a pose across a threshold


def test_dataset_is_seeded():
    a, b = generate_dataset("p1", 20, seed=5), generate_dataset("p1", 20, seed=5)
    assert torch.equal(a["images"], b["images"]) and torch.equal(a["labels"], b["labels"])
    assert not torch.equal(a["poses"], generate_dataset("p1", 20, seed=6)["poses"])


def test_features_shapes_and_input_types():
    net = QualityNet().eval()
    images = torch.randint(0, 256, (3, 1, 128, 128), dtype=torch.uint8)
    feats = net.features(images)
    assert feats.shape == (3, 256)
    assert torch.allclose(feats, net.features(images.float() / 255.0), atol=1e-6)
    assert torch.allclose(feats, net.features(images[:, 0]), atol=1e-6)
    assert torch.equal(net.features(images), feats)  # deterministic in eval mode
    assert net(images).shape == (3, 5)
    with pytest.raises(ValueError, match=r"\[B, 1, H, W\]"):
        net.features(torch.zeros(2, 3, 128, 128))


def test_rating_is_zero_below_contact_force():
    net = QualityNet().eval()
    images = torch.randint(0, 256, (4, 1, 128, 128), dtype=torch.uint8)
    ratings = net.rate(images, torch.tensor([0.0, 1.9, 2.0, 20.0]))
    assert ratings[:2].tolist() == [0, 0]
    assert all(1 <= r <= 5 for r in ratings[2:].tolist())
    assert torch.equal(ratings[2:], net(images[2:]).argmax(-1) + 1)


def test_matrix_square_root_of_spd_matrices():
    a = torch.randn(4, 6, 20, dtype=torch.float64)
    spd = a @ a.transpose(1, 2) / 20 + 0.1 * torch.eye(6, dtype=torch.float64)
    root = matrix_sqrt_newton_schulz(spd, iterations=30)
    assert torch.allclose(root @ root, spd, atol=1e-8)


def test_default_backbone_is_light_enough_for_cpus():
    net = QualityNet().eval()
    macs = []

    def count(module, inputs, output):
        if isinstance(module, torch.nn.Conv2d):
            macs.append(
                output[0].numel() * module.in_channels // module.groups * module.kernel_size[0] * module.kernel_size[1]
            )
        elif isinstance(module, torch.nn.Linear):
            macs.append(module.in_features * module.out_features)

    hooks = [m.register_forward_hook(count) for m in net.modules() if isinstance(m, (torch.nn.Conv2d, torch.nn.Linear))]
    net(torch.zeros(1, 1, 128, 128))
    for h in hooks:
        h.remove()
    assert 2 * sum(macs) <= 20e6  # at most 20 MFLOP (2 per multiply-accumulate) per 128 x 128 image


def test_paper_scale_preset_runs():
    net = QualityNet(QualityNetConfig(preset="resnet50", feature_dim=2048)).eval()
    assert net.features(torch.zeros(1, 1, 128, 128)).shape == (1, 2048)
    with pytest.raises(ValueError, match="preset"):
        QualityNetConfig(preset="vgg")


def test_shipped_checkpoint_loads_and_scores_on_fresh_p0_images(small_p0):
    assert pretrained_path().stat().st_size < 10 * 2**20
    net = load_pretrained()
    assert not net.training and not any(p.requires_grad for p in net.parameters())
    predicted = net.rate(small_p0["images"], small_p0["forces"])
    assert (predicted == small_p0["labels"]).float().mean() >= 0.85


def test_reward_formula_on_hand_made_ratings():
    scorer = QualityState(QualityNet(), eta=10.0)
    rewards = scorer.reward(torch.tensor([[5], [4], [0], [1]]))
    assert rewards[:, 0].tolist() == pytest.approx([11.0, 0.8, 0.0, 0.2])
    assert paper_reward(5) == pytest.approx(11.0)


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("reward_source", REWARD_SOURCES)
def test_env_specs_for_every_state_and_reward(state, reward_source):
    env = make_env("p0", batch_size=2, seed=0, state=state, reward_source=reward_source)
    check_env_specs(env)
    size = {"quality_features": 256, "ground_truth": 6, "features_and_proprio": 262}[state]
    assert env.observation_spec["observation"].shape == (2, size)


def test_paper_env_rewards_the_predicted_rating():
    env = make_env("p0", batch_size=2, seed=0)
    rollout = env.rollout(6, break_when_any_done=False)
    quality = rollout["next", "quality"]
    assert torch.allclose(rollout["next", "reward"], 10.0 * (quality == 5).float() + quality.float() / 5)
    assert rollout["next", "observation"].shape[-1] == 256 and rollout["next", "proprio"].shape[-1] == 6
    # the predicted rating tracks the ground truth it was trained on
    agree = (rollout["next", "quality"] - rollout["next", "quality_gt"]).abs() <= 1
    assert agree.float().mean() >= 0.8


@pytest.mark.parametrize("state", ["quality_features", "features_and_proprio"])
def test_a_partial_reset_images_and_scores_only_the_cells_it_places(state):
    env = make_env("p0", batch_size=4, seed=3, state=state)
    episodes, scorer = env.base_env.episodes, env.transform.scorer
    rendered, scored = [], []
    render, score = episodes.imager.render, type(scorer).__call__
    episodes.imager.render = lambda poses, forces: rendered.append(len(poses)) or render(poses, forces)
    type(scorer).__call__ = lambda self, image, *rest: scored.append(len(image)) or score(self, image, *rest)
    try:
        td = env.reset()
        for _ in range(3):
            td = env.rand_step(td)["next"]
        rendered.clear(), scored.clear()
        reset = torch.tensor([[False], [True], [False], [False]])
        out = env._reset(td.clone().set("_reset", reset))  # the env's own output, before TorchRL's merge
    finally:
        type(scorer).__call__ = score
    assert rendered == [1] and scored == [1]
    kept = [0, 2, 3]
    for key in ("image", "observation", "proprio", "quality", "quality_gt", "probe_pose", "force"):
        assert torch.equal(out[key][kept], td[key][kept]), key
    assert not torch.equal(out["probe_pose"][1], td["probe_pose"][1])
    # the placed cell's values are what a whole batch's observation would give (the network's to rounding)
    whole = env.transform.scorer(out["image"], out["force"], out["proprio"])
    torch.testing.assert_close(out["observation"], whole.observation, rtol=1e-5, atol=1e-5)
    assert torch.equal(out["quality"], whole.quality)
    measured = episodes.scanner.measure()
    image = render(measured.probe_pose[1:2, [0, 1, 3, 4, 5]], measured.force[1:2])[0]
    assert torch.equal(out["image"][1, 0], torch.as_tensor(image))


def test_bad_state_or_reward_source_is_rejected():
    with pytest.raises(ValueError, match="state must be one of"):
        make_env("p0", state="pixels")
    with pytest.raises(ValueError, match="reward_source must be one of"):
        make_env("p0", reward_source="coach")
    with pytest.raises(ValueError, match="image_size must be 128"):
        make_env("p0", image_size=64)


def _run(*args, check=True):
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=600, check=check)


def test_dataset_cli_writes_a_safe_file(tmp_path):
    out = tmp_path / "d.pt"
    _run("-m", "rus_coach.quality.dataset", "--phantom", "p1", "--n", "10", "--out", str(out))
    data = torch.load(out, weights_only=True)
    assert data["images"].shape == (10, 1, 128, 128) and data["meta"]["phantom"] == "p1"
    bad = _run("-m", "rus_coach.quality.dataset", "--n", "3", "--out", str(out), check=False)
    assert bad.returncode != 0 and "--n must be >= 5" in bad.stderr


def test_training_smoke_run_writes_checkpoint_and_metrics(tmp_path):
    run = tmp_path / "run"
    _run(
        "-m",
        "rus_coach.quality.train",
        "n_images=60",
        "epochs=1",
        "n_test_images=10",
        "batch_size=16",
        f"out_dir={run}",
        f"hydra.run.dir={run}",
    )
    metrics = (run / "metrics.json").read_text()
    assert '"p0"' in metrics and '"p1"' in metrics and "confusion" in metrics
    from rus_coach.quality.pretrained import load_quality_net

    net = load_quality_net(run / "quality_net.pt")
    assert net.features(torch.zeros(1, 1, 128, 128, dtype=torch.uint8)).shape == (1, 256)


@pytest.mark.parametrize(
    "override, message",
    [
        ("epochs=0", "epochs"),
        ("batch_size=-4", "batch_size"),
        ("phantom=p7", "phantom"),
        ("model.preset=vgg", "preset"),
    ],
)
def test_training_rejects_bad_config_before_any_work(tmp_path, override, message):
    run = tmp_path / "run"
    result = _run("-m", "rus_coach.quality.train", override, f"out_dir={run}", f"hydra.run.dir={run}", check=False)
    assert result.returncode != 0
    assert message in result.stderr and "invalid quality-training config" in result.stderr
    assert not (run / "quality_net.pt").exists() and not (run / "metrics.csv").exists()


def test_inference_copy_matches_the_network(small_p0):
    net = load_pretrained()
    fast = net.for_inference()
    images = small_p0["images"][:64]
    with torch.inference_mode():
        assert torch.allclose(net.features(images), fast.features(images), atol=1e-4)
        assert torch.equal(net(images).argmax(-1), fast(images).argmax(-1))
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in net.modules())
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fast.modules())
    assert not any(isinstance(m, torch.nn.MaxPool2d) for m in fast.modules())
    assert not any(isinstance(m, torch.nn.Conv2d) and m.kernel_size == (1, 1) for m in fast.modules())
    assert any(isinstance(m, CovarianceRowConv) for m in fast.modules())


def test_matrix_product_convolutions_give_the_convolutions_values_and_layout():
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(48, 16, 1)
    x = torch.randn(8, 48, 8, 8).contiguous(memory_format=torch.channels_last)
    with torch.inference_mode():
        out = PointwiseConv2d(conv)(x)
        assert torch.allclose(out, conv(x), atol=1e-6) and out.is_contiguous(memory_format=torch.channels_last)
        no_bias = torch.nn.Conv2d(48, 4, 1, bias=False)
        assert torch.allclose(PointwiseConv2d(no_bias)(x), no_bias(x), atol=1e-6)
        attention = SecondOrderAttention(48)
        cov = torch.randn(8, 16, 16, 1)
        assert torch.allclose(CovarianceRowConv(attention.row_conv)(cov), attention.row_conv(cov), atol=1e-5)
        with pytest.raises(ValueError, match=r"expects \[B, 16, 16, 1\]"):
            CovarianceRowConv(attention.row_conv)(torch.randn(8, 16, 15, 1))
    for conv in (torch.nn.Conv2d(4, 4, 3), torch.nn.Conv2d(4, 4, 1, stride=2), torch.nn.Conv2d(4, 4, 1, groups=2)):
        with pytest.raises(ValueError, match="1 x 1 convolutions of stride 1"):
            PointwiseConv2d(conv)
    with pytest.raises(ValueError, match="one channel per group"):
        CovarianceRowConv(torch.nn.Conv2d(16, 64, (16, 1), groups=8))


@pytest.mark.parametrize("shape", [(8, 8, 64, 64), (3, 5, 9, 7)])
def test_pair_max_pool_gives_the_max_pools_values_and_layout(shape):
    x = torch.randn(shape).contiguous(memory_format=torch.channels_last)
    pooled = PairMaxPool2d()(x)
    assert torch.equal(pooled, torch.nn.MaxPool2d(2)(x))
    assert pooled.is_contiguous(memory_format=torch.channels_last)
    assert PairMaxPool2d.replaces(torch.nn.MaxPool2d(2)) and PairMaxPool2d.replaces(torch.nn.MaxPool2d(2, 2, 0))
    assert not any(
        PairMaxPool2d.replaces(m)
        for m in (
            torch.nn.MaxPool2d(3, 2, 1),
            torch.nn.MaxPool2d(2, 1),
            torch.nn.MaxPool2d(2, ceil_mode=True),
            torch.nn.AvgPool2d(2),
        )
    )


def test_view_head_regresses_six_offsets_and_can_be_left_out():
    net = QualityNet().eval()
    images = torch.randint(0, 256, (3, 1, 128, 128), dtype=torch.uint8)
    logits, view = net.heads(net.features(images))
    assert logits.shape == (3, 5) and view.shape == (3, 6)
    assert torch.equal(logits, net(images))
    bare = QualityNet(QualityNetConfig(spatial_channels=0, view_outputs=0)).eval()
    assert bare.heads(bare.features(images))[1] is None
    with pytest.raises(ValueError, match="view_outputs"):
        QualityNetConfig(view_outputs=-1)
    with pytest.raises(ValueError, match="multiple of 16"):
        QualityNetConfig(image_size=120)
    assert QualityNetConfig(image_size=120, spatial_channels=0).image_size == 120


def test_spatial_branch_makes_the_features_depend_on_where_things_are():
    """Covariance pooling alone is blind to a structure's position; the spatial branch is not."""
    image = torch.zeros(1, 1, 128, 128)
    image[..., 40:56, 20:36] = 1.0
    moved = torch.roll(image, shifts=(0, 64), dims=(2, 3))
    change = {}
    for channels in (0, 8):
        torch.manual_seed(0)
        net = QualityNet(QualityNetConfig(spatial_channels=channels)).eval()
        with torch.no_grad():
            before, after = net.features(image), net.features(moved)
        change[channels] = float((before - after).norm() / before.norm())
    assert change[0] < 1e-3 < change[8]
    assert change[8] > 100 * change[0]


def test_old_checkpoints_without_view_head_still_load(tmp_path):
    from dataclasses import asdict

    from rus_coach.quality.pretrained import load_quality_net

    old = QualityNet(QualityNetConfig(spatial_channels=0, view_outputs=0))
    config = {k: v for k, v in asdict(old.config).items() if k not in ("spatial_channels", "view_outputs")}
    torch.save({"state_dict": old.state_dict(), "config": config}, tmp_path / "old.pt")
    net = load_quality_net(tmp_path / "old.pt")
    assert net.config.view_outputs == 0 and net.features(torch.zeros(1, 1, 128, 128)).shape == (1, 256)


def test_view_offsets_are_zero_at_the_optimum_and_signed():
    from rus_coach.sim import get_phantom
    from rus_coach.quality.dataset import view_offsets

    opt = get_phantom("p1").optimal_pose
    poses = np.stack([opt, opt + np.array([0.01, -0.006, 0.0, 0.04, 0.0, -2.5])])
    offsets = view_offsets("p1", poses[:, :5], poses[:, 5])
    assert np.allclose(offsets[0], 0.0)
    assert np.allclose(offsets[1], [0.2, -0.2, 0.0, 0.2, 0.0, -0.2])


def test_shipped_network_says_which_way_the_probe_is_off(small_p0):
    """The view head of the shipped network gets the sign of large offsets right (what the RL state needs)."""
    from rus_coach.quality.dataset import view_offsets

    net = load_pretrained()
    truth = view_offsets("p0", small_p0["poses"].double().numpy(), small_p0["forces"].double().numpy())
    with torch.no_grad():
        view = net.heads(net.features(small_p0["images"]))[1].numpy()
    for axis in range(6):
        large = np.abs(truth[:, axis]) > 0.2
        assert np.mean(np.sign(view[large, axis]) == np.sign(truth[large, axis])) > 0.85, axis
