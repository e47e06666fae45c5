"""Closed-form kinematics of the 3-UPU, vectorised over arrays of poses (the fast path).

Shapes: positions ``p`` (N, 3) [m] of the platform centre in the base frame O(XYZ); rotations
``R`` (N, 3, 3) of the platform frame in the base frame (identity when omitted: the nominal
3-UPU only translates). Leg index is the second-to-last axis, legs ordered 1..3.

Everything here is pure numpy and raises nothing on a batch: use :func:`check_reachable` at a
public boundary to turn out-of-stroke poses into :class:`~upu_mb.errors.PoseUnreachable`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from upu_mb.errors import InputError, JointLimitExceeded, PoseUnreachable
from upu_mb.geometry import JOINT_LIMIT_TOL, STROKE_TOL, Geometry
from upu_mb.kinematics import chain

F64 = NDArray[np.float64]



def as_positions(p: ArrayLike) -> F64:
    """Validate positions: (3,) or (N, 3) finite floats -> (N, 3)."""
    arr = np.asarray(p, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"positions must have shape (3,) or (N, 3), got {np.shape(p)}")
    if not np.all(np.isfinite(arr)):
        raise InputError("positions contain NaN or infinite values")
    return arr


def _as_rotations(rot: ArrayLike | None, n: int) -> F64:
    if rot is None:
        return np.broadcast_to(np.eye(3), (n, 3, 3))
    r = np.asarray(rot, dtype=float)
    if r.ndim == 2:
        r = r[None]
    if r.shape[1:] != (3, 3) or r.shape[0] not in (1, n):
        raise InputError(f"rotations must have shape (3, 3) or ({n}, 3, 3), got {np.shape(rot)}")
    return np.broadcast_to(r, (n, 3, 3))


def platform_points_world(geom: Geometry, p: ArrayLike, rot: ArrayLike | None = None) -> F64:
    """Platform connection points ``A_i`` in the base frame, shape (N, 3, 3) [m]."""
    pos = as_positions(p)
    r = _as_rotations(rot, len(pos))
    return pos[:, None, :] + np.einsum("nij,kj->nki", r, geom.platform_points)


def leg_vectors(geom: Geometry, p: ArrayLike, rot: ArrayLike | None = None) -> F64:
    """Leg vectors ``l_i = A_i - B_i`` (eq. 2) in the base frame, shape (N, 3, 3) [m]."""
    return platform_points_world(geom, p, rot) - geom.base_points


def inverse_kinematics(geom: Geometry, p: ArrayLike, rot: ArrayLike | None = None) -> F64:
    """Leg lengths ``l_i = |A_i - B_i|`` (eqs. 3-5), shape (N, 3) [m]."""
    return np.linalg.norm(leg_vectors(geom, p, rot), axis=-1)


def jacobian(geom: Geometry, p: ArrayLike) -> F64:
    """Translational Jacobian of eq. (7): ``dl = J dp``, shape (N, 3, 3).

    Row i is the unit leg vector ``l̂_i``; ``dp`` is the platform-centre displacement expressed in
    the base frame O(XYZ); ``dl`` the leg-length changes [m/m]. Pure translation (no rotation).
    """
    v = leg_vectors(geom, p)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def full_jacobian(geom: Geometry, p: ArrayLike, rot: ArrayLike | None = None) -> F64:
    """Leg-rate Jacobian for a general rigid motion, shape (N, 3, 6).

    ``dl = J [dp; dω]``, a twist in Pinocchio's order [v; ω]: ``dp`` the platform-centre displacement
    and ``dω`` the small rotation vector of the platform, both expressed in the base frame O(XYZ)
    (frame: LOCAL_WORLD_ALIGNED at the platform centre). Row i is ``[l̂_i, (R a_i) × l̂_i]``.
    """
    pos = as_positions(p)
    r = _as_rotations(rot, len(pos))
    v = leg_vectors(geom, pos, r)
    u = v / np.linalg.norm(v, axis=-1, keepdims=True)
    ra = np.einsum("nij,kj->nki", r, geom.platform_points)
    return np.concatenate([u, np.cross(ra, u)], axis=-1)


def jacobian_determinant(geom: Geometry, p: ArrayLike) -> F64:
    """``l̂1 · (l̂2 × l̂3)`` = det J, shape (N,): zero at a translational singularity."""
    return np.linalg.det(jacobian(geom, p))


def forward_kinematics(
    geom: Geometry, lengths: ArrayLike, mode: Literal["up", "down"] = "up"
) -> tuple[F64, NDArray[np.bool_]]:
    """Platform-centre position from leg lengths by three-sphere intersection (θ3 locked).

    Args:
        geom: the geometry.
        lengths: leg lengths, shape (3,) or (N, 3) [m].
        mode: assembly mode, "up" (z >= 0, the working mode) or "down" (mirror image, z <= 0).

    Returns:
        (positions (N, 3) [m], valid (N,)): ``valid`` is False where the spheres do not meet
        (positions there are NaN); callers at a public boundary must check it.
    """
    lens = np.asarray(lengths, dtype=float)
    if lens.ndim == 1:
        lens = lens[None, :]
    if lens.ndim != 2 or lens.shape[1] != 3:
        raise InputError(f"lengths must have shape (3,) or (N, 3), got {np.shape(lengths)}")
    if mode not in ("up", "down"):
        raise InputError(f"assembly mode must be 'up' or 'down', got {mode!r}")
    c = geom.leg_offsets[:, :2]  # sphere centres are -c_i (z = 0)
    sq = lens**2
    # |p + c_i|^2 = l_i^2  ->  2 p.(c_i - c_1) = l_i^2 - l_1^2 - |c_i|^2 + |c_1|^2
    a_mat = 2.0 * np.stack([c[1] - c[0], c[2] - c[0]])
    cc = np.sum(c**2, axis=1)
    rhs = np.stack([sq[:, 1] - sq[:, 0] - cc[1] + cc[0], sq[:, 2] - sq[:, 0] - cc[2] + cc[0]], axis=1)
    xy = rhs @ np.linalg.inv(a_mat).T
    z2 = sq[:, 0] - np.sum((xy + c[0]) ** 2, axis=1)
    valid = z2 >= 0.0
    z = np.sqrt(np.where(valid, z2, np.nan))
    if mode == "down":
        z = -z
    return np.concatenate([xy, z[:, None]], axis=1), valid


def leg_joint_values(geom: Geometry, p: ArrayLike, rot: ArrayLike | None = None) -> F64:
    """Closed-form joint values of every leg for a platform pose, shape (N, 3, 6).

    Per leg: ``(θ1, θ2, θ3, d, θ5, θ6)`` as in §4 / Fig. 7, in [rad] and, for ``d``, the prismatic
    displacement from home ``l - l_home`` [m] (the joint value of the URDF prismatic joint). The
    serial chain is ``R_0_1 Ry(θ1) Rz(θ2_home + θ2) Rx(θ3) [Tx(l)] Rz(θ5) Rz(-θ2_home) Ry(θ6)``
    and must equal the platform's F7 frame ``R R_0_1`` at ``A_i``. Principal branch: |θ2 + θ2_home|
    < 90°, |θ5 - θ2_home| < 90°.
    """
    pos = as_positions(p)
    r = _as_rotations(rot, len(pos))
    v = leg_vectors(geom, pos, r)
    length = np.linalg.norm(v, axis=-1)
    r01 = geom.frame1_rotations  # (3, 3, 3)
    u_loc = np.einsum("kji,nkj->nki", r01, v / length[..., None])
    psi = np.arcsin(np.clip(u_loc[..., 1], -1.0, 1.0))
    th1 = np.arctan2(-u_loc[..., 2], u_loc[..., 0])
    # relative rotation of F7 in F1 axes: rel = R_0_1^T R R_0_1, (N, 3, 3, 3)
    rel = np.swapaxes(r01, -1, -2) @ (r[:, None] @ r01)
    # m = (Ry(θ1) Rz(ψ))^T rel = Rx(θ3) Rz(θ5 - θ2h) Ry(θ6), written out row by row: only the five
    # entries the angles need are formed (m00, m01, m02 from row 0; m11; m21)
    c1, s1, cp, sp = np.cos(th1), np.sin(th1), np.cos(psi), np.sin(psi)
    a0 = c1[..., None] * rel[..., 0, :] - s1[..., None] * rel[..., 2, :]  # row 0 of Ry(θ1)^T rel
    m0 = cp[..., None] * a0 + sp[..., None] * rel[..., 1, :]  # row 0 of m
    m11 = cp * rel[..., 1, 1] - sp * a0[..., 1]
    m21 = s1 * rel[..., 0, 1] + c1 * rel[..., 2, 1]
    th3 = np.arctan2(m21, m11)
    bb = np.arcsin(np.clip(-m0[..., 1], -1.0, 1.0))
    th6 = np.arctan2(m0[..., 2], m0[..., 0])
    th2h = geom.theta2_home
    return np.stack([th1, psi - th2h, th3, length - geom.home_length, bb + th2h, th6], axis=-1)


def within_stroke(geom: Geometry, lengths: ArrayLike) -> NDArray[np.bool_]:
    """True where a leg length [m] is within the stroke, up to the one stroke tolerance ``STROKE_TOL`` (1 nm).

    The single stroke test of the package (lengths exactly on a stroke end, e.g. at the home posture, are
    inside). Non-finite lengths are outside. Shape of ``lengths``.
    """
    ln = np.asarray(lengths, dtype=float)
    return (ln >= geom.stroke_min - STROKE_TOL) & (ln <= geom.stroke_max + STROKE_TOL)


def within_stroke_squared(geom: Geometry, lengths_squared: ArrayLike) -> NDArray[np.bool_]:
    """:func:`within_stroke` for squared lengths [m²] (no square root on the hot path of a grid)."""
    l2 = np.asarray(lengths_squared, dtype=float)
    return (l2 >= (geom.stroke_min - STROKE_TOL) ** 2) & (l2 <= (geom.stroke_max + STROKE_TOL) ** 2)


def check_reachable(geom: Geometry, lengths: F64, tol: float = STROKE_TOL) -> None:
    """Raise :class:`PoseUnreachable` for the first pose/leg whose length is outside the stroke.

    Args:
        lengths: leg lengths (N, 3) [m].
        tol: tolerance on the stroke ends [m].
    """
    lo = geom.stroke_min - tol
    hi = geom.stroke_max + tol
    bad = (lengths < lo) | (lengths > hi) | ~np.isfinite(lengths)
    if np.any(bad):
        n, k = np.argwhere(bad)[0]
        detail = f"pose index {n}" if len(lengths) > 1 else ""
        raise PoseUnreachable(int(k) + 1, float(lengths[n, k]), (geom.stroke_min, geom.stroke_max), detail)


#: the passive joints a geometry limits, from :mod:`upu_mb.kinematics.chain`:
#: (index in a leg's joint vector, joint name, Geometry attribute, TOML key); the actuated d is the stroke's
LIMITED_JOINTS: tuple[tuple[int, str, str, str], ...] = tuple(
    (chain.index(j), j, *(("torsion_range", "torsion_range_deg") if j == chain.TORSION
                          else ("u_joint_range", "u_joint_range_deg")))
    for j in chain.JOINTS if j in chain.HINGES or j == chain.TORSION
)


def joint_limit_margins(geom: Geometry, joints: ArrayLike) -> F64:
    """``range - |θ|`` of every limited joint, shape (N, 3, 5) [rad] (negative: beyond the range).

    Args:
        joints: joint values (N, 3, 6) or (3, 6) as returned by :func:`leg_joint_values`; columns
            θ1, θ2, θ3, θ5, θ6 of the result follow :data:`LIMITED_JOINTS`. ``inf`` where unlimited.
    """
    q = np.asarray(joints, dtype=float)
    if q.ndim == 2:
        q = q[None]
    if q.ndim != 3 or q.shape[1:] != (3, 6):
        raise InputError(f"joint values must have shape (3, 6) or (N, 3, 6), got {np.shape(joints)}")
    lim = np.array([getattr(geom, attr) for _, _, attr, _ in LIMITED_JOINTS])
    return lim - np.abs(q[..., [j for j, _, _, _ in LIMITED_JOINTS]])


def joints_within_limits(geom: Geometry, joints: ArrayLike) -> bool:
    """True when every limited joint of one pose's (3, 6) joint values is within its range.

    The same test as :func:`check_joint_limits` (``range - |θ| >= -JOINT_LIMIT_TOL``; non-finite values
    are outside), in scalar arithmetic for a single pose: a fast yes/no before the raising check.
    """
    rows = np.asarray(joints, dtype=float).reshape(3, 6).tolist()
    for j, _, attr, _ in LIMITED_JOINTS:
        lim = float(getattr(geom, attr)) + JOINT_LIMIT_TOL
        for row in rows:
            if not abs(row[j]) <= lim:  # also False for NaN
                return False
    return True


def check_joint_limits(geom: Geometry, joints: ArrayLike, detail: str = "") -> None:
    """Raise :class:`~upu_mb.errors.JointLimitExceeded` for the first joint beyond the geometry's range.

    The one place where joint values are checked against ``geom.u_joint_range`` (θ1, θ2, θ5, θ6)
    and ``geom.torsion_range`` (θ3); a value within :data:`~upu_mb.geometry.JOINT_LIMIT_TOL` of
    its range counts as inside. Non-finite joint values are reported as beyond the range.

    Args:
        joints: (N, 3, 6) or (3, 6) joint values [rad; d in m], e.g. from :func:`leg_joint_values`.
        detail: appended to the message (e.g. "pose index 4").
    """
    margin = joint_limit_margins(geom, joints)
    bad = ~(margin >= -JOINT_LIMIT_TOL)
    if np.any(bad):
        n, k, c = (int(v) for v in np.argwhere(bad)[0])
        j, name, attr, key = LIMITED_JOINTS[c]
        q = np.asarray(joints, dtype=float).reshape(-1, 3, 6)
        where = f"pose index {n}" if len(q) > 1 else ""
        raise JointLimitExceeded(k + 1, name, float(q[n, k, j]), float(getattr(geom, attr)), key,
                                 "; ".join(x for x in (where, detail) if x))


def check_pose(geom: Geometry, p: ArrayLike, rot: ArrayLike | None = None, *, check_limits: bool = True,
               tol: float = STROKE_TOL) -> F64:
    """Check platform poses against the strokes and (by default) the joint ranges; return the joint values.

    The shared pose check of the public entry points: every leg length within the stroke
    (:func:`check_reachable`), then every passive joint within the geometry's range
    (:func:`check_joint_limits`).

    Args:
        p: positions (3,) or (N, 3) [m], base frame. rot: rotations (3, 3) or (N, 3, 3), identity if None.
        check_limits: False to skip the joint ranges (an analysis that must go beyond them, e.g. the
            torsion a large rotation would demand); the strokes are always checked.
        tol: tolerance on the stroke ends [m].

    Returns:
        closed-form joint values (N, 3, 6) as :func:`leg_joint_values`.

    Raises:
        PoseUnreachable: a leg length outside the stroke. JointLimitExceeded: a joint beyond its range.
    """
    pos = as_positions(p)
    r = _as_rotations(rot, len(pos))
    check_reachable(geom, inverse_kinematics(geom, pos, r), tol)
    q = leg_joint_values(geom, pos, r)
    if check_limits:
        check_joint_limits(geom, q)
    return q
