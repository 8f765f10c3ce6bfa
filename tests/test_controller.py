"""Hybrid force-position control on both phantoms (simulated time, not wall time)."""

import numpy as np
import pytest

from rus_coach.envs import PHANTOMS, get_phantom
from rus_coach.envs.controller import ControllerConfig, HybridForcePositionController
from rus_coach.envs.geometry import probe_rotation
from rus_coach.envs.scanner import BatchedScanner


@pytest.fixture(params=sorted(PHANTOMS))
def cell(request):
    scanner = BatchedScanner(get_phantom(request.param), batch_size=1)
    return scanner


def _settle_at(scanner, pose, force, time=1.0):
    scanner.place([0], np.array([list(pose) + [force]]))
    scanner.controllers[0].run(time)


@pytest.mark.parametrize("target", [5.0, 12.0, 20.0, 30.0])
def test_force_tracks_target_within_half_a_second(cell, target):
    ctrl = cell.controllers[0]
    for start in (17.5, 5.0 if target > 5 else 30.0):
        _settle_at(cell, [0.01, -0.005, 0.05, -0.05, 0.1], start, time=0.5)
        ctrl.set_target([0.01, -0.005, 0.05, -0.05, 0.1], target)
        ctrl.run(0.5)
        forces = [ctrl.tick()[0] for _ in range(10)]
        assert np.max(np.abs(np.array(forces) - target)) <= 0.5, (start, target, forces)


def test_pose_tracks_target(cell):
    rng = np.random.default_rng(0)
    ctrl = cell.controllers[0]
    _settle_at(cell, [0, 0, 0, 0, 0], 15.0)
    for _ in range(5):
        pose = rng.uniform([-0.05, -0.03, -0.2, -0.2, -0.5], [0.05, 0.03, 0.2, 0.2, 0.5])
        ctrl.set_target(pose, rng.uniform(5, 30))
        ctrl.run(2.0)
        cell.cells[0].forward()
        measured = cell.cells[0].probe_pose()
        assert np.max(np.abs(measured[:2] - pose[:2])) <= 0.002
        assert np.max(np.abs(measured[3:] - pose[2:])) <= 0.02


@pytest.mark.parametrize("target", [5.0, 15.0, 30.0])
def test_no_force_overshoot_at_first_contact(cell, target):
    phys = cell.cells[0]
    above = np.array([0.0, 0.0, cell.phantom.surface_z + 0.005])
    q = phys.solve_ik(above, probe_rotation(0, 0, 0), cell.home)
    phys.place(q, np.zeros(len(cell.phantom.layers)))
    ctrl = cell.controllers[0]
    ctrl.reset()
    ctrl.set_target([0, 0, 0, 0, 0], target)
    assert not phys.in_contact() and abs(phys.contact_force()) < 0.1
    forces = np.array([ctrl.tick()[0] for _ in range(200)])
    assert forces.max() <= 1.2 * target
    assert abs(forces[-1] - target) <= 0.5


def test_no_target_pushes_through_the_force_ceiling(cell):
    ctrl = cell.controllers[0]
    _settle_at(cell, [0, 0, 0, 0, 0], 20.0)
    ctrl.set_target([0, 0, 0, 0, 0], 80.0)  # an unsafe command the task would never send
    results = [ctrl.tick() for _ in range(200)]
    forces = np.array([f for f, _ in results])
    assert forces.max() <= 1.1 * ctrl.config.force_ceiling
    assert forces[-1] > 0.8 * ctrl.config.force_ceiling


def test_controller_retracts_after_an_overload_and_reports_it(cell):
    """A disturbance (the probe placed 15 mm into the phantom) overloads; the controller backs off."""
    phys, ctrl = cell.cells[0], cell.controllers[0]
    pressed = np.array([0.0, 0.0, cell.phantom.surface_z - 0.015])
    q = phys.solve_ik(pressed, probe_rotation(0, 0, 0), cell.home)
    phys.place(q, np.zeros(len(cell.phantom.layers)))
    ctrl.reset()
    ctrl.set_target([0, 0, 0, 0, 0], 20.0)
    results = [ctrl.tick() for _ in range(50)]
    assert results[0][1], "the overload must be reported"
    assert max(f for f, _ in results[20:]) <= ctrl.config.force_ceiling
    assert not any(v for _, v in results[30:])


def test_contact_force_is_zero_when_lifted(cell):
    phys = cell.cells[0]
    q = phys.solve_ik(np.array([0, 0, cell.phantom.surface_z + 0.03]), probe_rotation(0, 0, 0), cell.home)
    phys.place(q, np.zeros(len(cell.phantom.layers)))
    phys.step(50)
    assert abs(phys.contact_force()) < 0.05
    assert not phys.in_contact()


def test_layer_springs_give_the_declared_compliance(cell):
    _settle_at(cell, [0, 0, 0, 0, 0], 20.0, time=1.0)
    phys = cell.cells[0]
    phys.forward()
    force = phys.contact_force()
    expected = cell.phantom.tip_height(force)
    assert phys.tip_position()[2] == pytest.approx(expected, abs=5e-4)


def test_invalid_controller_config_is_rejected():
    with pytest.raises(ValueError, match="force_gain"):
        ControllerConfig(force_gain=-1.0)
    phys = BatchedScanner(get_phantom("p0"), 1).cells[0]
    with pytest.raises(ValueError, match="control_hz"):
        HybridForcePositionController(phys, np.zeros(7), ControllerConfig(control_hz=300.0))
