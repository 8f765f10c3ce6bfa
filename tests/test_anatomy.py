"""The pelvic anatomy around the bladder: where each cue shows, and that the standard plane is no mirror plane."""

import dataclasses

import numpy as np
import pytest
from torchrl.envs.utils import check_env_specs

from rus_coach.sim import PHANTOMS, get_phantom, ground_truth_quality
from rus_coach.envs import make_env
from rus_coach.sim.imaging import (
    BLADDER_BASE,
    BLOOD,
    GAS,
    LABEL_NAMES,
    MUSCLE,
    NONE,
    PROSTATE,
    SEMINAL_VESICLE,
    SMALL_BOWEL,
    TISSUE,
    URETHRA,
    URINE,
    BModeSimulator,
)
from rus_coach.sim.phantoms import BladderLandmark, Ellipsoid, Inclusion

AXES = {"x": 0, "y": 1, "roll": 2, "pitch": 3, "yaw": 4, "fz": 5}


@pytest.fixture(scope="module")
def simulators():
    return {name: BModeSimulator(name) for name in PHANTOMS}


def _labels(sim, phantom, **offsets):
    pose = get_phantom(phantom).optimal_pose.copy()
    for axis, value in offsets.items():
        pose[AXES[axis]] += value
    return sim.render_labels(pose[None, :5], pose[5:])[0]


def _moved(p0, scale=(1.0, 1.0, 1.0), roll=0.0):
    bladder = p0.bladder
    return dataclasses.replace(
        p0,
        bladder=Ellipsoid(
            centre=(bladder.centre[0] + 0.012, bladder.centre[1] + 0.004, bladder.centre[2] - 0.003),
            radii=tuple(np.asarray(bladder.radii) * scale),
            yaw=bladder.yaw - 0.1,
            roll=bladder.roll + roll,
        ),
    )


def test_bladder_landmarks_move_turn_and_scale_with_the_bladder():
    p0 = get_phantom("p0")
    scale = np.array([1.2, 0.9, 1.1])
    moved = _moved(p0, scale, roll=0.05)
    rotation = moved.bladder.rotation @ p0.bladder.rotation.T

    def carry(point):  # the affine map that takes the old bladder onto the new one: frame, radii and all
        local = p0.bladder.rotation.T @ (np.asarray(point) - np.asarray(p0.bladder.centre))
        return np.asarray(moved.bladder.centre) + moved.bladder.rotation @ (local * scale)

    for mark in p0.bladder_landmarks:
        before, after = p0.inclusion(mark.name).shape, moved.inclusion(mark.name).shape
        if isinstance(before, Ellipsoid):
            assert np.allclose(after.centre, carry(before.centre)), mark.name
            assert np.allclose(after.rotation, rotation @ before.rotation), mark.name  # turned with the bladder
            assert np.allclose(after.radii, before.radii), mark.name  # its own size in metres
        else:
            for a, b in zip(before.ends, after.ends):
                assert np.allclose(b, carry(a)), mark.name
            assert after.radius == before.radius, mark.name
    for organ in p0.surroundings:  # body-fixed organs stay where they are
        assert moved.inclusion(organ.name) == organ
    assert np.allclose(moved.landmark.centre, carry(p0.landmark.centre))


def test_make_env_accepts_a_phantom_as_well_as_a_name():
    variant = _moved(get_phantom("p0"))
    env = make_env(variant, batch_size=2, seed=0, state="ground_truth", reward_source="ground_truth")
    check_env_specs(env)
    assert env.phantom is variant
    # the env scores the variant's anatomy: its ratings are the variant's ground truth at the measured poses
    td = env.reset()
    pose, force = td["probe_pose"].double().numpy(), td["force"][:, 0].double().numpy()
    assert td["quality_gt"][:, 0].tolist() == ground_truth_quality(variant, pose[:, [0, 1, 3, 4, 5]], force).tolist()
    # and the variant differs from the stock phantom where it matters: its own optimum rates 5, the stock one less
    assert ground_truth_quality(variant, variant.optimal_pose[:5], variant.optimal_pose[5]) == 5
    stock = get_phantom("p0").optimal_pose
    assert ground_truth_quality(variant, stock[:5], stock[5]) < 5
    paper = make_env(variant, batch_size=2, seed=0)  # the paper's env (quality network) too
    check_env_specs(paper)
    with pytest.raises(ValueError, match="Phantom or one of"):
        make_env(3.5)


def test_unknown_tissues_are_refused_with_the_valid_ones():
    with pytest.raises(ValueError, match="unknown tissue 'plastic'.*valid"):
        Inclusion("thing", get_phantom("p0").bone, "plastic")
    with pytest.raises(ValueError, match="unknown tissue"):
        BladderLandmark("thing", "plastic", (0, 0, 0), None, (0.01, 0.01, 0.01))
    with pytest.raises(KeyError, match="no inclusion 'kidney'.*valid"):
        get_phantom("p0").inclusion("kidney")


def test_inclusions_that_the_simulator_cannot_handle_are_refused_when_declared():
    from rus_coach.sim.phantoms import GAS, URINE, Bar, Box

    with pytest.raises(ValueError, match="half_size"):
        Box(centre=(0, 0, -0.01), half_size=(0.01, 0.0, 0.01))
    with pytest.raises(ValueError, match="opaque inclusion .* must be a Bar"):
        Inclusion("bubble", Ellipsoid(centre=(0, 0, -0.05), radii=(0.01, 0.01, 0.01), acoustics=GAS), "gas")
    with pytest.raises(ValueError, match="acoustics differ from those of tissue 'gas'"):
        Inclusion("loop", Bar.between((0, 0, -0.05), (0.02, 0, -0.05), 0.005, URINE), "gas")
    with pytest.raises(ValueError, match="radius > 0"):
        Inclusion("loop", Bar.between((0, 0, -0.05), (0.02, 0, -0.05), 0.0, GAS), "gas")
    p0 = get_phantom("p0")
    twice = p0.surroundings + p0.surroundings[:1]
    with pytest.raises(ValueError, match="names must be unique"):
        dataclasses.replace(p0, surroundings=twice)


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_the_standard_view_shows_base_neck_and_prostate(simulators, name):
    labels = _labels(simulators[name], name)
    for label in (URINE, BLADDER_BASE, URETHRA, PROSTATE, MUSCLE):
        assert (labels == label).sum() > 5, LABEL_NAMES[label]
    # the seminal vesicles lie beside the midline plane: seen in paramedian planes only
    assert not (labels == SEMINAL_VESICLE).any()
    for dy in (-0.01, 0.01):
        assert (_labels(simulators[name], name, y=dy) == SEMINAL_VESICLE).sum() > 5
    # the neck's structures lie on the caudal side (x falls to the left of the image), the bladder beside them
    columns = np.arange(labels.shape[1])
    urine_col = columns[(labels == URINE).any(axis=0)].mean()
    for label in (URETHRA, PROSTATE):
        assert columns[(labels == label).any(axis=0)].mean() < urine_col, LABEL_NAMES[label]
    # the base band lies under the bladder, the prostate deeper still
    rows = np.arange(labels.shape[0])
    urine_rows = rows[(labels == URINE).any(axis=1)]
    assert rows[(labels == BLADDER_BASE).any(axis=1)].mean() > urine_rows.mean()
    assert rows[(labels == PROSTATE).any(axis=1)].max() > urine_rows.max()


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_sigmoid_gas_grows_as_the_plane_slides_left_and_vanishes_to_the_right(simulators, name):
    sim = simulators[name]
    gas = {dy: int((_labels(sim, name, y=dy) == GAS).sum()) for dy in (-0.02, -0.01, 0.0, 0.02)}
    assert gas[-0.02] == gas[-0.01] == 0
    assert 0 < gas[0.0] < gas[0.02]
    left = _labels(sim, name, y=0.02)
    # and it hides what lies behind it: a dark shadow under the bright wall
    pose = get_phantom(name).optimal_pose.copy()
    pose[1] += 0.02
    image = sim.render(pose[None, :5], pose[5:])[0].astype(float)
    below = np.zeros_like(left, bool)
    for c in np.flatnonzero((left == GAS).sum(axis=0) > 3):
        below[np.flatnonzero(left[:, c] == GAS).max() + 1 :, c] = True
    shadow = below & (left == TISSUE)
    assert shadow.sum() > 10
    assert image[shadow].mean() < 0.5 * image[(left == TISSUE) & ~below].mean()


def test_the_right_rectus_border_crosses_the_near_field(simulators):
    sim = simulators["p0"]
    near = slice(0, 12)  # the first 18 mm under the face
    share = {
        dy: (_labels(sim, "p0", y=dy)[near] == MUSCLE).sum() / (_labels(sim, "p0", y=dy)[near] != NONE).sum()
        for dy in (-0.006, 0.0, 0.006)
    }
    # right of the midline the plane runs in the muscle, towards the midline it leaves it
    assert share[-0.006] > share[0.0] > share[0.006]
    assert share[-0.006] > 0.2 and share[0.006] < 0.05


@pytest.mark.parametrize("name", sorted(PHANTOMS))
@pytest.mark.parametrize("axis, offset", [("y", 0.006), ("roll", 0.06), ("yaw", 0.15)])
def test_mirror_offsets_show_different_views(simulators, name, axis, offset):
    """Moving the plane either way off the standard plane gives two different views (the issue measured 0.3 %
    of differing tissue labels before the anatomy had cues beside the bladder)."""
    sim = simulators[name]
    plus, minus = _labels(sim, name, **{axis: offset}), _labels(sim, name, **{axis: -offset})
    inside = (plus != NONE) | (minus != NONE)
    assert (plus != minus)[inside].mean() > 0.02


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_the_vesicles_are_unequal(simulators, name):
    """Paramedian planes at the same distance left and right cut the two seminal vesicles at different depths."""
    sim = simulators[name]
    depths = {}
    for side, dy in (("left", 0.01), ("right", -0.01)):
        labels = _labels(sim, name, y=dy)
        rows = np.flatnonzero((labels == SEMINAL_VESICLE).any(axis=1))
        assert len(rows), side
        depths[side] = rows.mean()
    assert abs(depths["left"] - depths["right"]) > 3  # pixels (about 5 mm)


def test_the_optimum_still_rates_5_behind_the_new_bone_and_gas_shadows():
    for name in PHANTOMS:
        phantom = get_phantom(name)
        assert ground_truth_quality(phantom, phantom.optimal_pose[:5], phantom.optimal_pose[5]) == 5


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_the_right_iliac_vessels_show_only_far_to_the_right(simulators, name):
    sim = simulators[name]
    assert not (_labels(sim, name) == BLOOD).any()
    assert not (_labels(sim, name, y=0.02) == BLOOD).any()
    assert (_labels(sim, name, y=-0.02) == BLOOD).sum() > 20


def test_the_ileal_loop_slides_along_the_near_field_with_the_plane(simulators):
    sim = simulators["p0"]
    columns = []
    for dy in (-0.004, 0.0, 0.004):
        loop = _labels(sim, "p0", y=dy) == SMALL_BOWEL
        assert loop.sum() > 5
        columns.append(np.nonzero(loop)[1].mean())
    # it runs from the caudal left to the cranial right: a plane further right meets it further cranially
    assert columns[0] > columns[1] > columns[2]
