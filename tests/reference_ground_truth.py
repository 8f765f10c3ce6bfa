"""The ground-truth score as vectorised NumPy formulas over the batch: the oracle that
``rus_coach.sim.ground_truth``'s per-pose kernel is tested against (the same factors, the same order)."""

from __future__ import annotations

import numpy as np

from rus_coach.sim.ground_truth import _DISK, ALIGNMENT_SIGMA, CENTRING_SIGMA, QualityScore
from rus_coach.sim.phantoms import Bar, Phantom, get_phantom
from rus_coach.sim.probe import coupled_arc, imaging_frame


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Dot products over the last axis (3): the sum in ``np.sum``'s order, without its overhead on small axes."""
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross products over the last axis (3), in ``np.cross``'s arithmetic without its overhead."""
    out = np.empty(np.broadcast_shapes(u.shape, v.shape))
    out[..., 0] = u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1]
    out[..., 1] = u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2]
    out[..., 2] = u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return out


def _apply(matrices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``matrices`` [B, 3, 3] applied to ``points`` [B, N, 3] (``einsum('bij,bnj->bni')``, summed in its order)."""
    m = matrices[:, None]
    return points[..., 0:1] * m[..., 0] + points[..., 1:2] * m[..., 1] + points[..., 2:3] * m[..., 2]


def _unit_clip(x: np.ndarray) -> np.ndarray:
    return np.minimum(np.maximum(x, 0.0), 1.0)


def _segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Closest distance between segments p0-p1 and q0-q1 (broadcast over leading dims)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    denom = np.maximum(a * e - b * b, 1e-18)
    s = _unit_clip((b * f - c * e) / denom)
    t = _unit_clip((b * s + f) / np.maximum(e, 1e-18))
    s = _unit_clip((b * t - c) / np.maximum(a, 1e-18))
    diff = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.sqrt(_dot(diff, diff))


def _shadow_casters(phantom: Phantom) -> list[Bar]:
    """The opaque inclusions (bone, gas): Bars, as ``Inclusion`` requires."""
    return [item.shape for item in phantom.inclusions if item.opaque]


def reference_score(phantom: Phantom | str, pose, force) -> QualityScore:
    """Continuous quality score for poses ``(x, y, roll, pitch, yaw)`` [B, 5] and forces [B]."""
    phantom = get_phantom(phantom)
    pose = np.atleast_2d(np.asarray(pose, float))
    force = np.broadcast_to(np.asarray(force, float), pose.shape[:1]).astype(float)
    frame = imaging_frame(phantom, pose, force)
    probe = phantom.probe
    half_fov = probe.half_fov

    # --- cut of the (compressed) bladder by the imaging plane, in the ellipsoid's unit-sphere space
    centre, radii = phantom.deformed_bladder(force)
    rot = phantom.bladder.rotation
    affine = rot[None] * radii[:, None, :]  # M = R diag(radii): sphere -> phantom
    normal_s = np.einsum("bji,bj->bi", affine, frame.normal)  # plane normal in sphere space (M^T n)
    norm_s = np.linalg.norm(normal_s, axis=-1)
    unit_s = normal_s / norm_s[:, None]
    offset = np.einsum("bi,bi->b", frame.normal, frame.apex - centre) / norm_s
    cuts = np.abs(offset) < 1.0
    rho = np.sqrt(np.clip(1.0 - offset**2, 0.0, None))
    # area: pi rho^2 in sphere space, scaled by |det M| |M^-T n_s| (Nanson's formula)
    inv_t = np.linalg.inv(np.swapaxes(affine, -1, -2))
    area_scale = np.prod(radii, -1) * np.linalg.norm(np.einsum("bij,bj->bi", inv_t, unit_s), axis=-1)
    area = np.pi * rho**2 * area_scale
    reference_area = np.pi * phantom.bladder.radii[0] * phantom.bladder.radii[2]
    section = np.where(cuts, np.clip(area / reference_area, 0.0, 1.0), 0.0)

    # --- sample the cut disk and map it into the imaging plane
    helper = np.where(np.abs(unit_s[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    u = _cross(unit_s, helper)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    w = _cross(unit_s, u)
    pts_s = offset[:, None, None] * unit_s[:, None, :] + rho[:, None, None] * (
        _DISK[None, :, :1] * u[:, None, :] + _DISK[None, :, 1:] * w[:, None, :]
    )
    pts = centre[:, None, :] + _apply(affine, pts_s)
    rel = pts - frame.apex[:, None, :]
    lat = _dot(rel, frame.lateral[:, None, :])
    ax = _dot(rel, frame.axial[:, None, :])
    angle = np.arctan2(lat, ax)
    rng = np.hypot(lat, ax)

    # --- coupling: scanlines within the coupled arc, shifted by the in-plane tilt
    lo, hi = coupled_arc(phantom, frame, force)
    coupling = np.clip(hi - lo, 0.0, None) / (2.0 * half_fov)

    in_fan = (np.abs(angle) <= half_fov) & (rng >= probe.radius) & (rng <= probe.radius + probe.depth)
    coupled = (angle >= lo[:, None]) & (angle <= hi[:, None])
    # bone and gas hide what lies behind them; they move down with the anatomy as the bladder does
    drop = np.zeros((len(force), 1, 3))
    drop[:, 0, 2] = phantom.anatomy_drop(force)
    shadowed = np.zeros(pts.shape[:2], bool)
    for caster in _shadow_casters(phantom):
        a, b = caster.ends
        shadowed |= _segment_distance(frame.apex[:, None, :], pts, a - drop, b - drop) < caster.radius
    visible = np.where(cuts, np.mean(in_fan & coupled & ~shadowed, axis=-1), 0.0)

    # --- centring of the section's centroid, alignment with the standard plane
    centroid = centre + np.einsum("bij,bj->bi", affine, offset[:, None] * unit_s) - frame.apex
    centroid_angle = np.arctan2(np.sum(centroid * frame.lateral, -1), np.sum(centroid * frame.axial, -1))
    centring = 0.5 + 0.5 * np.exp(-0.5 * (centroid_angle / CENTRING_SIGMA) ** 2)
    standard_normal = rot[:, 1]
    misalign = np.arccos(np.clip(np.abs(frame.normal @ standard_normal), 0.0, 1.0))
    alignment = 0.5 + 0.5 * np.exp(-0.5 * (misalign / ALIGNMENT_SIGMA) ** 2)

    in_contact = force >= phantom.min_contact_force
    score = np.where(in_contact, section * visible * centring * alignment * coupling, 0.0)
    return QualityScore(score, section, visible, centring, alignment, coupling, in_contact)
