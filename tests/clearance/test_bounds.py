"""Tests of the three clearance estimates: theory identities, cvxpy vs closed form, statistics."""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np
import pytest

from upu_mb.clearance.bounds import (
    WorstCaseProblem,
    absolute_sum,
    clearance_bounds,
    component_worst,
    hemisphere_grid,
    norm_bracket,
    sample_states,
    statistical,
    variances,
    worst_case,
    worst_case_cvxpy,
    worst_case_state,
)
from upu_mb.clearance.model import (
    ROT,
    ClearanceSource,
    ClearanceSpec,
    error_model_closed_form,
    make_spec,
    torsion_only,
)
from upu_mb.errors import InputError, SolverFailed
from upu_mb.geometry import load_geometry
from upu_mb.kinematics import closed_form as cf

D = math.radians(0.05)
POSE = np.array([0.012, -0.02, 0.115])


@pytest.fixture(scope="module")
def geom():
    return load_geometry("prototype")


def _em(geom, spec, p=POSE):
    return error_model_closed_form(geom, p, spec)


def test_box_worst_case_is_sum_of_abs_closed_loop_coefficients(geom):
    spec = make_spec(D, D, 4e-6, 2e-6, 3e-6, D, planar_shape="box")
    em = _em(geom, spec)
    c = np.concatenate([[s.size] * s.dim for s in spec.sources])
    np.testing.assert_allclose(worst_case(em).components, np.abs(em.closed_loop) @ c, rtol=1e-13)
    np.testing.assert_allclose(absolute_sum(em).components, np.abs(em.serial) @ c, rtol=1e-13)


@pytest.mark.parametrize("shape", ["disk", "box"])
def test_cvxpy_equals_closed_form(geom, shape):
    spec = make_spec(D, D, 4e-6, 2e-6, 3e-6, D, planar_shape=shape)
    em = _em(geom, spec)
    ref = worst_case(em).components
    got = worst_case_cvxpy(em).components
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=0)
    prob = WorstCaseProblem(spec, poses_per_solve=3)
    assert prob.problem.is_dpp()
    other = _em(geom, spec, np.array([-0.03, 0.01, 0.14]))
    vals, states = prob.solve(np.stack([em.closed_loop, other.closed_loop]))
    np.testing.assert_allclose(vals[1], component_worst(other.closed_loop, spec), rtol=1e-6)
    # the maximizing states are feasible and attain the value
    np.testing.assert_allclose(np.einsum("km,km->k", states[0], em.closed_loop), ref, rtol=1e-6)
    # same compiled problem, other sizes
    big = spec.scaled(2.0)
    np.testing.assert_allclose(prob.solve(em.closed_loop, big)[0][0], 2 * ref, rtol=1e-6)


def test_mocked_solver_status_raises(geom, monkeypatch):
    spec = torsion_only(D)
    prob = WorstCaseProblem(spec, 1)

    def fake_solve(*args, **kwargs):
        prob.problem._status = cp.OPTIMAL_INACCURATE

    monkeypatch.setattr(prob.problem, "solve", fake_solve)
    with pytest.raises(SolverFailed, match="optimal_inaccurate"):
        prob.solve(_em(geom, spec).closed_loop)


def test_problem_input_errors(geom):
    spec = torsion_only(D)
    prob = WorstCaseProblem(spec, 1)
    with pytest.raises(InputError, match="maps must have shape"):
        prob.solve(np.zeros((2, 6, 3)))
    with pytest.raises(InputError, match="another clearance set shape"):
        prob.solve(np.zeros((6, 3)), make_spec(D, D))
    with pytest.raises(InputError, match="poses_per_solve"):
        WorstCaseProblem(spec, 0)


def test_worst_case_state_attains(geom):
    spec = make_spec(D, D, 4e-6)
    em = _em(geom, spec)
    w = worst_case(em).components
    for k in range(6):
        s = worst_case_state(em, k, -1.0)
        assert (em.closed_loop @ s)[k] == pytest.approx(-w[k], rel=1e-12)
    with pytest.raises(InputError, match="component must be"):
        worst_case_state(em, 7)


def test_monte_carlo_within_worst_case_and_rss_matches(geom):
    spec = make_spec(D, D, 4e-6, 2e-6, 3e-6, D)
    em = _em(geom, spec)
    w = worst_case(em).components
    n = 20_000
    for dist in ("uniform", "boundary"):
        st = statistical(em, n, seed=3, distribution=dist)
        assert np.all(st.mc_max[:6] <= w * (1 + 1e-12))  # float64 sampling: round-off only
        # sample variance: relative standard error sqrt((kurtosis - 1)/n) <= sqrt(2/n); allow 5 of them
        np.testing.assert_allclose(st.mc_std**2, st.std**2, rtol=5 * math.sqrt(2 / n))
        assert np.all(st.hoeffding_p99 >= st.mc_percentiles[99.0][:6])
        assert np.all(st.chebyshev_p99 >= st.mc_percentiles[99.0][:6])
        assert np.all(st.chebyshev_p99_norm >= st.mc_percentiles[99.0][6:])


@pytest.mark.parametrize(
    ("shape", "dim", "uniform", "boundary"),
    [("interval", 1, 1 / 3, 1.0), ("disk", 2, 1 / 4, 1 / 2), ("ball", 3, 1 / 5, 1 / 3)],
)
def test_variances_of_sets(shape, dim, uniform, boundary, rng):
    kind = {1: "torsion", 2: "prismatic_radial", 3: "joint_translation"}[dim]
    joint = {1: "theta3", 2: "d", 3: "theta3"}[dim]
    size = 2e-4
    spec = ClearanceSpec((ClearanceSource(1, joint, kind, shape, size),))  # type: ignore[arg-type]
    n = 40_000
    for dist, v in (("uniform", uniform), ("boundary", boundary)):
        assert variances(spec, dist) == pytest.approx(np.full(dim, v * size**2), rel=1e-12)
        s = sample_states(spec, n, rng, dist)
        assert np.all(np.linalg.norm(s, axis=1) <= size * math.sqrt(dim if shape == "interval" else 1) + 1e-18)
        np.testing.assert_allclose(s.var(axis=0), v * size**2, rtol=5 * math.sqrt(2 / n))


def test_norm_bracket(geom, rng):
    spec = make_spec(D, D, 4e-6)
    em = _em(geom, spec)
    br = norm_bracket(em.closed_loop[3:], spec, step_deg=3.0)
    _, gamma = hemisphere_grid(3.0)
    assert br.lower <= br.upper <= br.lower / math.cos(gamma) * (1 + 1e-12)
    s = sample_states(spec, 5000, rng, "boundary")
    assert np.linalg.norm(s @ em.closed_loop[3:].T, axis=1).max() <= br.upper * (1 + 1e-12)
    # all-box small set: exact by vertices
    et = _em(geom, torsion_only(D))
    bt = norm_bracket(et.closed_loop[3:], et.spec)
    assert bool(bt.exact) and bt.lower == bt.upper
    with pytest.raises(InputError, match="sweep step"):
        hemisphere_grid(0.0)


def test_hemisphere_grid_covering(rng):
    dirs, gamma = hemisphere_grid(5.0)
    x = rng.standard_normal((2000, 3))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    cosang = np.abs(x @ dirs.T).max(axis=1)
    assert np.all(cosang >= math.cos(gamma) - 1e-12)


def test_clearance_bounds_labels_and_order(geom):
    spec = make_spec(D, D, 4e-6, 2e-6, 3e-6, D)
    cb = clearance_bounds(_em(geom, spec), samples=2000, seed=1, step_deg=5.0)
    for est in (cb.absolute_sum, cb.worst_case, cb.statistical):
        assert est.kind and est.components.shape == (6,)
        for b in est.rotation_norm + est.translation_norm:
            assert b.kind in ("estimate", "exact", "lower", "upper", "statistical p99", "upper p99")
            assert np.isfinite(b.value) and b.value >= 0
    assert np.all(cb.statistical.components <= cb.worst_case.components * (1 + 1e-12))
    assert cb.worst_case.rotation_norm[0].kind == "lower" and cb.worst_case.rotation_norm[1].kind == "upper"
    assert np.all(cb.ratio_worst_to_p99 >= 1.0)


def test_statistical_bad_inputs(geom):
    em = _em(geom, torsion_only(D))
    with pytest.raises(InputError, match="samples must be"):
        statistical(em, 0)
    with pytest.raises(InputError, match="distribution must be"):
        statistical(em, 100, distribution="normal")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- independent derivations (item 25)
def test_absolute_sum_rotation_norm_torsion_only_at_home_is_3_delta(geom):
    """Torsion-only at home: Σ_j max_{|s|≤δ} ‖C_j,rot s‖ = 3δ by hand.

    The serial map of connector j's θ3 backlash is the rigid transport of a rotation δ about the leg
    axis X3 (a unit vector) to the platform centre: its rotational part is δ·l̂_j, of norm δ, whatever
    the lever. Three connectors: 3δ. (The closed-loop map gives ≈ 3.27δ at home: the loop amplifies.)
    """
    em = _em(geom, torsion_only(D), geom.home_position)
    ab = absolute_sum(em)
    assert ab.rotation_norm[0].value == pytest.approx(3 * D, rel=1e-12)
    # each serial rotation column is δ-scaled unit leg vector l̂_j
    u = cf.jacobian(geom, geom.home_position)[0]  # rows l̂_j
    np.testing.assert_allclose(np.abs(em.serial[ROT].T @ u.T).max(axis=0), 1.0, rtol=1e-12)


def test_hoeffding_and_chebyshev_p99_by_hand(geom):
    """Hoeffding for independent zero-mean X_j ∈ [-m_j, m_j]: P(|Σ X_j| ≥ t) ≤ 2 exp(-2t² / Σ (2m_j)²)
    = 2 exp(-t² / (2 Σ m_j²)); setting it to α = 0.01 gives t = √(2 ln(2/α) Σ m_j²) = √(2 ln 200 Σ m_j²).
    For the torsion-only set, m_jk = δ |A_kj| (interval of half-width δ). Chebyshev: P(|X| ≥ kσ) ≤ 1/k²
    = 0.01 → k = 10."""
    em = _em(geom, torsion_only(D))
    st = statistical(em, 2000, seed=0)
    m = D * np.abs(em.closed_loop)  # (6, 3)
    np.testing.assert_allclose(st.hoeffding_p99, np.sqrt(2 * math.log(200.0) * (m**2).sum(axis=1)), rtol=1e-12)
    sigma = np.sqrt((em.closed_loop**2).sum(axis=1) * D**2 / 3)  # uniform ±δ: variance δ²/3
    np.testing.assert_allclose(st.chebyshev_p99, 10 * sigma, rtol=1e-12)


def test_rss_p99_is_the_gaussian_99_percent_quantile(geom):
    """rss_p99 = z σ with Φ(z) = 0.995 (two-sided 99 %), z from the standard library, not our constant."""
    from statistics import NormalDist

    z = NormalDist().inv_cdf(0.995)
    assert z == pytest.approx(2.5758293035489, rel=1e-12)
    em = _em(geom, make_spec(D, D, 4e-6))
    st = statistical(em, 1000, seed=0)
    np.testing.assert_allclose(st.rss_p99, z * st.std, rtol=1e-12)
    # with many comparable independent sources the sum is close to Gaussian: the RSS p99 is then near
    # the Monte Carlo p99 (a 1.96 σ "p99" would be 24 % low)
    big = _em(geom, make_spec(D, D, 4e-6, 2e-6, 3e-6, D, planar_shape="box"))
    sb = statistical(big, 200_000, seed=5)
    np.testing.assert_allclose(sb.rss_p99, sb.mc_percentiles[99.0][:6], rtol=0.08)


def test_single_interval_source_p99_is_0_99_c(geom):
    """One interval source ±c: δx_k = a_k s with s uniform on [-c, c], so |δx_k| is uniform on
    [0, c|a_k|] and its p99 is exactly 0.99 c|a_k| (the Gaussian RSS value 2.576 c|a_k|/√3 = 1.487 c|a_k|
    over-estimates it: few sources). MC error of the quantile: √(p(1-p)/n) / density = 3e-4 relative at
    n = 1e5; the tolerance is 5 of those."""
    c = math.radians(0.1)
    spec = ClearanceSpec((ClearanceSource(2, "theta3", "torsion", "interval", c),))
    em = _em(geom, spec)
    n = 100_000
    st = statistical(em, n, seed=11)
    a = np.abs(em.closed_loop[:, 0])
    tol = 5 * math.sqrt(0.99 * 0.01 / n)
    np.testing.assert_allclose(st.mc_percentiles[99.0][:6], 0.99 * c * a, rtol=tol, atol=1e-15)
    np.testing.assert_allclose(st.mc_std, c * a / math.sqrt(3), rtol=5 * math.sqrt(2 / n), atol=1e-15)
    np.testing.assert_allclose(st.hoeffding_p99, math.sqrt(2 * math.log(200.0)) * c * a, rtol=1e-12)


def _multistart_ascent(m3: np.ndarray, spec, rng, starts: int = 3000, iters: int = 60) -> float:  # type: ignore[no-untyped-def]
    """Best ‖A s‖ over a dense multistart fixed-point ascent s ← s*(w), w ← A s / ‖A s‖ (achieved)."""
    from upu_mb.clearance.bounds import maximizer

    w = rng.standard_normal((starts, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    mats = np.broadcast_to(m3, (starts, *m3.shape))
    best = 0.0
    for _ in range(iters):
        x = np.einsum("nrm,nm->nr", mats, maximizer(mats, spec, w))
        nx = np.linalg.norm(x, axis=1)
        best = max(best, float(nx.max()))
        w = x / nx[:, None]
    return best


def test_norm_bracket_upper_beats_multistart_ascent(geom, rng):
    """The bracket's upper bound is valid on its own: ≥ every achieved ‖A s‖ on a mixed disk + box set.

    Every unit x has x or -x within γ of a sweep direction w, so ‖A s‖ cos γ ≤ wᵀ A s ≤ h(w) for the best
    s, i.e. R ≤ max_w h(w) / cos γ. Checked with a weak lower bound (ascent_iters 0 or 1) so that the
    upper bound's own formula, not the max with the lower, is what is tested, on coarse sweeps (10-30°)
    where the sweep term is the smallest of the three upper bounds.
    """
    disks = make_spec(D, D, 4e-6, 2e-6, 3e-6, D, planar_shape="disk").sources
    # leg 1's hinge radial clearances as boxes: intervals + disks + boxes in one set
    spec = ClearanceSpec(tuple(s if not (s.leg == 1 and s.kind == "hinge_radial")
                               else ClearanceSource(s.leg, s.joint, s.kind, "box", s.size) for s in disks))
    assert {s.shape for s in spec.sources} == {"interval", "disk", "box"}
    for p in (POSE, np.array([-0.03, 0.01, 0.14])):
        em = _em(geom, spec, p)
        for rows in (slice(0, 3), slice(3, 6)):
            best = _multistart_ascent(em.closed_loop[rows], spec, rng, starts=400, iters=30)
            for step in (10.0, 20.0, 30.0):
                for iters in (0, 1):
                    br = norm_bracket(em.closed_loop[rows], spec, step_deg=step, ascent_iters=iters)
                    assert br.upper >= best * (1 - 1e-12), (p, rows, step, iters, br.upper, best)
                    assert br.lower <= best * (1 + 1e-12)
