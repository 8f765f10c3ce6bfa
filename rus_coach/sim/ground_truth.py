"""Ground-truth image quality from scan geometry alone (the task side).

What a sonographer rates when judging a bladder view, computed analytically
from the phantom's anatomy, the probe pose and the normal force:

* ``section``   how much of the bladder's standard cross-section the imaging plane
  cuts: area of the cut ellipse over the area of the uncompressed longitudinal
  section (e1 x e3); it falls when the plane is offset or the bladder flattened;
* ``visible``   fraction of the cut section that is actually imaged: inside the fan
  (not clipped by its sides or depth), under coupled scanlines, not shadowed by
  bone or bowel gas;
* ``centring``  Gaussian in the angle between the central scanline and the section's
  centroid;
* ``alignment`` Gaussian in the angle between the imaging plane and the bladder's
  standard longitudinal plane (a sonographer's "standard view");
* ``coupling``  coupled fraction of the field of view: grows with force (curved face
  pressed into the surface), shrinks with in-plane tilt (one side lifts off).

The score is their product, in [0, 1], 1 at :attr:`Phantom.optimal_pose`; the
integer rating thresholds it (``QUALITY_THRESHOLDS``), and is 0 below the
phantom's minimum contact force, as in the paper. The thresholds make the
q = 5 set narrow (about +-6 mm, +-0.06 rad, -1.7/+3 N around the optimum) yet
several times wider than the controller's tracking error.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from rus_coach.sim.phantoms import Phantom, get_phantom
from rus_coach.sim.probe import coupled_arc, imaging_frame

Q_MAX = 5
"""Highest quality rating."""
HQI = 4
"""Lowest rating of a high-quality image (the paper's HQI: q >= 4)."""

QUALITY_THRESHOLDS = (0.15, 0.35, 0.7, 0.87)
"""Score thresholds for ratings 2, 3, 4, 5 (below the first, an image in contact rates 1)."""

CENTRING_SIGMA = 0.15
"""Angular width (rad) of the centring Gaussian."""

ALIGNMENT_SIGMA = 0.09
"""Angular width (rad) of the standard-plane alignment Gaussian."""

_N_SAMPLES = 96


def _disk_samples(n: int) -> np.ndarray:
    """Deterministic, evenly spread points in the unit disk (sunflower pattern) -> [n, 2]."""
    i = np.arange(n) + 0.5
    r = np.sqrt(i / n)
    theta = i * np.pi * (3.0 - np.sqrt(5.0))
    return np.stack([r * np.cos(theta), r * np.sin(theta)], axis=-1)


_DISK = _disk_samples(_N_SAMPLES)


class QualityScore(NamedTuple):
    """Continuous ground-truth score and its factors, each [B] in [0, 1]."""

    score: np.ndarray
    section: np.ndarray
    visible: np.ndarray
    centring: np.ndarray
    alignment: np.ndarray
    coupling: np.ndarray
    in_contact: np.ndarray


def _shadow_casters(phantom: Phantom) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The opaque inclusions (bone, gas; Bars, as ``Inclusion`` requires): segment starts [C, 3], ends [C, 3] and
    radii [C]."""
    bars = [item.shape for item in phantom.inclusions if item.opaque]
    ends = np.array([bar.ends for bar in bars], float).reshape(len(bars), 2, 3)
    return ends[:, 0].copy(), ends[:, 1].copy(), np.array([bar.radius for bar in bars], float)


@njit(cache=True, inline="always")
def _unit_clip(x):
    return min(max(x, 0.0), 1.0)


@njit(cache=True)
def _score_factors(
    apex,
    lateral,
    axial,
    normal,
    lo,
    hi,
    centre,
    radii,
    rot,
    disk,
    caster_start,
    caster_end,
    caster_radius,
    drop,
    half_fov,
    face_radius,
    depth,
    reference_area,
    out,
):
    """The score's factors into ``out`` [B, 5] (section, visible, centring, alignment, coupling) for the imaging
    frames (apex, lateral, axial, normal [B, 3]), coupled arcs (lo, hi [B]), compressed bladders (centre, radii
    [B, 3]; ``rot`` [3, 3] its axes), the disk's sample points [N, 2], the shadow casters' segments and radii and
    the anatomy's drop [B]. One pose at a time, in the order of the vectorised formulas it replaced."""
    n_pose, n_disk, n_casters = apex.shape[0], disk.shape[0], caster_radius.shape[0]
    affine = np.empty((3, 3))
    unit_s = np.empty(3)
    u = np.empty(3)
    w = np.empty(3)
    point = np.empty(3)
    for b in range(n_pose):
        # --- cut of the (compressed) bladder by the imaging plane, in the ellipsoid's unit-sphere space
        for i in range(3):
            for j in range(3):
                affine[i, j] = rot[i, j] * radii[b, j]  # M = R diag(radii): sphere -> phantom
        for i in range(3):  # plane normal in sphere space (M^T n)
            unit_s[i] = affine[0, i] * normal[b, 0] + affine[1, i] * normal[b, 1] + affine[2, i] * normal[b, 2]
        norm_s = np.sqrt(unit_s[0] * unit_s[0] + unit_s[1] * unit_s[1] + unit_s[2] * unit_s[2])
        for i in range(3):
            unit_s[i] /= norm_s
        offset = (
            normal[b, 0] * (apex[b, 0] - centre[b, 0])
            + normal[b, 1] * (apex[b, 1] - centre[b, 1])
            + normal[b, 2] * (apex[b, 2] - centre[b, 2])
        ) / norm_s
        cuts = abs(offset) < 1.0
        rho = np.sqrt(max(1.0 - offset * offset, 0.0))
        # area: pi rho^2 in sphere space, scaled by |det M| |M^-T n_s| (Nanson's formula); M^-T = R diag(1/radii)
        scaled = 0.0
        for i in range(3):
            row = (
                rot[i, 0] * (unit_s[0] / radii[b, 0])
                + rot[i, 1] * (unit_s[1] / radii[b, 1])
                + rot[i, 2] * (unit_s[2] / radii[b, 2])
            )
            scaled += row * row
        area = np.pi * rho * rho * (radii[b, 0] * radii[b, 1] * radii[b, 2] * np.sqrt(scaled))
        out[b, 0] = _unit_clip(area / reference_area) if cuts else 0.0

        # --- sample the cut disk, map it into the imaging plane; coupled, in the fan and not shadowed
        hx, hy = (1.0, 0.0) if abs(unit_s[0]) < 0.9 else (0.0, 1.0)  # helper axis; u = unit_s x helper
        u[0], u[1], u[2] = -unit_s[2] * hy, unit_s[2] * hx, unit_s[0] * hy - unit_s[1] * hx
        norm_u = np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        for i in range(3):
            u[i] /= norm_u
        w[0] = unit_s[1] * u[2] - unit_s[2] * u[1]
        w[1] = unit_s[2] * u[0] - unit_s[0] * u[2]
        w[2] = unit_s[0] * u[1] - unit_s[1] * u[0]
        lo_b, hi_b = lo[b], hi[b]
        seen = 0
        for n in range(n_disk):
            for i in range(3):
                point[i] = offset * unit_s[i] + rho * (disk[n, 0] * u[i] + disk[n, 1] * w[i])
            px = centre[b, 0] + (point[0] * affine[0, 0] + point[1] * affine[0, 1] + point[2] * affine[0, 2])
            py = centre[b, 1] + (point[0] * affine[1, 0] + point[1] * affine[1, 1] + point[2] * affine[1, 2])
            pz = centre[b, 2] + (point[0] * affine[2, 0] + point[1] * affine[2, 1] + point[2] * affine[2, 2])
            rx, ry, rz = px - apex[b, 0], py - apex[b, 1], pz - apex[b, 2]
            lat = rx * lateral[b, 0] + ry * lateral[b, 1] + rz * lateral[b, 2]
            ax = rx * axial[b, 0] + ry * axial[b, 1] + rz * axial[b, 2]
            angle = np.arctan2(lat, ax)
            rng = np.hypot(lat, ax)
            if not (abs(angle) <= half_fov and face_radius <= rng <= face_radius + depth and lo_b <= angle <= hi_b):
                continue
            # bone and gas hide what lies behind them (closest distance between the ray apex -> point and each
            # caster's segment); they move down with the anatomy as the bladder does
            shadowed = False
            for c in range(n_casters):
                q0x, q0y, q0z = caster_start[c, 0], caster_start[c, 1], caster_start[c, 2] - drop[b]
                d2x, d2y = caster_end[c, 0] - q0x, caster_end[c, 1] - q0y
                d2z = (caster_end[c, 2] - drop[b]) - q0z
                d1x, d1y, d1z = rx, ry, rz
                r0x, r0y, r0z = apex[b, 0] - q0x, apex[b, 1] - q0y, apex[b, 2] - q0z
                aa = d1x * d1x + d1y * d1y + d1z * d1z
                ee = d2x * d2x + d2y * d2y + d2z * d2z
                ff = d2x * r0x + d2y * r0y + d2z * r0z
                cc = d1x * r0x + d1y * r0y + d1z * r0z
                bb = d1x * d2x + d1y * d2y + d1z * d2z
                s = _unit_clip((bb * ff - cc * ee) / max(aa * ee - bb * bb, 1e-18))
                t = _unit_clip((bb * s + ff) / max(ee, 1e-18))
                s = _unit_clip((bb * t - cc) / max(aa, 1e-18))
                gx = (apex[b, 0] + d1x * s) - (q0x + d2x * t)
                gy = (apex[b, 1] + d1y * s) - (q0y + d2y * t)
                gz = (apex[b, 2] + d1z * s) - (q0z + d2z * t)
                if np.sqrt(gx * gx + gy * gy + gz * gz) < caster_radius[c]:
                    shadowed = True
                    break
            seen += not shadowed
        out[b, 1] = seen / n_disk if cuts else 0.0

        # --- centring of the section's centroid, alignment with the standard plane, coupling
        for i in range(3):
            point[i] = offset * unit_s[i]
        cx = centre[b, 0] + (affine[0, 0] * point[0] + affine[0, 1] * point[1] + affine[0, 2] * point[2]) - apex[b, 0]
        cy = centre[b, 1] + (affine[1, 0] * point[0] + affine[1, 1] * point[1] + affine[1, 2] * point[2]) - apex[b, 1]
        cz = centre[b, 2] + (affine[2, 0] * point[0] + affine[2, 1] * point[1] + affine[2, 2] * point[2]) - apex[b, 2]
        centroid_angle = np.arctan2(
            cx * lateral[b, 0] + cy * lateral[b, 1] + cz * lateral[b, 2],
            cx * axial[b, 0] + cy * axial[b, 1] + cz * axial[b, 2],
        )
        out[b, 2] = 0.5 + 0.5 * np.exp(-0.5 * (centroid_angle / CENTRING_SIGMA) ** 2)
        along = abs(normal[b, 0] * rot[0, 1] + normal[b, 1] * rot[1, 1] + normal[b, 2] * rot[2, 1])
        out[b, 3] = 0.5 + 0.5 * np.exp(-0.5 * (np.arccos(_unit_clip(along)) / ALIGNMENT_SIGMA) ** 2)
        out[b, 4] = max(hi_b - lo_b, 0.0) / (2.0 * half_fov)


def ground_truth_score(phantom: Phantom | str, pose, force) -> QualityScore:
    """Continuous quality score for poses ``(x, y, roll, pitch, yaw)`` [B, 5] and forces [B]."""
    phantom = get_phantom(phantom)
    pose = np.atleast_2d(np.asarray(pose, float))
    force = np.broadcast_to(np.asarray(force, float), pose.shape[:1]).astype(float)
    frame = imaging_frame(phantom, pose, force)
    lo, hi = coupled_arc(phantom, frame, force)
    centre, radii = phantom.deformed_bladder(force)
    probe = phantom.probe
    factors = np.empty((len(force), 5))
    # contiguous frame arrays (the frame's axes are column views): one compiled signature
    frame_arrays = (np.ascontiguousarray(v) for v in (frame.apex, frame.lateral, frame.axial, frame.normal))
    _score_factors(
        *frame_arrays,
        lo,
        hi,
        centre,
        radii,
        np.asarray(phantom.bladder.rotation, float),
        _DISK,
        *_shadow_casters(phantom),
        phantom.anatomy_drop(force),
        probe.half_fov,
        probe.radius,
        probe.depth,
        np.pi * phantom.bladder.radii[0] * phantom.bladder.radii[2],
        factors,
    )
    section, visible, centring, alignment, coupling = factors.T
    in_contact = force >= phantom.min_contact_force
    score = np.where(in_contact, section * visible * centring * alignment * coupling, 0.0)
    return QualityScore(score, section, visible, centring, alignment, coupling, in_contact)


def quality_from_score(score, in_contact) -> np.ndarray:
    """Integer rating 0..5 from a score in [0, 1]: 0 without contact, else 1 + thresholds passed."""
    rating = 1 + np.searchsorted(np.asarray(QUALITY_THRESHOLDS), np.asarray(score), side="right")
    return np.where(in_contact, rating, 0).astype(np.int64)


def ground_truth_quality(phantom: Phantom | str, pose, force):
    """Ground-truth rating in 0..5 for probe ``pose`` (x, y, roll, pitch, yaw) and normal ``force``.

    Arrays are batched on the leading dimension ([B, 5] and [B] -> int array [B]);
    a single pose of shape [5] gives a Python ``int``.
    """
    single = np.ndim(pose) == 1
    result = ground_truth_score(phantom, pose, force)
    rating = quality_from_score(result.score, result.in_contact)
    return int(rating[0]) if single else rating
