"""Batched rigid-body geometry helpers (NumPy) shared by the simulator parts.

Conventions used across rus_coach:
    * The *phantom frame* (also MuJoCo's world frame) has its origin at the centre
      of P0's top surface, x along the phantom's length, y across it, z up.
    * A probe orientation (roll, pitch, yaw) is the extrinsic x-y-z rotation
      ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` applied to the *scanning frame*
      ``PROBE_BASE``: probe axis (beam direction) pointing down (-z), array
      lateral direction along +x, elevation along -y. So roll tilts the imaging
      plane out of plane, pitch rocks the beam inside the plane, yaw turns the
      plane about the vertical.
"""

from __future__ import annotations

import numpy as np

#: Rotation from the probe-tip frame (x lateral, y elevation, z beam) to the phantom
#: frame at zero roll/pitch/yaw: the beam points down, the array lies along +x.
PROBE_BASE = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


def euler_to_matrix(roll, pitch, yaw) -> np.ndarray:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` for broadcastable angle arrays -> [..., 3, 3]."""
    roll, pitch, yaw = np.broadcast_arrays(np.asarray(roll, float), np.asarray(pitch, float), np.asarray(yaw, float))
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    out = np.empty(roll.shape + (3, 3))
    out[..., 0, 0] = cy * cp
    out[..., 0, 1] = cy * sp * sr - sy * cr
    out[..., 0, 2] = cy * sp * cr + sy * sr
    out[..., 1, 0] = sy * cp
    out[..., 1, 1] = sy * sp * sr + cy * cr
    out[..., 1, 2] = sy * sp * cr - cy * sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    return out


def matrix_to_euler(rot: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_to_matrix`: [..., 3, 3] -> [..., 3] (roll, pitch, yaw)."""
    rot = np.asarray(rot, float)
    pitch = -np.arcsin(np.clip(rot[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(rot[..., 2, 1], rot[..., 2, 2])
    yaw = np.arctan2(rot[..., 1, 0], rot[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def probe_rotation(roll, pitch, yaw) -> np.ndarray:
    """Orientation of the probe-tip frame in the phantom frame -> [..., 3, 3]."""
    return euler_to_matrix(roll, pitch, yaw) @ PROBE_BASE


def probe_euler(tip_rotation: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of a probe-tip frame orientation (inverse of :func:`probe_rotation`)."""
    return matrix_to_euler(np.asarray(tip_rotation) @ PROBE_BASE.T)


def probe_pose_from(position: np.ndarray, tip_rotation: np.ndarray) -> np.ndarray:
    """Probe pose [..., 6] = (x, y, z, roll, pitch, yaw) from the face centre [..., 3] and the tip-frame
    orientation [..., 3, 3]."""
    return np.concatenate([position, probe_euler(tip_rotation)], axis=-1)
