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
   imaging depth. Each sample is classified from the phantom's analytic anatomy
   (tissue, gel, urine in the compressed bladder, the hyperechoic bladder base,
   bone, outside the block).
2. **Along each scanline** (Numba kernel, one loop per line): two-way attenuation
   (alpha f, dB/cm/MHz, summed over the tissues crossed), transmission loss at each
   interface (1 - Gamma^2 with Gamma the amplitude reflection coefficient from the
   impedances), specular echoes Gamma (|cos incidence|^4 + floor) that fade at
   oblique incidence, and diffuse scattering from a speckle texture fixed to the
   phantom (two Gaussian fields, in phase and quadrature, trilinearly sampled in
   phantom coordinates). Urine attenuates almost nothing, so tissue behind the
   bladder is brighter than beside it (posterior enhancement); bone reflects and
   attenuates strongly (acoustic shadow); the block's bottom and sides meet air.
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
* Compression only moves and flattens the bladder (``Phantom.deformed_bladder``)
  and depresses P1's gel/tissue interface by the tissue layer's compression; the
  speckle texture is not deformed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from numba import njit, prange

from rus_coach.envs.phantoms import Acoustics, Phantom, get_phantom
from rus_coach.envs.probe import ProbeSpec, coupled_arc, imaging_frame

# The images are small (a few hundred microseconds of OpenCV work each): OpenCV's
# own thread pool only contends with Numba's kernel threads there, halving
# throughput on two cores (measured: 8.4 -> 4.2 ms per batch of 16), so it is off.
cv2.setNumThreads(0)

LABEL_NAMES = ("none", "tissue", "gel", "urine", "bone", "outside", "bladder_base")
"""Tissue labels of :meth:`BModeSimulator.render_labels`, by index."""
NONE, TISSUE, GEL, URINE, BONE, OUTSIDE, BLADDER_BASE = range(7)

AIR = Acoustics(attenuation_db_cm_mhz=1.0, impedance_mrayl=0.0004, scatter_density=0.0, scatter_strength=0.0)
"""What lies beyond the block (air / table top): a near-total reflector."""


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
    w000 = (1 - du) * (1 - dv) * (1 - dw)
    w100 = du * (1 - dv) * (1 - dw)
    w010 = (1 - du) * dv * (1 - dw)
    w110 = du * dv * (1 - dw)
    w001 = (1 - du) * (1 - dv) * dw
    w101 = du * (1 - dv) * dw
    w011 = (1 - du) * dv * dw
    w111 = du * dv * dw
    a = (tex[i0, j0, k0, 0] * w000 + tex[i1, j0, k0, 0] * w100 + tex[i0, j1, k0, 0] * w010
         + tex[i1, j1, k0, 0] * w110 + tex[i0, j0, k1, 0] * w001 + tex[i1, j0, k1, 0] * w101
         + tex[i0, j1, k1, 0] * w011 + tex[i1, j1, k1, 0] * w111)
    b = (tex[i0, j0, k0, 1] * w000 + tex[i1, j0, k0, 1] * w100 + tex[i0, j1, k0, 1] * w010
         + tex[i1, j1, k0, 1] * w110 + tex[i0, j0, k1, 1] * w001 + tex[i1, j0, k1, 1] * w101
         + tex[i0, j1, k1, 1] * w011 + tex[i1, j1, k1, 1] * w111)
    return a, b


@njit(cache=True, fastmath=True, parallel=True)
def _trace(apex, lateral, axial, lo, hi, active, centre, to_sphere, gel_bottom, has_gel,
           block, bone_a, bone_b, bone_r, mark_a, mark_b, mark_r, angles, ranges, step_loss, impedance, scatter,
           specular_gain, oblique_floor, ringing_gain, tex, inv_voxel, out_i, out_q, labels):
    n_batch, n_lines, n_samples = out_i.shape
    face = ranges[0]
    bone_d = bone_b - bone_a
    bone_len2 = bone_d[0] ** 2 + bone_d[1] ** 2 + bone_d[2] ** 2
    mark_d = mark_b - mark_a
    mark_len2 = mark_d[0] ** 2 + mark_d[1] ** 2 + mark_d[2] ** 2
    for job in prange(n_batch * n_lines):
        b = job // n_lines
        line = job % n_lines
        theta = angles[line]
        st, ct = np.sin(theta), np.cos(theta)
        dx = st * lateral[b, 0] + ct * axial[b, 0]
        dy = st * lateral[b, 1] + ct * axial[b, 1]
        dz = st * lateral[b, 2] + ct * axial[b, 2]
        coupled = active[b] and lo[b] <= theta <= hi[b]
        transmit = 1.0  # two-way interface transmission times attenuation so far (amplitude)
        previous = -1
        for k in range(n_samples):
            r = ranges[k]
            px = apex[b, 0] + r * dx
            py = apex[b, 1] + r * dy
            pz = apex[b, 2] + r * dz
            # --- tissue class from the analytic anatomy
            ex = px - centre[b, 0]
            ey = py - centre[b, 1]
            ez = pz - centre[b, 2]
            sx = to_sphere[b, 0, 0] * ex + to_sphere[b, 0, 1] * ey + to_sphere[b, 0, 2] * ez
            sy = to_sphere[b, 1, 0] * ex + to_sphere[b, 1, 1] * ey + to_sphere[b, 1, 2] * ez
            sz = to_sphere[b, 2, 0] * ex + to_sphere[b, 2, 1] * ey + to_sphere[b, 2, 2] * ez
            t = ((px - bone_a[0]) * bone_d[0] + (py - bone_a[1]) * bone_d[1] + (pz - bone_a[2]) * bone_d[2]) / bone_len2
            t = min(max(t, 0.0), 1.0)
            qx = px - bone_a[0] - t * bone_d[0]
            qy = py - bone_a[1] - t * bone_d[1]
            qz = pz - bone_a[2] - t * bone_d[2]
            t = ((px - mark_a[0]) * mark_d[0] + (py - mark_a[1]) * mark_d[1] + (pz - mark_a[2]) * mark_d[2]) / mark_len2
            t = min(max(t, 0.0), 1.0)
            mx = px - mark_a[0] - t * mark_d[0]
            my = py - mark_a[1] - t * mark_d[1]
            mz = pz - mark_a[2] - t * mark_d[2]
            if abs(px) > block[0] or abs(py) > block[1] or pz < -block[2]:
                label = 5
            elif qx * qx + qy * qy + qz * qz < bone_r * bone_r:
                label = 4
            elif sx * sx + sy * sy + sz * sz < 1.0:
                label = 3
            elif mx * mx + my * my + mz * mz < mark_r * mark_r:
                label = 6
            elif has_gel and pz > gel_bottom[b]:
                label = 2
            else:
                label = 1
            labels[b, line, k] = label
            if not coupled:
                out_q[b, line, k] = 0.0
                if active[b]:
                    depth = (r - face) * 1000.0  # mm
                    out_i[b, line, k] = ringing_gain * np.exp(-depth / 3.0) * (0.55 + 0.45 * np.cos(depth * 5.2))
                else:
                    out_i[b, line, k] = 0.0
                continue
            echo = 0.0
            if previous >= 0 and label != previous:
                z1, z2 = impedance[previous], impedance[label]
                gamma = abs(z2 - z1) / (z2 + z1)
                # surface normal of the structure crossed, for the incidence angle
                if label == 3 or previous == 3:
                    nx = to_sphere[b, 0, 0] * sx + to_sphere[b, 1, 0] * sy + to_sphere[b, 2, 0] * sz
                    ny = to_sphere[b, 0, 1] * sx + to_sphere[b, 1, 1] * sy + to_sphere[b, 2, 1] * sz
                    nz = to_sphere[b, 0, 2] * sx + to_sphere[b, 1, 2] * sy + to_sphere[b, 2, 2] * sz
                elif label == 4 or previous == 4:
                    nx, ny, nz = qx, qy, qz
                elif label == 6 or previous == 6:
                    nx, ny, nz = mx, my, mz
                elif label == 5 or previous == 5:
                    nx = 1.0 if abs(px) > block[0] else 0.0
                    ny = 1.0 if abs(py) > block[1] else 0.0
                    nz = 1.0 if pz < -block[2] else 0.0
                else:
                    nx, ny, nz = 0.0, 0.0, 1.0
                norm = np.sqrt(nx * nx + ny * ny + nz * nz) + 1e-12
                cos_inc = abs(nx * dx + ny * dy + nz * dz) / norm
                cos2 = cos_inc * cos_inc
                echo = specular_gain * gamma * (cos2 * cos2 * (1.0 - oblique_floor) + oblique_floor) * transmit
                transmit *= 1.0 - gamma * gamma
            transmit *= step_loss[label]  # two-way attenuation over this sample
            amplitude = transmit * scatter[label]
            speckle_i, speckle_q = _texture(tex, px, py, pz, inv_voxel)
            out_i[b, line, k] = echo + amplitude * speckle_i
            out_q[b, line, k] = amplitude * speckle_q
            previous = label


class BModeSimulator:
    """Batched B-mode images of ``phantom``.

    Args:
        phantom: phantom (or its name) to image; its ``probe`` sets the transducer.
        image_size: output height and width (pixels); shorthand for ``ImagingConfig.image_size``.
        probe: optional transducer replacing the phantom's (imaging geometry only).
        config: the remaining imaging settings.
    """

    def __init__(self, phantom: Phantom | str, image_size: int | None = None, probe: ProbeSpec | None = None,
                 config: ImagingConfig | None = None) -> None:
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
        media = [AIR, phantom.layers[-1].acoustics, phantom.layers[0].acoustics, phantom.bladder.acoustics,
                 phantom.bone.acoustics, AIR, phantom.landmark.acoustics]  # indexed by label
        dr_cm = (self.ranges[1] - self.ranges[0]) * 100.0
        # amplitude kept after crossing one sample twice (down and back): 10^(-2 alpha f dr / 20)
        self._step_loss = 10.0 ** (-2.0 * np.array([m.attenuation_db_cm_mhz for m in media])
                                   * spec.frequency_mhz * dr_cm / 20.0)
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
        self._bone_a, self._bone_b = _bar_ends(phantom.bone)
        self._mark_a, self._mark_b = _bar_ends(phantom.landmark)

    # ------------------------------------------------------------------ setup helpers
    def _speckle_mean(self) -> float:
        """Mean envelope of unit-scatter speckle after the point-spread blur (measured once)."""
        rng = np.random.default_rng(self.config.seed + 1)
        field_i = rng.standard_normal((256, 256)).astype(np.float32)
        field_q = rng.standard_normal((256, 256)).astype(np.float32)
        env = np.hypot(self._blur(field_i), self._blur(field_q))
        return float(env.mean())

    def _blur(self, beam: np.ndarray) -> np.ndarray:
        return cv2.GaussianBlur(beam, (0, 0), sigmaX=self._sigma_samples, sigmaY=self._sigma_lines,
                                borderType=cv2.BORDER_CONSTANT)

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
        centre, radii = phantom.deformed_bladder(forces)
        rot = phantom.bladder.rotation
        to_sphere = np.ascontiguousarray((rot.T[None] / radii[:, :, None]))  # diag(1/r) R^T
        base = phantom.layers[-1]
        gel_bottom = -forces / base.stiffness
        n = len(poses)
        shape = (n, self.config.n_lines, self.config.n_samples)
        out_i, out_q = np.empty(shape, np.float32), np.empty(shape, np.float32)
        labels = np.empty(shape, np.uint8)
        _trace(frame.apex, frame.lateral, frame.axial, lo, hi, forces >= phantom.min_contact_force,
               centre, to_sphere, gel_bottom, len(phantom.layers) > 1, self._block, self._bone_a, self._bone_b,
               phantom.bone.radius, self._mark_a, self._mark_b, phantom.landmark.radius, self.angles, self.ranges, self._step_loss, self._impedance, self._scatter,
               self.config.specular_gain, self.config.oblique_floor,
               self.config.ringing_gain, self._texture, 1.0 / self.config.speckle_voxel,
               out_i, out_q, labels)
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
        return cv2.remap(beam, self._map_x, self._map_y, interpolation, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=0)

    def coupled_fraction(self, poses, forces) -> np.ndarray:
        """Fraction [B] of scanlines that are coupled (0 without contact)."""
        poses = np.atleast_2d(np.asarray(poses, float))
        forces = np.broadcast_to(np.asarray(forces, float), poses.shape[:1])
        lo, hi = coupled_arc(self.phantom, imaging_frame(self.phantom, poses, forces), forces)
        inside = (self.angles[None] >= lo[:, None]) & (self.angles[None] <= hi[:, None])
        return np.where(forces >= self.phantom.min_contact_force, inside.mean(-1), 0.0)


def _bar_ends(bar) -> tuple[np.ndarray, np.ndarray]:
    direction = np.asarray(bar.direction, float) / np.linalg.norm(bar.direction)
    return np.asarray(bar.centre) - bar.half_length * direction, np.asarray(bar.centre) + bar.half_length * direction


TISSUE_ATTENUATION = 0.5
"""Nominal tissue attenuation (dB/cm/MHz) that time-gain compensation undoes."""
