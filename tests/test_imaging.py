import numpy as np
import pytest

from rus_coach.sim import ACTION_LIMITS, PHANTOMS, get_phantom, ground_truth_quality
from rus_coach.sim.imaging import BLADDER_BASE, GEL, NONE, TISSUE, URINE, BModeSimulator, ImagingConfig


@pytest.fixture(scope="module")
def simulators():
    return {name: BModeSimulator(name) for name in PHANTOMS}


def _optimum(name):
    opt = get_phantom(name).optimal_pose
    return opt[None, :5].copy(), opt[5:].copy()


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_same_pose_gives_the_identical_image(simulators, name):
    pose, force = _optimum(name)
    a = simulators[name].render(pose, force)
    b = BModeSimulator(name).render(pose, force)  # a fresh simulator with the same seed
    assert a.dtype == np.uint8 and a.shape == (1, 128, 128)
    assert np.array_equal(a, b)


def test_speckle_seed_changes_the_texture_not_the_anatomy():
    pose, force = _optimum("p0")
    a = BModeSimulator("p0").render(pose, force)[0].astype(float)
    b = BModeSimulator("p0", config=ImagingConfig(seed=1)).render(pose, force)[0].astype(float)
    labels = BModeSimulator("p0").render_labels(pose, force)[0]
    assert not np.array_equal(a, b)
    tissue = labels == TISSUE
    assert abs(a[tissue].mean() - b[tissue].mean()) < 5.0


def _speckle_correlation(sim, pose, force, shift):
    moved = pose.copy()
    moved[0, 1] += shift  # out of plane: same anatomy, a different slice of the speckle texture
    import cv2

    a, b = (_speckle(sim.render(p, force)[0]) for p in (pose, moved))
    both = (sim.render_labels(pose, force)[0] == TISSUE) & (sim.render_labels(moved, force)[0] == TISSUE)
    # away from edges, where the fan border and interfaces would dominate the high-pass part
    mask = cv2.erode(both.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    return np.corrcoef(a[mask], b[mask])[0, 1]


def _speckle(image):
    """High-pass part of an image: speckle without the anatomy's slow brightness changes."""
    import cv2

    image = image.astype(np.float32)
    return image - cv2.GaussianBlur(image, (0, 0), 3.0)


def test_a_1mm_move_decorrelates_speckle_partly_not_completely(simulators):
    sim = simulators["p0"]
    pose, force = _optimum("p0")
    small = _speckle_correlation(sim, pose, force, 0.0002)
    one_mm = _speckle_correlation(sim, pose, force, 0.001)
    far = _speckle_correlation(sim, pose, force, 0.008)
    assert small > one_mm > far
    assert 0.15 < one_mm < 0.8
    assert far < 0.15


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_lifted_probe_gives_a_black_image(simulators, name):
    pose, _ = _optimum(name)
    image = simulators[name].render(pose, np.array([0.0]))
    assert image.max() == 0


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_coupled_fraction_grows_with_force(simulators, name):
    sim = simulators[name]
    pose, _ = _optimum(name)
    forces = np.array([3.0, 6.0, 10.0, 15.0, 25.0])
    fractions = sim.coupled_fraction(np.repeat(pose, len(forces), 0), forces)
    assert np.all(np.diff(fractions) >= 0) and fractions[0] < 0.8 and fractions[-1] == 1.0
    # and the image shows it: the lit part of the near field widens with force
    images = sim.render(np.repeat(pose, len(forces), 0), forces).astype(float)
    labels = sim.render_labels(pose, forces[-1:])[0]
    band = slice(40, 60)
    lit = [(img[band][labels[band] != NONE] > 20).mean() for img in images]
    assert np.all(np.diff(lit) >= -0.02) and lit[-1] - lit[0] > 0.2


def test_tilt_uncouples_one_side(simulators):
    sim = simulators["p0"]
    pose, force = _optimum("p0")
    tilted = pose.copy()
    tilted[0, 3] = 0.2
    image = sim.render(tilted, force)[0].astype(float)
    labels = sim.render_labels(tilted, force)[0]
    rows = slice(30, 50)
    left = image[rows, :40][labels[rows, :40] != NONE].mean()
    right = image[rows, -40:][labels[rows, -40:] != NONE].mean()
    assert sim.coupled_fraction(tilted, force)[0] < 1.0
    assert abs(left - right) > 15


def test_gel_band_exists_in_p1_and_not_in_p0(simulators):
    for name, expect in (("p0", False), ("p1", True)):
        pose, force = _optimum(name)
        labels = simulators[name].render_labels(pose, force)[0]
        assert (labels == GEL).any() == expect
    pose, force = _optimum("p1")
    image = simulators["p1"].render(pose, force)[0].astype(float)
    labels = simulators["p1"].render_labels(pose, force)[0]
    gel_rows = np.flatnonzero((labels == GEL).any(axis=1))
    assert gel_rows.max() - gel_rows.min() >= 4  # a band of about 15 mm, not a line
    # the gel scatters less than the tissue below it, and its lower interface is a bright line
    centre = image.shape[1] // 2
    cols = slice(centre - 3, centre + 4)
    column = labels[:, centre]
    interface = np.flatnonzero((column[:-1] == GEL) & (column[1:] == TISSUE))[0]
    gel = image[interface - 6 : interface - 1, cols].mean()
    line = image[interface - 1 : interface + 3, cols].max(axis=0).mean()
    tissue_below = image[interface + 5 : interface + 12, cols].mean()
    assert gel < tissue_below < line


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_bladder_is_dark_and_enhances_what_lies_behind_it(name):
    # the bladder alone (no organs behind it), so that the tissue behind it can be compared with tissue beside it
    import dataclasses

    sim = BModeSimulator(dataclasses.replace(get_phantom(name), surroundings=(), bladder_landmarks=()))
    pose, force = _optimum(name)
    image = sim.render(pose, force)[0].astype(float)
    labels = sim.render_labels(pose, force)[0]
    urine = labels == URINE
    assert image[urine].mean() < 0.3 * image[labels == TISSUE].mean()
    # posterior enhancement: tissue below the bladder vs tissue at the same depth beside it
    cols = np.flatnonzero(urine.any(axis=0))
    bottom = max(np.flatnonzero(urine[:, c]).max() for c in cols)
    rows = slice(bottom + 4, bottom + 12)
    inner = cols[len(cols) // 4 : 3 * len(cols) // 4]
    below = labels[rows][:, inner] == TISSUE
    behind = image[rows][:, inner][below].mean()
    side_cols = np.r_[max(cols.min() - 25, 0) : max(cols.min() - 8, 1), cols.max() + 8 : cols.max() + 25]
    side_labels = labels[rows][:, side_cols]
    beside = image[rows][:, side_cols][side_labels == TISSUE].mean()
    assert behind > beside + 10


def test_standard_plane_shows_the_whole_bladder_base(simulators):
    sim = simulators["p0"]
    pose, force = _optimum("p0")
    aligned = (sim.render_labels(pose, force)[0] == BLADDER_BASE).sum()
    turned = pose.copy()
    turned[0, 4] += 0.35
    oblique = (sim.render_labels(turned, force)[0] == BLADDER_BASE).sum()
    assert aligned > 2 * oblique > 0


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_images_agree_with_ground_truth_quality(simulators, name):
    """q = 5: whole bladder section in the fan and centred; low q: clipped, off-plane or absent."""
    sim = simulators[name]
    phantom = get_phantom(name)
    pose, force = _optimum(name)
    labels = sim.render_labels(pose, force)[0]
    urine = labels == URINE
    cols = np.flatnonzero(urine.any(axis=0))
    assert ground_truth_quality(phantom, pose, force)[0] == 5
    assert not (urine[:, 0].any() or urine[:, -1].any())  # not clipped by the fan sides
    assert abs(cols.mean() - labels.shape[1] / 2) < 8  # centred
    off_plane = pose.copy()
    off_plane[0, 1] += 0.025
    assert ground_truth_quality(phantom, off_plane, force)[0] == 1
    assert (sim.render_labels(off_plane, force)[0] == URINE).sum() < 0.05 * urine.sum()
    clipped = pose.copy()
    clipped[0, 0] = -0.05
    q_clipped = ground_truth_quality(phantom, clipped, force)[0]
    urine_clipped = (sim.render_labels(clipped, force)[0] == URINE).sum()
    assert q_clipped <= 3 and urine_clipped < 0.8 * urine.sum()


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_no_nan_or_overflow_anywhere_in_the_workspace(simulators, name):
    sim = simulators[name]
    rng = np.random.default_rng(0)
    poses = rng.uniform(ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1], size=(64, 6))
    corners = np.array(np.meshgrid(*[[0, 1]] * 6)).reshape(6, -1).T
    poses = np.vstack([poses, ACTION_LIMITS[np.arange(6), corners]])
    envelope = sim.envelope(poses[:, :5], poses[:, 5])
    assert np.isfinite(envelope).all() and envelope.max() < 1e6
    images = sim.render(poses[:, :5], poses[:, 5])
    assert images.dtype == np.uint8 and images.reshape(len(poses), -1).max(1).min() > 0


def test_image_size_and_probe_are_configurable():
    from rus_coach.sim.probe import ProbeSpec

    sim = BModeSimulator("p0", image_size=64, probe=ProbeSpec(fov_deg=80.0, depth=0.10))
    pose, force = _optimum("p0")
    assert sim.render(pose, force).shape == (1, 64, 64)
    with pytest.raises(ValueError, match="image_size"):
        ImagingConfig(image_size=8)
    with pytest.raises(ValueError, match="fov_deg"):
        ProbeSpec(fov_deg=200.0)
