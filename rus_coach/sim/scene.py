"""MJCF of the scanning cell: the arm asset plus a phantom generated from its declaration.

The arm, probe holder and table live in ``assets/sawyer_like_scanner.xml``; the
phantom (block, compliant layers, visual anatomy) is written here from a
:class:`~rus_coach.sim.phantoms.Phantom`, so its geometry and stiffness are
declared exactly once.
"""

from __future__ import annotations

from importlib import resources

from rus_coach.sim.phantoms import Bar, Box, Phantom

_SKIN = 0.01  # visual thickness (m) of the base block's compliant top slab

_RGBA = {"tissue": "0.93 0.78 0.70 0.45", "ballistic_gel": "0.75 0.88 0.95 0.45"}
_TISSUE_RGBA = {
    "urine": "0.95 0.85 0.2 0.7",
    "bone": "0.95 0.95 0.9 0.8",
    "bladder_base": "0.8 0.5 0.3 0.7",
    "prostate": "0.75 0.45 0.55 0.7",
    "urethra": "0.9 0.6 0.6 0.8",
    "seminal_vesicle": "0.6 0.7 0.4 0.7",
    "bowel": "0.55 0.4 0.3 0.7",
    "gas": "0.7 0.7 0.75 0.6",
    "blood": "0.8 0.1 0.1 0.7",
    "muscle": "0.7 0.3 0.3 0.35",
    "small_bowel": "0.85 0.7 0.5 0.6",
}


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _layer_name(index: int) -> str:
    return f"layer{index}"


def phantom_mjcf(phantom: Phantom) -> str:
    """MJCF snippet (world-body children) for ``phantom``.

    Each layer is a slab on a vertical slide joint whose spring has the layer's
    stiffness and damping; the layers are nested from the base up, so their
    springs act in series and the surface sinks by ``force * compliance``.
    """
    length, width, height = phantom.block_size
    lx, ly = length / 2, width / 2
    block_half = (height - _SKIN) / 2
    parts = [
        '<body name="phantom">',
        f'  <geom name="phantom_block" class="scenery" type="box" size="{_fmt(lx, ly, block_half)}" '
        f'pos="{_fmt(0, 0, -_SKIN - block_half)}" rgba="{_RGBA["tissue"]}"/>',
    ]
    bladder = phantom.bladder
    parts.append(_geom("bladder", bladder, _TISSUE_RGBA["urine"]))
    for item in phantom.inclusions:
        parts.append(_geom(item.name, item.shape, _TISSUE_RGBA.get(item.tissue, "0.8 0.8 0.8 0.6")))
    closing = []
    bottom = 0.0
    for index, layer in reversed(list(enumerate(phantom.layers))):
        is_base = index == len(phantom.layers) - 1
        thickness = _SKIN if is_base else layer.thickness
        centre_z = -thickness / 2 if is_base else bottom + thickness / 2
        name = _layer_name(index)
        parts += [
            f'  <body name="{name}" gravcomp="1">',
            f'    <joint name="{name}_z" type="slide" axis="0 0 1" stiffness="{layer.stiffness:.6g}" '
            f'damping="{layer.damping:.6g}" range="-0.03 0.002"/>',
            f'    <geom name="{name}" type="box" size="{_fmt(lx, ly, thickness / 2)}" pos="{_fmt(0, 0, centre_z)}" '
            f'mass="0.2" contype="2" conaffinity="2" condim="3" friction="0.08 0.005 0.0001" solref="0.004 1" '
            f'rgba="{_RGBA.get(layer.name, _RGBA["tissue"])}"/>',
        ]
        closing.append("  </body>")
        if not is_base:
            bottom += layer.thickness
    parts += closing + ["</body>"]
    return "\n    ".join(parts)


def _geom(name: str, shape, rgba: str) -> str:
    """A visual-only geom (no collisions) for one anatomical shape."""
    visual = f'contype="0" conaffinity="0" rgba="{rgba}"'
    if isinstance(shape, Bar):
        start, end = shape.ends
        return (
            f'  <geom name="{name}" type="capsule" fromto="{_fmt(*start, *end)}" size="{shape.radius:.6g}" {visual}/>'
        )
    quat = _fmt(*_matrix_to_quat(shape.rotation))
    if isinstance(shape, Box):
        return (
            f'  <geom name="{name}" type="box" size="{_fmt(*shape.half_size)}" pos="{_fmt(*shape.centre)}" '
            f'quat="{quat}" {visual}/>'
        )
    return (
        f'  <geom name="{name}" type="ellipsoid" size="{_fmt(*shape.radii)}" pos="{_fmt(*shape.centre)}" '
        f'quat="{quat}" {visual}/>'
    )


def _matrix_to_quat(rot) -> tuple[float, float, float, float]:
    import mujoco
    import numpy as np

    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(rot, float).reshape(-1))
    return tuple(quat)


def build_mjcf(phantom: Phantom, timestep: float = 0.002) -> str:
    """Complete MJCF string of the scanning cell with ``phantom`` on the table."""
    probe = phantom.probe
    template = resources.files("rus_coach.sim").joinpath("assets/sawyer_like_scanner.xml").read_text()
    tip_z = 0.04 + probe.handle_length
    return template.format(
        timestep=f"{timestep:.6g}",
        table_top_minus_half=f"{-phantom.block_size[2] - 0.02:.6g}",
        phantom=phantom_mjcf(phantom),
        handle_end=f"{tip_z - probe.radius:.6g}",
        handle_mass=f"{max(probe.mass - 0.07, 0.01):.6g}",
        probe_radius=f"{probe.radius:.6g}",
        half_elevation=f"{probe.elevation_width / 2:.6g}",
        apex_z=f"{tip_z - probe.radius:.6g}",
        tip_z=f"{tip_z:.6g}",
    )


def layer_joint_names(phantom: Phantom) -> list[str]:
    """Names of the layers' slide joints, top layer first."""
    return [f"{_layer_name(i)}_z" for i in range(len(phantom.layers))]
