"""Hybrid force-position control on both phantoms (simulated time, not wall time)."""

import numpy as np
import pytest

from rus_coach.sim import PHANTOMS, get_phantom
from rus_coach.sim.controller import ControllerConfig, HybridForcePositionController
from rus_coach.sim.geometry import probe_rotation
from rus_coach.sim.scanner import BatchedScanner


@pytest.fixture(params=sorted(PHANTOMS))
def cell(request):
    scanner = BatchedScanner(get_phantom(request.param), batch_size=1)
    return scanner


def _settle_at(scanner, pose, force, time=1.0):
    scanner.place([0], np.array([list(pose) + [force]]))
    scanner.controller.run(time)


def _ticks(ctrl, n):
    """Measured force and violation flag of cell 0 over ``n`` ticks."""
    return [(float(f[0]), bool(v[0])) for f, v in (ctrl.tick() for _ in range(n))]


@pytest.mark.parametrize("target", [5.0, 12.0, 20.0, 30.0])
def test_force_tracks_target_within_half_a_second(cell, target):
    ctrl = cell.controller
    for start in (17.5, 5.0 if target > 5 else 30.0):
        _settle_at(cell, [0.01, -0.005, 0.05, -0.05, 0.1], start, time=0.5)
        ctrl.set_target([[0.01, -0.005, 0.05, -0.05, 0.1]], [target])
        ctrl.run(0.5)
        forces = [f for f, _ in _ticks(ctrl, 10)]
        assert np.max(np.abs(np.array(forces) - target)) <= 0.5, (start, target, forces)


def test_pose_tracks_target(cell):
    rng = np.random.default_rng(0)
    ctrl = cell.controller
    _settle_at(cell, [0, 0, 0, 0, 0], 15.0)
    for _ in range(5):
        pose = rng.uniform([-0.05, -0.03, -0.2, -0.2, -0.5], [0.05, 0.03, 0.2, 0.2, 0.5])
        ctrl.set_target([pose], [rng.uniform(5, 30)])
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
    ctrl = cell.controller
    ctrl.reset()
    ctrl.set_target([[0, 0, 0, 0, 0]], [target])
    assert not phys.in_contact() and abs(phys.contact_force()) < 0.1
    forces = np.array([f for f, _ in _ticks(ctrl, 200)])
    assert forces.max() <= 1.2 * target
    assert abs(forces[-1] - target) <= 0.5


def test_no_target_pushes_through_the_force_ceiling(cell):
    ctrl = cell.controller
    _settle_at(cell, [0, 0, 0, 0, 0], 20.0)
    ctrl.set_target([[0, 0, 0, 0, 0]], [80.0])  # an unsafe command the task would never send
    results = _ticks(ctrl, 200)
    forces = np.array([f for f, _ in results])
    assert forces.max() <= 1.1 * ctrl.config.force_ceiling
    assert forces[-1] > 0.8 * ctrl.config.force_ceiling


def test_controller_retracts_after_an_overload_and_reports_it(cell):
    """A disturbance (the probe placed 15 mm into the phantom) overloads; the controller backs off."""
    phys, ctrl = cell.cells[0], cell.controller
    pressed = np.array([0.0, 0.0, cell.phantom.surface_z - 0.015])
    q = phys.solve_ik(pressed, probe_rotation(0, 0, 0), cell.home)
    phys.place(q, np.zeros(len(cell.phantom.layers)))
    ctrl.reset()
    ctrl.set_target([[0, 0, 0, 0, 0]], [20.0])
    results = _ticks(ctrl, 50)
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
        HybridForcePositionController([phys], np.zeros(7), ControllerConfig(control_hz=300.0))
    with pytest.raises(ValueError, match="at least one cell"):
        HybridForcePositionController([], np.zeros(7))


def _random_targets(rng, n):
    return rng.uniform([-0.04, -0.02, -0.15, -0.15, -0.4, 8.0], [0.04, 0.02, 0.15, 0.15, 0.4, 25.0], (n, 6))


def test_cells_driven_together_move_exactly_as_when_driven_alone():
    rng = np.random.default_rng(3)
    start, moves = _random_targets(rng, 3), _random_targets(rng, 3)
    together = BatchedScanner(get_phantom("p1"), batch_size=3)
    together.place([0, 1, 2], start)
    together.step(moves, 0.3)
    for row in range(3):
        alone = BatchedScanner(get_phantom("p1"), batch_size=1)
        alone.place([0], start[row : row + 1])
        alone.step(moves[row : row + 1], 0.3)
        assert np.array_equal(alone.cells[0].get_state(), together.cells[row].get_state())
        # the batch's measured pose is each cell's own, to the bit
        measured = together.measure().probe_pose[row]
        alone.cells[0].forward()
        assert np.array_equal(measured, alone.cells[0].probe_pose())
        assert alone.controller.state(0).keys() == together.controller.state(row).keys()
        for key, value in alone.controller.state(0).items():
            assert np.array_equal(value, together.controller.state(row)[key]), key


def test_placing_some_cells_leaves_the_others_standing_still():
    scanner = BatchedScanner(get_phantom("p0"), batch_size=3)
    rng = np.random.default_rng(4)
    scanner.place([0, 1, 2], _random_targets(rng, 3))
    before = [scanner.get_state(row) for row in range(3)]
    scanner.place([1], _random_targets(rng, 1))
    for row in (0, 2):
        after = scanner.get_state(row)
        assert np.array_equal(after["physics"], before[row]["physics"])
        for key, value in after["controller"].items():
            assert np.array_equal(value, before[row]["controller"][key]), key
    assert not np.array_equal(scanner.get_state(1)["physics"], before[1]["physics"])


@pytest.mark.parametrize("force", [0.2, 2.0, 12.0, 30.0, 38.0])  # out of contact, admittance (capped at 2 N),
# the barrier band, over the ceiling
def test_one_tick_sends_the_damped_least_squares_joint_targets(force):
    """The compiled law against its equations written out, in each branch of the normal speed:
    dq = J^+ twist + (I - J^+ J) posture, J^+ = J^T (J J^T + lambda I)^-1, integrated for one period and
    kept within the anti-windup band."""
    scanner = BatchedScanner(get_phantom("p0"), batch_size=2)
    rng = np.random.default_rng(5)
    scanner.place([0, 1], _random_targets(rng, 2))
    targets = _random_targets(rng, 2)
    targets[:, 5] = [29.0, 6.0]  # far above and below the force: the speed caps matter
    ctrl, cfg = scanner.controller, scanner.controller.config
    ctrl.set_target(targets[:, :5], targets[:, 5])
    ctrl.force[:] = ctrl._measured[:] = force  # the filter then holds the force where it is

    def normal_speed(target_force):
        if force > cfg.force_ceiling:  # retract
            return cfg.approach_speed + cfg.retract_gain * (force - cfg.force_ceiling)
        if force < cfg.contact_threshold:  # approach
            return -cfg.approach_speed
        press_limit = cfg.max_normal_speed * min(max((cfg.force_ceiling - force) / cfg.ceiling_band, 0.0), 1.0)
        return min(max(-cfg.force_gain * (target_force - force), -press_limit), cfg.max_normal_speed)

    expected = []
    for row, phys in enumerate(scanner.cells):
        normal = normal_speed(targets[row, 5])
        linear = cfg.position_gain * (targets[row, :2] - phys.tip_position()[:2])
        rel = probe_rotation(*targets[row, 2:5]) @ phys.tip_rotation().T
        angle = np.arccos(np.clip((np.trace(rel) - 1) / 2, -1, 1))
        vee = np.array([rel[2, 1] - rel[1, 2], rel[0, 2] - rel[2, 0], rel[1, 0] - rel[0, 1]])
        angular = cfg.orientation_gain * vee * (angle / (2 * np.sin(angle)) if angle > 1e-9 else 0.5)
        saturate = lambda v, limit: v * min(1.0, limit / np.linalg.norm(v))  # noqa: E731
        twist = np.concatenate(
            [saturate(linear, cfg.max_linear_speed), [normal], saturate(angular, cfg.max_angular_speed)]
        )
        jac, q = phys.tip_jacobian().copy(), phys.joint_pos()
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + cfg.damping * np.eye(6))
        dq = pinv @ twist + (np.eye(7) - pinv @ jac) @ (cfg.nullspace_gain * (scanner.home - q))
        sent = np.clip(ctrl.joint_targets[row] + dq * ctrl.dt, q - cfg.max_target_lead, q + cfg.max_target_lead)
        expected.append(np.clip(sent, phys.joint_limits[:, 0], phys.joint_limits[:, 1]))
    _, violation = ctrl.tick()
    np.testing.assert_allclose(ctrl.joint_targets, np.array(expected), rtol=0, atol=1e-12)
    for row, phys in enumerate(scanner.cells):
        np.testing.assert_array_equal(phys.data.ctrl[:7], ctrl.joint_targets[row])
    if force > cfg.force_ceiling:
        assert violation.all()  # a filtered force above the ceiling is reported


def test_cells_placed_in_any_order_settle_as_when_placed_alone():
    rng = np.random.default_rng(6)
    targets = _random_targets(rng, 2)
    scanner = BatchedScanner(get_phantom("p0"), batch_size=3)
    scanner.place([2, 0], targets)
    for row, target in zip([2, 0], targets):
        alone = BatchedScanner(get_phantom("p0"), batch_size=1)
        alone.place([0], target[None])
        assert np.array_equal(alone.cells[0].get_state(), scanner.cells[row].get_state())


def test_controller_refuses_bad_rows_and_targets_before_changing_anything():
    scanner = BatchedScanner(get_phantom("p0"), batch_size=2)
    ctrl = scanner.controller
    before = [ctrl.state(row) for row in range(2)]
    physics_before = [cell.get_state() for cell in scanner.cells]
    with pytest.raises(ValueError, match="distinct cell indices in 0..1"):
        ctrl.tick([1, 1])
    with pytest.raises(ValueError, match="distinct cell indices in 0..1"):
        ctrl.run(0.1, [2])
    with pytest.raises(ValueError, match="distinct cell indices in 0..1"):
        scanner.place([0, 0], np.zeros((2, 6)))
    with pytest.raises(ValueError, match="must be finite"):
        ctrl.set_target([[0, 0, 0, 0, 0], [0, 0, np.nan, 0, 0]], [10.0, 10.0])
    for row in range(2):
        for key, value in ctrl.state(row).items():
            assert np.array_equal(value, before[row][key]), key
        assert np.array_equal(scanner.cells[row].get_state(), physics_before[row])
