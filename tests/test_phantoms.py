import dataclasses

import numpy as np
import pytest

from rus_coach.sim import PHANTOMS, get_phantom
from rus_coach.sim.phantoms import Ellipsoid


def test_unknown_phantom_lists_valid_names():
    with pytest.raises(ValueError, match=r"valid phantoms: \['p0', 'p1'\]"):
        get_phantom("p7")


def test_names_are_case_insensitive():
    assert get_phantom("P1").name == "p1"
    assert set(PHANTOMS) == {"p0", "p1"}


def test_p1_is_p0_under_a_gel_layer():
    p0, p1 = get_phantom("p0"), get_phantom("p1")
    assert p1.bladder == p0.bladder and p1.bone == p0.bone
    assert p1.layers[1:] == p0.layers
    gel = p1.layers[0]
    assert 0.01 <= gel.thickness <= 0.02 and gel.stiffness != p0.layers[0].stiffness
    assert p1.surface_z == pytest.approx(gel.thickness)
    # the anatomy lies deeper below the probe, and full coupling needs more force
    depth0 = p0.tip_height(p0.optimal_pose[5]) - p0.bladder.centre[2]
    depth1 = p1.tip_height(p1.optimal_pose[5]) - p1.bladder.centre[2]
    assert depth1 > depth0 + 0.01
    assert p1.full_coupling_force > p0.full_coupling_force


def test_optimal_pose_is_derived_from_the_anatomy():
    p0 = get_phantom("p0")
    bladder = p0.bladder
    moved = dataclasses.replace(
        p0,
        bladder=Ellipsoid(
            centre=(bladder.centre[0] + 0.01, bladder.centre[1] - 0.005, bladder.centre[2]),
            radii=bladder.radii,
            yaw=bladder.yaw + 0.1,
            roll=bladder.roll,
        ),
    )
    shift = moved.optimal_pose - p0.optimal_pose
    assert shift[4] == pytest.approx(0.1)  # yaw follows the bladder
    assert shift[5] == pytest.approx(0.0)  # force depends on mechanics, not position
    assert np.hypot(shift[0], shift[1]) == pytest.approx(np.hypot(0.01, 0.005), abs=2e-3)


def test_optimal_pose_lies_inside_the_paper_limits():
    from rus_coach.sim import ACTION_LIMITS

    for name in PHANTOMS:
        pose = get_phantom(name).optimal_pose
        assert np.all(pose >= ACTION_LIMITS[:, 0]) and np.all(pose <= ACTION_LIMITS[:, 1]), name


def test_invalid_phantom_declaration_is_rejected():
    with pytest.raises(ValueError, match="anatomy_displacement"):
        dataclasses.replace(get_phantom("p0"), anatomy_displacement=1.5)
