"""Urinary-bladder phantoms P0 and P1: geometry, mechanics and acoustics in one place.

A phantom is a tissue-mimicking block on a table holding a fluid-filled
bladder and the pelvic anatomy a transabdominal bladder scan shows around it.
Its top is compliant: in the MuJoCo scene each layer is a slab on a vertical
spring of the layer's stiffness, so the probe's indentation under a normal
force F is ``F * compliance`` exactly at steady state.

* **P0** is the training phantom: a single tissue layer.
* **P1** is P0 with a ballistic-gel layer on top (the paper's unseen test
  phantom): the surface is 15 mm higher, the bladder correspondingly deeper below
  the probe, the gel is stiffer locally, so full acoustic coupling needs more
  force, and the two layers in series are softer overall.

Everything downstream (scene, ground-truth quality, imaging) reads these numbers;
nothing else declares anatomy. The optimal probe pose is derived here from the
bladder (see :attr:`Phantom.optimal_pose`), never typed in.

Frames and anatomy
------------------
The phantom frame has x cranial (towards the head), y to the patient's left and
z anterior (up, towards the probe). The scan is the longitudinal (sagittal)
bladder view: the sonographer's standard plane contains the bladder's long axis,
from the neck (caudal) to the dome (cranial), and its vertical axis.

A bladder alone is an ellipsoid, and the standard plane is one of its mirror
planes: moving the plane left or right, or tilting or turning it either way,
shows the same image, so no image could tell a policy which way to go. A real
pelvis is not mirror-symmetric about the bladder's plane, and neither is this
phantom. Two kinds of structure surround the bladder:

* **attached to the bladder** (:attr:`Phantom.bladder_landmarks`), declared in the
  bladder's own frame (e1 long axis towards the dome, e2 towards the patient's
  left, e3 anterior) in units of its radii, so a phantom built with
  ``dataclasses.replace(phantom, bladder=...)`` carries them along:

  - *bladder base* (trigone and posterior wall): a hyperechoic band under the
    bladder along its long axis, seen whole only in the standard plane;
  - *urethra*: leaves the bladder neck at the caudal, inferior end and runs
    caudally and posteriorly, a thin echogenic line (its collapsed lumen)
    through the prostate;
  - *prostate*: a homogeneous, slightly hypoechoic gland under the neck (a male
    pelvis), so that the caudal end of the view never looks like the dome;
  - *seminal vesicles*: paired, flat, hypoechoic tubes behind the bladder base,
    diverging cranially and laterally from the prostate, unequal as they often
    are: the left one longer and running more cranially, the right one shorter,
    steeper and deeper. A paramedian plane cuts each in an oval behind the
    bladder, whose place along the bladder follows the plane's distance from the
    midline, and left and right cuts lie at different depths.
* **fixed to the body** (:attr:`Phantom.surroundings`), in the phantom frame. The
  bladder lies right of the body's midline and is turned against it (as when
  the sigmoid colon presses on it from the left), so midline and one-sided
  organs stand asymmetrically about its standard plane:

  - *pubic bone* (symphysis): a bone bar on the caudal side only, across the
    midline; bright echo, acoustic shadow;
  - *rectus abdominis muscles* in the anterior abdominal wall, either side of
    the linea alba, whose width grows cranially: in the near field the plane
    runs in the right rectus (hypoechoic) on the caudal side and leaves it
    cranially where it crosses the muscle's medial border; the crossing slides
    along the image as the plane moves left or right, and not as it tilts (the
    tilt pivots about the face);
  - *a fluid-filled ileal loop* above the bladder, crossing the plane obliquely
    at a shallow depth: its oval cut slides with the plane's side at that
    depth;
  - *rectum*: on the midline behind the bladder base, echogenic content with a
    partial shadow; it runs obliquely to the bladder's plane, so how much of it
    the deep field cuts follows the plane's side at that depth (tilting the
    plane moves the deep field most);
  - *sigmoid colon*: on the left, cranial to and behind the dome, with gas (a
    bright wall with ring-down and a dense shadow), in the fan's cranial corner
    at the optimum, and more of it as the plane slides left;
  - *external iliac vessels*: anechoic tubes along both pelvic side walls,
    running anteriorly and caudally; seen when the plane slides far laterally.

Sources for the anatomy and its sonographic appearance: Standring (ed.), Gray's
Anatomy: The Anatomical Basis of Clinical Practice (the bladder, its trigone and
neck, the prostate and seminal vesicles, the rectum and sigmoid colon, the
rectus sheath and linea alba, the external iliac vessels on the pelvic side
wall); Rumack, Levine (eds.), Diagnostic Ultrasound, and Hagen-Ansert, Textbook
of Diagnostic Sonography (the longitudinal bladder view; posterior acoustic
enhancement behind the bladder; the prostate below the bladder neck and the
seminal vesicles behind the base, often unequal; bowel gas as a bright
reflector with dirty shadowing beyond the dome). Positions and sizes are
textbook magnitudes placed for this phantom, not measurements of one patient.
Under force the anatomy drops with part of the tissue's compression
(:meth:`Phantom.anatomy_drop`) and the bladder also flattens about its centre
(:meth:`Phantom.deformed_bladder`); the attached structures keep their place
on the undeformed bladder, so a large force widens the gap between the
bladder's floor and its base band (P0 at 30 N: the band's axis from 8 to about 19 mm under the floor), a
simplification that the images show as one more cue of over-pressing.
The ground-truth rating (``ground_truth.py``) keeps its meaning: it grades the
bladder's section and shadows only behind bone and gas, so q = 5 stays the
narrow domain around the optimal pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Union

import numpy as np

from rus_coach.sim.geometry import euler_to_matrix
from rus_coach.sim.probe import ProbeSpec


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
PROSTATE = Acoustics(attenuation_db_cm_mhz=0.55, impedance_mrayl=1.60, scatter_density=1.0, scatter_strength=0.55)
URETHRA = Acoustics(attenuation_db_cm_mhz=0.7, impedance_mrayl=1.75, scatter_density=1.0, scatter_strength=3.5)
SEMINAL_VESICLE = Acoustics(attenuation_db_cm_mhz=0.3, impedance_mrayl=1.56, scatter_density=0.3, scatter_strength=0.3)
BOWEL = Acoustics(attenuation_db_cm_mhz=3.0, impedance_mrayl=1.90, scatter_density=1.0, scatter_strength=3.0)
GAS = Acoustics(attenuation_db_cm_mhz=40.0, impedance_mrayl=0.0004, scatter_density=0.0, scatter_strength=0.0)
BLOOD = Acoustics(attenuation_db_cm_mhz=0.18, impedance_mrayl=1.61, scatter_density=0.03, scatter_strength=0.08)
MUSCLE = Acoustics(attenuation_db_cm_mhz=1.0, impedance_mrayl=1.70, scatter_density=1.0, scatter_strength=0.45)
SMALL_BOWEL = Acoustics(attenuation_db_cm_mhz=0.2, impedance_mrayl=1.55, scatter_density=0.3, scatter_strength=0.35)

TISSUES: dict[str, Acoustics] = {
    "bladder_base": BLADDER_BASE,
    "bone": BONE,
    "prostate": PROSTATE,
    "urethra": URETHRA,
    "seminal_vesicle": SEMINAL_VESICLE,
    "bowel": BOWEL,
    "gas": GAS,
    "blood": BLOOD,
    "muscle": MUSCLE,
    "small_bowel": SMALL_BOWEL,
    "urine": URINE,
}
"""Tissue classes an inclusion can be made of, by name (the imaging labels follow this registry)."""

OPAQUE_ATTENUATION = 5.0
"""Inclusions attenuating more than this (dB / cm / MHz: bone, gas) cast an acoustic shadow
that hides what lies behind them, in the images and in the ground-truth rating."""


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

    def to_phantom(self, local) -> np.ndarray:
        """Points ``local`` [..., 3] given in this ellipsoid's frame in units of its radii -> phantom frame."""
        return np.asarray(self.centre) + (np.asarray(local, float) * np.asarray(self.radii)) @ self.rotation.T


@dataclass(frozen=True)
class Bar:
    """A capsule (a bar with rounded ends) of ``radius`` around the segment ``centre +- half_length * direction``."""

    centre: tuple[float, float, float]
    direction: tuple[float, float, float]
    radius: float
    half_length: float
    acoustics: Acoustics = BONE

    @classmethod
    def between(cls, start, end, radius: float, acoustics: Acoustics = BONE) -> "Bar":
        """The capsule of ``radius`` around the segment from ``start`` to ``end``."""
        start, end = np.asarray(start, float), np.asarray(end, float)
        length = float(np.linalg.norm(end - start))
        if length <= 0:
            raise ValueError("a Bar needs two distinct end points")
        return cls(
            centre=tuple((start + end) / 2),
            direction=tuple((end - start) / length),
            radius=radius,
            half_length=length / 2,
            acoustics=acoustics,
        )

    @property
    def ends(self) -> tuple[np.ndarray, np.ndarray]:
        """The segment's two end points [3] (m)."""
        direction = np.asarray(self.direction, float) / np.linalg.norm(self.direction)
        centre = np.asarray(self.centre, float)
        return centre - self.half_length * direction, centre + self.half_length * direction


@dataclass(frozen=True)
class Box:
    """A box of ``half_size`` along the axes ``Rz(yaw) @ Rx(roll)`` around ``centre`` (a muscle, a slab)."""

    centre: tuple[float, float, float]
    """Centre (m, phantom frame)."""
    half_size: tuple[float, float, float]
    """Half of its length, width and height along its own axes (m)."""
    yaw: float = 0.0
    """Turn about the vertical (rad)."""
    roll: float = 0.0
    """Tilt about its long axis (rad)."""

    def __post_init__(self) -> None:
        if len(self.half_size) != 3 or min(self.half_size) <= 0:
            raise ValueError(f"Box.half_size must be three sizes > 0, got {self.half_size!r}")

    @property
    def rotation(self) -> np.ndarray:
        """[3, 3] columns are the box's axes in the phantom frame."""
        return euler_to_matrix(self.roll, 0.0, self.yaw)


Shape = Union[Ellipsoid, Bar, Box]


@dataclass(frozen=True)
class Inclusion:
    """A structure inside the tissue block: a shape made of one tissue class."""

    name: str
    """Unique name within the phantom (``Phantom.inclusion(name)``)."""
    shape: Shape
    """Where it lies (phantom frame); an ``Ellipsoid``, a ``Bar`` or a ``Box``."""
    tissue: str
    """Key of :data:`TISSUES`: what it is made of (its acoustics, its imaging label)."""

    def __post_init__(self) -> None:
        if self.tissue not in TISSUES:
            raise ValueError(f"inclusion {self.name!r}: unknown tissue {self.tissue!r}; valid: {sorted(TISSUES)}")
        if not isinstance(self.shape, (Ellipsoid, Bar, Box)):
            raise ValueError(
                f"inclusion {self.name!r}: shape must be an Ellipsoid, a Bar or a Box, got {type(self.shape).__name__}"
            )
        own = getattr(self.shape, "acoustics", TISSUES[self.tissue])
        if own != TISSUES[self.tissue]:
            raise ValueError(
                f"inclusion {self.name!r}: its shape's acoustics differ from those of tissue "
                f"{self.tissue!r}; the tissue decides: build the shape with TISSUES[{self.tissue!r}]"
            )
        if isinstance(self.shape, Bar) and not (self.shape.radius > 0 and self.shape.half_length > 0):
            raise ValueError(f"inclusion {self.name!r}: a Bar needs radius > 0 and half_length > 0")
        if isinstance(self.shape, Ellipsoid) and min(self.shape.radii) <= 0:
            raise ValueError(f"inclusion {self.name!r}: an Ellipsoid needs radii > 0")
        if self.opaque and not isinstance(self.shape, Bar):
            raise ValueError(
                f"inclusion {self.name!r}: an opaque inclusion ({self.tissue}) must be a Bar (the ground "
                f"truth traces shadows behind capsules)"
            )

    @property
    def acoustics(self) -> Acoustics:
        return TISSUES[self.tissue]

    @property
    def opaque(self) -> bool:
        """Whether it shadows what lies behind it (bone, gas)."""
        return self.acoustics.attenuation_db_cm_mhz > OPAQUE_ATTENUATION


@dataclass(frozen=True)
class BladderLandmark:
    """A structure attached to the bladder, declared in the bladder's frame.

    ``start`` / ``end`` (a bar) or ``start`` alone (an ellipsoid centre) are in
    units of the bladder's radii along its axes (e1 towards the dome, e2 to the
    patient's left, e3 anterior); ``size`` is the bar's radius or the ellipsoid's
    radii along the bladder's axes, in metres.
    """

    name: str
    """Unique name within the phantom."""
    tissue: str
    """Key of :data:`TISSUES`."""
    start: tuple[float, float, float]
    """A bar's first end, or an ellipsoid's centre (bladder frame, units of its radii)."""
    end: tuple[float, float, float] | None
    """A bar's second end (bladder frame, units of its radii); None for an ellipsoid."""
    size: float | tuple[float, float, float]
    """A bar's radius, or an ellipsoid's three radii along the bladder's axes (m)."""

    def __post_init__(self) -> None:
        if self.tissue not in TISSUES:
            raise ValueError(f"landmark {self.name!r}: unknown tissue {self.tissue!r}; valid: {sorted(TISSUES)}")
        if self.end is None and np.ndim(self.size) != 1:
            raise ValueError(f"landmark {self.name!r}: an ellipsoid (no end) needs three radii as its size")
        if self.end is not None and np.ndim(self.size) != 0:
            raise ValueError(f"landmark {self.name!r}: a bar needs one radius as its size")
        if np.any(np.asarray(self.size, float) <= 0):
            raise ValueError(f"landmark {self.name!r}: size must be > 0")

    def place(self, bladder: Ellipsoid) -> Inclusion:
        """This landmark on ``bladder``, in the phantom frame."""
        if self.end is None:
            shape = Ellipsoid(
                centre=tuple(bladder.to_phantom(self.start)),
                radii=tuple(self.size),
                yaw=bladder.yaw,
                roll=bladder.roll,
                acoustics=TISSUES[self.tissue],
            )
        else:
            shape = Bar.between(
                bladder.to_phantom(self.start), bladder.to_phantom(self.end), float(self.size), TISSUES[self.tissue]
            )
        return Inclusion(self.name, shape, self.tissue)


BLADDER_LANDMARKS = (
    # the bladder base: hyperechoic band 8 mm under the bladder (1.4 x its 20 mm vertical radius), 50 mm long
    BladderLandmark("bladder_base", "bladder_base", start=(-0.78, 0.0, -1.4), end=(0.78, 0.0, -1.4), size=0.004),
    # the urethra leaves the neck (caudal, inferior) and runs caudally and posteriorly through the prostate
    BladderLandmark("urethra", "urethra", start=(-0.85, 0.0, -0.6), end=(-1.55, 0.0, -2.3), size=0.0015),
    BladderLandmark("prostate", "prostate", start=(-1.0, 0.0, -1.45), end=None, size=(0.014, 0.017, 0.012)),
    # unequal seminal vesicles behind the base: left longer and more cranial, right shorter, steeper, deeper
    BladderLandmark(
        "left_seminal_vesicle", "seminal_vesicle", start=(-0.7, 0.15, -1.75), end=(0.25, 1.15, -1.55), size=0.0045
    ),
    BladderLandmark(
        "right_seminal_vesicle", "seminal_vesicle", start=(-0.7, -0.15, -1.75), end=(-0.35, -1.1, -2.3), size=0.0045
    ),
)
"""P0's structures attached to the bladder (see the module docstring)."""


def _rectus(side: float) -> Box:
    """A rectus abdominis muscle (``side`` +1 left, -1 right) under the skin, 10 mm thick, 67 mm wide, the
    block's length; its medial border passes 2.5 mm beside the midline at the pubis (x = -75 mm) and
    diverges cranially (the linea alba widens towards the umbilicus)."""
    yaw, half = 0.05 * side, (0.1, 0.03375, 0.005)
    along, across = np.array([np.cos(yaw), np.sin(yaw), 0.0]), np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    border = np.array([-0.075, 0.0025 * side, -0.009])  # a point of the medial border
    centre = border + side * half[1] * across - (border[0] / along[0]) * along  # the border point at x = 0, moved out
    return Box(centre=tuple(float(c) for c in centre), half_size=half, yaw=yaw)


def _surroundings() -> tuple[Inclusion, ...]:
    """P0's body-fixed pelvic organs (phantom frame, m); the bladder sits right of the midline, turned."""
    return (
        Inclusion("right_rectus_muscle", _rectus(-1.0), "muscle"),
        Inclusion("left_rectus_muscle", _rectus(1.0), "muscle"),
        Inclusion(
            "ileal_loop",
            Bar.between((-0.010, 0.010, -0.017), (0.030, -0.010, -0.021), 0.0045, SMALL_BOWEL),
            "small_bowel",
        ),
        Inclusion("rectum", Bar.between((-0.10, 0.0, -0.088), (0.035, 0.0, -0.088), 0.010, BOWEL), "bowel"),
        Inclusion("sigmoid_colon", Bar.between((0.035, 0.002, -0.088), (0.07, 0.045, -0.058), 0.010, GAS), "gas"),
        Inclusion(
            "right_iliac_vessels", Bar.between((0.06, -0.046, -0.078), (-0.07, -0.030, -0.040), 0.005, BLOOD), "blood"
        ),
        Inclusion(
            "left_iliac_vessels", Bar.between((0.06, 0.046, -0.078), (-0.07, 0.030, -0.040), 0.005, BLOOD), "blood"
        ),
    )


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
    """The pubic bone (symphysis), caudal to the bladder, across the midline."""
    bladder_landmarks: tuple[BladderLandmark, ...] = BLADDER_LANDMARKS
    """Structures attached to the bladder, in its frame; they move and turn with it."""
    surroundings: tuple[Inclusion, ...] = field(default_factory=_surroundings)
    """Body-fixed organs around the bladder (phantom frame)."""
    anatomy_displacement: float = 0.5
    """Fraction of the tissue layer's compression that moves the anatomy down with the probe."""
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
        names = [s.name for s in self.inclusions]
        if len(set(names)) != len(names):
            raise ValueError(f"Phantom {self.name!r}: inclusion names must be unique, got {names}")

    # ----------------------------------------------------------------- anatomy
    @cached_property
    def inclusions(self) -> tuple[Inclusion, ...]:
        """Every structure in the block but the bladder, in the phantom frame, by precedence (first wins
        where two overlap): the pubic bone, the body-fixed organs, then the bladder's landmarks."""
        bone = Inclusion("pubic_bone", self.bone, "bone")
        return (bone, *self.surroundings, *(mark.place(self.bladder) for mark in self.bladder_landmarks))

    def inclusion(self, name: str) -> Inclusion:
        """The inclusion called ``name``; unknown names raise ``KeyError`` listing the valid ones."""
        for item in self.inclusions:
            if item.name == name:
                return item
        raise KeyError(f"phantom {self.name!r} has no inclusion {name!r}; valid: {[i.name for i in self.inclusions]}")

    @property
    def landmark(self) -> Bar:
        """The bladder base band (the standard plane's classic cue), placed on the current bladder."""
        return self.inclusion("bladder_base").shape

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

    def anatomy_drop(self, force) -> np.ndarray:
        """How far (m) the anatomy moves down under normal force ``force`` [B]: part of the tissue's compression."""
        force = np.atleast_1d(np.maximum(np.asarray(force, float), 0.0))
        return self.anatomy_displacement * force / self.layers[-1].stiffness

    def deformed_bladder(self, force) -> tuple[np.ndarray, np.ndarray]:
        """Bladder centre [B, 3] and radii [B, 3] under normal force ``force`` [B].

        The bladder moves down with the anatomy (:meth:`anatomy_drop`), and beyond
        full coupling it flattens vertically (volume preserved).
        """
        force = np.atleast_1d(np.maximum(np.asarray(force, float), 0.0))
        centre = np.broadcast_to(np.asarray(self.bladder.centre, float), force.shape + (3,)).copy()
        centre[:, 2] -= self.anatomy_drop(force)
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
    return dict(
        block_size=(0.20, 0.15, 0.10),
        bladder=Ellipsoid(centre=(0.010, -0.006, -0.048), radii=(0.032, 0.018, 0.020), yaw=0.12, roll=0.06),
        bone=Bar(centre=(-0.075, 0.0, -0.035), direction=(0.0, 1.0, 0.0), radius=0.009, half_length=0.06),
    )


def make_p0() -> Phantom:
    """P0: the training phantom, a single tissue-mimicking layer."""
    return Phantom(name="p0", description="urinary-bladder phantom", layers=_p0_layers(), **_anatomy())


def make_p1() -> Phantom:
    """P1: P0 with a 15 mm ballistic-gel layer on top (the unseen test phantom)."""
    gel = Layer("ballistic_gel", thickness=0.015, stiffness=6500.0, damping=100.0, acoustics=BALLISTIC_GEL)
    return Phantom(
        name="p1",
        description="urinary-bladder phantom under a ballistic-gel layer",
        layers=(gel,) + _p0_layers(),
        **_anatomy(),
    )


PHANTOMS = {"p0": make_p0, "p1": make_p1}
"""Registry of phantom factories by name."""


def get_phantom(name: "str | Phantom") -> Phantom:
    """Phantom by name ('p0' or 'p1', case-insensitive), or a :class:`Phantom` itself (returned as is);
    unknown names raise ``ValueError`` listing the valid ones."""
    if isinstance(name, Phantom):
        return name
    key = str(name).lower()
    if key not in PHANTOMS:
        raise ValueError(f"unknown phantom {name!r}; valid phantoms: {sorted(PHANTOMS)}")
    return PHANTOMS[key]()
