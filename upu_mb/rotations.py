"""Vectorised rotation helpers (URDF roll-pitch-yaw: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``) and the one
pose validator of the toolkit (:func:`validate_pose`), used at every public boundary that takes a pose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from upu_mb.errors import InputError

#: tolerance of a proper rotation matrix: ``max |RᵀR - I| <= ORTHONORMAL_TOL`` and ``|det R - 1| <=
#: ORTHONORMAL_TOL`` (a rotation built in double precision from angles is orthonormal to ~1e-15; 1e-9
#: admits matrices read back from 10-digit text and rejects anything that is not a rotation)
ORTHONORMAL_TOL = 1e-9

#: largest accepted angle magnitude at the edges [deg] (two turns): beyond a few turns an angle in
#: degrees loses the precision of its value modulo 360° (1e308 deg has no meaningful remainder; at
#: 1e17 deg one ulp is 16 deg), so it is refused rather than silently wrapped
MAX_ANGLE_DEG = 720.0

#: largest accepted coordinate magnitude [m] (1 km): keeps every squared length finite in the closed
#: forms (no overflow) while being far beyond any 3-UPU workspace
MAX_COORD_M = 1e3


def rot_x(a: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices about X by angles ``a`` [rad], shape ``a.shape + (3, 3)``."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices about Y by angles ``a`` [rad], shape ``a.shape + (3, 3)``."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices about Z by angles ``a`` [rad], shape ``a.shape + (3, 3)``."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def rpy_to_matrix(rpy: ArrayLike) -> NDArray[np.float64]:
    """URDF roll-pitch-yaw [rad], shape (..., 3) -> rotation matrices (..., 3, 3), Rz·Ry·Rx."""
    rpy = np.asarray(rpy, dtype=float)
    return rot_z(rpy[..., 2]) @ rot_y(rpy[..., 1]) @ rot_x(rpy[..., 0])


def matrix_to_rpy(rot: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`rpy_to_matrix`, shape (..., 3, 3) -> (..., 3) [rad], pitch in [-90°, 90°].

    At gimbal lock (pitch = ±90°) the yaw is set to zero and the roll carries the rotation.
    """
    r = np.asarray(rot, dtype=float)
    cp = np.hypot(r[..., 0, 0], r[..., 1, 0])
    pitch = np.arctan2(-r[..., 2, 0], cp)
    lock = cp < 1e-12
    roll = np.where(lock, np.arctan2(-np.sign(r[..., 2, 0]) * r[..., 0, 1], r[..., 1, 1]),
                    np.arctan2(r[..., 2, 1], r[..., 2, 2]))
    yaw = np.where(lock, 0.0, np.arctan2(r[..., 1, 0], r[..., 0, 0]))
    return np.stack([roll, pitch, yaw], axis=-1)


def rotation_angle(rot: ArrayLike) -> NDArray[np.float64]:
    """Angle [rad] in [0, π] of rotation matrices (..., 3, 3).

    ``atan2(|axial part|, cos)`` with ``cos = (tr R − 1)/2`` and the axial vector of ``(R − Rᵀ)/2`` (norm
    ``sin θ``): accurate for tiny angles too, where ``arccos`` of a number next to 1 loses every digit.
    """
    r = np.asarray(rot, dtype=float)
    tr = np.trace(r, axis1=-2, axis2=-1)
    ax = np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    return np.arctan2(0.5 * np.linalg.norm(ax, axis=-1), 0.5 * (tr - 1.0))


def validate_position(position: ArrayLike, above_base: bool = True) -> NDArray[np.float64]:
    """A platform centre (3,) [m] in the base frame O(XYZ), validated.

    Args:
        position: three finite numbers [m], each of magnitude <= :data:`MAX_COORD_M`.
        above_base: also require ``z > 0`` (the platform above the base plane; z = 0 is the
            translational singularity and z < 0 the mirrored assembly mode, §3.4).

    Raises:
        InputError: wrong shape, NaN/inf, a coordinate beyond 1 km, or ``z <= 0`` with ``above_base``.
    """
    try:
        p = np.array(position, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"position must be 3 finite numbers [m], got {position!r}") from None
    # scalar checks on the three values (a single pose: numpy reductions would cost more than the checks)
    xyz = p.tolist() if p.shape == (3,) else None
    if xyz is None or not all(math.isfinite(c) for c in xyz):
        raise InputError(f"position must be 3 finite numbers [m], got {np.asarray(position).tolist()!r}")
    if max(abs(c) for c in xyz) > MAX_COORD_M:
        raise InputError(f"position coordinates must be within ±{MAX_COORD_M:g} m, got {xyz!r}")
    if above_base and not xyz[2] > 0.0:
        raise InputError(f"platform must be above the base plane (z > 0; z = 0 is a translational singularity, "
                         f"z < 0 the mirrored assembly), got z = {xyz[2] * 1e3:.6g} mm")
    return p


def validate_positions(points: ArrayLike, above_base: bool = True) -> NDArray[np.float64]:
    """Platform centres (3,) or (N, 3) [m] -> (N, 3), each checked as :func:`validate_position`."""
    try:
        p = np.array(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError("positions must be finite numbers [m] of shape (3,) or (N, 3)") from None
    if p.ndim == 1:
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0:
        raise InputError(f"positions must have shape (3,) or (N, 3), got {np.shape(points)}")
    if not np.all(np.isfinite(p)):
        raise InputError("positions contain NaN or infinite values")
    if np.abs(p).max() > MAX_COORD_M:
        k = int(np.argmax(np.abs(p).max(axis=1)))
        raise InputError(f"position {k} is beyond ±{MAX_COORD_M:g} m: {p[k].tolist()!r}")
    if above_base and np.any(p[:, 2] <= 0.0):
        k = int(np.argmax(p[:, 2] <= 0.0))
        raise InputError(f"platform must be above the base plane (z > 0; z = 0 is a translational singularity, "
                         f"z < 0 the mirrored assembly), got z = {p[k, 2] * 1e3:.6g} mm at position {k}")
    return p


def validate_rotation(rotation: ArrayLike | None, tol: float = ORTHONORMAL_TOL) -> NDArray[np.float64]:
    """A platform rotation (3, 3) (base <- platform), validated; ``None`` is the identity.

    Raises:
        InputError: wrong shape, NaN/inf, not orthonormal (``max |RᵀR - I| > tol``) or ``det R`` not
            within ``tol`` of +1 (a reflection).
    """
    if rotation is None:
        return np.eye(3)
    try:
        r = np.array(rotation, dtype=float)
    except (TypeError, ValueError):
        raise InputError("rotation must be a finite (3, 3) matrix") from None
    rows = r.tolist() if r.shape == (3, 3) else None
    if rows is None or not all(math.isfinite(v) for row in rows for v in row):
        raise InputError(f"rotation must be a finite (3, 3) matrix, got shape {r.shape}")
    # every entry of a rotation is within [-1, 1]: larger ones are refused before any product (no overflow)
    err, det = _orthonormality(rows)
    if not (err <= tol and abs(det - 1.0) <= tol):
        raise InputError(f"rotation is not a proper rotation matrix (max |RᵀR - I| = {err:.3g}, det R = "
                         f"{det:.6g}; need both within {tol:g} of I and +1)")
    return r


def _orthonormality(rows: list[list[float]]) -> tuple[float, float]:
    """``(max |RᵀR - I|, det R)`` of one 3 × 3 matrix given as rows (scalar arithmetic).

    Entries beyond 2 in magnitude give ``(inf, nan)`` (no product is formed: no overflow); ``det`` is nan
    when the orthonormality error exceeds 1 (it would be meaningless).
    """
    (a, b, c), (d, e, f), (g, h, i) = rows
    if max(abs(a), abs(b), abs(c), abs(d), abs(e), abs(f), abs(g), abs(h), abs(i)) > 2.0:
        return math.inf, math.nan
    # RᵀR: dot products of the columns (a, d, g), (b, e, h), (c, f, i)
    err = max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0), abs(c * c + f * f + i * i - 1.0),
              abs(a * b + d * e + g * h), abs(a * c + d * f + g * i), abs(b * c + e * f + h * i))
    if err > 1.0:
        return err, math.nan
    return err, a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def validate_rotations(rotations: ArrayLike, n: int, tol: float = ORTHONORMAL_TOL) -> NDArray[np.float64]:
    """Platform rotations (3, 3) or (n, 3, 3) -> (n, 3, 3), each validated as :func:`validate_rotation`."""
    try:
        r = np.array(rotations, dtype=float)
    except (TypeError, ValueError):
        raise InputError("rotations must be finite (3, 3) matrices") from None
    if r.ndim == 2:
        r = r[None]
    if r.ndim != 3 or r.shape[1:] != (3, 3) or r.shape[0] not in (1, n):
        raise InputError(f"rotations must have shape (3, 3) or ({n}, 3, 3), got {r.shape}")
    if not np.all(np.isfinite(r)):
        raise InputError("rotations contain NaN or infinite values")
    small = np.abs(r).max(axis=(-2, -1)) <= 2.0  # entries of a rotation are within [-1, 1]: no overflow
    rs = np.where(small[:, None, None], r, 0.0)
    err = np.where(small, np.abs(np.swapaxes(rs, -1, -2) @ rs - np.eye(3)).max(axis=(-2, -1)), np.inf)
    det = np.linalg.det(np.where((err <= 1.0)[:, None, None], r, np.eye(3)))
    bad = ~((err <= tol) & (np.abs(det - 1.0) <= tol))
    if np.any(bad):
        k = int(np.argmax(bad))
        raise InputError(f"rotation {k} is not a proper rotation matrix (max |RᵀR - I| = {err[k]:.3g}, "
                         f"det R = {det[k]:.6g}; need both within {tol:g} of I and +1)")
    return np.array(np.broadcast_to(r, (n, 3, 3)))


def validate_pose(position: ArrayLike, rotation: ArrayLike | None = None, above_base: bool = True,
                  tol: float = ORTHONORMAL_TOL) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The one pose validator: ``(p (3,) [m], R (3, 3))`` checked and returned as float arrays.

    ``p`` is the platform centre in the base frame O(XYZ), ``R`` the platform rotation (base <- platform,
    default identity). Checks :func:`validate_position` (finite, shape (3,), within 1 km, z > 0 unless
    ``above_base=False``) and :func:`validate_rotation` (finite, orthonormal and det +1 within ``tol``).
    Reachability (strokes) and singularities are the kinematics' checks, made after this one.

    Raises:
        InputError: naming the first check that failed and the offending value.
    """
    return validate_position(position, above_base), validate_rotation(rotation, tol)


def check_angles_deg(angles_deg: Sequence[float], what: str = "angle") -> None:
    """Refuse non-finite angles and magnitudes beyond :data:`MAX_ANGLE_DEG` [deg] (precision lost)."""
    for a in angles_deg:
        if not math.isfinite(a) or abs(a) > MAX_ANGLE_DEG:
            raise InputError(f"{what} {a:g} deg is out of range: angles must be finite and within "
                             f"±{MAX_ANGLE_DEG:g} deg (larger magnitudes lose the value modulo 360°)")

