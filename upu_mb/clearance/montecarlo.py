"""Compiled Monte Carlo of the linearised clearance model ``δx = A s`` (blocked, bounded memory).

Random numbers: a counter-based SplitMix64 stream (Steele, Lea & Flood, OOPSLA 2014). Draw number
``c`` of a stream keyed by ``key`` is ``mix(key + (c + 1)·γ)`` — exactly SplitMix64's c-th output — so
any sample can be generated independently of the others. Sample ``i``, state slot ``j``, attempt ``t``
uses draw ``c = (i·slots + j)·64 + t``.

Per source (sizes folded into the columns of ``A``):

* interval / box coordinate: ``2u - 1`` with ``u`` a 53-bit uniform on [0, 1) (uniform), or a random
  sign (boundary contact);
* disk / ball: a point uniform in the unit square / cube (32-bit coordinates, cell centres) accepted
  inside the unit disk / ball (rejection, at most 64 attempts: the chance of running out is
  ``(1 - π/4)^64 < 1e-42`` for a disk and ``(1 - π/6)^64 < 1e-20`` for a ball; the origin is used
  then), and for boundary contact that point normalised (a uniform direction).

Same distributions as :func:`upu_mb.clearance.bounds.sample_states`; float64 throughout.

Blocked evaluation (:data:`BLOCK` samples at a time): the samples of a block are the SIMD lanes. For
one state slot the SplitMix64 states of consecutive samples differ by a constant (``slots·64·γ``), a
vector induction, so LLVM generates the draws of all lanes with vector 64-bit multiplies (AVX-512DQ
``vpmullq``); disks and balls try two rejection attempts in the lanes and finish the few lanes
rejected twice one by one. The block's states (M, BLOCK) then go through one matrix product with the
map (four state coordinates per pass over the lanes).

What is guaranteed (tested):

* a sample depends only on ``(key, i)``: :func:`generate` gives bit-identical samples whatever the
  block size, the thread count and how a run is split (``first``); :func:`generate_states` are the
  states of those very samples (``generate = generate_states · Aᵀ`` to round-off: the two sum the
  products in different orders);
* :func:`monte_carlo`: maxima and percentiles (order statistics of those samples) are bit-identical
  for any block size and thread count; the moments are sums over a fixed partition of the samples
  (:data:`N_CHUNKS` chunks, per-lane partial sums within a chunk), so they do not depend on the
  thread count, and change with the block size only by round-off.

Statistics of ``|δx_k|`` and of the two norms (columns ``abs_0..R-1, ‖rot‖, ‖trans‖``) are
accumulated in one pass (sums, sums of squares, maxima and a fine histogram on ``[0, bound]`` with an
analytic ``bound``); a second pass regenerates the same samples and collects only those in the
histogram bins that hold the requested order statistics, so the percentiles are exactly numpy's
``"linear"`` percentiles of all samples, with memory independent of the sample count (histograms per
worker thread: integer counts, exact in any order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from upu_mb.clearance.model import ClearanceSpec

# the stream's constants and seed -> key map: one definition, in the numba-free module
from upu_mb.clearance.montecarlo_numpy import GAMMA, M1, M2, MAX_ATTEMPTS, key_from_seed
from upu_mb.errors import InputError
from upu_mb.kinematics import jit as _jit  # noqa: F401  (numba cache dir, before any @njit runs)

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

N_BINS = 1 << 14
N_CHUNKS = 64  # fixed: the moment sums do not depend on the thread count
BLOCK = 256  # samples per block (SIMD lanes); any 1..MAX_BLOCK gives the same samples
MAX_BLOCK = 1 << 16


@numba.njit(inline="always")
def _mix(z: np.uint64) -> np.uint64:  # pragma: no cover - compiled
    """SplitMix64's output function of the state ``z``."""
    z = (z ^ (z >> np.uint64(30))) * M1
    z = (z ^ (z >> np.uint64(27))) * M2
    return z ^ (z >> np.uint64(31))


@numba.njit(inline="always")
def _draw(key: np.uint64, c: np.uint64) -> np.uint64:  # pragma: no cover - compiled
    """Draw ``c`` of the stream ``key``: SplitMix64's output for the state ``key + (c + 1)·γ``."""
    return _mix(key + (c + np.uint64(1)) * GAMMA)


@numba.njit(inline="always")
def _u53(z: np.uint64) -> float:  # pragma: no cover - compiled
    return float(np.int64(z >> np.uint64(11))) * (1.0 / 9007199254740992.0)  # signed: one cvtsi2sd


@numba.njit(inline="always")
def _sym32(z: np.uint64) -> float:  # pragma: no cover - compiled
    """Low 32 bits -> cell centre in (-1, 1)."""
    return (float(np.int64(z & np.uint64(0xFFFFFFFF))) + 0.5) * (2.0 / 4294967296.0) - 1.0


@numba.njit(inline="always")
def _round(key: np.uint64, c0: np.uint64, c1: np.uint64, ball: bool, boundary: bool,
           t0: int) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """Rejection attempts ``t0 .. MAX_ATTEMPTS - 1`` of a point in the unit disk / ball (or on its boundary)."""
    for t in range(t0, MAX_ATTEMPTS):
        z = _draw(key, c0 + np.uint64(t))
        a0 = _sym32(z >> np.uint64(32))
        a1 = _sym32(z)
        a2 = 0.0
        if ball:
            a2 = _sym32(_draw(key, c1 + np.uint64(t)) >> np.uint64(32))
        rr = a0 * a0 + a1 * a1 + a2 * a2
        if rr <= 1.0:
            if boundary:
                inv = 1.0 / math.sqrt(rr)
                return a0 * inv, a1 * inv, a2 * inv
            return a0, a1, a2
    return 0.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True)
def _states(key: np.uint64, box: I64, disk: I64, ball: I64, slots: int, boundary: bool, i0: int, nb: int,
            st: F64, rej: NDArray[np.bool_]) -> None:  # pragma: no cover - compiled
    """Unit-set states of samples ``i0 .. i0 + nb - 1`` into ``st[:, :nb]`` (M, BLOCK); ``rej`` scratch.

    The samples of the block are the SIMD lanes: for one state slot, the SplitMix64 state of sample
    ``i0 + k`` is ``h0 + k·(step·γ)`` (``step`` = counter stride between samples), a vector induction.
    Disks and balls: attempts 0 and 1 of the rejection in the lanes, the few lanes rejected twice
    (4.6 % for a disk, 23 % for a ball) go on one by one. Bit for bit the stream of the module docstring.
    """
    ma = np.uint64(MAX_ATTEMPTS)
    step = np.uint64(slots) * ma  # counter step from one sample to the next
    sg = step * GAMMA  # SplitMix64 state step from one sample to the next
    base = np.uint64(i0) * np.uint64(slots)
    for q in range(box.shape[0]):
        col = box[q]
        s0 = st[col]
        h = key + ((base + np.uint64(col)) * ma + np.uint64(1)) * GAMMA
        if boundary:
            for k in range(nb):
                s0[k] = 1.0 - 2.0 * float(np.int64(_mix(h) >> np.uint64(63)))
                h += sg
        else:
            for k in range(nb):
                s0[k] = 2.0 * _u53(_mix(h)) - 1.0
                h += sg
    for q in range(disk.shape[0]):
        col = disk[q]
        s0 = st[col]
        s1 = st[col + 1]
        c0 = (base + np.uint64(col)) * ma
        h = key + (c0 + np.uint64(1)) * GAMMA
        for k in range(nb):  # attempts 0 and 1 in the lanes
            z = _mix(h)
            p0 = _sym32(z >> np.uint64(32))
            p1 = _sym32(z)
            z = _mix(h + GAMMA)
            t0 = _sym32(z >> np.uint64(32))
            t1 = _sym32(z)
            ok = p0 * p0 + p1 * p1 <= 1.0
            p0 = p0 if ok else t0
            p1 = p1 if ok else t1
            rej[k] = p0 * p0 + p1 * p1 > 1.0
            s0[k] = p0
            s1[k] = p1
            h += sg
        if boundary:
            for k in range(nb):
                inv = 1.0 / math.sqrt(s0[k] * s0[k] + s1[k] * s1[k])
                s0[k] *= inv
                s1[k] *= inv
        for k in range(nb):  # the lanes rejected twice go on, one by one
            if rej[k]:
                s0[k], s1[k], _ = _round(key, c0 + np.uint64(k) * step, np.uint64(0), False, boundary, 2)
    for q in range(ball.shape[0]):
        col = ball[q]
        s0 = st[col]
        s1 = st[col + 1]
        s2 = st[col + 2]
        c0 = (base + np.uint64(col)) * ma
        c1 = (base + np.uint64(col + 1)) * ma
        h = key + (c0 + np.uint64(1)) * GAMMA
        g = key + (c1 + np.uint64(1)) * GAMMA
        for k in range(nb):  # attempts 0 and 1 in the lanes
            z = _mix(h)
            p0 = _sym32(z >> np.uint64(32))
            p1 = _sym32(z)
            p2 = _sym32(_mix(g) >> np.uint64(32))
            z = _mix(h + GAMMA)
            t0 = _sym32(z >> np.uint64(32))
            t1 = _sym32(z)
            t2 = _sym32(_mix(g + GAMMA) >> np.uint64(32))
            ok = p0 * p0 + p1 * p1 + p2 * p2 <= 1.0
            p0 = p0 if ok else t0
            p1 = p1 if ok else t1
            p2 = p2 if ok else t2
            rej[k] = p0 * p0 + p1 * p1 + p2 * p2 > 1.0
            s0[k] = p0
            s1[k] = p1
            s2[k] = p2
            h += sg
            g += sg
        if boundary:
            for k in range(nb):
                inv = 1.0 / math.sqrt(s0[k] * s0[k] + s1[k] * s1[k] + s2[k] * s2[k])
                s0[k] *= inv
                s1[k] *= inv
                s2[k] *= inv
        for k in range(nb):
            if rej[k]:
                s0[k], s1[k], s2[k] = _round(key, c0 + np.uint64(k) * step, c1 + np.uint64(k) * step, True,
                                             boundary, 2)


@numba.njit(cache=True, nogil=True)
def _map(at: F64, st: F64, nb: int, x: F64) -> None:  # pragma: no cover - compiled
    """``x[:, :nb] = atᵀ st[:, :nb]``: (R, BLOCK) from the map ``at`` (M, R) and the states (M, BLOCK).

    Four state coordinates per pass over the lanes; each sample's sum runs over the coordinates in
    state order, ``x_r = (((… + a_0 s_0 + a_1 s_1) + a_2 s_2) + a_3 s_3) …`` — the same operations
    whatever the block, so a sample's value does not depend on the block it falls in.
    """
    n_state, n_rows = at.shape
    n4 = n_state - n_state % 4
    for r in range(n_rows):
        xr = x[r]
        for k in range(nb):
            xr[k] = 0.0
        for c in range(0, n4, 4):
            a0 = at[c, r]
            a1 = at[c + 1, r]
            a2 = at[c + 2, r]
            a3 = at[c + 3, r]
            s0 = st[c]
            s1 = st[c + 1]
            s2 = st[c + 2]
            s3 = st[c + 3]
            for k in range(nb):
                xr[k] += ((a0 * s0[k] + a1 * s1[k]) + a2 * s2[k]) + a3 * s3[k]
        for c in range(n4, n_state):
            a0 = at[c, r]
            s0 = st[c]
            for k in range(nb):
                xr[k] += a0 * s0[k]


@numba.njit(parallel=True, cache=True, nogil=True)
def _generate(key: np.uint64, at: F64, box: I64, disk: I64, ball: I64, sizes: F64, boundary: bool,
              first: int, states: bool, block: int, out: F64) -> None:  # pragma: no cover - compiled
    """Samples ``first .. first + n - 1`` into ``out``: errors ``A s`` (n, R), or the states (n, M) [SI]."""
    n = out.shape[0]
    slots = sizes.shape[0]
    n_rows = at.shape[1]
    n_blocks = (n + block - 1) // block
    n_chunks = min(N_CHUNKS, n_blocks)
    for ch in numba.prange(n_chunks):
        st = np.empty((slots, block))
        x = np.empty((n_rows, block))
        rej = np.empty(block, dtype=np.bool_)
        for b in range(ch * n_blocks // n_chunks, (ch + 1) * n_blocks // n_chunks):
            i = b * block
            nb = min(block, n - i)
            _states(key, box, disk, ball, slots, boundary, first + i, nb, st, rej)
            if states:
                for k in range(nb):
                    for c in range(slots):
                        out[i + k, c] = st[c, k] * sizes[c]
            else:
                _map(at, st, nb, x)
                for k in range(nb):
                    for r in range(n_rows):
                        out[i + k, r] = x[r, k]


@numba.njit(cache=True, nogil=True)
def _derive(x: F64, nb: int, rot0: int, trans0: int, inv_width: F64, d: F64,
            bins: I64) -> None:  # pragma: no cover - compiled
    """Derived columns ``d[:, :nb]`` (C, block) and their histogram bins ``bins[:, :nb]``.

    Columns: |x_r| for every row, then ‖x[rot0:rot0+3]‖ and ‖x[trans0:trans0+3]‖ (a negative index:
    absent). Bin ``floor(d·inv_width)``, the values at or beyond the last bin in the last bin.
    """
    n_rows = x.shape[0]
    n_bins = N_BINS
    top = float(N_BINS)
    for r in range(n_rows):
        xr = x[r]
        dr = d[r]
        for k in range(nb):
            dr[k] = abs(xr[k])
    j = n_rows
    for r0 in (rot0, trans0):
        if r0 >= 0:
            xa = x[r0]
            xb = x[r0 + 1]
            xc = x[r0 + 2]
            dj = d[j]
            for k in range(nb):
                dj[k] = math.sqrt(xa[k] * xa[k] + xb[k] * xb[k] + xc[k] * xc[k])
            j += 1
    for c in range(j):
        w = inv_width[c]
        dc = d[c]
        bc = bins[c]
        for k in range(nb):
            t = dc[k] * w
            bc[k] = n_bins - 1 if t >= top else int(t)


@numba.njit(parallel=True, cache=True, nogil=True)
def _pass_stats(key: np.uint64, at: F64, box: I64, disk: I64, ball: I64, slots: int, boundary: bool,
                n: int, rot0: int, trans0: int, inv_width: F64, block: int, s1: F64, s2: F64, mx: F64,
                hist: I64) -> None:  # pragma: no cover - compiled
    """Per chunk ``ch``: sums ``s1``, ``s2`` (chunks, R) and maxima ``mx`` (chunks, C); per worker
    ``w`` (chunks ``w, w + W, …``): histograms ``hist`` (W, C, N_BINS)."""
    n_chunks = s1.shape[0]
    n_workers = hist.shape[0]
    n_rows = at.shape[1]
    n_cols = inv_width.shape[0]
    for w in numba.prange(n_workers):
        st = np.empty((slots, block))
        x = np.empty((n_rows, block))
        d = np.empty((n_cols, block))
        bins = np.empty((n_cols, block), dtype=np.int64)
        rej = np.empty(block, dtype=np.bool_)
        l1 = np.empty((n_rows, block))
        l2 = np.empty((n_rows, block))
        lm = np.empty((n_cols, block))
        hw = hist[w]
        for ch in range(w, n_chunks, n_workers):
            l1[:] = 0.0
            l2[:] = 0.0
            lm[:] = 0.0
            a = ch * n // n_chunks
            e = (ch + 1) * n // n_chunks
            for i in range(a, e, block):
                nb = min(block, e - i)
                _states(key, box, disk, ball, slots, boundary, i, nb, st, rej)
                _map(at, st, nb, x)
                for r in range(n_rows):
                    xr = x[r]
                    l1r = l1[r]
                    l2r = l2[r]
                    for k in range(nb):
                        l1r[k] += xr[k]
                        l2r[k] += xr[k] * xr[k]
                _derive(x, nb, rot0, trans0, inv_width, d, bins)
                for c in range(n_cols):
                    dc = d[c]
                    lmc = lm[c]
                    for k in range(nb):
                        lmc[k] = max(lmc[k], dc[k])
                    hc = hw[c]
                    bc = bins[c]
                    for k in range(nb):
                        hc[bc[k]] += 1
            for r in range(n_rows):
                s1[ch, r] = l1[r].sum()
                s2[ch, r] = l2[r].sum()
            for c in range(n_cols):
                mx[ch, c] = lm[c].max()


@numba.njit(parallel=True, cache=True, nogil=True)
def _pass_collect(key: np.uint64, at: F64, box: I64, disk: I64, ball: I64, slots: int, boundary: bool,
                  n: int, rot0: int, trans0: int, inv_width: F64, block: int, n_chunks: int, want: I64,
                  offsets: I64, out: F64) -> None:  # pragma: no cover - compiled
    """Write the values of column c that fall in a wanted bin (``want[c, bin]`` = 1) to ``out``.

    Same samples, chunks and workers as :func:`_pass_stats`; ``offsets[w, c]`` is where worker w starts
    writing column c's values (from its histograms, so workers never collide).
    """
    n_workers = offsets.shape[0]
    n_rows = at.shape[1]
    n_cols = inv_width.shape[0]
    for w in numba.prange(n_workers):
        st = np.empty((slots, block))
        x = np.empty((n_rows, block))
        d = np.empty((n_cols, block))
        bins = np.empty((n_cols, block), dtype=np.int64)
        rej = np.empty(block, dtype=np.bool_)
        pos = offsets[w].copy()
        for ch in range(w, n_chunks, n_workers):
            a = ch * n // n_chunks
            e = (ch + 1) * n // n_chunks
            for i in range(a, e, block):
                nb = min(block, e - i)
                _states(key, box, disk, ball, slots, boundary, i, nb, st, rej)
                _map(at, st, nb, x)
                _derive(x, nb, rot0, trans0, inv_width, d, bins)
                for c in range(n_cols):
                    wc = want[c]
                    dc = d[c]
                    bc = bins[c]
                    p = pos[c]
                    for k in range(nb):
                        if wc[bc[k]]:
                            out[p] = dc[k]
                            p += 1
                    pos[c] = p


@dataclass(frozen=True)
class Sampler:
    """A clearance spec and a linear map prepared for the compiled sampler (build once, sample many).

    Attributes:
        at: (M, R) transposed map with the source sizes folded in.
        box: state columns of the interval/box coordinates; disk, ball: first state column of each
            disk / ball source.
        sizes: (M,) size of the source of each state coordinate [rad | m].
        slots: state coordinates per sample (M).
    """

    at: F64
    box: I64
    disk: I64
    ball: I64
    sizes: F64
    slots: int

    @classmethod
    def build(cls, mat: F64, spec: ClearanceSpec) -> Sampler:
        """From a map ``mat`` (R, M) (``δx = mat · s``; R may be 0 to draw states only) and the spec of ``s``."""
        a = np.asarray(mat, dtype=float)
        if a.ndim != 2 or a.shape[1] != spec.n_vars or not np.all(np.isfinite(a)):
            raise InputError(f"map must be a finite (R, {spec.n_vars}) array, got shape {np.shape(mat)}")
        sizes = np.concatenate([[s.size] * s.dim for s in spec.sources]).astype(float)
        off = spec.offsets
        box = [c for k, s in enumerate(spec.sources) if s.shape in ("interval", "box")
               for c in range(off[k], off[k + 1])]
        disk = [off[k] for k, s in enumerate(spec.sources) if s.shape == "disk"]
        ball = [off[k] for k, s in enumerate(spec.sources) if s.shape == "ball"]
        return cls(np.ascontiguousarray((a * sizes).T), np.array(box, dtype=np.int64),
                   np.array(disk, dtype=np.int64), np.array(ball, dtype=np.int64), sizes, spec.n_vars)


def _check_count(n: object, what: str = "sample count") -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InputError(f"{what} must be an integer >= 0, got {n!r}")
    return int(n)


def _check_block(block: object) -> int:
    if isinstance(block, bool) or not isinstance(block, (int, np.integer)) or not 1 <= block <= MAX_BLOCK:
        raise InputError(f"block must be an integer within 1..{MAX_BLOCK}, got {block!r}")
    return int(block)


def _run(sampler: Sampler, n: int, key: np.uint64, boundary: bool, first: int, block: int, states: bool) -> F64:
    n = _check_count(n)
    first = _check_count(first, "first sample index")
    block = _check_block(block)
    if (first + n) * sampler.slots * MAX_ATTEMPTS >= 2**64:
        raise InputError(f"samples {first}..{first + n - 1} run past the 2^64 draws of one stream")
    out = np.empty((n, sampler.slots if states else sampler.at.shape[1]))
    if n:
        _generate(np.uint64(key), sampler.at, sampler.box, sampler.disk, sampler.ball, sampler.sizes,
                  bool(boundary), first, states, block, out)
    return out


def generate(sampler: Sampler, n: int, key: np.uint64, boundary: bool, first: int = 0,
             block: int = BLOCK) -> F64:
    """Samples ``first .. first + n - 1`` of the stream ``key``: platform errors (n, R) (``A s``, SI).

    ``block`` only sets how many samples share the SIMD lanes: the samples are the same for any block.
    """
    return _run(sampler, n, key, boundary, first, block, False)


def generate_states(sampler: Sampler, n: int, key: np.uint64, boundary: bool, first: int = 0,
                    block: int = BLOCK) -> F64:
    """The clearance states (n, M) [rad | m] of the samples :func:`generate` maps (same key, same indices)."""
    return _run(sampler, n, key, boundary, first, block, True)


@dataclass(frozen=True)
class Moments:
    """Monte Carlo statistics of ``n`` samples.

    ``mean``, ``std``: (R,) per row of δx; ``max``: (C,) of the derived columns (|δx_k|, then the
    norms); ``percentiles``: {p: (C,)} exact (numpy "linear") percentiles of the derived columns.
    """

    n: int
    mean: F64
    std: F64
    max: F64
    percentiles: dict[float, F64]


def monte_carlo(sampler: Sampler, n: int, key: np.uint64, boundary: bool, bounds: F64,
                percentiles: tuple[float, ...], rot0: int = -1, trans0: int = -1,
                block: int = BLOCK) -> Moments:
    """Moments, maxima and exact percentiles of ``|δx_k|`` and the norms over ``n`` samples.

    Args:
        sampler: the prepared map.
        n: sample count (>= 1).
        key: stream key (:func:`key_from_seed`).
        boundary: boundary contact (True) or uniform in the sets (False).
        bounds: (C,) upper bounds of the derived columns (C = R + number of norms); the histogram
            spans [0, bound] (values above it, from round-off, go to the last bin and are still exact).
        percentiles: in [0, 100].
        rot0, trans0: first row of the rotation / translation triple (-1: no such norm).
        block: samples per block (SIMD lanes); see the module docstring for what depends on it.

    Memory: O(threads · C · N_BINS) integers plus the samples of the few bins that hold the
    requested ranks (about ``n · C · len(percentiles) · 2 / N_BINS`` values for smooth distributions).
    """
    n = _check_count(n)
    block = _check_block(block)
    n_rows = sampler.at.shape[1]
    if n < 1 or n_rows < 1:
        raise InputError(f"monte_carlo needs n >= 1 samples of a map with >= 1 row, got n = {n}, R = {n_rows}")
    if n * sampler.slots * MAX_ATTEMPTS >= 2**64:
        raise InputError(f"{n} samples run past the 2^64 draws of one stream")
    for name, r0 in (("rot0", rot0), ("trans0", trans0)):
        if isinstance(r0, bool) or not isinstance(r0, (int, np.integer)) or not -1 <= r0 <= n_rows - 3:
            raise InputError(f"{name} must be -1 or a row index within 0..{n_rows - 3}, got {r0!r}")
    n_cols = n_rows + (rot0 >= 0) + (trans0 >= 0)
    b = np.asarray(bounds, dtype=float)
    if b.shape != (n_cols,) or not np.all(np.isfinite(b)):
        raise InputError(f"bounds must be {n_cols} finite numbers")
    pcts = [float(p) for p in percentiles]
    if not all(0.0 <= p <= 100.0 for p in pcts):
        raise InputError(f"percentiles must be within 0..100, got {percentiles!r}")
    width = np.maximum(b, 1e-300) * (1.0 + 1e-9) / N_BINS
    iw = np.ascontiguousarray(1.0 / width)
    chunks = N_CHUNKS if n >= N_CHUNKS else 1
    workers = max(1, min(numba.get_num_threads(), chunks))
    s1 = np.zeros((chunks, n_rows))
    s2 = np.zeros((chunks, n_rows))
    mx = np.zeros((chunks, n_cols))
    hist = np.zeros((workers, n_cols, N_BINS), dtype=np.int64)
    args = (np.uint64(key), sampler.at, sampler.box, sampler.disk, sampler.ball, sampler.slots, bool(boundary),
            int(n), int(rot0), int(trans0), iw, block)
    _pass_stats(*args, s1, s2, mx, hist)
    h = hist.sum(axis=0)  # (C, B)
    mean = s1.sum(0) / n
    std = np.sqrt(np.maximum(s2.sum(0) / n - mean**2, 0.0))
    # ranks needed by numpy's linear interpolation: floor(h) and floor(h) + 1
    ranks = {}
    for p in pcts:
        pos = (n - 1) * p / 100.0
        lo = math.floor(pos)
        ranks[p] = (lo, min(lo + 1, n - 1), pos - lo)
    cum = np.cumsum(h, axis=1)  # rank r is in bin searchsorted(cum, r, side="right")
    want = np.zeros((n_cols, N_BINS), dtype=np.int64)
    for lo, hi, _ in ranks.values():
        for r in (lo, hi):
            want[np.arange(n_cols), [int(np.searchsorted(cum[j], r, side="right")) for j in range(n_cols)]] = 1
    per_worker = (hist * want[None]).sum(axis=2)  # (W, C)
    total = per_worker.sum(0)
    col_start = np.concatenate([[0], np.cumsum(total)[:-1]])
    offsets = (col_start[None, :] + np.cumsum(per_worker, axis=0) - per_worker).astype(np.int64)
    out = np.empty(int(total.sum()))
    _pass_collect(*args, chunks, want, np.ascontiguousarray(offsets), out)
    pct: dict[float, F64] = {}
    sorted_cols = []
    for j in range(n_cols):  # the wanted bins are whole: sorted, they are consecutive ranks per bin
        sorted_cols.append(np.sort(out[col_start[j]:col_start[j] + total[j]]))
    for p, (lo, hi, frac) in ranks.items():
        vals = np.empty(n_cols)
        for j in range(n_cols):
            seg = sorted_cols[j]
            wanted_bins = np.flatnonzero(want[j])
            before = np.concatenate([[0], cum[j]])  # before[b] = count in bins < b

            def at_rank(r: int, j: int = j, seg: F64 = seg, wanted_bins: NDArray[np.int64] = wanted_bins,
                        before: I64 = before) -> float:
                b_r = int(np.searchsorted(cum[j], r, side="right"))
                idx = int(h[j, wanted_bins[wanted_bins < b_r]].sum()) + (r - int(before[b_r]))
                return float(seg[idx])

            v_lo = at_rank(lo)
            v_hi = at_rank(hi)
            vals[j] = v_lo + frac * (v_hi - v_lo)
        pct[p] = vals
    return Moments(n, mean, std, mx.max(axis=0), pct)


__all__ = ["BLOCK", "MAX_ATTEMPTS", "Moments", "Sampler", "generate", "generate_states", "key_from_seed",
           "monte_carlo"]
