"""Compiled Monte Carlo sampler: distributions from the set definitions, exact percentiles, reproducibility."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from upu_mb.clearance import montecarlo as mc
from upu_mb.clearance.bounds import sample_errors, sample_states, statistical, variances
from upu_mb.clearance.model import ClearanceSource, ClearanceSpec, error_model_closed_form, make_spec
from upu_mb.clearance.montecarlo import MAX_BLOCK
from upu_mb.errors import InputError
from upu_mb.geometry import Geometry

SIZE = 2e-4
# (shape, dim, kind, joint, variance per coordinate / size^2: uniform, boundary) — c²/3, r²/4, r²/5; c², r²/2, r²/3
SETS = [("interval", 1, "torsion", "theta3", 1 / 3, 1.0), ("disk", 2, "prismatic_radial", "d", 1 / 4, 1 / 2),
        ("ball", 3, "joint_translation", "theta3", 1 / 5, 1 / 3), ("box", 2, "prismatic_radial", "d", 1 / 3, 1.0)]


def _spec(shape: str, kind: str, joint: str) -> ClearanceSpec:
    return ClearanceSpec((ClearanceSource(1, joint, kind, shape, SIZE),))  # type: ignore[arg-type]


@pytest.mark.parametrize(("shape", "dim", "kind", "joint", "v_uni", "v_bnd"), SETS)
def test_states_have_the_set_distributions(shape: str, dim: int, kind: str, joint: str, v_uni: float,
                                           v_bnd: float) -> None:
    """Identity map: the samples are the states themselves; support, variance, mean from the set."""
    spec = _spec(shape, kind, joint)
    n = 60_000
    for boundary, v in ((False, v_uni), (True, v_bnd)):
        s = mc.generate(mc.Sampler.build(np.eye(dim), spec), n, mc.key_from_seed(7), boundary)
        r = np.linalg.norm(s, axis=1)
        if shape in ("interval", "box"):
            assert np.abs(s).max() <= SIZE
            if boundary:
                np.testing.assert_allclose(np.abs(s), SIZE, rtol=0, atol=0)
        else:
            assert r.max() <= SIZE * (1 + 1e-12)
            if boundary:
                np.testing.assert_allclose(r, SIZE, rtol=1e-12)
            else:  # uniform in a d-ball: P(|s| <= t r) = t^d, so E|s|/r = d/(d+1)
                assert r.mean() / SIZE == pytest.approx(dim / (dim + 1), abs=5 * 0.3 / math.sqrt(n))
        # sample variance: relative standard error <= sqrt(2/n); allow 5 of them
        np.testing.assert_allclose(s.var(axis=0), v * SIZE**2, rtol=5 * math.sqrt(2 / n))
        np.testing.assert_allclose(s.mean(axis=0), 0.0, atol=5 * SIZE * math.sqrt(v / n))
        if dim > 1:  # independent / isotropic coordinates: no correlation
            c = np.corrcoef(s.T)
            assert np.abs(c[np.triu_indices(dim, 1)]).max() < 5 / math.sqrt(n)


def test_uniform_interval_is_uniform() -> None:
    """Kolmogorov-Smirnov distance to the uniform CDF below the 1e-6-level critical value."""
    spec = _spec("interval", "torsion", "theta3")
    n = 100_000
    s = np.sort(mc.generate(mc.Sampler.build(np.eye(1), spec), n, mc.key_from_seed(3), False)[:, 0])
    cdf = (s / SIZE + 1) / 2
    d = max(np.abs(cdf - np.arange(1, n + 1) / n).max(), np.abs(cdf - np.arange(n) / n).max())
    assert d < 2.6 / math.sqrt(n)


def test_blocks_and_seeds_reproducible(prototype: Geometry) -> None:
    spec = make_spec(torsion_backlash=1e-3, u_joint_play=1e-3, hinge_axial=2e-6)  # 27 sources
    assert len(spec.sources) == 27
    em = error_model_closed_form(prototype, prototype.home_position + np.array([0.01, 0.0, 0.02]), spec)
    smp = mc.Sampler.build(em.closed_loop, spec)
    key = mc.key_from_seed(11)
    whole = mc.generate(smp, 3000, key, False)
    parts = np.vstack([mc.generate(smp, 1000, key, False, first=f) for f in (0, 1000, 2000)])
    assert np.array_equal(whole, parts)
    assert not np.array_equal(whole, mc.generate(smp, 3000, mc.key_from_seed(12), False))
    # sample_errors from a seeded generator: reproducible, and equal to A s for the same states
    a1 = sample_errors(em.closed_loop, spec, 500, np.random.default_rng(5))
    a2 = sample_errors(em.closed_loop, spec, 500, np.random.default_rng(5))
    assert np.array_equal(a1, a2)
    key5 = np.uint64(np.random.default_rng(5).integers(0, 2**64, dtype=np.uint64))
    states = mc.generate(mc.Sampler.build(np.eye(spec.n_vars), spec), 500, key5, False)
    np.testing.assert_allclose(a1, states @ em.closed_loop.T, rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("n", [11, 1000, 100_003])
def test_percentiles_are_exact(prototype: Geometry, n: int) -> None:
    """The two-pass histogram selection equals numpy's linear percentiles of the same samples."""
    spec = make_spec(torsion_backlash=1e-3, u_joint_play=1e-3)
    em = error_model_closed_form(prototype, prototype.home_position + np.array([0.0, 0.02, 0.03]), spec)
    a = em.closed_loop
    smp = mc.Sampler.build(a, spec)
    key = mc.key_from_seed(2)
    x = mc.generate(smp, n, key, True)
    v = np.column_stack([np.abs(x), np.linalg.norm(x[:, 3:], axis=1), np.linalg.norm(x[:, :3], axis=1)])
    bounds = v.max(axis=0) * 0.5  # deliberately too small: values above go to the last bin, still exact
    ps = (0.0, 1.0, 50.0, 99.0, 99.9, 100.0)
    mom = mc.monte_carlo(smp, n, key, True, bounds, ps, rot0=3, trans0=0)
    for p in ps:
        np.testing.assert_allclose(mom.percentiles[p], np.percentile(v, p, axis=0), rtol=1e-13, atol=0)
    np.testing.assert_array_equal(mom.max, v.max(axis=0))
    np.testing.assert_allclose(mom.std, x.std(axis=0), rtol=1e-9)
    np.testing.assert_allclose(mom.mean, x.mean(axis=0), rtol=1e-6, atol=1e-12 * np.abs(x).max())


def test_bad_inputs(prototype: Geometry) -> None:
    spec = make_spec(torsion_backlash=1e-3)
    em = error_model_closed_form(prototype, prototype.home_position, spec)
    with pytest.raises(InputError, match="seed must be an integer >= 0"):
        statistical(em, 100, seed=-1)
    with pytest.raises(InputError, match="seed must be an integer >= 0"):
        mc.key_from_seed(1.5)  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"map must be a finite \(R, 3\) array"):
        mc.Sampler.build(np.zeros((6, 4)), spec)
    with pytest.raises(InputError, match="map must be a finite"):
        mc.Sampler.build(np.full((6, 3), np.nan), spec)
    with pytest.raises(InputError, match="sample count must be an integer"):
        sample_errors(em.closed_loop, spec, -1, np.random.default_rng(0))
    smp = mc.Sampler.build(em.closed_loop, spec)
    with pytest.raises(InputError, match="bounds must be 8 finite numbers"):
        mc.monte_carlo(smp, 100, mc.key_from_seed(0), False, np.ones(6), (50.0,), rot0=3, trans0=0)


# ----------------------------------------------------------------------------- issue 11: the blocked sampler
# An independent reference of the stream of the module docstring, written with numpy uint64 arithmetic
# (wrapping modulo 2^64) and numpy's own conversions, one whole column of samples at a time.
_G, _M1, _M2 = np.uint64(0x9E3779B97F4A7C15), np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)


def _ref_draw(key: int, c: np.ndarray) -> np.ndarray:
    """SplitMix64 (Steele, Lea & Flood 2014): output for the state ``key + (c + 1)·γ`` (mod 2^64)."""
    with np.errstate(over="ignore"):
        z = np.uint64(key) + (c + np.uint64(1)) * _G
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def _ref_sym32(u: np.ndarray) -> np.ndarray:
    return ((u & np.uint64(0xFFFFFFFF)).astype(np.float64) + 0.5) * (2.0 / 2**32) - 1.0


def _ref_states(spec: ClearanceSpec, n: int, key: int, boundary: bool, first: int = 0) -> np.ndarray:
    m = spec.n_vars
    i = np.arange(first, first + n, dtype=np.uint64)
    out = np.zeros((n, m))
    off = spec.offsets
    for k, src in enumerate(spec.sources):
        if src.shape in ("interval", "box"):
            for col in range(off[k], off[k + 1]):
                z = _ref_draw(key, (i * np.uint64(m) + np.uint64(col)) * np.uint64(64))
                if boundary:
                    v = np.where((z >> np.uint64(63)) == 0, 1.0, -1.0)
                else:
                    v = 2.0 * ((z >> np.uint64(11)).astype(np.float64) * 2.0**-53) - 1.0
                out[:, col] = v * src.size
            continue
        col = off[k]
        v = np.zeros((n, 3))
        pending = np.ones(n, dtype=bool)
        for t in range(64):
            z = _ref_draw(key, (i * np.uint64(m) + np.uint64(col)) * np.uint64(64) + np.uint64(t))
            a = np.stack([_ref_sym32(z >> np.uint64(32)), _ref_sym32(z), np.zeros(n)], axis=1)
            if src.shape == "ball":
                a[:, 2] = _ref_sym32(_ref_draw(key, (i * np.uint64(m) + np.uint64(col + 1)) * np.uint64(64)
                                               + np.uint64(t)) >> np.uint64(32))
            rr = a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2]
            take = pending & (rr <= 1.0)
            v[take] = a[take] * (1.0 / np.sqrt(rr[take]))[:, None] if boundary else a[take]
            pending &= ~take
        out[:, col:col + src.dim] = v[:, :src.dim] * src.size
    return out


_POOL = ([ClearanceSource(leg, "theta3", "torsion", "interval", 1e-3) for leg in (1, 2, 3)]
         + [ClearanceSource(leg, h, "hinge_tilt", shape, 2e-3) for leg in (1, 2) for h in ("theta1", "theta6")
            for shape in ("disk", "box")]
         + [ClearanceSource(leg, "d", "prismatic_radial", shape, 3e-6) for leg in (1, 3) for shape in ("disk", "box")]
         + [ClearanceSource(leg, j, "joint_translation", shape, 5e-6) for leg in (2, 3) for j in ("theta2", "theta5")
            for shape in ("ball", "box")]
         + [ClearanceSource(3, "theta5", "hinge_axial", "interval", 4e-6)])


def _specs() -> st.SearchStrategy[ClearanceSpec]:
    return st.lists(st.sampled_from(_POOL), min_size=1, max_size=7,
                    unique_by=lambda s: s.label).map(lambda ss: ClearanceSpec(tuple(ss)))


def test_splitmix64_known_answers() -> None:
    """Draw c of the key-0 stream is SplitMix64's c-th output from state 0 (published first value
    0xE220A8397B1DCDAF), computed with Python integers here: an independent check of the compiled mix."""
    def splitmix(state: int) -> tuple[int, int]:
        state = (state + 0x9E3779B97F4A7C15) % 2**64
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) % 2**64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) % 2**64
        return state, z ^ (z >> 31)

    state, outs = 0, []
    for _ in range(5):
        state, z = splitmix(state)
        outs.append(z)
    assert outs[0] == 0xE220A8397B1DCDAF
    got = [int(mc._draw(np.uint64(0), np.uint64(c))) for c in range(5)]
    assert got == outs
    key = 0x0123456789ABCDEF
    np.testing.assert_array_equal(_ref_draw(key, np.arange(100, dtype=np.uint64)),
                                  [mc._draw(np.uint64(key), np.uint64(c)) for c in range(100)])


@settings(max_examples=40)
@given(spec=_specs(), n=st.integers(0, 700), first=st.integers(0, 10**7), block=st.integers(1, 300),
       boundary=st.booleans(), seed=st.integers(0, 2**32))
def test_states_equal_the_numpy_reference_stream(spec: ClearanceSpec, n: int, first: int, block: int,
                                                 boundary: bool, seed: int) -> None:
    """Bit for bit: the blocked SIMD sampler draws exactly the documented stream, for any block size and
    offset; the errors are those states through the map (to round-off: different summation order)."""
    key = mc.key_from_seed(seed)
    ref = _ref_states(spec, n, int(key), boundary, first)
    a = np.random.default_rng(seed).normal(size=(6, spec.n_vars))
    smp = mc.Sampler.build(a, spec)
    np.testing.assert_array_equal(mc.generate_states(smp, n, key, boundary, first=first, block=block), ref)
    x = mc.generate(smp, n, key, boundary, first=first, block=block)
    scale = np.abs(a) @ smp.sizes
    np.testing.assert_allclose(x, ref @ a.T, rtol=0, atol=1e-14 * float(scale.max()))


def test_samples_do_not_depend_on_block_threads_or_split(prototype: Geometry) -> None:
    """generate: bit-identical for any block size, thread count and split of the run; monte_carlo: the
    order statistics (maxima, percentiles) bit-identical, the moments to round-off."""
    spec = make_spec(torsion_backlash=1e-3, u_joint_play=1e-3, hinge_axial=2e-6)
    em = error_model_closed_form(prototype, prototype.home_position + np.array([0.01, -0.01, 0.03]), spec)
    smp = mc.Sampler.build(em.closed_loop, spec)
    key = mc.key_from_seed(4)
    n = 5003
    ref = mc.generate(smp, n, key, False)
    for block in (1, 3, 64, 255, 256, 4096):
        assert np.array_equal(mc.generate(smp, n, key, False, block=block), ref), block
    assert np.array_equal(np.vstack([mc.generate(smp, 1234, key, False, block=97),
                                     mc.generate(smp, n - 1234, key, False, first=1234, block=13)]), ref)
    bounds = np.concatenate([np.abs(em.closed_loop) @ smp.sizes, [1e-2, 1e-4]])
    ps = (0.0, 50.0, 99.0, 99.9, 100.0)
    threads = numba.get_num_threads()
    runs = []
    try:
        for nt, block in ((threads, 256), (1, 256), (1, 7), (threads, 1000)):
            numba.set_num_threads(nt)
            assert np.array_equal(mc.generate(smp, n, key, False), ref)
            runs.append(mc.monte_carlo(smp, n, key, False, bounds, ps, rot0=3, trans0=0, block=block))
    finally:
        numba.set_num_threads(threads)
    v = np.column_stack([np.abs(ref), np.linalg.norm(ref[:, 3:], axis=1), np.linalg.norm(ref[:, :3], axis=1)])
    for mom in runs:
        for p in ps:
            np.testing.assert_array_equal(mom.percentiles[p], runs[0].percentiles[p])
            np.testing.assert_allclose(mom.percentiles[p], np.percentile(v, p, axis=0), rtol=1e-13, atol=0)
        np.testing.assert_array_equal(mom.max, v.max(axis=0))
        np.testing.assert_allclose(mom.mean, ref.mean(axis=0), rtol=1e-9, atol=1e-12 * np.abs(ref).max())
        np.testing.assert_allclose(mom.std, ref.std(axis=0), rtol=1e-11)
    # same block, other thread count: the moments too are bit-identical (fixed chunks)
    np.testing.assert_array_equal(runs[0].mean, runs[1].mean)
    np.testing.assert_array_equal(runs[0].std, runs[1].std)


def test_seeds_reproducible_and_distinct(prototype: Geometry) -> None:
    spec = make_spec(torsion_backlash=1e-3, u_joint_play=1e-3)
    em = error_model_closed_form(prototype, prototype.home_position, spec)
    a = statistical(em, 5000, seed=21)
    b = statistical(em, 5000, seed=21)
    c = statistical(em, 5000, seed=22)
    for p in a.mc_percentiles:
        np.testing.assert_array_equal(a.mc_percentiles[p], b.mc_percentiles[p])
        assert not np.array_equal(a.mc_percentiles[p], c.mc_percentiles[p])
    np.testing.assert_array_equal(a.mc_std, b.mc_std)
    assert mc.key_from_seed(None) != mc.key_from_seed(None)  # fresh OS entropy
    # sample_states and sample_errors from equally seeded generators: the same states
    s = sample_states(spec, 800, np.random.default_rng(9))
    x = sample_errors(em.closed_loop, spec, 800, np.random.default_rng(9))
    np.testing.assert_allclose(x, s @ em.closed_loop.T, rtol=0, atol=1e-14 * float(np.abs(x).max()))


def _sample_moments_tol(n: int) -> float:
    return 5.0 * math.sqrt(2.0 / n)  # relative standard error of a variance ≤ sqrt(2/n) (kurtosis ≤ 3)


@pytest.mark.parametrize("distribution", ["uniform", "boundary"])
def test_moments_match_the_exact_variances(prototype: Geometry, distribution: str) -> None:
    """Full state covariance = diag(bounds.variances) (c²/3, r²/4, r²/5; boundary c², r²/2, r²/3) and the
    errors' covariance = A V Aᵀ, on a spec with every set shape; 5 standard errors."""
    srcs = (ClearanceSource(1, "theta3", "torsion", "interval", 1e-3),
            ClearanceSource(1, "theta1", "hinge_tilt", "disk", 2e-3),
            ClearanceSource(2, "theta2", "hinge_tilt", "box", 1e-3),
            ClearanceSource(3, "theta5", "joint_translation", "ball", 4e-6),
            ClearanceSource(2, "theta6", "joint_translation", "box", 3e-6))
    spec = ClearanceSpec(srcs)
    n = 200_000
    s = sample_states(spec, n, np.random.default_rng(17), distribution)  # type: ignore[arg-type]
    var = variances(spec, distribution)  # type: ignore[arg-type]
    cov = np.cov(s.T, bias=True)
    np.testing.assert_allclose(np.diag(cov), var, rtol=_sample_moments_tol(n))
    corr = cov / np.sqrt(np.outer(var, var))
    off = corr[~np.eye(len(var), dtype=bool)]
    assert np.abs(off).max() < 5 / math.sqrt(n)  # independent / uncorrelated coordinates
    np.testing.assert_allclose(s.mean(axis=0), 0.0, atol=5 * float(np.sqrt(var.max() / n)))
    em = error_model_closed_form(prototype, prototype.home_position + np.array([0.0, 0.01, 0.02]),
                                 make_spec(torsion_backlash=1e-3, u_joint_play=1e-3, hinge_axial=2e-6))
    x = sample_errors(em.closed_loop, em.spec, n, np.random.default_rng(3), distribution)  # type: ignore[arg-type]
    exact = (em.closed_loop * variances(em.spec, distribution)) @ em.closed_loop.T  # type: ignore[arg-type]
    np.testing.assert_allclose(x.var(axis=0), np.diag(exact), rtol=_sample_moments_tol(n))


ALPHA = 1e-4  # significance of each goodness-of-fit test below (fixed seeds: deterministic)


def _ks(values: np.ndarray, cdf: object) -> float:
    from scipy import stats

    return float(stats.kstest(values, cdf).pvalue)


@pytest.mark.parametrize("boundary", [False, True])
def test_goodness_of_fit_per_set_shape(boundary: bool) -> None:
    """Kolmogorov-Smirnov (continuous laws) and chi-square (discrete / 2-D cells) per set shape, each at
    significance ALPHA, from the laws of the sets (not from a run):

    interval: s/c ~ U(-1, 1), boundary P(±c) = 1/2; box: each coordinate ~ U(-1, 1), and the pair
    uniform on a 10×10 grid of the square (independence); disk: (|s|/r)² ~ U(0, 1) and the polar angle
    ~ U(-π, π), boundary |s| = r; ball: (|s|/r)³ ~ U(0, 1), s_z/|s| ~ U(-1, 1) (Archimedes) and the
    azimuth ~ U(-π, π), boundary |s| = r.
    """
    from scipy import stats

    uni = stats.uniform(-1.0, 2.0).cdf
    ang = stats.uniform(-math.pi, 2 * math.pi).cdf
    n = 100_000
    key = mc.key_from_seed(31 + boundary)
    for shape, kind, joint in (("interval", "torsion", "theta3"), ("box", "prismatic_radial", "d"),
                               ("disk", "prismatic_radial", "d"), ("ball", "joint_translation", "theta3")):
        spec = _spec(shape, kind, joint)
        u = mc.generate_states(mc.Sampler.build(np.zeros((0, spec.n_vars)), spec), n, key, boundary) / SIZE
        if shape in ("interval", "box"):
            if boundary:
                for c in range(u.shape[1]):
                    pos = int((u[:, c] > 0).sum())
                    assert stats.binomtest(pos, n, 0.5).pvalue > ALPHA
                np.testing.assert_array_equal(np.abs(u), 1.0)
                continue
            for c in range(u.shape[1]):
                assert _ks(u[:, c], uni) > ALPHA, (shape, c)
            if shape == "box":
                cells = np.histogram2d(u[:, 0], u[:, 1], bins=10, range=[[-1, 1], [-1, 1]])[0].ravel()
                assert stats.chisquare(cells).pvalue > ALPHA
            continue
        r = np.linalg.norm(u, axis=1)
        if boundary:
            np.testing.assert_allclose(r, 1.0, rtol=1e-15)
        else:
            assert _ks(r ** u.shape[1], stats.uniform(0.0, 1.0).cdf) > ALPHA, shape
        assert _ks(np.arctan2(u[:, 1], u[:, 0]), ang) > ALPHA, shape
        if shape == "ball":
            assert _ks(u[:, 2] / r, uni) > ALPHA


def test_sampler_bad_inputs(prototype: Geometry) -> None:
    spec = make_spec(torsion_backlash=1e-3)
    em = error_model_closed_form(prototype, prototype.home_position, spec)
    smp = mc.Sampler.build(em.closed_loop, spec)
    key = mc.key_from_seed(0)
    for bad in (0, MAX_BLOCK + 1, 2.0, True):
        with pytest.raises(InputError, match="block must be an integer within"):
            mc.generate(smp, 10, key, False, block=bad)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="sample count must be an integer >= 0"):
        mc.generate(smp, -1, key, False)
    with pytest.raises(InputError, match="first sample index must be an integer >= 0"):
        mc.generate(smp, 10, key, False, first=-5)
    with pytest.raises(InputError, match=r"run past the 2\^64 draws"):
        mc.generate(smp, 10, key, False, first=2**62)
    with pytest.raises(InputError, match=r"percentiles must be within 0\.\.100"):
        mc.monte_carlo(smp, 100, key, False, np.ones(8), (101.0,), rot0=3, trans0=0)
    with pytest.raises(InputError, match="rot0 must be -1 or a row index"):
        mc.monte_carlo(smp, 100, key, False, np.ones(8), (50.0,), rot0=4, trans0=0)
    with pytest.raises(InputError, match="monte_carlo needs n >= 1"):
        mc.monte_carlo(smp, 0, key, False, np.ones(8), (50.0,), rot0=3, trans0=0)
    with pytest.raises(InputError, match="rng must be a numpy Generator"):
        sample_states(spec, 10, np.random.RandomState(0))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="distribution must be"):
        sample_states(spec, 10, np.random.default_rng(0), "normal")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="sample count must be an integer"):
        sample_states(spec, 2.5, np.random.default_rng(0))  # type: ignore[arg-type]
    assert mc.generate(smp, 0, key, False).shape == (0, 6)
