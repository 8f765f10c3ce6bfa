"""The cells' physics steps of one control tick, on torch's threads (``cell_stepping.cpp``).

A tick advances every cell by a few physics steps (5 at 500 Hz physics and a 100 Hz
controller). Stepped one after another from Python, that is most of an env step's time
and uses one core. :func:`step_cells` steps them in one C++ call, split over torch's
intra-op threads (``torch.get_num_threads()``: the run's choice, ``rus_coach.threads``)
with the GIL released. Each cell is its own MuJoCo model and data, so the states are
bit-identical to the loop's at any thread count (``tests/test_cell_stepping.py``).
Where the extension cannot be built (``rus_coach.native_build``: a warning, once), the
cells are stepped by the loop.
"""

from __future__ import annotations

from pathlib import Path

import mujoco

from rus_coach.native_build import NativeExtension, NativeUnavailable

SOURCE = Path(__file__).with_name("cell_stepping.cpp")


def _mujoco_library() -> dict:
    """Build options: MuJoCo's headers and library from the installed ``mujoco`` package, and OpenMP's pragmas
    (the team is torch's, whose library the extension's torch libraries bring; none is linked here)."""
    folder = Path(mujoco.__file__).resolve().parent
    libraries = sorted(folder.glob("libmujoco.so*")) + sorted(folder.glob("libmujoco*.dylib"))
    if not libraries or not (folder / "include" / "mujoco" / "mujoco.h").is_file():
        raise FileNotFoundError(f"no MuJoCo library and headers in {folder}")
    return {"extra_include_paths": [str(folder / "include")], "extra_cflags": ["-O2", "-fopenmp"],
            "extra_ldflags": [f"-L{folder}", f"-l:{libraries[0].name}", f"-Wl,-rpath,{folder}"]}


EXTENSION = NativeExtension("rus_coach_cell_stepping", SOURCE, "the cells' physics stepping",
                            "the cells are stepped one after another from Python (the same states, slower)",
                            load_options=_mujoco_library)


def step_cells(cells, nstep: int) -> None:
    """Advance each of ``cells`` (``ScannerPhysics``, distinct) by ``nstep`` physics steps."""
    if len(cells) > 1:
        try:
            module = EXTENSION.module()
        except NativeUnavailable:
            module = None
        if module is not None:
            # the MjModel and MjData objects stay referenced by the cells for the whole call
            module.step_cells([cell.model._address for cell in cells], [cell.data._address for cell in cells],
                              int(nstep))
            return
    for cell in cells:
        cell.step(nstep)
