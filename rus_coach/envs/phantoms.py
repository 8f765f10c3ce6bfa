"""Urinary-bladder phantoms P0 and P1: geometry, mechanics and acoustics in one place.

A phantom is a tissue-mimicking block on a table with a fluid-filled bladder, a
hyperechoic band at the bladder base and a pubic-bone bar inside it. Its top is compliant: in the MuJoCo scene each layer
is a slab on a vertical spring of the layer's stiffness, so the probe's
indentation under a normal force F is ``F * compliance`` exactly at steady state.

* **P0** is the training phantom: a single tissue layer.
* **P1** is P0 with a ballistic-gel layer on top (the paper's unseen test
  phantom): the surface is 15 mm higher, the bladder correspondingly deeper below
  the probe, the gel is stiffer locally, so full acoustic coupling needs more
  force, and the two layers in series are softer overall.

Everything downstream (scene, ground-truth quality, imaging) reads these numbers;
nothing else declares anatomy. The optimal probe pose is derived here from the
anatomy (see :attr:`Phantom.optimal_pose`), never typed in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from rus_coach.envs.geometry import euler_to_matrix
from rus_coach.envs.probe import ProbeSpec


@dataclass(frozen=True)
class Acoustics:
    """Acoustic properties of one tissue class (for the B-mode simulator)."""

    attenuation_db_cm_mhz: float
    """Attenuation coefficient (dB / cm / MHz)."""
    impedance_mrayl: float
    """Characteristic acoustic impedance (MRayl)."""
    scatter_density: float
    """Relative number density of sub-resolution scatterers (tissue = 1)."""
    scatter_strength: float
    """Relative backscatter amplitude of those scatterers (tissue = 1)."""


TISSUE = Acoustics(attenuation_db_cm_mhz=0.5, impedance_mrayl=1.63, scatter_density=1.0, scatter_strength=1.0)
URINE = Acoustics(attenuation_db_cm_mhz=0.002, impedance_mrayl=1.50, scatter_density=0.02, scatter_strength=0.05)
BALLISTIC_GEL = Acoustics(attenuation_db_cm_mhz=0.25, impedance_mrayl=1.58, scatter_density=0.08, scatter_strength=0.3)
BLADDER_BASE = Acoustics(attenuation_db_cm_mhz=0.7, impedance_mrayl=1.72, scatter_density=1.0, scatter_strength=3.0)
BONE = Acoustics(attenuation_db_cm_mhz=10.0, impedance_mrayl=7.8, scatter_density=1.0, scatter_strength=2.5)


@dataclass(frozen=True)
class Layer:
    """A compliant slab of the phantom, listed from the top down."""

    name: str
    thickness: float
    """Slab thickness (m); the layers above the base block raise the surface."""
    stiffness: float
    """Normal stiffness under the probe (N/m)."""
    damping: float
    """Normal damping (N s/m)."""
    acoustics: Acoustics


@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoidal organ: principal axes ``Rz(yaw) @ Rx(roll)`` times the unit axes."""

    centre: tuple[float, float, float]
    radii: tuple[float, float, float]
    yaw: float = 0.0
    roll: float = 0.0
    acoustics: Acoustics = URINE

    @property
    def rotation(self) -> np.ndarray:
        """[3, 3] columns are the principal axes e1 (radii[0]), e2, e3 in the phantom frame."""
        return euler_to_matrix(self.roll, 0.0, self.yaw)


@dataclass(frozen=True)
class Bar:
    """A cylindrical bar (the pubic bone) with axis ``direction`` through ``centre``."""

    centre: tuple[float, float, float]
    direction: tuple[float, float, float]
    radius: float
    half_length: float
    acoustics: Acoustics = BONE


@dataclass(frozen=True)
class Phantom:
    """A scanning phantom: block, compliant layers, anatomy, coupling model."""

    name: str
    description: str
    block_size: tuple[float, float, float]
    """Tissue block length, width, height (m); its top is at z = 0."""
    layers: tuple[Layer, ...]
    """Compliant slabs from the top down; the last one is the tissue block's skin."""
    bladder: Ellipsoid
    bone: Bar
    landmark: Bar
    """Hyperechoic band under the bladder along its long axis (bladder base): the sonographer's
    cue for the standard longitudinal plane, seen whole only when the plane is aligned."""
    anatomy_displacement: float = 0.5
    """Fraction of the tissue layer's compression that moves the bladder down with the probe."""
    flattening_per_newton: float = 0.07
    """Relative vertical flattening of the bladder per newton beyond full coupling."""
    coupling_gap: float = 0.0005
    """Gap (m) between array face and surface that coupling gel still bridges."""
    min_contact_force: float = 2.0
    """Below this normal force (N) the probe counts as not in contact: quality 0."""
    probe: ProbeSpec = field(default_factory=ProbeSpec)

    def __post_init__(self) -> None:
        if not self.layers:
            raise ValueError(f"Phantom {self.name!r}: needs at least one layer")
        for layer in self.layers:
            if layer.stiffness <= 0 or layer.thickness <= 0 or layer.damping < 0:
                raise ValueError(f"Phantom {self.name!r}: layer {layer.name!r} needs positive thickness/stiffness")
        if not 0.0 <= self.anatomy_displacement <= 1.0:
            raise ValueError(f"Phantom {self.name!r}: anatomy_displacement must be in [0, 1]")
        if min(self.bladder.radii) <= 0:
            raise ValueError(f"Phantom {self.name!r}: bladder radii must be > 0")

    # ----------------------------------------------------------------- surface & mechanics
    @property
    def surface_z(self) -> float:
        """Height of the unloaded top surface (m): the layers above the base block."""
        return float(sum(layer.thickness for layer in self.layers[:-1]))

    @property
    def compliance(self) -> float:
        """Total normal compliance of the layers in series (m/N)."""
        return float(sum(1.0 / layer.stiffness for layer in self.layers))

    def tip_height(self, force) -> np.ndarray:
        """Height of the probe face pressing with normal force ``force`` (N) at steady state."""
        return self.surface_z - np.maximum(np.asarray(force, float), 0.0) * self.compliance

    def coupling_indentation(self, force) -> np.ndarray:
        """Local indentation (m) of the top layer around the curved face; sets the coupled arc."""
        return np.maximum(np.asarray(force, float), 0.0) / self.layers[0].stiffness

    def coupled_half_angle(self, force) -> np.ndarray:
        """Half-angle (rad) of the coupled part of the array arc for an untilted probe.

        The arc point at angle theta stands ``R (1 - cos theta)`` above the face's
        lowest point; it is coupled while that stays below indentation + gel gap.
        """
        lift = self.coupling_indentation(force) + self.coupling_gap
        return np.arccos(np.clip(1.0 - lift / self.probe.radius, -1.0, 1.0))

    @property
    def full_coupling_force(self) -> float:
        """Smallest normal force (N) at which the whole field of view is coupled."""
        lift = self.probe.radius * (1.0 - np.cos(self.probe.half_fov))
        return float(self.layers[0].stiffness * max(lift - self.coupling_gap, 0.0))

    def deformed_bladder(self, force) -> tuple[np.ndarray, np.ndarray]:
        """Bladder centre [B, 3] and radii [B, 3] under normal force ``force`` [B].

        The bladder moves down with part of the tissue compression, and beyond
        full coupling it flattens vertically (volume preserved).
        """
        force = np.atleast_1d(np.maximum(np.asarray(force, float), 0.0))
        centre = np.broadcast_to(np.asarray(self.bladder.centre, float), force.shape + (3,)).copy()
        centre[:, 2] -= self.anatomy_displacement * force / self.layers[-1].stiffness
        squash = 1.0 + self.flattening_per_newton * np.maximum(force - self.full_coupling_force, 0.0)
        radii = np.asarray(self.bladder.radii, float) * np.stack(
            [np.sqrt(squash), np.sqrt(squash), 1.0 / squash], axis=-1
        )
        return centre, radii

    # ----------------------------------------------------------------- the sonographer's target
    @cached_property
    def optimal_pose(self) -> np.ndarray:
        """Ground-truth optimal (x, y, roll, pitch, yaw, fz), derived from the anatomy.

        * orientation: the imaging plane is the bladder's standard longitudinal
          plane, spanned by its longest axis e1 and its vertical axis e3, with the
          beam along -e3 (pitch 0): roll and yaw are the bladder's own;
        * force: the least force that couples the whole arc (more only flattens the
          bladder, less leaves dark scanlines at the fan's edges);
        * position: the face sits where the central scanline through the
          compressed bladder's centre meets the loaded surface.
        """
        force = self.full_coupling_force
        roll, yaw = self.bladder.roll, self.bladder.yaw
        beam = -self.bladder.rotation[:, 2]
        centre, _ = self.deformed_bladder(force)
        travel = (centre[0, 2] - self.tip_height(force)) / beam[2]
        tip = centre[0] - travel * beam
        return np.array([tip[0], tip[1], roll, 0.0, yaw, force])


def _p0_layers() -> tuple[Layer, ...]:
    return (Layer("tissue", thickness=0.10, stiffness=4000.0, damping=80.0, acoustics=TISSUE),)


def _anatomy() -> dict:
    bladder = Ellipsoid(centre=(0.010, -0.006, -0.048), radii=(0.032, 0.018, 0.020), yaw=0.12, roll=0.06)
    axes = bladder.rotation
    base = np.asarray(bladder.centre) - (bladder.radii[2] + 0.008) * axes[:, 2]
    return dict(
        block_size=(0.20, 0.15, 0.10),
        bladder=bladder,
        bone=Bar(centre=(-0.075, 0.0, -0.035), direction=(0.0, 1.0, 0.0), radius=0.009, half_length=0.06),
        landmark=Bar(centre=tuple(base), direction=tuple(axes[:, 0]), radius=0.004, half_length=0.025,
                     acoustics=BLADDER_BASE),
    )


def make_p0() -> Phantom:
    """P0: the training phantom, a single tissue-mimicking layer."""
    return Phantom(name="p0", description="urinary-bladder phantom", layers=_p0_layers(), **_anatomy())


def make_p1() -> Phantom:
    """P1: P0 with a 15 mm ballistic-gel layer on top (the unseen test phantom)."""
    gel = Layer("ballistic_gel", thickness=0.015, stiffness=6500.0, damping=100.0, acoustics=BALLISTIC_GEL)
    return Phantom(
        name="p1", description="urinary-bladder phantom under a ballistic-gel layer",
        layers=(gel,) + _p0_layers(), **_anatomy(),
    )


PHANTOMS = {"p0": make_p0, "p1": make_p1}
"""Registry of phantom factories by name."""


def get_phantom(name: str) -> Phantom:
    """Phantom by name ('p0' or 'p1', case-insensitive); unknown names raise ``ValueError``."""
    if isinstance(name, Phantom):
        return name
    key = str(name).lower()
    if key not in PHANTOMS:
        raise ValueError(f"unknown phantom {name!r}; valid phantoms: {sorted(PHANTOMS)}")
    return PHANTOMS[key]()
