"""The ultrasound probe: a micro-convex array (Telemed MC10-5R10S-3 class).

`ProbeSpec` holds the transducer geometry shared by the MuJoCo scene (the curved
footprint), the ground-truth quality (the fan) and the B-mode imaging.
`imaging_frame` places the fan in the phantom frame for a probe pose and force.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from rus_coach.sim.geometry import probe_rotation


@dataclass(frozen=True)
class ProbeSpec:
    """Micro-convex transducer geometry (SI units)."""

    radius: float = 0.010
    """Radius of curvature of the array face (m); the fan's virtual apex lies this far behind the face."""
    fov_deg: float = 100.0
    """Angular field of view of the fan (degrees)."""
    depth: float = 0.12
    """Imaging depth measured from the array face (m)."""
    frequency_mhz: float = 5.0
    """Centre frequency (MHz), used for attenuation."""
    elevation_width: float = 0.008
    """Length of the footprint along the elevation direction (m)."""
    handle_length: float = 0.12
    """Length of the probe body from the wrist flange to the array face (m)."""
    mass: float = 0.15
    """Mass of probe and holder (kg), carried by the wrist force-torque sensor."""

    def __post_init__(self) -> None:
        for name in ("radius", "depth", "frequency_mhz", "elevation_width", "handle_length", "mass"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ProbeSpec.{name} must be > 0, got {getattr(self, name)!r}")
        if not 0 < self.fov_deg < 180:
            raise ValueError(f"ProbeSpec.fov_deg must be in (0, 180), got {self.fov_deg!r}")

    @property
    def half_fov(self) -> float:
        """Half the field of view (rad)."""
        return np.deg2rad(self.fov_deg) / 2.0


class ImagingFrame(NamedTuple):
    """Where the fan lies in the phantom frame, batched on the leading dimension."""

    tip: np.ndarray
    """[B, 3] centre of the array face (the point that touches the phantom)."""
    apex: np.ndarray
    """[B, 3] virtual apex of the fan (centre of curvature of the array)."""
    lateral: np.ndarray
    """[B, 3] unit vector along the array, in the imaging plane."""
    axial: np.ndarray
    """[B, 3] unit beam direction of the central scanline, in the imaging plane."""
    normal: np.ndarray
    """[B, 3] unit normal of the imaging plane (the elevation direction)."""


class ProbedTissue(Protocol):
    """What the fan geometry needs of a phantom (``rus_coach.sim.phantoms.Phantom`` is one)."""

    probe: ProbeSpec

    def tip_height(self, force): ...

    def coupled_half_angle(self, force): ...


def imaging_frame(phantom: ProbedTissue, pose, force) -> ImagingFrame:
    """Fan geometry for probe poses ``(x, y, roll, pitch, yaw)`` [B, 5] and forces [B].

    The face's height follows from the force through the phantom's calibrated
    compliance (the same springs as the MuJoCo scene), so pose and force alone
    determine what the probe sees.
    """
    pose = np.atleast_2d(np.asarray(pose, float))
    force = np.broadcast_to(np.asarray(force, float), pose.shape[:1])
    rot = probe_rotation(pose[:, 2], pose[:, 3], pose[:, 4])
    lateral, normal, axial = rot[..., :, 0], rot[..., :, 1], rot[..., :, 2]
    tip = np.stack([pose[:, 0], pose[:, 1], phantom.tip_height(force)], axis=-1)
    apex = tip - phantom.probe.radius * axial
    return ImagingFrame(tip=tip, apex=apex, lateral=lateral, axial=axial, normal=normal)


def coupled_arc(phantom: ProbedTissue, frame: ImagingFrame, force) -> tuple[np.ndarray, np.ndarray]:
    """Scanline angles [B] (low, high), relative to the central line, whose face is coupled.

    The curved face is pressed into the surface: coupled are the arc points less
    than indentation + gel gap above its lowest point (``Phantom.coupled_half_angle``
    for an untilted probe). Tilting the probe in the imaging plane rotates that
    window, lifting one side off; the result is clipped to the field of view.
    """
    half_fov = phantom.probe.half_fov
    down = np.array([0.0, 0.0, -1.0])
    tilt = np.arctan2(frame.lateral @ down, frame.axial @ down)
    half = phantom.coupled_half_angle(force)
    return np.maximum(tilt - half, -half_fov), np.minimum(tilt + half, half_fov)
