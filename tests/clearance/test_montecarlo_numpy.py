"""The numpy Monte Carlo stream (no numba) against the compiled sampler: same samples, same statistics.

The compiled sampler (upu_mb.clearance.montecarlo) is the independent reference here: another
implementation (numba, scalar per sample, registers) of the stream defined in its module docstring.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from upu_mb.clearance import montecarlo as mc
from upu_mb.clearance import montecarlo_numpy as mn
from upu_mb.clearance.bounds import clearance_bounds, statistical
from upu_mb.clearance.model import ClearanceSource, ClearanceSpec, error_model_closed_form, make_spec
from upu_mb.errors import InputError
from upu_mb.geometry import load_geometry

GEOM = load_geometry("prototype")
ROOT = Path(__file__).resolve().parents[2]

_POOL = ([ClearanceSource(leg, "theta3", "torsion", "interval", 1e-3) for leg in (1, 2, 3)]
         + [ClearanceSource(leg, h, "hinge_tilt", shape, 2e-3) for leg in (1, 2) for h in ("theta1", "theta6")
            for shape in ("disk", "box")]
         + [ClearanceSource(leg, "d", "prismatic_radial", shape, 3e-6) for leg in (1, 3) for shape in ("disk", "box")]
         + [ClearanceSource(leg, j, "joint_translation", shape, 5e-6) for leg in (2, 3) for j in ("theta2", "theta5")
            for shape in ("ball", "box")]
         + [ClearanceSource(3, "theta5", "hinge_axial", "interval", 4e-6)])

specs = st.lists(st.sampled_from(_POOL), min_size=1, max_size=8,
                 unique_by=lambda s: s.label).map(lambda ss: ClearanceSpec(tuple(ss)))


def test_constants_and_keys_are_the_compiled_ones() -> None:
    assert (mn.GAMMA, mn.M1, mn.M2, mn.MAX_ATTEMPTS) == (mc.GAMMA, mc.M1, mc.M2, mc.MAX_ATTEMPTS)
    for seed in (0, 1, 12345, None):
        if seed is not None:
            assert mn.key_from_seed(seed) == mc.key_from_seed(seed)
    assert mn.key_from_seed(None) != mn.key_from_seed(None)  # fresh entropy


def test_splitmix64_first_outputs() -> None:
    """Key 0: SplitMix64 from state 0 — first output 0xE220A8397B1DCDAF (published test vector)."""
    z = mn._draw(np.uint64(0), np.array([0], dtype=np.uint64))
    assert int(z[0]) == 0xE220A8397B1DCDAF


@settings(max_examples=40)
@given(spec=specs, seed=st.integers(0, 2**31), boundary=st.booleans(), first=st.integers(0, 10**9))
def test_states_bit_identical_to_compiled(spec: ClearanceSpec, seed: int, boundary: bool, first: int) -> None:
    """Unit-size states of the numpy stream = the compiled sampler's states (identity map, sizes folded)."""
    key = mc.key_from_seed(seed)
    n = 257
    sizes = np.concatenate([[s.size] * s.dim for s in spec.sources])
    ref = mc.generate(mc.Sampler.build(np.eye(spec.n_vars), spec), n, key, boundary, first=first)
    got = mn.unit_states(spec, first, n, key, boundary) * sizes
    np.testing.assert_allclose(got, ref, rtol=1e-15, atol=0)


@settings(max_examples=15)
@given(spec=specs, seed=st.integers(0, 2**31), boundary=st.booleans())
def test_errors_equal_compiled(spec: ClearanceSpec, seed: int, boundary: bool) -> None:
    em = error_model_closed_form(GEOM, GEOM.home_position + np.array([0.01, -0.02, 0.03]), spec)
    key = mc.key_from_seed(seed)
    ref = mc.generate(mc.Sampler.build(em.closed_loop, spec), 3000, key, boundary)
    got = mn.generate(em.closed_loop, spec, 3000, key, boundary)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * np.abs(ref).max())


@pytest.mark.parametrize("distribution", ["uniform", "boundary"])
def test_statistical_numpy_equals_compiled(distribution: str) -> None:
    spec = make_spec(torsion_backlash=math.radians(0.1), u_joint_play=math.radians(0.01), hinge_axial=2e-6,
                     prismatic_radial=3e-6)
    em = error_model_closed_form(GEOM, GEOM.home_position + np.array([0.02, 0.01, 0.04]), spec)
    a = statistical(em, 20_011, 7, distribution)  # type: ignore[arg-type]
    b = mn.statistical_numpy(em, 20_011, 7, distribution)  # type: ignore[arg-type]
    for f in ("std", "rss_p99", "chebyshev_p99", "hoeffding_p99", "chebyshev_p99_norm", "mc_std", "mc_max"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=1e-12, err_msg=f)
    assert set(a.mc_percentiles) == set(b.mc_percentiles)
    for p in a.mc_percentiles:
        np.testing.assert_allclose(b.mc_percentiles[p], a.mc_percentiles[p], rtol=1e-12)
    assert (b.distribution, b.samples, b.seed) == (a.distribution, a.samples, a.seed)
    assert b.rms_rotation_norm == pytest.approx(a.rms_rotation_norm, rel=1e-14)


def test_clearance_bounds_same_answer_on_both_engines() -> None:
    spec = make_spec(torsion_backlash=math.radians(0.1), u_joint_play=math.radians(0.01))
    em = error_model_closed_form(GEOM, GEOM.home_position + np.array([0.0, 0.01, 0.05]), spec)
    a = clearance_bounds(em, samples=5000, seed=3, engine="compiled")
    b = clearance_bounds(em, samples=5000, seed=3, engine="numpy")
    c = clearance_bounds(em, samples=5000, seed=3)  # auto: numpy for few samples
    for x in (b, c):
        np.testing.assert_allclose(x.statistical.components, a.statistical.components, rtol=1e-12)
        np.testing.assert_allclose(x.boundary.mc_percentiles[99.0], a.boundary.mc_percentiles[99.0], rtol=1e-12)
    # a different seed gives different samples (not a constant stream)
    d = clearance_bounds(em, samples=5000, seed=4, engine="numpy")
    assert not np.allclose(d.statistical.components, b.statistical.components, rtol=1e-6)


def test_bad_inputs() -> None:
    spec = make_spec(torsion_backlash=1e-3)
    em = error_model_closed_form(GEOM, GEOM.home_position, spec)
    with pytest.raises(InputError, match="samples must be an integer"):
        mn.statistical_numpy(em, mn.NUMPY_MAX_SAMPLES + 1)
    with pytest.raises(InputError, match="samples must be an integer"):
        mn.statistical_numpy(em, True)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="samples must be an integer"):
        mn.statistical_numpy(em, 9)
    with pytest.raises(InputError, match="distribution"):
        mn.statistical_numpy(em, 100, 0, "gaussian")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="seed must be"):
        mn.statistical_numpy(em, 100, -1)
    with pytest.raises(InputError, match="engine must be"):
        clearance_bounds(em, samples=100, engine="gpu")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="map must be"):
        mn.generate(np.full((6, 3), np.nan), spec, 10, np.uint64(1), False)


def test_cli_clearance_does_not_import_numba() -> None:
    """One-pose ``upu-mb clearance`` (default 1e5 samples) runs without numba (its start-up is ~1 s)."""
    code = ("import sys, io, contextlib\nfrom upu_mb.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    rc = main(['clearance', '--pose', '0', '0', '100', '0', '0', '0', '--torsion-backlash-deg', '0.1',"
            " '--u-joint-play-deg', '0.01'])\n"
            "print(rc, 'numba' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert out.stdout.split() == ["0", "False"], out.stderr[-2000:]
