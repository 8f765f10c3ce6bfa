"""The cells' control tick in C++: ``read_cells`` reads what each cell's accessors read, ``step_cells`` moves every cell
exactly as setting its targets and stepping each in turn."""

import mujoco
import numpy as np
import pytest
import torch

from rus_coach.envs import cell_stepping
from rus_coach.envs.cell_stepping import read_cells, read_forces, reading_layout, step_cells
from rus_coach.envs.phantoms import get_phantom
from rus_coach.envs.scanner import BatchedScanner

FIELDS = ("time", "qpos", "qvel", "qacc_warmstart", "ctrl", "sensordata", "site_xpos", "site_xmat")


def _pressed_cells(n: int = 5) -> list:
    """``n`` cells placed in contact at different targets and forces, each with its own servo targets."""
    scanner = BatchedScanner(get_phantom("p1"), n)
    rng = np.random.default_rng(4)
    targets = np.column_stack([rng.uniform(-0.02, 0.02, (n, 2)), rng.uniform(-0.2, 0.2, (n, 3)),
                               rng.uniform(0.0, 25.0, n)])
    scanner.place(np.arange(n), targets)
    for cell in scanner.cells:
        cell.set_joint_targets(cell.joint_pos() + rng.normal(0.0, 0.02, 7))
        mujoco.mj_step(cell.model, cell.data, nstep=3)  # moving: velocities and forces of their own
    return scanner.cells


def _copies(cells) -> list:
    copies = []
    for cell in cells:
        data = mujoco.MjData(cell.model)
        mujoco.mj_copyData(data, cell.model, cell.data)
        copies.append(data)
    return copies


@pytest.mark.parametrize("threads", [1, 2])
def test_cells_stepped_together_move_exactly_as_each_stepped_in_turn(cell_stepping, threads):
    cells = _pressed_cells()
    alone = _copies(cells)
    start = [cell.data.time for cell in cells]
    rng = np.random.default_rng(1)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for tick in range(4):
            ctrl = np.array([cell.joint_pos() for cell in cells]) + rng.normal(0.0, 0.01, (len(cells), 7))
            step_cells(cells, 5, ctrl if tick % 2 else None)  # with new servo targets, and keeping the last ones
            for row, (cell, data) in enumerate(zip(cells, alone)):
                if tick % 2:
                    data.ctrl[:] = ctrl[row]
                mujoco.mj_step(cell.model, data, nstep=5)
    finally:
        torch.set_num_threads(before)
    for cell, data, t0 in zip(cells, alone, start):
        assert cell.data.time == pytest.approx(t0 + 20 * cell.model.opt.timestep)
        for field in FIELDS:
            assert np.array_equal(getattr(cell.data, field), getattr(data, field)), field
    assert all(cell.contact_force() > 0 for cell in cells)  # pressing on the phantom: contacts in every step


def test_a_subset_of_cells_moves_and_the_others_stay_still(cell_stepping):
    cells = _pressed_cells(4)
    before = _copies(cells)
    step_cells([cells[1], cells[3]], 5)
    for i, (cell, data) in enumerate(zip(cells, before)):
        moved = not np.array_equal(cell.data.qpos, data.qpos) or cell.data.time != data.time
        assert moved is (i in (1, 3))


def test_where_the_stepping_cannot_be_built_the_cells_are_stepped_in_turn(monkeypatch):
    def no_compiler(*args, **kwargs):
        raise RuntimeError("Error building extension: c++: command not found")

    cells = _pressed_cells(3)
    alone = _copies(cells)
    monkeypatch.setattr(cell_stepping.EXTENSION, "_module", None)
    monkeypatch.setattr(cell_stepping.EXTENSION, "_failure", None)
    monkeypatch.setattr("torch.utils.cpp_extension.load", no_compiler)
    with pytest.warns(UserWarning, match="c\\+\\+: command not found.*one after another"):
        step_cells(cells, 5)
    step_cells(cells, 5)  # warned once
    assert not read_cells(cells, reading_layout(cells), np.zeros((3, 4)), np.zeros((3, 6, 7)), np.zeros((3, 7)),
                          np.zeros((3, 2)), np.zeros((3, 3)))  # the controller's loop reads them
    assert not read_forces(cells, reading_layout(cells), np.zeros(3))
    for cell, data in zip(cells, alone):
        mujoco.mj_step(cell.model, data, nstep=10)
        assert np.array_equal(cell.data.qpos, data.qpos) and np.array_equal(cell.data.qvel, data.qvel)


def test_the_batched_readings_are_each_cells_own_accessors(cell_stepping):
    """Jacobian, joint angles, tip (x, y) and orientation error towards each cell's own target, bit for bit, into
    the first rows of larger scratch arrays (the rest untouched)."""
    cells = _pressed_cells(4)
    rng = np.random.default_rng(2)
    target_quat = rng.normal(size=(4, 4))
    target_quat /= np.linalg.norm(target_quat, axis=1, keepdims=True)
    jac, q, tip_xy, rotvec = np.full((6, 6, 7), 7.0), np.full((6, 7), 7.0), np.full((6, 2), 7.0), np.full((6, 3), 7.0)
    assert read_cells(cells, reading_layout(cells), target_quat, jac, q, tip_xy, rotvec)
    for row, cell in enumerate(cells):
        assert np.array_equal(jac[row], cell.tip_jacobian())
        assert np.array_equal(q[row], cell.joint_pos_view())
        assert np.array_equal(tip_xy[row], cell.tip_position_view()[:2])
        assert np.array_equal(rotvec[row], cell.tip_rotation_error(target_quat[row], np.zeros(3)))
    assert (jac[4:] == 7.0).all() and (q[4:] == 7.0).all() and (tip_xy[4:] == 7.0).all() and (rotvec[4:] == 7.0).all()
    with pytest.raises(TypeError):  # an output it would have to convert is refused, not written into a copy
        read_cells(cells, reading_layout(cells), target_quat, jac.astype(np.float32), q, tip_xy, rotvec)


def test_the_batched_forces_are_each_cells_contact_force(cell_stepping):
    """The normal force of every cell at the end of a tick, bit for bit ``contact_force``, from barely touching
    (under 1 N) to pressing hard (over 20 N)."""
    cells = _pressed_cells(4)
    cells[2].set_joint_targets(cells[2].joint_pos() + np.array([0, -0.3, 0, 0.3, 0, 0, 0]))
    step_cells(cells, 50)
    forces = np.full(6, 7.0)
    assert read_forces(cells, reading_layout(cells), forces)
    assert np.array_equal(forces[:4], [cell.contact_force() for cell in cells])
    assert (forces[4:] == 7.0).all() and len(set(forces[:4].tolist())) == 4
    with pytest.raises(TypeError):
        read_forces(cells, reading_layout(cells), forces.astype(np.float32))
