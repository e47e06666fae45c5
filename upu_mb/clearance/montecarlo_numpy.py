"""The Monte Carlo stream of :mod:`upu_mb.clearance.montecarlo` in plain numpy (no numba), for small runs.

For one pose and ~10⁵ samples (``upu-mb clearance``) the compiled sampler's start-up — importing numba
and loading its kernels from the cache, ~1 s — costs more than the sampling itself (~0.1 s in numpy).
This module draws **the same samples**: the counter-based SplitMix64 stream of
:mod:`upu_mb.clearance.montecarlo` (draw ``c`` of stream ``key`` is ``mix(key + (c + 1)·γ)``; sample
``i``, state slot ``j``, rejection attempt ``t`` use ``c = (i·slots + j)·64 + t``; interval/box
coordinates ``2u - 1`` from the top 53 bits, or the sign bit for boundary contact; disks/balls by
rejection from the square/cube with 32-bit cell-centre coordinates, normalised for boundary contact),
written with numpy ``uint64`` arithmetic (wrapping modulo 2⁶⁴). The platform errors are the same
numbers up to the order of the floating-point sums (~1e-16 relative), so every percentile, maximum
and moment agrees with the compiled path to ~1e-13 (tests/clearance/test_montecarlo_numpy.py), and
a seed gives the same answer on either path.

:func:`statistical_numpy` is :func:`upu_mb.clearance.bounds.statistical` on this stream (the RSS
covariance and the distribution-free bounds by the same formulas, pinned by a test), used by
:func:`upu_mb.clearance.bounds.clearance_bounds` up to :data:`NUMPY_MAX_SAMPLES` samples.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from upu_mb.clearance.bounds import (
    PERCENTILES,
    ROT,
    TRANS,
    Z99,
    Distribution,
    Statistical,
    _per_source_support,
    variances,
)
from upu_mb.clearance.model import ClearanceSpec, ErrorModel
from upu_mb.errors import InputError

F64 = NDArray[np.float64]
U64 = NDArray[np.uint64]

#: SplitMix64 constants (Steele, Lea & Flood 2014); :mod:`upu_mb.clearance.montecarlo` imports these
GAMMA = np.uint64(0x9E3779B97F4A7C15)
M1 = np.uint64(0xBF58476D1CE4E5B9)
M2 = np.uint64(0x94D049BB133111EB)
MAX_ATTEMPTS = 64
#: the numpy path holds (block, M) states and (samples, R + 2) derived values: keep it for small runs
NUMPY_MAX_SAMPLES = 1_000_000
BLOCK = 8192


def key_from_seed(seed: int | None) -> np.uint64:
    """A 64-bit stream key from a seed (int >= 0; None draws fresh OS entropy), via SeedSequence; the
    compiled sampler (:mod:`upu_mb.clearance.montecarlo`) uses this one."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise InputError(f"seed must be an integer >= 0 or None, got {seed!r}")
    return np.uint64(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint64)[0])


def _draw(key: np.uint64, c: U64) -> U64:
    """SplitMix64 output for the state ``key + (c + 1)·γ`` (mod 2⁶⁴), elementwise (``c`` is consumed)."""
    z = c
    tmp = np.empty_like(z)
    with np.errstate(over="ignore"):
        np.add(z, np.uint64(1), out=z)
        np.multiply(z, GAMMA, out=z)
        np.add(z, key, out=z)
        for shift, mul in ((30, M1), (27, M2)):
            np.right_shift(z, np.uint64(shift), out=tmp)
            np.bitwise_xor(z, tmp, out=z)
            np.multiply(z, mul, out=z)
        np.right_shift(z, np.uint64(31), out=tmp)
        np.bitwise_xor(z, tmp, out=z)
    return z


def _sym_pair(z: U64) -> tuple[F64, F64]:
    """High and low 32 bits of each draw -> cell centres in (-1, 1): ``(u + 0.5)·2⁻³¹ - 1``, computed as
    ``u·2⁻³¹ + (2⁻³² - 1)`` (the same exact value rounded once: bit-identical)."""
    halves = z.view(np.uint32).reshape(-1, 2)  # little-endian: [low, high]
    lo_hi = halves.astype(np.float64)
    lo_hi *= 2.0 / 4294967296.0
    lo_hi += 2.0**-32 - 1.0
    return lo_hi[:, 1], lo_hi[:, 0]


def _unit_parts(spec: ClearanceSpec, first: int, n: int, key: np.uint64,
                boundary: bool) -> list[tuple[NDArray[np.int64], F64]]:
    """The unit-size states of samples ``first .. first + n - 1`` as pieces (state columns (c,), values (n, c))."""
    m = spec.n_vars
    ma = np.uint64(MAX_ATTEMPTS)
    base = np.arange(first, first + n, dtype=np.uint64) * np.uint64(m)  # (n,)
    off = spec.offsets
    parts: list[tuple[NDArray[np.int64], F64]] = []
    box_cols = np.array([c for k, s in enumerate(spec.sources) if s.shape in ("interval", "box")
                         for c in range(off[k], off[k + 1])], dtype=np.int64)
    if len(box_cols):
        with np.errstate(over="ignore"):
            z = _draw(key, ((base[:, None] + box_cols.astype(np.uint64)[None, :]) * ma).ravel())
        if boundary:
            v = np.where((z >> np.uint64(63)) == np.uint64(0), 1.0, -1.0)
        else:
            v = (z >> np.uint64(11)).astype(np.float64)
            v *= 2.0 / 9007199254740992.0  # 2·(u·2⁻⁵³) - 1: both products by powers of 2 are exact
            v -= 1.0
        parts.append((box_cols, v.reshape(n, len(box_cols))))
    for dim in (2, 3):
        firsts = np.array([off[k] for k, s in enumerate(spec.sources) if s.shape in ("disk", "ball") and s.dim == dim],
                          dtype=np.int64)
        if not len(firsts):
            continue
        g = len(firsts)
        with np.errstate(over="ignore"):
            c0 = ((base[:, None] + firsts.astype(np.uint64)[None, :]) * ma).ravel()  # (n·g,) attempt-0 counters
            c1 = ((base[:, None] + (firsts + 1).astype(np.uint64)[None, :]) * ma).ravel() if dim == 3 else c0
        val = [np.empty(n * g) for _ in range(dim)]
        idx: NDArray[np.int64] | None = None  # pending entries (None: all, at the first attempt)
        for t in range(MAX_ATTEMPTS):
            tt = np.uint64(t)
            with np.errstate(over="ignore"):
                z = _draw(key, (c0 if idx is None else c0[idx]) + tt)
            coords = list(_sym_pair(z))
            if dim == 3:
                with np.errstate(over="ignore"):
                    coords.append(_sym_pair(_draw(key, (c1 if idx is None else c1[idx]) + tt))[0])
            rr = coords[0] * coords[0] + coords[1] * coords[1]
            if dim == 3:
                rr += coords[2] * coords[2]
            ok = rr <= 1.0
            if idx is None:  # first attempt: every entry written, the rejected ones are overwritten below
                if boundary:
                    inv = 1.0 / np.sqrt(rr)
                    for k in range(dim):
                        np.multiply(coords[k], inv, out=val[k])
                else:
                    for k in range(dim):
                        val[k][:] = coords[k]
                idx = np.flatnonzero(~ok)
            else:
                tgt = idx[ok]
                scale = 1.0 / np.sqrt(rr[ok]) if boundary else 1.0
                for k in range(dim):
                    val[k][tgt] = coords[k][ok] * scale
                idx = idx[~ok]
            if not len(idx):
                break
        else:  # 64 rejections (probability < 1e-20): the origin, as the compiled sampler
            for k in range(dim):
                val[k][idx] = 0.0
        for k in range(dim):
            parts.append((firsts + k, val[k].reshape(n, g)))
    return parts


def unit_states(spec: ClearanceSpec, first: int, n: int, key: np.uint64, boundary: bool) -> F64:
    """States of samples ``first .. first + n - 1`` with every size 1, shape (n, M) (stream of the module docstring)."""
    out = np.zeros((n, spec.n_vars))
    for cols, v in _unit_parts(spec, first, n, key, boundary):
        out[:, cols] = v
    return out


def generate(mat: F64, spec: ClearanceSpec, n: int, key: np.uint64, boundary: bool, first: int = 0) -> F64:
    """Platform errors (n, R) ``A s`` of samples ``first ..`` of stream ``key`` (the compiled
    :func:`upu_mb.clearance.montecarlo.generate`'s samples, to round-off of the sums)."""
    a = np.asarray(mat, dtype=float)
    if a.ndim != 2 or a.shape[1] != spec.n_vars or not np.all(np.isfinite(a)):
        raise InputError(f"map must be a finite (R, {spec.n_vars}) array, got shape {np.shape(mat)}")
    sizes = np.concatenate([[s.size] * s.dim for s in spec.sources])
    at = (a * sizes).T  # (M, R)
    x = np.zeros((n, a.shape[0]))
    for cols, v in _unit_parts(spec, first, n, key, boundary):
        x += v @ at[cols]
    return x


def moments(mat: F64, spec: ClearanceSpec, n: int, key: np.uint64, boundary: bool,
            percentiles: tuple[float, ...] = PERCENTILES) -> tuple[F64, F64, dict[float, F64]]:
    """Monte Carlo std (R,), maxima (R + 2,) and numpy "linear" percentiles {p: (R + 2,)} of
    ``|δx_k|`` (R = 6 rows) and ``‖δθ‖``, ``‖δp‖`` over ``n`` samples (in blocks of :data:`BLOCK`).

    ``std`` by the compiled sampler's formula ``sqrt(max(E[x²] - E[x]², 0))``.
    """
    a = np.asarray(mat, dtype=float)
    if a.shape[0] != 6:
        raise InputError(f"map must have 6 rows (a platform error), got shape {a.shape}")
    vals = np.empty((8, n))  # one contiguous row per derived column: fast partitions
    s1 = np.zeros(6)
    s2 = np.zeros(6)
    for i in range(0, n, BLOCK):
        j = min(i + BLOCK, n)
        x = generate(a, spec, j - i, key, boundary, first=i)
        s1 += x.sum(0)
        s2 += (x * x).sum(0)
        vals[:6, i:j] = np.abs(x).T
        vals[6, i:j] = np.sqrt((x[:, ROT] ** 2).sum(1))
        vals[7, i:j] = np.sqrt((x[:, TRANS] ** 2).sum(1))
    mean = s1 / n
    std = np.sqrt(np.maximum(s2 / n - mean**2, 0.0))
    pct = np.percentile(vals, list(percentiles), axis=1)  # numpy's "linear" method, as the compiled path
    return std, vals.max(1), {p: np.asarray(pct[k]) for k, p in enumerate(percentiles)}


def statistical_numpy(em: ErrorModel, samples: int = 100_000, seed: int | None = 0,
                      distribution: Distribution = "uniform") -> Statistical:
    """:func:`upu_mb.clearance.bounds.statistical` on the numpy stream (same samples; no numba).

    Raises:
        InputError: ``samples`` not an integer within 10..:data:`NUMPY_MAX_SAMPLES`, a negative seed,
            an unknown distribution.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not 10 <= samples <= NUMPY_MAX_SAMPLES:
        raise InputError(f"samples must be an integer within 10..{NUMPY_MAX_SAMPLES:.0e} on the numpy path, "
                         f"got {samples!r}")
    if distribution not in ("uniform", "boundary"):
        raise InputError(f"distribution must be 'uniform' or 'boundary', got {distribution!r}")
    key = key_from_seed(seed)
    a = em.closed_loop
    cov = (a * variances(em.spec, distribution)) @ a.T
    std = np.sqrt(np.diag(cov))
    mc_std, mc_max, pct = moments(a, em.spec, samples, key, distribution == "boundary")
    m_jk = np.stack([_per_source_support(a[k], em.spec) for k in range(6)])  # (6, n_sources)
    hoeff = np.sqrt(2.0 * math.log(2.0 / 0.01) * (m_jk**2).sum(-1))
    tr = np.array([math.sqrt(np.trace(cov[ROT, ROT])), math.sqrt(np.trace(cov[TRANS, TRANS]))])
    return Statistical(distribution, samples, seed, std, Z99 * std, float(tr[0]), float(tr[1]), mc_std, pct, mc_max,
                       10.0 * std, hoeff, 10.0 * tr)


__all__ = ["NUMPY_MAX_SAMPLES", "generate", "key_from_seed", "moments", "statistical_numpy", "unit_states"]
