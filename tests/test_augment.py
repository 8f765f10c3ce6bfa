import numpy as np
import pytest
import torch

from rus_coach.sim import get_phantom
from rus_coach.sim.imaging import GEL, BModeSimulator
from rus_coach.sim.phantoms import Acoustics
from rus_coach.quality.augment import AugmentConfig, ImageAugment
from rus_coach.quality.dataset import STANDOFF_ACOUSTICS, generate_dataset, view_offsets, with_standoff


@pytest.fixture(scope="module")
def p0_images():
    sim = BModeSimulator("p0")
    opt = get_phantom("p0").optimal_pose
    poses = np.repeat(opt[None], 4, axis=0)
    return sim, torch.from_numpy(sim.render(poses[:, :5], poses[:, 5])).unsqueeze(1)


def _augment(sim, config, seed=0):
    return ImageAugment(config, sim.fan_mask, 55.0, torch.Generator().manual_seed(seed))


def test_gain_changes_the_level_and_the_same_seed_gives_the_same_images(p0_images):
    sim, images = p0_images
    config = AugmentConfig(gain_db=6.0, contrast=0.1)
    a, b = _augment(sim, config, seed=3)(images), _augment(sim, config, seed=3)(images)
    assert a.dtype == torch.uint8 and a.shape == images.shape and torch.equal(a, b)
    assert not torch.equal(a, _augment(sim, config, seed=4)(images))
    fan = torch.as_tensor(sim.fan_mask)
    assert (a[..., ~fan] == 0).all()
    levels = [float(x[0][fan].float().mean()) for x in a]
    assert max(levels) - min(levels) > 2.0
    assert torch.equal(_augment(sim, AugmentConfig(gain_db=0.0, contrast=0.0))(images), images)


def test_bad_augmentation_settings_are_refused():
    with pytest.raises(ValueError, match="contrast"):
        AugmentConfig(contrast=1.0)
    with pytest.raises(ValueError, match="gain_db"):
        AugmentConfig(gain_db=-1.0)
    with pytest.raises(ValueError, match="speckle_seeds"):
        generate_dataset("p0", 10, seed=0, speckle_seeds=(-1,))
    with pytest.raises(ValueError, match="standoff_probability"):
        generate_dataset("p0", 10, seed=0, standoff_probability=1.5)


def test_a_standoff_pad_pushes_the_anatomy_down_and_keeps_the_optimal_force():
    p0 = get_phantom("p0")
    gel = Acoustics(**{name: float(np.mean(bounds)) for name, bounds in STANDOFF_ACOUSTICS.items()})
    padded = with_standoff(p0, 0.012, gel)
    assert padded.surface_z == pytest.approx(0.012) and padded.layers[1:] == p0.layers
    assert padded.optimal_pose[5] == pytest.approx(p0.optimal_pose[5])  # coupling is the top layer's
    sim, plain = BModeSimulator(padded), BModeSimulator(p0)
    opt = padded.optimal_pose
    labels = sim.render_labels(opt[None, :5], opt[5:])[0]
    rows = np.flatnonzero((labels == GEL).any(axis=1))
    assert rows.min() == 0 and rows.max() >= 5  # a band of about 12 mm under the face
    urine = lambda lab: np.flatnonzero((lab == 3).any(axis=1)).min()  # noqa: E731 (top row of the bladder)
    assert urine(labels) > urine(plain.render_labels(opt[None, :5], opt[5:])[0]) + 4


def test_padded_batches_carry_their_own_labels_and_offsets():
    from rus_coach.sim import ground_truth_quality

    data = generate_dataset("p0", 48, seed=4, batch_size=8, standoff_probability=0.5)
    padded = data["standoff_mm"] > 0
    assert 0 < int(padded.sum()) < 48 and bool((data["standoff_mm"][padded] >= 3).all())
    poses, forces = data["poses"].double().numpy(), data["forces"].double().numpy()
    bare = ~padded.numpy()
    assert np.allclose(data["offsets"][bare].numpy(), view_offsets("p0", poses[bare], forces[bare]), atol=1e-5)
    # each padded batch is labelled for its own padded phantom (labels and offsets do not depend on acoustics)
    gel = Acoustics(**{name: float(np.mean(bounds)) for name, bounds in STANDOFF_ACOUSTICS.items()})
    moved = 0
    for start in range(0, 48, 8):
        rows = slice(start, start + 8)
        if not padded[start]:
            continue
        phantom = with_standoff("p0", float(data["standoff_mm"][start]) / 1000.0, gel)
        assert np.allclose(data["offsets"][rows].numpy(), view_offsets(phantom, poses[rows], forces[rows]), atol=1e-5)
        assert np.array_equal(data["labels"][rows].numpy(), ground_truth_quality(phantom, poses[rows], forces[rows]))
        moved += int(
            not np.allclose(data["offsets"][rows].numpy(), view_offsets("p0", poses[rows], forces[rows]), atol=1e-4)
        )
    assert moved > 0  # a pad moves the optimum (the face sits higher), so the offsets are not P0's
    again = generate_dataset("p0", 48, seed=4, batch_size=8, standoff_probability=0.5)
    assert torch.equal(data["images"], again["images"]) and torch.equal(data["standoff_mm"], again["standoff_mm"])
