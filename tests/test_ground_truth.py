import numpy as np
import pytest

from rus_coach.sim import ACTION_LIMITS, PHANTOMS, get_phantom, ground_truth_quality, ground_truth_score

AXES = ["x", "y", "roll", "pitch", "yaw", "fz"]


@pytest.fixture(params=sorted(PHANTOMS))
def phantom(request):
    return get_phantom(request.param)


def test_quality_is_5_at_the_optimal_pose(phantom):
    opt = phantom.optimal_pose
    assert ground_truth_quality(phantom, opt[:5], opt[5]) == 5
    assert ground_truth_score(phantom, opt[None, :5], opt[5:]).score[0] == pytest.approx(1.0)


def test_quality_is_0_when_lifted_off(phantom):
    opt = phantom.optimal_pose
    assert ground_truth_quality(phantom, opt[:5], 0.0) == 0
    assert ground_truth_quality(phantom, opt[:5], phantom.min_contact_force * 0.9) == 0


@pytest.mark.parametrize("axis", range(6), ids=AXES)
def test_quality_decreases_monotonically_away_from_the_optimum(phantom, axis):
    opt = phantom.optimal_pose
    low, high = ACTION_LIMITS[axis]
    for end in (low, high):
        values = np.linspace(opt[axis], end, 200)
        poses = np.tile(opt, (len(values), 1))
        poses[:, axis] = values
        q = ground_truth_quality(phantom, poses[:, :5], poses[:, 5])
        assert q[0] == 5
        assert np.all(np.diff(q) <= 0), f"{AXES[axis]} towards {end}: {q}"
        assert q[-1] < 5, f"{AXES[axis]}: the q=5 region must not reach the workspace edge"


def test_q5_region_is_narrow_but_wider_than_tracking_error(phantom):
    opt = phantom.optimal_pose
    # every corner of the controller's tolerance box (2 mm, 0.02 rad, 0.5 N) still reads 5
    tol = np.array([0.002, 0.002, 0.02, 0.02, 0.02, 0.5])
    corners = np.array(np.meshgrid(*[[-1, 1]] * 6)).reshape(6, -1).T
    poses = opt + corners * tol
    assert np.all(ground_truth_quality(phantom, poses[:, :5], poses[:, 5]) == 5)
    # a narrow domain of the action space
    rng = np.random.default_rng(0)
    samples = rng.uniform(ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1], size=(20000, 6))
    q = ground_truth_quality(phantom, samples[:, :5], samples[:, 5])
    assert np.mean(q == 5) < 0.005
    assert set(np.unique(q)) >= {1, 2, 3}


def test_batched_matches_single_calls(phantom):
    rng = np.random.default_rng(1)
    poses = rng.uniform(ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1], size=(16, 6))
    batched = ground_truth_quality(phantom, poses[:, :5], poses[:, 5])
    singles = [ground_truth_quality(phantom, p[:5], p[5]) for p in poses]
    assert isinstance(singles[0], int)
    assert batched.tolist() == singles


def test_p1_needs_more_force_than_p0_at_the_same_pose():
    p0, p1 = get_phantom("p0"), get_phantom("p1")
    pose = p0.optimal_pose[:5]
    force = p0.optimal_pose[5]
    assert ground_truth_quality(p0, pose, force) == 5
    assert ground_truth_quality(p1, pose, force) < 5


def test_score_kernel_matches_the_vectorised_formulas(phantom):
    """The per-pose kernel gives the batch formulas' factors to float rounding and the same ratings, over the
    whole action space and near the optimum (planes that miss the bladder, shadowed and clipped sections)."""
    from reference_ground_truth import reference_score

    from rus_coach.sim.ground_truth import quality_from_score

    rng = np.random.default_rng(7)
    wide = rng.uniform(ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1], size=(3000, 6))
    near = phantom.optimal_pose + rng.normal(size=(3000, 6)) * [0.01, 0.01, 0.1, 0.1, 0.2, 4.0]
    poses = np.concatenate([wide, near])
    kernel, reference = (
        ground_truth_score(phantom, poses[:, :5], poses[:, 5]),
        reference_score(phantom, poses[:, :5], poses[:, 5]),
    )
    for name in reference._fields:
        np.testing.assert_allclose(getattr(kernel, name), getattr(reference, name), rtol=0, atol=1e-12, err_msg=name)
    assert np.any(kernel.section == 0) and np.any((kernel.visible > 0) & (kernel.visible < 1))
    np.testing.assert_array_equal(
        ground_truth_quality(phantom, poses[:, :5], poses[:, 5]),
        quality_from_score(reference.score, reference.in_contact),
    )
