"""Synthetic B-mode ultrasound of the phantoms (NumPy, OpenCV and a Numba kernel).

``BModeSimulator(phantom).render(poses, forces)`` returns the images a
micro-convex probe would show at probe poses ``(x, y, roll, pitch, yaw)`` and
normal forces: a pure function of (phantom, pose, force, seed), with no reward
logic. The geometry (fan placement, compression, coupled arc) is the one the
ground-truth quality uses (``probe.imaging_frame``, ``probe.coupled_arc``,
``Phantom.deformed_bladder``), so what the images show agrees with q.

How an image is made
--------------------
1. **Beam space.** ``n_lines`` scanlines fan out from the virtual apex over the
   field of view, each sampled at ``n_samples`` ranges from the array face to the
   imaging depth. Each sample is classified from the phantom's analytic anatomy:
   outside the block, then the structures by precedence (bone and gas first,
   then the compressed bladder, then the other inclusions of
   ``Phantom.inclusions``: ellipsoids, capsules and boxes, each of one tissue
   class), then P1's gel layer or the tissue mimic. Where each structure lies
   along a scanline is solved in closed form once per line (ray-ellipsoid,
   ray-capsule and ray-box intervals), so a sample costs one comparison per
   structure the line meets.
2. **Along each scanline** (Numba kernel, one loop per line): two-way attenuation
   (alpha f, dB/cm/MHz, summed over the tissues crossed), transmission loss at each
   interface (1 - Gamma^2 with Gamma the amplitude reflection coefficient from the
   impedances), specular echoes Gamma (|cos incidence|^4 + floor) that fade at
   oblique incidence, and diffuse scattering from a speckle texture fixed to the
   phantom (two Gaussian fields, in phase and quadrature, trilinearly sampled in
   phantom coordinates). Urine attenuates almost nothing, so tissue behind the
   bladder is brighter than beside it (posterior enhancement); bone reflects and
   attenuates strongly (acoustic shadow); bowel gas reflects almost everything,
   with a fading, banded ring-down behind its wall (reverberation) and a dense
   shadow; the block's bottom and sides meet air.
3. **Coupling.** Scanlines outside the coupled arc carry no echoes, only decaying
   near-field ringing (reverberation in the coupling gap); below the phantom's
   minimum contact force the image is black.
4. **Imaging chain.** A separable Gaussian point-spread blur of the in-phase and
   quadrature fields, envelope detection (their magnitude: Rayleigh speckle),
   time-gain compensation for the nominal tissue attenuation, log compression to
   ``dynamic_range_db`` against a fixed reference level, and scan conversion to a
   Cartesian fan with a precomputed ``cv2.remap`` table.

What the paper leaves open, and what is chosen here
---------------------------------------------------
* The paper uses a real probe; the simulator follows the Telemed MC10-5R10S-3
  class (10 mm radius, 100 degree fan, 12 cm depth, 5 MHz) through ``ProbeSpec``.
* Acoustic values are textbook magnitudes: tissue mimic 0.5 dB/cm/MHz and
  1.63 MRayl, urine 0.002 dB/cm/MHz and 1.50 MRayl, bone 10 dB/cm/MHz and
  7.8 MRayl; the ballistic gel is given 1.45 MRayl so its interface with the
  tissue mimic shows as a bright line, and low scatter so it shows as a dark band.
* Speckle is a texture, not a scatterer simulation (no Field II / k-Wave): a
  periodic 3-D Gaussian field with ``speckle_voxel`` spacing (period 128 voxels,
  19 cm at the default 1.5 mm, so no repeat shows in one image). One voxel size
  serves both the in-plane grain (about the 5 MHz resolution cell after the
  point-spread blur) and the slice thickness: the speckle correlation falls to
  about a quarter over 1 mm of out-of-plane motion (a three-tap elevational
  profile with a finer texture gave the same at three times the cost).
* The image is square, pixels are square, the fan's top edge is at the top row;
  rows below the fan and pixels outside it are black.
* Compression moves the anatomy down by part of the tissue's compression
  (``Phantom.anatomy_drop``), flattens the bladder (``Phantom.deformed_bladder``)
  and depresses P1's gel/tissue interface by the tissue layer's compression; the
  other structures keep their shape and the speckle texture is not deformed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np
from numba import njit, prange

from rus_coach.sim.phantoms import TISSUES, Acoustics, Box, Ellipsoid, Phantom, get_phantom
from rus_coach.sim.probe import ProbeSpec, coupled_arc, imaging_frame

# The images are small: OpenCV's own thread pool only contends with Numba's kernel
# threads there, so it is off (the measurement: docs/performance.md, "Measured once").
cv2.setNumThreads(0)

LABEL_NAMES = (
    "none",
    "tissue",
    "gel",
    "urine",
    "bone",
    "outside",
    "bladder_base",
    "prostate",
    "urethra",
    "seminal_vesicle",
    "bowel",
    "gas",
    "blood",
    "muscle",
    "small_bowel",
)
"""Tissue labels of :meth:`BModeSimulator.render_labels`, by index; inclusions take their tissue's label."""
(
    NONE,
    TISSUE,
    GEL,
    URINE,
    BONE,
    OUTSIDE,
    BLADDER_BASE,
    PROSTATE,
    URETHRA,
    SEMINAL_VESICLE,
    BOWEL,
    GAS,
    BLOOD,
    MUSCLE,
    SMALL_BOWEL,
) = range(len(LABEL_NAMES))

AIR = Acoustics(attenuation_db_cm_mhz=1.0, impedance_mrayl=0.0004, scatter_density=0.0, scatter_strength=0.0)
"""What lies beyond the block (air / table top): a near-total reflector."""

_ELLIPSOID, _CAPSULE, _BOX = 0, 1, 2


@dataclass(frozen=True)
class ImagingConfig:
    """Settings of the B-mode simulator (probe geometry comes from ``ProbeSpec``)."""

    image_size: int = 128
    """Output image height and width (pixels)."""
    n_lines: int = 64
    """Scanlines across the field of view."""
    n_samples: int = 128
    """Samples along each scanline, from the face to the imaging depth."""
    dynamic_range_db: float = 55.0
    """Displayed dynamic range of the log compression (dB)."""
    reference_level_db: float = 26.0
    """Level (dB) above mean tissue speckle that maps to white."""
    speckle_voxel: float = 0.0015
    """Spacing (m) of the speckle texture fixed to the phantom; it also sets the slice
    thickness, hence how fast speckle decorrelates as the plane moves out of itself."""
    psf_axial: float = 0.0004
    """Axial point-spread standard deviation (m)."""
    psf_lateral: float = 0.012
    """Lateral point-spread standard deviation (rad)."""
    specular_gain: float = 120.0
    """Echo amplitude of a normal-incidence interface per unit reflection coefficient (tissue speckle = 1)."""
    oblique_floor: float = 0.05
    """Fraction of a specular echo that survives at grazing incidence (wall roughness)."""
    ringing_gain: float = 1.5
    """Amplitude of near-field ringing on uncoupled scanlines (tissue speckle = 1)."""
    seed: int = 0
    """Seed of the speckle texture."""

    def __post_init__(self) -> None:
        for name in ("image_size", "n_lines", "n_samples"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 16):
                raise ValueError(f"ImagingConfig.{name} must be an int >= 16, got {value!r}")
        for name in ("dynamic_range_db", "speckle_voxel", "psf_axial", "psf_lateral", "specular_gain"):
            if not getattr(self, name) > 0:
                raise ValueError(f"ImagingConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if not 20 <= self.dynamic_range_db <= 80:
            raise ValueError(f"ImagingConfig.dynamic_range_db must be in [20, 80] dB, got {self.dynamic_range_db!r}")
        if not 0 <= self.oblique_floor <= 1 or self.ringing_gain < 0:
            raise ValueError("ImagingConfig.oblique_floor must be in [0, 1] and ringing_gain >= 0")


_TEXTURE = 128  # speckle texture edge (voxels); periodic


@njit(cache=True, fastmath=True, inline="always")
def _blend(tex, c, i0, j0, k0, i1, j1, k1, w):
    """Channel ``c`` of ``tex`` at the cell's eight corners, weighted by ``w`` (w000, w100, w010, w110, w001, w101,
    w011, w111: the corner's index bits i, j, k)."""
    return (
        tex[i0, j0, k0, c] * w[0]
        + tex[i1, j0, k0, c] * w[1]
        + tex[i0, j1, k0, c] * w[2]
        + tex[i1, j1, k0, c] * w[3]
        + tex[i0, j0, k1, c] * w[4]
        + tex[i1, j0, k1, c] * w[5]
        + tex[i0, j1, k1, c] * w[6]
        + tex[i1, j1, k1, c] * w[7]
    )


@njit(cache=True, fastmath=True, inline="always")
def _texture(tex, x, y, z, inv_voxel):
    """Trilinear lookup of the (in-phase, quadrature) speckle texture [n, n, n, 2], periodic (n a power of 2)."""
    u = x * inv_voxel
    v = y * inv_voxel
    w = z * inv_voxel
    fu, fv, fw = np.floor(u), np.floor(v), np.floor(w)
    du, dv, dw = u - fu, v - fv, w - fw
    mask = tex.shape[0] - 1
    i0, j0, k0 = int(fu) & mask, int(fv) & mask, int(fw) & mask
    i1, j1, k1 = (i0 + 1) & mask, (j0 + 1) & mask, (k0 + 1) & mask
    weights = (
        (1 - du) * (1 - dv) * (1 - dw),
        du * (1 - dv) * (1 - dw),
        (1 - du) * dv * (1 - dw),
        du * dv * (1 - dw),
        (1 - du) * (1 - dv) * dw,
        du * (1 - dv) * dw,
        (1 - du) * dv * dw,
        du * dv * dw,
    )
    return _blend(tex, 0, i0, j0, k0, i1, j1, k1, weights), _blend(tex, 1, i0, j0, k0, i1, j1, k1, weights)


@njit(cache=True, fastmath=True, inline="always")
def _sphere_span(wx, wy, wz, dx, dy, dz, r2):
    """Ray parameters (enter, exit) of the unit-speed ray o + t d in a sphere of squared radius r2, w = o - centre."""
    bq = wx * dx + wy * dy + wz * dz
    disc = bq * bq - (wx * wx + wy * wy + wz * wz - r2)
    if disc <= 0.0:
        return np.inf, -np.inf
    s = np.sqrt(disc)
    return -bq - s, -bq + s


@njit(cache=True, fastmath=True, inline="always")
def _capsule_span(ox, oy, oz, dx, dy, dz, a, b, radius):
    """Ray parameters (enter, exit) in the capsule of ``radius`` around segment a-b (convex: one interval)."""
    r2 = radius * radius
    lo, hi = _sphere_span(ox - a[0], oy - a[1], oz - a[2], dx, dy, dz, r2)
    lo2, hi2 = _sphere_span(ox - b[0], oy - b[1], oz - b[2], dx, dy, dz, r2)
    lo, hi = min(lo, lo2), max(hi, hi2)
    ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    length = np.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / length, uy / length, uz / length
    wx, wy, wz = ox - a[0], oy - a[1], oz - a[2]
    du = dx * ux + dy * uy + dz * uz
    wu = wx * ux + wy * uy + wz * uz
    px, py, pz = dx - du * ux, dy - du * uy, dz - du * uz
    qx, qy, qz = wx - wu * ux, wy - wu * uy, wz - wu * uz
    aq = px * px + py * py + pz * pz
    if aq > 1e-12:
        bq = qx * px + qy * py + qz * pz
        disc = bq * bq - aq * (qx * qx + qy * qy + qz * qz - r2)
        if disc > 0.0:
            s = np.sqrt(disc)
            t1, t2 = (-bq - s) / aq, (-bq + s) / aq
            if abs(du) > 1e-12:  # keep the part whose axial coordinate lies on the segment
                ta, tb = -wu / du, (length - wu) / du
                t1, t2 = max(t1, min(ta, tb)), min(t2, max(ta, tb))
            elif not 0.0 <= wu <= length:
                t2 = t1
            if t1 < t2:
                lo, hi = min(lo, t1), max(hi, t2)
    return lo, hi


@njit(cache=True, fastmath=True, inline="always")
def _apply(t, x, y, z):
    """The 3 x 3 matrix ``t`` times (x, y, z) (``t.T`` for its transpose: a view, the same products and sums)."""
    return (
        t[0, 0] * x + t[0, 1] * y + t[0, 2] * z,
        t[1, 0] * x + t[1, 1] * y + t[1, 2] * z,
        t[2, 0] * x + t[2, 1] * y + t[2, 2] * z,
    )


@njit(cache=True, fastmath=True, inline="always")
def _ellipsoid_span(ox, oy, oz, dx, dy, dz, centre, to_sphere):
    """Ray parameters (enter, exit) in the ellipsoid that ``to_sphere`` maps (about ``centre``) onto the unit sphere."""
    sx, sy, sz = _apply(to_sphere, ox - centre[0], oy - centre[1], oz - centre[2])
    ex, ey, ez = _apply(to_sphere, dx, dy, dz)
    aq = ex * ex + ey * ey + ez * ez
    bq = sx * ex + sy * ey + sz * ez
    disc = bq * bq - aq * (sx * sx + sy * sy + sz * sz - 1.0)
    if disc <= 0.0:
        return np.inf, -np.inf
    root = np.sqrt(disc)
    return (-bq - root) / aq, (-bq + root) / aq


@njit(cache=True, fastmath=True, inline="always")
def _box_span(ox, oy, oz, dx, dy, dz, centre, half, axes):
    """Ray parameters (enter, exit) in the box of ``half`` sizes along the rows of ``axes`` around ``centre``."""
    lo, hi = -np.inf, np.inf
    wx, wy, wz = ox - centre[0], oy - centre[1], oz - centre[2]
    for axis in range(3):
        o = axes[axis, 0] * wx + axes[axis, 1] * wy + axes[axis, 2] * wz
        d = axes[axis, 0] * dx + axes[axis, 1] * dy + axes[axis, 2] * dz
        if abs(d) < 1e-12:
            if abs(o) > half[axis]:
                return np.inf, -np.inf
            continue
        t1, t2 = (-half[axis] - o) / d, (half[axis] - o) / d
        lo, hi = max(lo, min(t1, t2)), min(hi, max(t1, t2))
    if lo >= hi:
        return np.inf, -np.inf
    return lo, hi


@njit(cache=True, fastmath=True, parallel=True)
def _trace(
    apex,
    lateral,
    axial,
    lo,
    hi,
    active,
    drop,
    gel_bottom,
    has_gel,
    block,
    kinds,
    start,
    end,
    radius,
    to_sphere,
    shape_label,
    angles,
    ranges,
    step_loss,
    impedance,
    scatter,
    specular_gain,
    oblique_floor,
    ringing_gain,
    gas_label,
    tex,
    inv_voxel,
    spans,
    hits,
    out_i,
    out_q,
    labels,
):
    n_batch, n_lines, n_samples = out_i.shape
    n_shapes = kinds.shape[0]
    face = ranges[0]
    for job in prange(n_batch * n_lines):
        b = job // n_lines
        line = job % n_lines
        theta = angles[line]
        st, ct = np.sin(theta), np.cos(theta)
        dx = st * lateral[b, 0] + ct * axial[b, 0]
        dy = st * lateral[b, 1] + ct * axial[b, 1]
        dz = st * lateral[b, 2] + ct * axial[b, 2]
        coupled = active[b] and lo[b] <= theta <= hi[b]
        # the ray in anatomy coordinates (the anatomy has dropped by drop[b] under the probe's force),
        # and where along it each structure lies: analytic spans, so each sample only compares ranges
        ox, oy, oz = apex[b, 0], apex[b, 1], apex[b, 2] + drop[b]
        for s in range(n_shapes):
            if kinds[s] == 0:
                spans[job, s, 0], spans[job, s, 1] = _ellipsoid_span(ox, oy, oz, dx, dy, dz, start[s], to_sphere[b, s])
            elif kinds[s] == 1:
                spans[job, s, 0], spans[job, s, 1] = _capsule_span(ox, oy, oz, dx, dy, dz, start[s], end[s], radius[s])
            else:  # a box: centre start[s], half sizes end[s], local axes to_sphere[b, s] (rows)
                spans[job, s, 0], spans[job, s, 1] = _box_span(
                    ox, oy, oz, dx, dy, dz, start[s], end[s], to_sphere[b, s]
                )
        # the structures this line meets, in precedence order: only these are compared per sample
        n_hit = 0
        for s in range(n_shapes):
            if spans[job, s, 1] > ranges[0] and spans[job, s, 0] < ranges[n_samples - 1]:
                hits[job, n_hit] = s
                n_hit += 1
        transmit = 1.0  # two-way interface transmission times attenuation so far (amplitude)
        previous = -1
        previous_owner = -1
        ring, ring_start = 0.0, 0.0  # reverberation behind a gas wall: amplitude and where it began
        for k in range(n_samples):
            r = ranges[k]
            px = apex[b, 0] + r * dx
            py = apex[b, 1] + r * dy
            pz = apex[b, 2] + r * dz
            # --- tissue class: the block's walls, then the structures by precedence, then the layers
            owner = -1
            if abs(px) > block[0] or abs(py) > block[1] or pz < -block[2]:
                label = 5
            else:
                label = -1
                for h in range(n_hit):
                    s = hits[job, h]
                    if spans[job, s, 0] <= r < spans[job, s, 1]:
                        label = shape_label[s]
                        owner = s
                        break
                if label < 0:
                    label = 2 if has_gel and pz > gel_bottom[b] else 1
            labels[b, line, k] = label
            if not coupled:
                out_q[b, line, k] = 0.0
                if active[b]:
                    depth = (r - face) * 1000.0  # mm
                    out_i[b, line, k] = ringing_gain * np.exp(-depth / 3.0) * (0.55 + 0.45 * np.cos(depth * 5.2))
                else:
                    out_i[b, line, k] = 0.0
                previous, previous_owner = label, owner
                continue
            echo = 0.0
            if previous >= 0 and label != previous:
                z1, z2 = impedance[previous], impedance[label]
                gamma = abs(z2 - z1) / (z2 + z1)
                # surface normal of the structure entered (or left), for the incidence angle
                s = owner if owner >= 0 else previous_owner
                if label == 5 or previous == 5:
                    nx = 1.0 if abs(px) > block[0] else 0.0
                    ny = 1.0 if abs(py) > block[1] else 0.0
                    nz = 1.0 if pz < -block[2] else 0.0
                elif s >= 0 and kinds[s] == 0:  # gradient of |T (p - c)|^2: T^T T (p - c)
                    t = to_sphere[b, s]
                    sx, sy, sz = _apply(t, px - start[s, 0], py - start[s, 1], pz + drop[b] - start[s, 2])
                    nx, ny, nz = _apply(t.T, sx, sy, sz)
                elif s >= 0 and kinds[s] == 2:
                    t = to_sphere[b, s]
                    wx, wy, wz = px - start[s, 0], py - start[s, 1], pz + drop[b] - start[s, 2]
                    face_axis, closest = 0, -1.0
                    for axis in range(3):
                        rel = abs(t[axis, 0] * wx + t[axis, 1] * wy + t[axis, 2] * wz) / end[s, axis]
                        if rel > closest:
                            face_axis, closest = axis, rel
                    nx, ny, nz = t[face_axis, 0], t[face_axis, 1], t[face_axis, 2]
                elif s >= 0:
                    ux, uy, uz = end[s, 0] - start[s, 0], end[s, 1] - start[s, 1], end[s, 2] - start[s, 2]
                    wx, wy, wz = px - start[s, 0], py - start[s, 1], pz + drop[b] - start[s, 2]
                    u = (wx * ux + wy * uy + wz * uz) / (ux * ux + uy * uy + uz * uz)
                    u = min(max(u, 0.0), 1.0)
                    nx, ny, nz = wx - u * ux, wy - u * uy, wz - u * uz
                else:
                    nx, ny, nz = 0.0, 0.0, 1.0
                norm = np.sqrt(nx * nx + ny * ny + nz * nz) + 1e-12
                cos_inc = abs(nx * dx + ny * dy + nz * dz) / norm
                cos2 = cos_inc * cos_inc
                echo = specular_gain * gamma * (cos2 * cos2 * (1.0 - oblique_floor) + oblique_floor) * transmit
                transmit *= 1.0 - gamma * gamma
            if label == gas_label and previous != gas_label:
                ring, ring_start = echo, r
            elif label != gas_label:
                ring = 0.0
            transmit *= step_loss[label]  # two-way attenuation over this sample
            amplitude = transmit * scatter[label]
            speckle_i, speckle_q = _texture(tex, px, py, pz, inv_voxel)
            if ring > 0.0:  # ring-down: the echo bounces inside the gas wall, a bright, fading, banded tail
                depth = (r - ring_start) * 1000.0  # mm
                echo += 0.08 * ring * np.exp(-depth / 3.0) * (0.6 + 0.4 * np.cos(depth * 2.5)) * (k > 0)
            out_i[b, line, k] = echo + amplitude * speckle_i
            out_q[b, line, k] = amplitude * speckle_q
            previous, previous_owner = label, owner


class BModeSimulator:
    """Batched B-mode images of ``phantom``.

    Args:
        phantom: phantom (or its name) to image; its ``probe`` sets the transducer.
        image_size: output height and width (pixels); shorthand for ``ImagingConfig.image_size``.
        probe: optional transducer replacing the phantom's (imaging geometry only).
        config: the remaining imaging settings.
    """

    def __init__(
        self,
        phantom: Phantom | str,
        image_size: int | None = None,
        probe: ProbeSpec | None = None,
        config: ImagingConfig | None = None,
    ) -> None:
        phantom = get_phantom(phantom)
        if probe is not None:
            phantom = replace(phantom, probe=probe)
        config = config or ImagingConfig()
        if image_size is not None:
            config = replace(config, image_size=image_size)
        self.phantom, self.config = phantom, config
        spec = phantom.probe
        self.angles = np.linspace(-spec.half_fov, spec.half_fov, config.n_lines)
        self.ranges = spec.radius + np.linspace(0.0, spec.depth, config.n_samples)
        media = [
            AIR,
            phantom.layers[-1].acoustics,
            phantom.layers[0].acoustics,
            phantom.bladder.acoustics,
            phantom.bone.acoustics,
            AIR,
        ]  # indexed by label
        media += [TISSUES[name] for name in LABEL_NAMES[len(media) :]]
        self._shapes = _shape_table(phantom)
        dr_cm = (self.ranges[1] - self.ranges[0]) * 100.0
        # amplitude kept after crossing one sample twice (down and back): 10^(-2 alpha f dr / 20)
        self._step_loss = 10.0 ** (
            -2.0 * np.array([m.attenuation_db_cm_mhz for m in media]) * spec.frequency_mhz * dr_cm / 20.0
        )
        self._impedance = np.array([m.impedance_mrayl for m in media])
        rng = np.random.default_rng(config.seed)
        self._texture = rng.standard_normal((_TEXTURE,) * 3 + (2,)).astype(np.float32)
        self._sigma_samples = config.psf_axial / (self.ranges[1] - self.ranges[0])
        self._sigma_lines = config.psf_lateral / (self.angles[1] - self.angles[0])
        # scale scatter so that blurred tissue speckle has unit mean envelope
        self._scatter = np.array([np.sqrt(m.scatter_density) * m.scatter_strength for m in media])
        self._scatter *= 1.0 / self._speckle_mean()
        # time-gain compensation for the nominal tissue attenuation (two-way)
        depth_cm = (self.ranges - spec.radius) * 100.0
        self._tgc_f32 = (10.0 ** (2.0 * TISSUE_ATTENUATION * spec.frequency_mhz * depth_cm / 20.0)).astype(np.float32)
        self._map_x, self._map_y, self.pixel_size = self._scan_conversion_maps()
        self._block = np.array([phantom.block_size[0] / 2, phantom.block_size[1] / 2, phantom.block_size[2]])

    # ------------------------------------------------------------------ setup helpers
    def _speckle_mean(self) -> float:
        """Mean envelope of unit-scatter speckle after the point-spread blur (measured once)."""
        rng = np.random.default_rng(self.config.seed + 1)
        field_i = rng.standard_normal((256, 256)).astype(np.float32)
        field_q = rng.standard_normal((256, 256)).astype(np.float32)
        env = np.hypot(self._blur(field_i), self._blur(field_q))
        return float(env.mean())

    def _blur(self, beam: np.ndarray) -> np.ndarray:
        return cv2.GaussianBlur(
            beam, (0, 0), sigmaX=self._sigma_samples, sigmaY=self._sigma_lines, borderType=cv2.BORDER_CONSTANT
        )

    def _scan_conversion_maps(self):
        """Pixel -> (sample, line) lookup for cv2.remap; the fan's top at row 0, square pixels."""
        spec, size = self.phantom.probe, self.config.image_size
        r_max = spec.radius + spec.depth
        width = 2.0 * r_max * np.sin(spec.half_fov)
        top = spec.radius * np.cos(spec.half_fov)
        height = r_max - top
        pixel = max(width, height) / size
        cols = (np.arange(size) + 0.5 - size / 2) * pixel
        rows = top + (np.arange(size) + 0.5) * pixel
        lateral, depth = np.meshgrid(cols, rows)
        theta = np.arctan2(lateral, depth)
        rng = np.hypot(lateral, depth)
        line = (theta - self.angles[0]) / (self.angles[1] - self.angles[0])
        sample = (rng - self.ranges[0]) / (self.ranges[1] - self.ranges[0])
        outside = (line < 0) | (line > len(self.angles) - 1) | (sample < 0) | (sample > len(self.ranges) - 1)
        line[outside] = -10.0
        sample[outside] = -10.0
        return sample.astype(np.float32), line.astype(np.float32), pixel

    # ------------------------------------------------------------------ rendering
    def _beam(self, poses, forces):
        poses = np.atleast_2d(np.asarray(poses, float))
        forces = np.broadcast_to(np.asarray(forces, float), poses.shape[:1]).astype(float)
        phantom = self.phantom
        frame = imaging_frame(phantom, poses, forces)
        lo, hi = coupled_arc(phantom, frame, forces)
        _, radii = phantom.deformed_bladder(forces)
        shapes = self._shapes
        to_sphere = np.repeat(shapes.to_sphere[None], len(poses), axis=0)
        # the bladder (shape 0 of its kind) flattens under force: diag(1/r) R^T per image
        to_sphere[:, shapes.bladder] = phantom.bladder.rotation.T[None] / radii[:, :, None]
        gel_bottom = -forces / phantom.layers[-1].stiffness
        n = len(poses)
        shape = (n, self.config.n_lines, self.config.n_samples)
        out_i, out_q = np.empty(shape, np.float32), np.empty(shape, np.float32)
        labels = np.empty(shape, np.uint8)
        spans = np.empty((n * self.config.n_lines, len(shapes.kinds), 2))
        hits = np.empty((n * self.config.n_lines, len(shapes.kinds)), np.int64)
        _trace(
            frame.apex,
            frame.lateral,
            frame.axial,
            lo,
            hi,
            forces >= phantom.min_contact_force,
            phantom.anatomy_drop(forces),
            gel_bottom,
            len(phantom.layers) > 1,
            self._block,
            shapes.kinds,
            shapes.start,
            shapes.end,
            shapes.radius,
            np.ascontiguousarray(to_sphere),
            shapes.labels,
            self.angles,
            self.ranges,
            self._step_loss,
            self._impedance,
            self._scatter,
            self.config.specular_gain,
            self.config.oblique_floor,
            self.config.ringing_gain,
            GAS,
            self._texture,
            1.0 / self.config.speckle_voxel,
            spans,
            hits,
            out_i,
            out_q,
            labels,
        )
        return out_i, out_q, labels

    def envelope(self, poses, forces) -> np.ndarray:
        """Detected, time-gain-compensated echo envelope in beam space [B, n_lines, n_samples]."""
        out_i, out_q, _ = self._beam(poses, forces)
        # one blur call for the whole batch: images stacked along the line axis,
        # separated by zero lines wider than the kernel so they do not mix
        n, lines, samples = out_i.shape
        gap = int(np.ceil(4 * self._sigma_lines)) + 1
        stacked = np.zeros((2, n, lines + gap, samples), np.float32)
        stacked[0, :, :lines], stacked[1, :, :lines] = out_i, out_q
        blurred_i = self._blur(stacked[0].reshape(-1, samples)).reshape(n, lines + gap, samples)[:, :lines]
        blurred_q = self._blur(stacked[1].reshape(-1, samples)).reshape(n, lines + gap, samples)[:, :lines]
        return np.hypot(blurred_i, blurred_q) * self._tgc_f32

    def render(self, poses, forces) -> np.ndarray:
        """B-mode images uint8 [B, H, W] for poses [B, 5] = (x, y, roll, pitch, yaw) and forces [B]."""
        env = self.envelope(poses, forces)
        dr = self.config.dynamic_range_db
        # log compression: reference_level_db above mean tissue speckle is white, dr below it black
        scale = np.float32(255.0 / dr * 20.0)
        offset = np.float32((dr - self.config.reference_level_db) * 255.0 / dr)
        grey = np.log10(np.maximum(env, np.float32(1e-6))) * scale + offset
        np.clip(grey, 0.0, 255.0, out=grey)
        return np.stack([self._scan_convert(g, cv2.INTER_LINEAR) for g in grey]).round().astype(np.uint8)

    def render_labels(self, poses, forces) -> np.ndarray:
        """Tissue labels uint8 [B, H, W] of the same imaging plane (see ``LABEL_NAMES``); 0 outside the fan."""
        _, _, labels = self._beam(poses, forces)
        return np.stack([self._scan_convert(lab, cv2.INTER_NEAREST) for lab in labels])

    def _scan_convert(self, beam: np.ndarray, interpolation: int) -> np.ndarray:
        # beam is [lines, samples]: remap's x indexes samples (columns), y indexes lines (rows)
        return cv2.remap(beam, self._map_x, self._map_y, interpolation, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    @property
    def fan_mask(self) -> np.ndarray:
        """[H, W] bool: the pixels inside the fan (the rest of every image is black)."""
        return self._map_x >= 0

    def coupled_fraction(self, poses, forces) -> np.ndarray:
        """Fraction [B] of scanlines that are coupled (0 without contact)."""
        poses = np.atleast_2d(np.asarray(poses, float))
        forces = np.broadcast_to(np.asarray(forces, float), poses.shape[:1])
        lo, hi = coupled_arc(self.phantom, imaging_frame(self.phantom, poses, forces), forces)
        inside = (self.angles[None] >= lo[:, None]) & (self.angles[None] <= hi[:, None])
        return np.where(forces >= self.phantom.min_contact_force, inside.mean(-1), 0.0)


class _ShapeTable(NamedTuple):
    """The phantom's structures as flat arrays for the kernel, in precedence order."""

    kinds: np.ndarray
    """[S] int: 0 ellipsoid, 1 capsule, 2 box."""
    start: np.ndarray
    """[S, 3] ellipsoid or box centre, or capsule start (anatomy frame, m)."""
    end: np.ndarray
    """[S, 3] capsule end, or box half sizes (unused for ellipsoids)."""
    radius: np.ndarray
    """[S] capsule radius (unused for ellipsoids)."""
    to_sphere: np.ndarray
    """[S, 3, 3] ellipsoid map to the unit sphere, diag(1/r) R^T; a box's axes as rows, R^T; identity for capsules."""
    labels: np.ndarray
    """[S] uint8 tissue label of each structure."""
    bladder: int
    """Index of the bladder, whose map changes with force."""


def _shape_table(phantom: Phantom) -> _ShapeTable:
    """Opaque structures first (nothing shows through bone or gas), then the bladder, then the rest."""
    inclusions = phantom.inclusions
    opaque = [item for item in inclusions if item.opaque]
    ordered = opaque + [None] + [item for item in inclusions if not item.opaque]
    kinds, start, end, radius, to_sphere, labels = [], [], [], [], [], []
    for item in ordered:
        shape = phantom.bladder if item is None else item.shape
        label = URINE if item is None else LABEL_NAMES.index(item.tissue)
        labels.append(label)
        if isinstance(shape, Box):
            kinds.append(_BOX)
            start.append(shape.centre)
            end.append(shape.half_size)
            radius.append(0.0)
            to_sphere.append(shape.rotation.T)
        elif isinstance(shape, Ellipsoid):
            kinds.append(_ELLIPSOID)
            start.append(shape.centre)
            end.append(shape.centre)
            radius.append(0.0)
            to_sphere.append(shape.rotation.T / np.asarray(shape.radii, float)[:, None])
        else:
            a, b = shape.ends
            kinds.append(_CAPSULE)
            start.append(a)
            end.append(b)
            radius.append(shape.radius)
            to_sphere.append(np.eye(3))
    return _ShapeTable(
        np.array(kinds, np.int64),
        np.array(start, float),
        np.array(end, float),
        np.array(radius, float),
        np.array(to_sphere, float),
        np.array(labels, np.uint8),
        ordered.index(None),
    )


TISSUE_ATTENUATION = 0.5
"""Nominal tissue attenuation (dB/cm/MHz) that time-gain compensation undoes."""
