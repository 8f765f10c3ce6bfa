"""The scanning cells' control tick outside Python (``cell_stepping.cpp``).

A tick reads each cell's tip Jacobian, joint angles, tip position and orientation
error, runs the control law once for the batch (numba), sets each cell's servo
targets and advances it by a few physics steps (5 at 500 Hz physics and a 100 Hz
controller). Done cell by cell from Python, the readings are a few dozen MuJoCo and
NumPy calls per tick, and the physics steps run one after another on one core.
:func:`read_cells` makes the readings in one C++ call with the same MuJoCo functions
and copies, and :func:`read_forces` the forces measured at the end of the tick in
another; :func:`step_cells` sets the targets and steps the cells in a third,
split over torch's intra-op threads (``torch.get_num_threads()``: the run's choice,
``rus_coach.threads``) with the GIL released. Each cell is its own MuJoCo model and
data, so the states are bit-identical to the loop's at any thread count
(``tests/test_cell_stepping.py``). Where the extension cannot be built
(``rus_coach.native_build``: a warning, once), the cells are read and stepped by
the Python loop.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from rus_coach.native_build import NativeExtension, NativeUnavailable

SOURCE = Path(__file__).with_name("cell_stepping.cpp")


def _mujoco_library() -> dict:
    """Build options: MuJoCo's headers and library from the installed ``mujoco`` package (Linux), and OpenMP's pragmas
    (the team is torch's, whose library the extension's torch libraries bring; none is linked here)."""
    folder = Path(mujoco.__file__).resolve().parent
    libraries = sorted(folder.glob("libmujoco.so*"))  # Linux; elsewhere the build is not tried, the loop runs
    if not libraries or not (folder / "include" / "mujoco" / "mujoco.h").is_file():
        raise FileNotFoundError(f"no MuJoCo library and headers in {folder}")
    return {"extra_include_paths": [str(folder / "include")], "extra_cflags": ["-O2", "-fopenmp", "-ffp-contract=off"],
            "extra_ldflags": [f"-L{folder}", f"-l:{libraries[0].name}", f"-Wl,-rpath,{folder}"]}


EXTENSION = NativeExtension("rus_coach_cell_stepping", SOURCE, "the cells' control tick",
                            "the cells are read and stepped one after another from Python (the same states, slower)",
                            load_options=_mujoco_library)


def _module():
    try:
        return EXTENSION.module()
    except NativeUnavailable:
        return None


def _addresses(cells) -> tuple[list[int], list[int]]:
    # the MjModel and MjData objects stay referenced by the cells for the whole call
    return [cell.model._address for cell in cells], [cell.data._address for cell in cells]


class ReadingLayout(NamedTuple):
    """Where in every cell's model the tick's readings are: what :func:`read_cells` and :func:`read_forces` read by."""

    tip_site: int
    qpos_adr: int
    """First arm joint in qpos (the 7 are contiguous)."""
    dof_adr: int
    """First arm dof in qvel (the 7 are contiguous)."""
    ft_site: int
    force_adr: int
    """The wrist force sensor's first value in sensordata."""
    tool_weight_z: float
    """The probe's weight along z (N): what the wrist carries at rest."""


def reading_layout(cells) -> ReadingLayout | None:
    """The :class:`ReadingLayout` that every one of ``cells`` shares (a controller takes it once for its cells, which
    keep their models); None where the cells differ or an arm joint range is not contiguous."""
    first = cells[0]
    if not (isinstance(first._arm_qpos, slice) and isinstance(first._arm_dof, slice)):
        return None
    layout = ReadingLayout(int(first._tip), first._arm_qpos.start, first._arm_dof.start, int(first._ft),
                           int(first._force_adr), float(first._tool_weight[2]))
    if any(cell._arm_qpos != first._arm_qpos or cell._arm_dof != first._arm_dof or cell._tip != first._tip
           or cell._ft != first._ft or cell._force_adr != first._force_adr
           or float(cell._tool_weight[2]) != layout.tool_weight_z for cell in cells):
        return None
    return layout


def read_cells(cells, layout: ReadingLayout | None, target_quat: np.ndarray, jac: np.ndarray, q: np.ndarray,
               tip_xy: np.ndarray, rotvec: np.ndarray) -> bool:
    """Rows [:k] of ``jac`` [n, 6, 7], ``q`` [n, 7], ``tip_xy`` [n, 2] and ``rotvec`` [n, 3] (C-contiguous float64,
    n >= k) from the k ``cells`` with their :func:`reading_layout`, as ``tip_jacobian``, ``joint_pos_view``,
    ``tip_position_view[:2]`` and ``tip_rotation_error(target_quat[i])`` give them, bit for bit; False (nothing written) where
    the extension is not available or ``layout`` is None, for the caller's loop."""
    module = _module()
    if module is None or layout is None:
        return False
    models, datas = _addresses(cells)
    module.read_cells(models, datas, layout.tip_site, layout.qpos_adr, layout.dof_adr,
                      np.ascontiguousarray(target_quat, dtype=float), jac, q, tip_xy, rotvec)
    return True


def read_forces(cells, layout: ReadingLayout | None, forces: np.ndarray) -> bool:
    """``forces[i]`` (C-contiguous float64 [k]) = ``cells[i].contact_force()``, bit for bit, in one call; False
    (nothing written) where the extension is not available or ``layout`` is None, for the caller's loop."""
    module = _module()
    if module is None or layout is None:
        return False
    models, datas = _addresses(cells)
    module.read_forces(models, datas, layout.ft_site, layout.force_adr, layout.tool_weight_z, forces)
    return True


def step_cells(cells, nstep: int, ctrl: np.ndarray | None = None) -> None:
    """Set each of ``cells``' (``ScannerPhysics``, distinct) servo targets to row i of ``ctrl`` [k, nu] if given,
    then advance each by ``nstep`` physics steps."""
    module = _module() if len(cells) > 1 or ctrl is not None else None
    if module is not None:
        models, datas = _addresses(cells)
        module.step_cells(models, datas, int(nstep), None if ctrl is None else np.ascontiguousarray(ctrl, dtype=float))
        return
    for row, cell in enumerate(cells):
        if ctrl is not None:
            cell.set_joint_targets(ctrl[row])
        cell.step(nstep)
