"""Compiled closed-form clearance map: :func:`upu_mb.clearance.model.batch_linear_map` pose by pose.

The same algebra as the vectorised numpy path of :func:`~upu_mb.clearance.model.batch_linear_map`
(which stays the reference, cross-checked in ``tests/clearance/test_map_kernel.py``), scalarised so
that nothing larger than one pose's 6 × 6 matrices is ever held besides the outputs (memory and time
linear in N, no batched LAPACK calls on tiny matrices):

1. joint values of every leg by the closed form of
   :func:`upu_mb.kinematics.closed_form.leg_joint_values` (principal branch), then the joint frames of
   the chain of :mod:`upu_mb.kinematics.chain` (``R_1 = R_0_1 Ry(θ1)``, ``R_2 = R_1 Rz(θ2_home + θ2)``,
   ``R_3 = R_4 = R_2 Rx(θ3)``, ``R_5 = R_3 Rz(θ5)``, ``R_6 = R_5 Rz(−θ2_home) Ry(θ6)``; origins ``B_i``,
   ``B_i + d X_3`` for the prismatic frame, ``A_i``);
2. twist columns at the platform centre ``p`` (Pinocchio order [v; ω], base axes): a unit translation
   along local axis k is ``[r_k; 0]``, a unit rotation about it ``[r_k × (p − o); r_k]``;
3. per leg, the two wrenches reciprocal to its four U-joint screws: columns 4 and 5 of the complete
   Householder QR of the 6 × 4 screw matrix, with LAPACK's conventions (``dgeqr2``/``dlarfg``:
   ``β = −sign(α)‖x‖``, ``τ = 0`` for a zero sub-column), so the basis — hence ``rcond`` — is the
   one ``numpy.linalg.qr`` gives;
4. ``rcond``: σ_min/σ_max of the length-scaled, row-normalised ``K`` by one-sided (Hestenes) Jacobi
   SVD, accurate for small singular values; ``K⁻¹`` by Gauss-Jordan with partial pivoting where
   ``rcond > 1e-14`` (NaN maps elsewhere, as the numpy path);
5. per state column: ``A = K⁻¹[:, leg] W_legᵀ C``.

The kernel compiles once into the user cache (:mod:`upu_mb.kinematics.jit`); importing this module
imports numba, so :mod:`upu_mb.clearance.model` imports it only when a batch is large enough.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

from upu_mb.kinematics import jit as _jit  # noqa: F401  (numba cache dir, before any @njit runs)

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: singular-K threshold on rcond below which the maps are NaN (the numpy path's value)
RCOND_MIN = 1e-14
MAX_SWEEPS = 60
#: one-sided Jacobi stops when every pair of rows is orthogonal to 1e-10 relative: a residual
#: off-orthogonality ε perturbs each σ² by a relative ε² (1e-20), far below round-off
JACOBI_TOL2 = 1e-20


def _round_robin(n: int) -> I64:
    """All pairs of n (even) rows in n - 1 rounds of n/2 disjoint pairs (circle method): the rotations
    of a round are independent, so the CPU overlaps their latency."""
    others = list(range(1, n))
    out: list[list[int]] = []
    for _ in range(n - 1):
        ring = [0, *others]
        out.extend(sorted((ring[k], ring[n - 1 - k])) for k in range(n // 2))
        others = others[-1:] + others[:-1]
    return np.array(out, dtype=np.int64)


PAIRS = _round_robin(6)


@numba.njit(cache=True, nogil=True)
def _frames(i: int, pos: F64, rot: F64, a_pts: F64, b_pts: F64, r01: F64, cth2h: F64,
            sth2h: F64, l0: float, fr: F64, og: F64, rel: F64, tmp: F64) -> None:  # pragma: no cover - compiled
    """Joint rotations fr (3, 6, 3, 3) and origins og (3, 6, 3) of pose i (chain frames, after motion).

    ``rel``, ``tmp``: (3, 3) scratch.
    """
    rm = rot[i]
    for k in range(3):
        f = r01[k]
        # A_k = p + R a_k, leg vector v = A_k - B_k
        ax = pos[i, 0] + rm[0, 0] * a_pts[k, 0] + rm[0, 1] * a_pts[k, 1] + rm[0, 2] * a_pts[k, 2]
        ay = pos[i, 1] + rm[1, 0] * a_pts[k, 0] + rm[1, 1] * a_pts[k, 1] + rm[1, 2] * a_pts[k, 2]
        az = pos[i, 2] + rm[2, 0] * a_pts[k, 0] + rm[2, 1] * a_pts[k, 1] + rm[2, 2] * a_pts[k, 2]
        vx = ax - b_pts[k, 0]
        vy = ay - b_pts[k, 1]
        vz = az - b_pts[k, 2]
        length = math.sqrt(vx * vx + vy * vy + vz * vz)
        ux = vx / length
        uy = vy / length
        uz = vz / length
        u0 = f[0, 0] * ux + f[1, 0] * uy + f[2, 0] * uz
        u1 = f[0, 1] * ux + f[1, 1] * uy + f[2, 1] * uz
        u2 = f[0, 2] * ux + f[1, 2] * uy + f[2, 2] * uz
        # ψ = asin(u1) (|ψ| <= 90°), θ1 = atan2(-u2, u0): their cosines and sines by algebra
        sp = min(1.0, max(-1.0, u1))
        cp = math.sqrt(max(0.0, 1.0 - sp * sp))
        rho = math.hypot(u0, u2)
        if rho > 0.0:
            c1 = u0 / rho
            s1 = -u2 / rho
        else:  # leg along Y1 (degenerate): atan2(0, 0) = 0
            c1 = 1.0
            s1 = 0.0
        # pre = Ry(θ1) Rz(ψ), entries p_ab
        p00 = c1 * cp
        p01 = -c1 * sp
        p02 = s1
        p10 = sp
        p11 = cp
        p12 = 0.0
        p20 = -s1 * cp
        p21 = s1 * sp
        p22 = c1
        # rel = fᵀ R f; m = preᵀ rel = Rx(θ3) Rz(θ5 - θ2h) Ry(θ6): m[a, b] = Σ_c pre[c, a] rel[c, b]
        for c in range(3):
            for b in range(3):
                s = 0.0
                for x in range(3):
                    g = rm[x, 0] * f[0, b] + rm[x, 1] * f[1, b] + rm[x, 2] * f[2, b]
                    s += f[x, c] * g
                rel[c, b] = s
        m00 = p00 * rel[0, 0] + p10 * rel[1, 0] + p20 * rel[2, 0]
        m01 = p00 * rel[0, 1] + p10 * rel[1, 1] + p20 * rel[2, 1]
        m02 = p00 * rel[0, 2] + p10 * rel[1, 2] + p20 * rel[2, 2]
        m11 = p01 * rel[0, 1] + p11 * rel[1, 1] + p21 * rel[2, 1]
        m21 = p02 * rel[0, 1] + p12 * rel[1, 1] + p22 * rel[2, 1]
        # θ3 = atan2(m21, m11), bb = asin(-m01) (θ5 = bb + θ2h), θ6 = atan2(m02, m00)
        h3 = math.hypot(m11, m21)
        c3, s3 = (m11 / h3, m21 / h3) if h3 > 0.0 else (1.0, 0.0)
        sb = min(1.0, max(-1.0, -m01))
        cb = math.sqrt(max(0.0, 1.0 - sb * sb))
        h6 = math.hypot(m00, m02)
        c6, s6 = (m00 / h6, m02 / h6) if h6 > 0.0 else (1.0, 0.0)
        ch = cth2h[k]
        sh = sth2h[k]
        d = length - l0
        # chain rotations: R1 = f Ry(θ1); R2 = R1 Rz(θ2h + θ2) = R1 Rz(ψ); R3 = R2 Rx(θ3);
        # R5 = R3 Rz(θ5), θ5 = bb + θ2h; R6 = R5 Rz(-θ2h) Ry(θ6) = R3 Rz(bb) Ry(θ6)
        _mul_ry(f, c1, s1, fr[k, 0])
        _mul_rz(fr[k, 0], cp, sp, fr[k, 1])
        _mul_rx(fr[k, 1], c3, s3, fr[k, 2])
        fr[k, 3, :, :] = fr[k, 2]
        _mul_rz(fr[k, 2], cb * ch - sb * sh, sb * ch + cb * sh, fr[k, 4])
        _mul_rz(fr[k, 2], cb, sb, tmp)
        _mul_ry(tmp, c6, s6, fr[k, 5])
        for x in range(3):
            og[k, 0, x] = b_pts[k, x]
            og[k, 1, x] = b_pts[k, x]
            og[k, 2, x] = b_pts[k, x]
            og[k, 3, x] = b_pts[k, x] + d * fr[k, 2, x, 0]
        og[k, 4, 0] = ax
        og[k, 4, 1] = ay
        og[k, 4, 2] = az
        og[k, 5, 0] = ax
        og[k, 5, 1] = ay
        og[k, 5, 2] = az


@numba.njit(cache=True, nogil=True, inline="always")
def _mul_rx(a: F64, c: float, s: float, out: F64) -> None:  # pragma: no cover - compiled
    for x in range(3):
        out[x, 0] = a[x, 0]
        out[x, 1] = a[x, 1] * c + a[x, 2] * s
        out[x, 2] = -a[x, 1] * s + a[x, 2] * c


@numba.njit(cache=True, nogil=True, inline="always")
def _mul_ry(a: F64, c: float, s: float, out: F64) -> None:  # pragma: no cover - compiled
    for x in range(3):
        out[x, 0] = a[x, 0] * c - a[x, 2] * s
        out[x, 1] = a[x, 1]
        out[x, 2] = a[x, 0] * s + a[x, 2] * c


@numba.njit(cache=True, nogil=True, inline="always")
def _mul_rz(a: F64, c: float, s: float, out: F64) -> None:  # pragma: no cover - compiled
    for x in range(3):
        out[x, 0] = a[x, 0] * c + a[x, 1] * s
        out[x, 1] = -a[x, 0] * s + a[x, 1] * c
        out[x, 2] = a[x, 2]


@numba.njit(cache=True, nogil=True, inline="always")
def _twist(fr: F64, og: F64, px: float, py: float, pz: float, leg: int, joint: int, t: int,
           out: F64) -> None:  # pragma: no cover - compiled
    """Local unit twist t (0-2 translation, 3-5 rotation about local axis t-3) of a joint frame, at p."""
    r = fr[leg, joint]
    if t < 3:
        out[0] = r[0, t]
        out[1] = r[1, t]
        out[2] = r[2, t]
        out[3] = 0.0
        out[4] = 0.0
        out[5] = 0.0
    else:
        a = t - 3
        wx = r[0, a]
        wy = r[1, a]
        wz = r[2, a]
        mx = px - og[leg, joint, 0]
        my = py - og[leg, joint, 1]
        mz = pz - og[leg, joint, 2]
        out[0] = wy * mz - wz * my
        out[1] = wz * mx - wx * mz
        out[2] = wx * my - wy * mx
        out[3] = wx
        out[4] = wy
        out[5] = wz


@numba.njit(cache=True, nogil=True)
def _reciprocal(pm: F64, tau: F64, w: F64) -> None:  # pragma: no cover - compiled
    """Columns 4, 5 of the complete QR of pm (6, 4) into w (6, 2) (LAPACK dgeqr2 + dorg2r conventions).

    ``pm`` is overwritten with the Householder vectors.
    """
    for j in range(4):
        alpha = pm[j, j]
        xn = 0.0
        for r in range(j + 1, 6):
            xn += pm[r, j] * pm[r, j]
        xn = math.sqrt(xn)
        if xn == 0.0:
            tau[j] = 0.0
        else:
            beta = -math.copysign(math.hypot(alpha, xn), alpha)
            tau[j] = (beta - alpha) / beta
            sc = 1.0 / (alpha - beta)
            for r in range(j + 1, 6):
                pm[r, j] *= sc
            pm[j, j] = beta
        for c in range(j + 1, 4):
            s = pm[j, c]
            for r in range(j + 1, 6):
                s += pm[r, j] * pm[r, c]
            s *= tau[j]
            pm[j, c] -= s
            for r in range(j + 1, 6):
                pm[r, c] -= s * pm[r, j]
    for col in range(2):
        for r in range(6):
            w[r, col] = 0.0
        w[4 + col, col] = 1.0
        for j in range(3, -1, -1):
            s = w[j, col]
            for r in range(j + 1, 6):
                s += pm[r, j] * w[r, col]
            s *= tau[j]
            w[j, col] -= s
            for r in range(j + 1, 6):
                w[r, col] -= s * pm[r, j]


@numba.njit(cache=True, nogil=True)
def _rcond(ms: F64) -> float:  # pragma: no cover - compiled
    """σ_min/σ_max of ms (6, 6) after normalising each row to unit norm (ms is overwritten).

    One-sided (Hestenes) Jacobi on the rows: pairwise rotations until every pair is orthogonal to
    1e-10 relative (:data:`JACOBI_TOL2`); the singular values are then the row norms.
    """
    for r in range(6):
        s = 0.0
        for c in range(6):
            s += ms[r, c] * ms[r, c]
        s = math.sqrt(s)
        for c in range(6):
            ms[r, c] /= s
    nr = np.empty(6)
    for _ in range(MAX_SWEEPS):
        for r in range(6):
            s = 0.0
            for c in range(6):
                s += ms[r, c] * ms[r, c]
            nr[r] = s
        rotated = False
        for pair in range(15):
            p = PAIRS[pair, 0]
            q = PAIRS[pair, 1]
            g = 0.0
            for c in range(6):
                g += ms[p, c] * ms[q, c]
            a = nr[p]
            b = nr[q]
            if g * g > JACOBI_TOL2 * a * b:
                rotated = True
                zeta = (b - a) / (2.0 * g)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for c in range(6):
                    x = ms[p, c]
                    y = ms[q, c]
                    ms[p, c] = cs * x - sn * y
                    ms[q, c] = sn * x + cs * y
                nr[p] = a - t * g
                nr[q] = b + t * g
        if not rotated:
            break
    smax = 0.0
    smin = math.inf
    for r in range(6):
        s = 0.0
        for c in range(6):
            s += ms[r, c] * ms[r, c]
        s = math.sqrt(s)
        smax = max(smax, s)
        smin = min(smin, s)
    return smin / smax


@numba.njit(cache=True, nogil=True)
def _inverse(a: F64, out: F64) -> None:  # pragma: no cover - compiled
    """out = a⁻¹ (n × n) by Gauss-Jordan with partial pivoting (a is overwritten)."""
    n = a.shape[0]
    for r in range(n):
        for c in range(n):
            out[r, c] = 1.0 if r == c else 0.0
    for j in range(n):
        piv = j
        big = abs(a[j, j])
        for r in range(j + 1, n):
            if abs(a[r, j]) > big:
                big = abs(a[r, j])
                piv = r
        if piv != j:
            for c in range(n):
                x = a[j, c]
                a[j, c] = a[piv, c]
                a[piv, c] = x
                x = out[j, c]
                out[j, c] = out[piv, c]
                out[piv, c] = x
        d = 1.0 / a[j, j]
        for c in range(n):
            a[j, c] *= d
            out[j, c] *= d
        for r in range(n):
            if r != j:
                f = a[r, j]
                if f != 0.0:
                    for c in range(n):
                        a[r, c] -= f * a[j, c]
                        out[r, c] -= f * out[j, c]


@numba.njit(cache=True, nogil=True)
def _pose_system(i: int, o: int, pos: F64, rot: F64, a_pts: F64, b_pts: F64, r01: F64, cth2h: F64, sth2h: F64,
                 l0: float, fr: F64, og: F64, pm: F64, tau: F64, w: F64, kmat: F64, ms: F64, kinv: F64, col: F64,
                 rel: F64, tmp: F64, rcond: F64, axes: F64) -> bool:  # pragma: no cover - compiled
    """Pose ``i`` (output row ``o``) of both range kernels: the joint frames, each leg's two reciprocal
    wrenches ``w``, the 6 × 6 closure matrix ``kmat``, its ``rcond`` and U-joint axes into the outputs, and
    its inverse into ``kinv`` when ``rcond > RCOND_MIN``. Returns that condition."""
    passive = (0, 1, 4, 5)
    paxis = (1, 2, 2, 1)  # JOINT_AXIS of θ1, θ2, θ5, θ6
    _frames(i, pos, rot, a_pts, b_pts, r01, cth2h, sth2h, l0, fr, og, rel, tmp)
    px = pos[i, 0]
    py = pos[i, 1]
    pz = pos[i, 2]
    for leg in range(3):
        for h in range(4):
            _twist(fr, og, px, py, pz, leg, passive[h], 3 + paxis[h], col)
            for r in range(6):
                pm[r, h] = col[r]
        _reciprocal(pm, tau, w[leg])
        for k in range(2):
            for c in range(6):
                kmat[2 * leg + k, c] = w[leg, c, k]
        for x in range(3):
            axes[o, leg, 0, x] = fr[leg, 0, x, 1]
            axes[o, leg, 1, x] = fr[leg, 1, x, 2]
    for r in range(6):
        for c in range(6):
            ms[r, c] = kmat[r, c] * (l0 if c < 3 else 1.0)
    rc = _rcond(ms)
    rcond[o] = rc
    ok = rc > RCOND_MIN
    if ok:
        for r in range(6):
            for c in range(6):
                ms[r, c] = kmat[r, c]
        _inverse(ms, kinv)
    return ok


@numba.njit(cache=True, nogil=True)
def _map_range(i0: int, i1: int, pos: F64, rot: F64, a_pts: F64, b_pts: F64, r01: F64, cth2h: F64,
               sth2h: F64, l0: float, col_leg: I64, col_joint: I64, col_twist: I64, closed: F64, serial: F64,
               rcond: F64, axes: F64) -> None:  # pragma: no cover - compiled
    """Poses i0 .. i1-1 (output rows i - i0): maps, rcond and the U-joint axes (θ1 Y, θ2 Z) per leg."""
    fr = np.empty((3, 6, 3, 3))
    og = np.empty((3, 6, 3))
    pm = np.empty((6, 4))
    tau = np.empty(4)
    w = np.empty((3, 6, 2))
    kmat = np.empty((6, 6))
    ms = np.empty((6, 6))
    kinv = np.empty((6, 6))
    col = np.empty(6)
    rel = np.empty((3, 3))
    tmp = np.empty((3, 3))
    n_cols = col_leg.shape[0]
    for i in range(i0, i1):
        o = i - i0
        ok = _pose_system(i, o, pos, rot, a_pts, b_pts, r01, cth2h, sth2h, l0, fr, og, pm, tau, w, kmat, ms,
                          kinv, col, rel, tmp, rcond, axes)
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        for m in range(n_cols):
            leg = col_leg[m]
            _twist(fr, og, px, py, pz, leg, col_joint[m], col_twist[m], col)
            y0 = 0.0
            y1 = 0.0
            for r in range(6):
                serial[o, r, m] = col[r]
                y0 += w[leg, r, 0] * col[r]
                y1 += w[leg, r, 1] * col[r]
            if ok:
                for r in range(6):
                    closed[o, r, m] = kinv[r, 2 * leg] * y0 + kinv[r, 2 * leg + 1] * y1
            else:
                for r in range(6):
                    closed[o, r, m] = np.nan


@numba.njit(cache=True, nogil=True)
def _worst_range(i0: int, i1: int, pos: F64, rot: F64, a_pts: F64, b_pts: F64, r01: F64, cth2h: F64,
                 sth2h: F64, l0: float, col_leg: I64, col_joint: I64, col_twist: I64, col_box: F64,
                 col_round: I64, round_size: F64, worst: F64, serial_sum: F64, rcond: F64,
                 axes: F64) -> None:  # pragma: no cover - compiled
    """The support functions fused into :func:`_map_range`: per pose, the closed-loop worst case
    ``Σ_j h_j(A_jᵀ e_r)`` and the serial sum ``Σ_j h_j(C_jᵀ e_r)`` (r = 0..5) without storing the maps.

    ``col_box`` (M,): the size on interval/box columns (0 elsewhere); ``col_round`` (M,): the disk/ball
    source slot of a column (-1 for box columns); ``round_size`` (n_round,): the slot's radius.
    """
    fr = np.empty((3, 6, 3, 3))
    og = np.empty((3, 6, 3))
    pm = np.empty((6, 4))
    tau = np.empty(4)
    w = np.empty((3, 6, 2))
    kmat = np.empty((6, 6))
    ms = np.empty((6, 6))
    kinv = np.empty((6, 6))
    col = np.empty(6)
    val = np.empty(6)
    rel = np.empty((3, 3))
    tmp = np.empty((3, 3))
    n_round = round_size.shape[0]
    sq_c = np.empty((max(n_round, 1), 6))
    sq_s = np.empty((max(n_round, 1), 6))
    n_cols = col_leg.shape[0]
    for i in range(i0, i1):
        o = i - i0
        ok = _pose_system(i, o, pos, rot, a_pts, b_pts, r01, cth2h, sth2h, l0, fr, og, pm, tau, w, kmat, ms,
                          kinv, col, rel, tmp, rcond, axes)
        px = pos[i, 0]
        py = pos[i, 1]
        pz = pos[i, 2]
        for r in range(6):
            worst[o, r] = 0.0
            serial_sum[o, r] = 0.0
        for q in range(n_round):
            for r in range(6):
                sq_c[q, r] = 0.0
                sq_s[q, r] = 0.0
        for m in range(n_cols):
            leg = col_leg[m]
            _twist(fr, og, px, py, pz, leg, col_joint[m], col_twist[m], col)
            y0 = 0.0
            y1 = 0.0
            for r in range(6):
                y0 += w[leg, r, 0] * col[r]
                y1 += w[leg, r, 1] * col[r]
            for r in range(6):
                val[r] = kinv[r, 2 * leg] * y0 + kinv[r, 2 * leg + 1] * y1 if ok else np.nan
            q = col_round[m]
            if q < 0:
                wb = col_box[m]
                for r in range(6):
                    worst[o, r] += wb * abs(val[r])
                    serial_sum[o, r] += wb * abs(col[r])
            else:
                for r in range(6):
                    sq_c[q, r] += val[r] * val[r]
                    sq_s[q, r] += col[r] * col[r]
        for q in range(n_round):
            for r in range(6):
                worst[o, r] += round_size[q] * math.sqrt(sq_c[q, r])
                serial_sum[o, r] += round_size[q] * math.sqrt(sq_s[q, r])


__all__ = ["RCOND_MIN"]
