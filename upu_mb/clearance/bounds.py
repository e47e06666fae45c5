"""Three estimates of the platform error due to joint clearance, from an :class:`ErrorModel`.

Notation: ``δx = Σ_j A_j s_j`` (closed loop), ``C_j`` the serial map of source j, ``s_j ∈ S_j``
(interval/box of half-width c, disk/ball of radius r), ``h_j(g) = max_{s ∈ S_j} gᵀ s`` the support
function (box: ``c Σ|g_k|``, disk/ball: ``r ‖g‖``). Component k is row k of δx in Pinocchio's twist
order [v; ω] (x, y, z [m], rx, ry, rz [rad]: ``COMPONENTS``); the norms are ‖δp‖ (rows ``TRANS``, 0-2) and
‖δθ‖ (rows ``ROT``, 3-5).

(a) **absolute sum** (the rule the paper attributes to refs. [9, 10]): each joint's maximum error
    propagated through its own leg as a serial chain, summed in absolute value over all joints of all
    legs: ``abs_k = Σ_j max_{s∈S_j} |(C_j s)_k| = Σ_j h_j(C_jᵀ e_k)``; norms ``Σ_j max_{s∈S_j} ‖C_j s‖``.
    Kind "estimate": it is *not* a bound of the closed-loop error (it can be below or above it).
(b) **worst case** of the closed loop: ``W_k = max_{s ∈ ΠS_j} e_kᵀ A s = Σ_j h_j(A_jᵀ e_k)`` — exact;
    an LP (boxes) / SOCP (disks, balls), solved by cvxpy + Clarabel from a DPP problem built once
    (:class:`WorstCaseProblem`), and in closed form (the fast path; they agree to 1e-6). The Euclidean
    worst case ``R = max ‖A_rot s‖`` (non-convex) is bracketed: lower = best achieved ‖A s*(w)‖ over a
    direction sweep with fixed-point ascent (or exact by vertex enumeration for small all-box sets),
    upper = min(sweep max / cos γ — γ the sweep's covering angle —, √Σ W_k², Σ_j max ‖A_j s_j‖).
(c) **statistical**: independent clearances, uniform in their sets (or in contact on the boundary:
    ±c, uniform on the circle / sphere); RSS covariance ``Σ = Σ_j A_j V_j A_jᵀ`` with per-coordinate
    variances c²/3 (interval/box), r²/4 (disk), r²/5 (ball) — boundary: c², r²/2, r²/3; seeded Monte
    Carlo percentiles; distribution-free p99 bounds: Chebyshev ``10 σ_k`` and, using independence and
    boundedness, Hoeffding ``√(2 ln(2/α) Σ_j m_jk²)`` with ``m_jk = h_j(A_jᵀ e_k)``.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass
from functools import lru_cache
from itertools import product
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from upu_mb.clearance.model import (
    COMPILED_MIN,
    COMPONENTS,
    ROT,
    TRANS,
    ClearanceSpec,
    ErrorModel,
    MapMethod,
    as_batch,
    fill_maps,
    fill_worst,
)
from upu_mb.errors import InputError, SolverFailed
from upu_mb.geometry import Geometry
from upu_mb.units import to_deg

if TYPE_CHECKING:  # cvxpy is imported where a problem is built (it costs ~1 s of start-up)
    import cvxpy as cp

F64 = NDArray[np.float64]
Distribution = Literal["uniform", "boundary"]
Z99 = 2.5758293035489  # two-sided 99 % Gaussian quantile
PERCENTILES: tuple[float, ...] = (50.0, 95.0, 99.0, 99.9)
MAX_VERTICES = 4096


@dataclass(frozen=True)
class Bound:
    """A labelled scalar bound. ``value`` in SI ([rad] or [m]); ``kind`` e.g. "upper", "lower", "exact"."""

    value: float
    kind: str
    method: str


@dataclass(frozen=True)
class Estimate:
    """One estimate: six per-component values (x, y, z [m], rx, ry, rz [rad]) and labelled norm bounds."""

    name: str
    components: F64
    kind: str
    method: str
    rotation_norm: tuple[Bound, ...]
    translation_norm: tuple[Bound, ...]


# ----------------------------------------------------------------------------- support functions
def _is_box(spec: ClearanceSpec) -> list[bool]:
    return [s.shape in ("interval", "box") for s in spec.sources]


@dataclass(frozen=True)
class _Group:
    """Sources of one set type and dimension: ``first`` state column (n_g,), ``sizes`` (n_g,), ``index`` in the spec."""

    box: bool
    dim: int
    first: NDArray[np.int64]
    sizes: F64
    index: NDArray[np.int64]


@dataclass(frozen=True)
class _Layout:
    """A spec's state columns grouped for whole-array support functions (no per-source Python loop).

    ``box_weight`` (M,): the size on every interval/box column, 0 elsewhere; ``groups``: sources by
    (box or round, dimension).
    """

    box_weight: F64
    has_box: bool
    groups: tuple[_Group, ...]


@lru_cache(maxsize=64)
def _layout(spec: ClearanceSpec) -> _Layout:
    off = spec.offsets
    w = np.zeros(spec.n_vars)
    keys: dict[tuple[bool, int], list[int]] = {}
    for k, (src, box) in enumerate(zip(spec.sources, _is_box(spec), strict=True)):
        if box:
            w[off[k]:off[k + 1]] = src.size
        keys.setdefault((box, src.dim), []).append(k)
    groups = tuple(_Group(box, dim, np.array([off[k] for k in ks], dtype=np.int64),
                          np.array([spec.sources[k].size for k in ks]), np.array(ks, dtype=np.int64))
                   for (box, dim), ks in sorted(keys.items()))
    w.setflags(write=False)
    return _Layout(w, bool(np.any(_is_box(spec))), groups)


def support(mat: F64, spec: ClearanceSpec, w: F64) -> F64:
    """``Σ_j h_j(A_jᵀ w)`` for maps ``mat`` (..., R, M) and directions ``w`` (..., D, R) -> (..., D)."""
    g = np.einsum("...dr,...rm->...dm", w, mat)
    return _support_g(g, spec)


def _support_g(g: F64, spec: ClearanceSpec) -> F64:
    """``Σ_j h_j(g_j)`` over the last axis (M) of ``g``: ``c Σ|g_k|`` per box, ``r ‖g_j‖`` per disk/ball."""
    lay = _layout(spec)
    out = np.abs(g) @ lay.box_weight if lay.has_box else np.zeros(g.shape[:-1])
    for grp in lay.groups:
        if not grp.box:
            sq = g[..., grp.first] ** 2
            for k in range(1, grp.dim):
                sq += g[..., grp.first + k] ** 2
            out = out + np.sqrt(sq) @ grp.sizes
    return np.asarray(out, dtype=float)


def maximizer(mat: F64, spec: ClearanceSpec, w: F64) -> F64:
    """A state ``s*`` (..., M) attaining ``max_s wᵀ A s`` for ``mat`` (..., R, M), ``w`` (..., R)."""
    g = np.einsum("...r,...rm->...m", w, mat)
    lay = _layout(spec)
    s = np.where(g >= 0, 1.0, -1.0) * lay.box_weight  # box coordinates (0 on the round ones, set below)
    for grp in lay.groups:
        if not grp.box:
            cols = grp.first[:, None] + np.arange(grp.dim)  # (n_g, m)
            blk = g[..., cols]  # (..., n_g, m)
            nrm = np.linalg.norm(blk, axis=-1, keepdims=True)
            s[..., cols] = grp.sizes[:, None] * np.divide(blk, nrm, out=np.zeros_like(blk), where=nrm > 0)
    return s


def component_worst(mat: F64, spec: ClearanceSpec) -> F64:
    """Closed-form per-component worst case ``Σ_j h_j(A_jᵀ e_k)`` for ``mat`` (..., 6, M) -> (..., 6)."""
    return _support_g(mat, spec)


def per_source_norm_max(mat: F64, spec: ClearanceSpec) -> F64:
    """``max_{s_j ∈ S_j} ‖A_j s_j‖`` per source for ``mat`` (..., R, M) -> (..., n_sources).

    Exact: box -> vertex enumeration (≤ 8 vertices), disk/ball -> r·σ_max(A_j).
    """
    m3 = np.asarray(mat, dtype=float)
    out = np.empty((*m3.shape[:-2], len(spec.sources)))
    for grp in _layout(spec).groups:
        cols = grp.first[:, None] + np.arange(grp.dim)  # (n_g, m)
        blk = m3[..., cols]  # (..., R, n_g, m)
        if grp.box:
            verts = np.array(list(product((-1.0, 1.0), repeat=grp.dim)))  # (V, m)
            val = np.linalg.norm(np.einsum("...rgm,vm->...gvr", blk, verts), axis=-1).max(-1)
        elif grp.dim == 1:  # pragma: no cover - a round set is 2-D or 3-D
            val = np.linalg.norm(blk[..., 0], axis=-2)
        else:
            val = np.linalg.svd(np.moveaxis(blk, -3, -2), compute_uv=False)[..., 0]  # (..., n_g, R, m)
        out[..., grp.index] = grp.sizes * val
    return out


#: poses per chunk of :func:`worst_case_map`: two (chunk, 6, M) map buffers of ~0.5 MB each for a
#: 72-coordinate spec stay in cache and are reused, so time and memory are linear in N
MAP_CHUNK = 1024


@dataclass(frozen=True)
class WorstCaseMap:
    """Closed-form worst case at N poses (the clearance map).

    Attributes:
        positions (N, 3) [m], rotations (N, 3, 3), spec: inputs.
        worst: (N, 6) exact closed-loop worst case per component ``Σ_j h_j(A_jᵀ e_k)``
            (x, y, z [m], rx, ry, rz [rad]; δx base-aligned at the platform centre).
        serial_sum: (N, 6) serial absolute sum per component (estimate (a) of this module).
        rcond, rotational_measure: (N,) as :class:`~upu_mb.clearance.model.BatchMap` (non-finite
            ``worst`` where the closure system is singular, ``rcond`` ≈ 0).
    """

    positions: F64
    rotations: F64
    spec: ClearanceSpec
    worst: F64
    serial_sum: F64
    rcond: F64
    rotational_measure: F64


def worst_case_map(geom: Geometry, positions: ArrayLike, spec: ClearanceSpec, rotations: ArrayLike | None = None,
                   chunk: int = MAP_CHUNK, method: MapMethod = "auto",
                   threads: int | None = None) -> WorstCaseMap:
    """Per-component worst case and serial sum at N poses, chunked (linear time, O(chunk) memory).

    Compiled path: the support functions fused into the map kernel
    (:func:`~upu_mb.clearance.model.fill_worst`), no map stored. Numpy path: the maps of each chunk
    of poses go into one pair of reused buffers (:func:`~upu_mb.clearance.model.fill_maps`), reduced
    at once by the support functions (:func:`component_worst`). ``method`` ("auto": compiled from
    :data:`~upu_mb.clearance.model.COMPILED_MIN` poses) is chosen once for the whole batch, so the
    result does not depend on ``chunk`` or ``threads`` (each pose is computed alone: bitwise the same
    on the compiled path; ``threads`` None: one per CPU, at most one per chunk). No checks on stroke
    or singularity.

    Raises:
        InputError: bad positions/rotations shape, ``chunk`` or ``threads`` not an integer >= 1,
            unknown ``method``.
    """
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or threads < 1):
        raise InputError(f"threads must be an integer >= 1 or None, got {threads!r}")
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise InputError(f"chunk must be an integer >= 1, got {chunk!r}")
    if method not in ("auto", "numpy", "compiled"):
        raise InputError(f"method must be 'auto', 'numpy' or 'compiled', got {method!r}")
    pos, rot = as_batch(geom, positions, rotations)
    n = len(pos)
    size = min(int(chunk), max(n, 1))
    if method == "auto":  # decide once for the whole batch, so that chunking does not change the path
        method = "compiled" if n >= COMPILED_MIN else "numpy"
    worst = np.empty((n, 6))
    ssum = np.empty((n, 6))
    rc = np.empty(n)
    meas = np.empty(n)
    starts = list(range(0, n, size))
    n_threads = max(1, min(int(threads) if threads is not None else (os.cpu_count() or 1), len(starts)))
    # compiled chunks release the GIL (numba nogil; numpy's reductions mostly too): one buffer pair per
    # thread, chunks taken in order from a shared counter; every chunk's result is independent of the others
    lock = threading.Lock()
    nxt = iter(starts)

    def work() -> None:
        if method != "compiled":
            closed = np.empty((size, 6, spec.n_vars))
            serial = np.empty((size, 6, spec.n_vars))
        while True:
            with lock:
                i = next(nxt, None)
            if i is None:
                return
            j = min(i + size, n)
            k = j - i
            if method == "compiled":  # support functions fused into the kernel: no maps stored
                fill_worst(geom, pos[i:j], rot[i:j], spec, worst[i:j], ssum[i:j], rc[i:j], meas[i:j])
            else:
                fill_maps(geom, pos[i:j], rot[i:j], spec, closed[:k], serial[:k], rc[i:j], meas[i:j], method)
                worst[i:j] = _support_g(closed[:k], spec)
                ssum[i:j] = _support_g(serial[:k], spec)

    if n_threads == 1:
        work()
    else:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(n_threads) as ex:
            for f in [ex.submit(work) for _ in range(n_threads)]:
                f.result()
    return WorstCaseMap(pos, rot, spec, worst, ssum, rc, meas)


def hemisphere_grid(step_deg: float) -> tuple[F64, float]:
    """Unit directions (D, 3) on the upper hemisphere and their covering angle γ [rad].

    Nodes θ = 0..90° and φ = 0..360° at ``step_deg``; every unit vector x has x or −x within
    γ = (Δθ + Δφ)/2 of a node (move along the meridian, then along the parallel).
    """
    if not (0.1 <= step_deg <= 30.0):
        raise InputError(f"direction sweep step must be within 0.1..30 deg, got {step_deg!r}")
    n_t = max(1, math.ceil(90.0 / step_deg))
    n_p = max(3, math.ceil(360.0 / step_deg))
    th = np.linspace(0.0, math.pi / 2, n_t + 1)
    ph = np.arange(n_p) * (2 * math.pi / n_p)
    t, p = np.meshgrid(th[1:], ph, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(-1, 3)
    d = np.vstack([[0.0, 0.0, 1.0], d])
    return d, 0.5 * (th[1] + ph[1])


@dataclass(frozen=True)
class NormBracket:
    """Bracket of ``max_{s} ‖A_sub s‖``: lower (achieved), upper (valid bound), and how."""

    lower: F64
    upper: F64
    exact: NDArray[np.bool_]
    lower_method: str
    upper_method: str


def norm_bracket(mat: F64, spec: ClearanceSpec, step_deg: float = 2.0, ascent_iters: int = 30) -> NormBracket:
    """Lower and upper bounds of the worst Euclidean norm for ``mat`` (..., 3, M), vectorised."""
    m3 = np.asarray(mat)
    m_tot = spec.n_vars
    all_box = all(_is_box(spec))
    if all_box and 2**m_tot <= MAX_VERTICES:
        sizes = np.concatenate([[s.size] * s.dim for s in spec.sources])
        verts = np.array(list(product((-1.0, 1.0), repeat=m_tot))) * sizes
        val = np.linalg.norm(np.einsum("...rm,vm->...vr", m3, verts), axis=-1).max(-1)
        ex = np.ones(val.shape, dtype=bool)
        return NormBracket(val, val, ex, "exact (vertex enumeration)", "exact (vertex enumeration)")
    dirs, gamma = hemisphere_grid(step_deg)
    h = support(m3, spec, np.broadcast_to(dirs, m3.shape[:-2] + dirs.shape))  # (..., D)
    best = np.argmax(h, axis=-1)
    sweep_max = np.take_along_axis(h, best[..., None], axis=-1)[..., 0]
    w = dirs[best]
    lower = np.zeros(sweep_max.shape)
    for _ in range(ascent_iters):
        x = np.einsum("...rm,...m->...r", m3, maximizer(m3, spec, w))
        nx = np.linalg.norm(x, axis=-1)
        lower = np.maximum(lower, nx)
        w = np.divide(x, nx[..., None], out=w.copy(), where=nx[..., None] > 0)
    comp = component_worst(m3, spec)
    ub = np.minimum(np.minimum(sweep_max / math.cos(gamma), np.sqrt((comp**2).sum(-1))),
                    per_source_norm_max(m3, spec).sum(-1))
    ub = np.maximum(ub, lower)  # equal up to round-off when the bound is tight
    return NormBracket(lower, ub, np.zeros(lower.shape, dtype=bool),
                       f"lower (direction sweep {step_deg:g} deg + ascent, achieved)",
                       f"upper (min of sweep/cos {to_deg(gamma):.3g} deg, sqrt(sum W_k^2), "
                       "sum of per-joint maxima)")


def _norm_bounds(br: NormBracket) -> tuple[Bound, ...]:
    if bool(np.all(br.exact)):
        return (Bound(float(br.lower), "exact", br.lower_method),)
    return (Bound(float(br.lower), "lower", br.lower_method), Bound(float(br.upper), "upper", br.upper_method))


# ----------------------------------------------------------------------------- (a) absolute sum
def absolute_sum(em: ErrorModel) -> Estimate:
    """The serial absolute sum of refs. [9, 10] as characterised by the paper (module docstring (a))."""
    comp = component_worst(em.serial, em.spec)
    rot = float(per_source_norm_max(em.serial[ROT], em.spec).sum())
    tr = float(per_source_norm_max(em.serial[TRANS], em.spec).sum())
    m = "sum over all joints of all legs of |each joint's max error through its own leg as a serial chain|"
    return Estimate("absolute_sum", comp, "estimate (serial absolute sum; not a bound)", m,
                    (Bound(rot, "estimate", "sum_j max ||C_j,rot s_j||"),),
                    (Bound(tr, "estimate", "sum_j max ||C_j,trans s_j||"),))


# ----------------------------------------------------------------------------- (b) worst case
def worst_case(em: ErrorModel, step_deg: float = 2.0) -> Estimate:
    """Exact per-component closed-loop worst case (closed form) and the bracketed Euclidean worst case."""
    comp = component_worst(em.closed_loop, em.spec)
    rb = norm_bracket(em.closed_loop[ROT], em.spec, step_deg)
    tb = norm_bracket(em.closed_loop[TRANS], em.spec, step_deg)
    return Estimate("worst_case", comp, "exact", "closed form: sum_j h_j(A_j^T e_k) (support functions)",
                    _norm_bounds(rb), _norm_bounds(tb))


def worst_case_state(em: ErrorModel, component: int, sign: float = 1.0) -> F64:
    """A clearance state (M,) attaining the worst case of ``sign · δx_component``."""
    if component not in range(6):
        raise InputError(f"component must be 0..5 ({', '.join(COMPONENTS)}), got {component!r}")
    w = np.zeros(6)
    w[component] = 1.0 if sign >= 0 else -1.0
    return maximizer(em.closed_loop, em.spec, w)


class WorstCaseProblem:
    """``max Σ_c g_cᵀ z_c`` with every source block of every column ``z_c`` in its unit set (DPP).

    Column c of ``G`` (M, n_cols) is ``diag(size) Aᵀ e_k`` for one pose and component k, scaled to
    unit max-abs; the optimum of column c is the worst case of that component. Box/interval
    coordinates are one variable with bounds [-1, 1] (LP part); all disks (balls) are one second-order
    cone constraint ``‖z‖ ≤ 1`` over a (2, ·) ((3, ·)) variable. The problem depends only on the set
    *shapes* and ``n_cols``: it is built and compiled once, then re-solved with Clarabel for each batch
    of ``poses_per_solve`` poses (and any sizes).
    """

    def __init__(self, spec: ClearanceSpec, poses_per_solve: int = 8) -> None:
        import cvxpy as cp

        if isinstance(poses_per_solve, bool) or not isinstance(poses_per_solve, int) or poses_per_solve < 1:
            raise InputError(f"poses_per_solve must be an integer >= 1, got {poses_per_solve!r}")
        self.spec = spec
        self.poses_per_solve = poses_per_solve
        self.n_cols = n_cols = 6 * poses_per_solve
        off = spec.offsets
        self._box_idx = np.array([i for k, s in enumerate(spec.sources) if s.shape in ("interval", "box")
                                  for i in range(off[k], off[k + 1])], dtype=int)
        self._cone_idx = {d: np.array([list(range(off[k], off[k + 1])) for k, s in enumerate(spec.sources)
                                       if s.shape in ("disk", "ball") and s.dim == d], dtype=int).reshape(-1, d)
                          for d in (2, 3)}
        obj = 0
        cons: list[cp.Constraint] = []
        self._params: dict[str, cp.Parameter] = {}
        self._vars: dict[str, cp.Variable] = {}
        if len(self._box_idx):
            self._params["box"] = cp.Parameter((len(self._box_idx), n_cols))
            self._vars["box"] = cp.Variable((len(self._box_idx), n_cols), bounds=[-1.0, 1.0])
            obj = obj + cp.sum(cp.multiply(self._params["box"], self._vars["box"]))
        for d, idx in self._cone_idx.items():
            if len(idx):
                key = f"cone{d}"
                k = len(idx) * n_cols
                self._params[key] = cp.Parameter((d, k))
                self._vars[key] = cp.Variable((d, k))
                obj = obj + cp.sum(cp.multiply(self._params[key], self._vars[key]))
                cons.append(cp.SOC(np.ones(k), self._vars[key], axis=0))
        self.problem = cp.Problem(cp.Maximize(obj), cons)
        if not self.problem.is_dpp():  # pragma: no cover - guarded by construction
            raise SolverFailed("not DPP", "the worst-case problem must be DPP to be compiled once")

    def solve(self, maps: F64, spec: ClearanceSpec | None = None) -> tuple[F64, F64]:
        """Worst case per component for ``maps`` (P, 6, M) or (6, M), P ≤ poses_per_solve.

        ``spec`` (same shapes, other sizes) overrides the sizes of the spec the problem was built for.

        Returns:
            (values (P, 6) [rad | m], maximizing states (P, 6, M)).

        Raises:
            SolverFailed: any solver status other than "optimal".
        """
        import cvxpy as cp

        a = np.asarray(maps, dtype=float)
        a = a[None] if a.ndim == 2 else a
        n_p = len(a)
        if a.ndim != 3 or n_p > self.poses_per_solve or a.shape[1:] != (6, self.spec.n_vars):
            raise InputError(f"maps must have shape (<= {self.poses_per_solve}, 6, {self.spec.n_vars}), "
                             f"got {np.shape(maps)}")
        use = self.spec if spec is None else spec
        if use.dims != self.spec.dims or _is_box(use) != _is_box(self.spec):
            raise InputError("the WorstCaseProblem was built for another clearance set shape")
        sizes = np.concatenate([[s.size] * s.dim for s in use.sources])
        g = np.zeros((self.spec.n_vars, self.n_cols))
        g[:, :6 * n_p] = (a * sizes).reshape(-1, self.spec.n_vars).T  # (M, 6P)
        scale = np.abs(g).max(axis=0)
        scale[scale == 0] = 1.0
        g /= scale
        if "box" in self._params:
            self._params["box"].value = g[self._box_idx]
        for d, idx in self._cone_idx.items():
            if len(idx):  # column layout (source, col) -> source * n_cols + col
                self._params[f"cone{d}"].value = np.transpose(g[idx], (1, 0, 2)).reshape(d, -1)
        self.problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
        status = self.problem.status
        if status != cp.OPTIMAL:
            raise SolverFailed(str(status), "worst-case LP/SOCP (cvxpy + Clarabel)")
        z = np.zeros_like(g)
        if "box" in self._vars:
            z[self._box_idx] = np.asarray(self._vars["box"].value)
        for d, idx in self._cone_idx.items():
            if len(idx):
                zc = np.asarray(self._vars[f"cone{d}"].value).reshape(d, len(idx), self.n_cols)
                z[idx] = np.transpose(zc, (1, 0, 2))
        vals = ((g * z).sum(axis=0) * scale)[:6 * n_p]
        states = (z[:, :6 * n_p].T * sizes).reshape(n_p, 6, -1)
        return vals.reshape(n_p, 6), states


def worst_case_cvxpy(em: ErrorModel, problem: WorstCaseProblem | None = None) -> Estimate:
    """Per-component worst case by cvxpy + Clarabel (same definition as :func:`worst_case`)."""
    prob = problem or WorstCaseProblem(em.spec, 1)
    vals, _ = prob.solve(em.closed_loop, em.spec)
    closed = worst_case(em)
    return Estimate("worst_case", vals[0], "exact", "cvxpy DPP + Clarabel (LP/SOCP)",
                    closed.rotation_norm, closed.translation_norm)


# ----------------------------------------------------------------------------- (c) statistical
def variances(spec: ClearanceSpec, distribution: Distribution) -> F64:
    """Per-coordinate variances (M,) of the clearance state for a distribution."""
    if distribution not in ("uniform", "boundary"):
        raise InputError(f"distribution must be 'uniform' or 'boundary', got {distribution!r}")
    out = []
    for s in spec.sources:
        if s.shape in ("interval", "box"):
            v = s.size**2 / 3.0 if distribution == "uniform" else s.size**2
        elif s.shape == "disk":
            v = s.size**2 / 4.0 if distribution == "uniform" else s.size**2 / 2.0
        else:
            v = s.size**2 / 5.0 if distribution == "uniform" else s.size**2 / 3.0
        out.extend([v] * s.dim)
    return np.array(out)


def _stream_key(rng: np.random.Generator) -> np.uint64:
    """One 64-bit stream key drawn from ``rng`` (the whole Monte Carlo stream follows from it)."""
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy Generator (np.random.default_rng(seed)), got {type(rng).__name__}")
    return np.uint64(rng.integers(0, 2**64, dtype=np.uint64))


def _check_sampling(n: object, distribution: object) -> int:
    if distribution not in ("uniform", "boundary"):
        raise InputError(f"distribution must be 'uniform' or 'boundary', got {distribution!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InputError(f"sample count must be an integer >= 0, got {n!r}")
    return int(n)


def sample_states(spec: ClearanceSpec, n: int, rng: np.random.Generator,
                  distribution: Distribution = "uniform") -> F64:
    """``n`` independent clearance states (n, M) [rad | m]: uniform in each set or on its boundary.

    Generated by the compiled counter-based sampler of :mod:`upu_mb.clearance.montecarlo` (float64;
    one 64-bit stream key drawn from ``rng``): the very states whose images :func:`sample_errors`
    returns for an ``rng`` in the same state, i.e. ``sample_errors(A, …) = sample_states(…) @ Aᵀ``
    (to round-off).
    """
    n = _check_sampling(n, distribution)
    from upu_mb.clearance import montecarlo as mc

    key = _stream_key(rng)
    smp = mc.Sampler.build(np.zeros((0, spec.n_vars)), spec)
    return mc.generate_states(smp, n, key, distribution == "boundary")


def sample_errors(mat: F64, spec: ClearanceSpec, n: int, rng: np.random.Generator,
                  distribution: Distribution = "uniform") -> F64:
    """``n`` platform errors ``A s`` (n, R) for independent random states, without storing ``s``.

    ``mat`` (R, M) is the map (e.g. :attr:`ErrorModel.closed_loop`, rows x, y, z [m], rx, ry, rz [rad]).
    Same distributions and, for an ``rng`` in the same state, the same states as
    :func:`sample_states`; generated by the compiled counter-based sampler of
    :mod:`upu_mb.clearance.montecarlo` in float64 (blocks of samples in SIMD lanes, one matrix product per
    block; one 64-bit stream key drawn from ``rng``, so a seeded ``rng`` gives reproducible samples).
    """
    n = _check_sampling(n, distribution)
    from upu_mb.clearance import montecarlo as mc

    key = _stream_key(rng)
    return mc.generate(mc.Sampler.build(mat, spec), n, key, distribution == "boundary")


@dataclass(frozen=True)
class Statistical:
    """Statistical description of δx for independent clearances.

    Attributes:
        distribution: "uniform" or "boundary"; samples, seed: Monte Carlo inputs.
        std: RSS standard deviation per component (6,); rss_p99 = 2.576·std (Gaussian approximation).
        rms_rotation_norm, rms_translation_norm: √trace of the rotation / translation covariance.
        mc_std: Monte Carlo standard deviation (6,).
        mc_percentiles: {p: (8,)} of |δx_k| (6) then ‖δθ‖, ‖δp‖.
        mc_max: (8,) largest sampled values (never above the worst case).
        chebyshev_p99: (6,) distribution-free upper bound of the p99 of |δx_k| (10 σ_k).
        hoeffding_p99: (6,) upper bound of the p99 (independent bounded sources).
        chebyshev_p99_norm: (2,) 10·√trace bound for ‖δθ‖, ‖δp‖ (Markov on ‖δx‖²).
    """

    distribution: Distribution
    samples: int
    seed: int | None
    std: F64
    rss_p99: F64
    rms_rotation_norm: float
    rms_translation_norm: float
    mc_std: F64
    mc_percentiles: dict[float, F64]
    mc_max: F64
    chebyshev_p99: F64
    hoeffding_p99: F64
    chebyshev_p99_norm: F64


def statistical(em: ErrorModel, samples: int = 100_000, seed: int | None = 0,
                distribution: Distribution = "uniform") -> Statistical:
    """RSS, Monte Carlo percentiles and distribution-free p99 bounds (module docstring (c)).

    The Monte Carlo runs in the compiled sampler (:func:`upu_mb.clearance.montecarlo.monte_carlo`):
    two passes over the same counter-based samples (moments, maxima and histograms; then the samples
    of the bins holding the requested ranks), so the percentiles are exact and memory does not grow
    with ``samples``. For a given seed the result does not depend on the thread count (percentiles and
    maxima bit for bit; see the module docstring of :mod:`upu_mb.clearance.montecarlo`).

    Raises:
        InputError: ``samples`` not an integer within 10..1e8, a negative seed, an unknown distribution.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not 10 <= samples <= 100_000_000:
        raise InputError(f"samples must be an integer within 10..1e8, got {samples!r}")
    if distribution not in ("uniform", "boundary"):
        raise InputError(f"distribution must be 'uniform' or 'boundary', got {distribution!r}")
    from upu_mb.clearance import montecarlo as mc

    key = mc.key_from_seed(seed)
    a = em.closed_loop
    cov = (a * variances(em.spec, distribution)) @ a.T
    std = np.sqrt(np.diag(cov))
    bounds = np.concatenate([component_worst(a, em.spec), [per_source_norm_max(a[ROT], em.spec).sum(),
                                                          per_source_norm_max(a[TRANS], em.spec).sum()]])
    mom = mc.monte_carlo(mc.Sampler.build(a, em.spec), samples, key, distribution == "boundary", bounds,
                         PERCENTILES, rot0=ROT.start, trans0=TRANS.start)
    m_jk = np.stack([_per_source_support(a[k], em.spec) for k in range(6)])  # (6, n_sources)
    hoeff = np.sqrt(2.0 * math.log(2.0 / 0.01) * (m_jk**2).sum(-1))
    tr = np.array([math.sqrt(np.trace(cov[ROT, ROT])), math.sqrt(np.trace(cov[TRANS, TRANS]))])
    return Statistical(distribution, samples, seed, std, Z99 * std, float(tr[0]), float(tr[1]), mom.std,
                       mom.percentiles, mom.max, 10.0 * std, hoeff, 10.0 * tr)


def _per_source_support(g: F64, spec: ClearanceSpec) -> F64:
    """``h_j(g_j)`` per source for one row ``g`` (M,) -> (n_sources,)."""
    off = spec.offsets
    out = []
    for k, (src, box) in enumerate(zip(spec.sources, _is_box(spec), strict=True)):
        blk = g[off[k]:off[k + 1]]
        out.append(src.size * (np.abs(blk).sum() if box else np.linalg.norm(blk)))
    return np.array(out)


# ----------------------------------------------------------------------------- all three
@dataclass(frozen=True)
class ClearanceBounds:
    """The three estimates at one pose, plus the statistical details (uniform and boundary contact)."""

    model: ErrorModel
    absolute_sum: Estimate
    worst_case: Estimate
    statistical: Estimate
    uniform: Statistical
    boundary: Statistical
    status: str = "ok"

    @property
    def ratio_abs_to_worst(self) -> F64:
        """abs-sum / worst case per component (inf where the worst case is 0 and the sum is not)."""
        return _ratio(self.absolute_sum.components, self.worst_case.components)

    @property
    def ratio_worst_to_p99(self) -> F64:
        """worst case / Monte Carlo p99 (uniform) per component."""
        return _ratio(self.worst_case.components, self.statistical.components)


def _ratio(a: F64, b: F64) -> F64:
    tol = 1e-12 * max(float(np.abs(a).max()), float(np.abs(b).max()), 1e-300)
    out = np.where(np.abs(b) > tol, a / np.where(np.abs(b) > tol, b, 1.0), np.where(np.abs(a) > tol, np.inf, 1.0))
    return np.asarray(out, dtype=float)


#: Monte Carlo engine of :func:`clearance_bounds`: "compiled" (numba, :func:`statistical`), "numpy"
#: (:func:`upu_mb.clearance.montecarlo_numpy.statistical_numpy`: the same samples, no numba start-up) or
#: "auto" (numpy up to :data:`NUMPY_MC_SAMPLES` samples, where numba's ~1 s start-up dominates)
McEngine = Literal["auto", "compiled", "numpy"]
NUMPY_MC_SAMPLES = 200_000


def clearance_bounds(em: ErrorModel, samples: int = 100_000, seed: int | None = 0,
                     step_deg: float = 2.0, engine: McEngine = "auto") -> ClearanceBounds:
    """Absolute sum, exact worst case and statistical estimates at the pose of ``em``.

    ``engine`` picks the Monte Carlo implementation (:data:`McEngine`); both draw the same seeded
    samples, so the result is the same to round-off (~1e-13 relative) whichever runs.
    """
    if engine not in ("auto", "compiled", "numpy"):
        raise InputError(f"engine must be 'auto', 'compiled' or 'numpy', got {engine!r}")
    use_numpy = engine == "numpy" or (engine == "auto" and isinstance(samples, int)
                                      and samples <= NUMPY_MC_SAMPLES)
    if use_numpy:
        from upu_mb.clearance.montecarlo_numpy import statistical_numpy as stat
    else:
        stat = statistical
    ab = absolute_sum(em)
    wc = worst_case(em, step_deg)
    uni = stat(em, samples, seed, "uniform")
    bnd = stat(em, samples, None if seed is None else seed + 1, "boundary")  # an independent stream
    st = Estimate(
        "statistical", uni.mc_percentiles[99.0][:6], "statistical p99 (Monte Carlo, uniform clearances)",
        f"{samples} seeded samples (seed {seed}); RSS and boundary-contact variant in details",
        (Bound(float(uni.mc_percentiles[99.0][6]), "statistical p99", "Monte Carlo, uniform"),
         Bound(float(bnd.mc_percentiles[99.0][6]), "statistical p99", "Monte Carlo, boundary contact"),
         Bound(float(min(uni.chebyshev_p99_norm[0], wc.rotation_norm[-1].value)), "upper p99",
               "distribution-free: min(10 sqrt(trace cov), worst case)")),
        (Bound(float(uni.mc_percentiles[99.0][7]), "statistical p99", "Monte Carlo, uniform"),
         Bound(float(bnd.mc_percentiles[99.0][7]), "statistical p99", "Monte Carlo, boundary contact"),
         Bound(float(min(uni.chebyshev_p99_norm[1], wc.translation_norm[-1].value)), "upper p99",
               "distribution-free: min(10 sqrt(trace cov), worst case)")),
    )
    return ClearanceBounds(em, ab, wc, st, uni, bnd)


__all__ = [
    "MAP_CHUNK", "NUMPY_MC_SAMPLES", "Bound", "ClearanceBounds", "Estimate", "McEngine", "NormBracket", "Statistical",
    "WorstCaseMap", "WorstCaseProblem", "absolute_sum", "clearance_bounds", "component_worst", "hemisphere_grid",
    "maximizer", "norm_bracket", "per_source_norm_max", "sample_errors", "sample_states", "statistical", "support",
    "variances", "worst_case", "worst_case_cvxpy", "worst_case_map", "worst_case_state",
]
