from __future__ import annotations

import importlib.util
import math
from fractions import Fraction
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from upu_mb.errors import InputError
from upu_mb.geometry import Geometry, load_geometry
from upu_mb.kinematics import batch, jit
from upu_mb.kinematics import closed_form as cf
from upu_mb.kinematics.batch import PARALLEL_MIN, pose_joint_values, translation_batch
from upu_mb.kinematics.model import build_model
from upu_mb.kinematics.solver import solve_pose
from upu_mb.rotations import rpy_to_matrix

from helpers import random_workspace_poses, random_workspace_positions


@pytest.mark.parametrize("arrangement", ["tangent", "radial"])
def test_batch_equals_general_closed_form(prototype: Geometry, rng: np.random.Generator, arrangement: str) -> None:
    g = prototype.with_arrangement(arrangement)  # type: ignore[arg-type]
    p = random_workspace_positions(g, 5000, rng)
    b = translation_batch(g, p)
    np.testing.assert_allclose(b.lengths, cf.inverse_kinematics(g, p), atol=1e-15)
    np.testing.assert_allclose(b.jacobian, cf.jacobian(g, p), atol=1e-15)
    np.testing.assert_allclose(b.joints, cf.leg_joint_values(g, p), atol=1e-12)


def test_buffer_reuse(prototype: Geometry, rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 100, rng)
    first = translation_batch(prototype, p)
    again = translation_batch(prototype, p[::-1], out=first)
    assert again.lengths is first.lengths
    np.testing.assert_allclose(again.lengths, cf.inverse_kinematics(prototype, p[::-1]), atol=1e-15)


def test_batch_rejects_bad_shapes(prototype: Geometry) -> None:
    with pytest.raises(InputError, match="positions must have shape"):
        translation_batch(prototype, np.zeros((3, 2)))
    with pytest.raises(InputError, match="NaN or infinite"):
        translation_batch(prototype, [np.inf, 0.0, 0.1])


# ----------------------------------------------------------------------------- general 6-DOF kernel
_GEOM = load_geometry("prototype")
_CM = build_model(_GEOM)


@pytest.mark.parametrize("arrangement", ["tangent", "radial"])
def test_pose_kernel_equals_closed_form(prototype: Geometry, rng: np.random.Generator, arrangement: str) -> None:
    g = prototype.with_arrangement(arrangement)  # type: ignore[arg-type]
    p, rots = random_workspace_poses(g, 4000, rng)
    ref = cf.leg_joint_values(g, p, rots)
    for parallel in (False, True):
        b = pose_joint_values(g, p, rots, parallel=parallel)
        np.testing.assert_allclose(b.joints, ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.lengths, cf.inverse_kinematics(g, p, rots), rtol=0, atol=1e-15)
    # pure translations: the translation kernel's values (θ3 = 0, θ5 = -θ2, θ6 = -θ1)
    np.testing.assert_allclose(pose_joint_values(g, p).joints, translation_batch(g, p).joints, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(xyz=st.tuples(st.floats(-0.03, 0.03), st.floats(-0.03, 0.03), st.floats(0.0, 0.06)),
       rpy=st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.4, 0.4)))
def test_pose_kernel_equals_pinocchio_solver(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> None:
    """Property: on random 6-DOF poses the fused kernel equals the closed-loop Newton solve to 1e-10."""
    p = _GEOM.home_position + np.array(xyz)
    r = rpy_to_matrix(np.array(rpy))
    lengths = cf.inverse_kinematics(_GEOM, p, r)[0]
    if np.any((lengths < _GEOM.stroke_min) | (lengths > _GEOM.stroke_max)):
        return  # outside the stroke: the solver rejects it (tested elsewhere)
    sol = solve_pose(_CM, p, r, torsion="free", q0=_CM.q_home(), check_limits=False)  # kernel vs solver only
    b = pose_joint_values(_GEOM, p, r)
    np.testing.assert_allclose(b.joints[0], sol.joints, rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.lengths[0], sol.lengths, rtol=0, atol=1e-10)


def test_pose_kernel_threads_by_n_and_reuses_buffers(prototype: Geometry, rng: np.random.Generator) -> None:
    n = PARALLEL_MIN + 5
    p, rots = random_workspace_poses(prototype, n, rng)
    auto = pose_joint_values(prototype, p, rots)
    serial = pose_joint_values(prototype, p, rots, parallel=False)
    np.testing.assert_array_equal(auto.joints, serial.joints)  # same arithmetic, any threading
    again = pose_joint_values(prototype, p[::-1], rots[::-1], out=auto)
    assert again.joints is auto.joints
    np.testing.assert_array_equal(again.joints, serial.joints[::-1])


def test_pose_kernel_bad_inputs(prototype: Geometry) -> None:
    with pytest.raises(InputError, match=r"rotations must have shape \(3, 3\) or \(2, 3, 3\)"):
        pose_joint_values(prototype, np.tile([0.0, 0.0, 0.1], (2, 1)), np.eye(2))
    with pytest.raises(InputError, match="rotations contain NaN"):
        pose_joint_values(prototype, [0, 0, 0.1], np.full((3, 3), np.nan))
    with pytest.raises(InputError, match="positions contain NaN"):
        pose_joint_values(prototype, [0, np.nan, 0.1])
    with pytest.raises(InputError, match="parallel must be True, False or None"):
        pose_joint_values(prototype, [0, 0, 0.1], parallel="yes")  # type: ignore[arg-type]


def test_kernel_cache_lives_outside_the_package() -> None:
    """Compiled kernels are cached in the user cache dir (or $NUMBA_CACHE_DIR), never in upu_mb/."""
    import os
    from pathlib import Path

    import numba.core.config as config

    import upu_mb

    cache = Path(config.CACHE_DIR).resolve()  # type: ignore[attr-defined]
    assert cache == Path(os.environ[jit.ENV]).resolve()
    pkg = Path(upu_mb.__file__).resolve().parent
    assert pkg not in cache.parents and cache != pkg
    assert cache.is_dir()
    assert jit.default_cache_dir().name == "numba"


# ----------------------------------------------------------------------------- the compiled inverse trigonometry
_TOOLS = Path(__file__).resolve().parents[2] / "tools" / "fit_atan.py"
_HAS_EXTENDED = np.finfo(np.longdouble).eps < 1e-18  # x87 80-bit long double (Linux x86-64)


@numba.njit(cache=False)
def _ours_atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    out = np.empty(y.shape[0])
    for i in range(y.shape[0]):
        out[i] = batch.atan2(y[i], x[i])
    return out


@numba.njit(cache=False)
def _libm_atan2(y: np.ndarray, x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    out = np.empty(y.shape[0])
    for i in range(y.shape[0]):
        out[i] = math.atan2(y[i], x[i])  # libm (numpy's own arctan2 may be a SIMD variant)
    return out


@numba.njit(cache=False)
def _ours_asin(x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = batch.asin(x[i])
    return out


@numba.njit(cache=False)
def _libm_asin(x: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = math.asin(x[i])
    return out


def _atan2_points(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """2.2·10⁶ (y, x): every quadrant, magnitudes 1e-200..1e200, and the edge cases."""
    n = 1_000_000
    y1, x1 = rng.normal(size=(2, n))  # all quadrants, ratios of every size
    mag = 10.0 ** rng.uniform(-200, 200, size=(2, n // 5))
    y2, x2 = mag * rng.choice([-1.0, 1.0], size=(2, n // 5))
    # around the reduction threshold |mn| = tan(π/8)|mx| and the diagonal |x| = |y|
    t = np.tan(np.pi / 8) * (1 + rng.uniform(-1e-12, 1e-12, n // 10))
    big = rng.uniform(0.1, 10.0, n // 10)
    y3, x3 = np.r_[t * big, big, -t * big, big * (1 + 1e-15)], np.r_[big, -t * big, -big, -big]
    edges = np.array([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 5e-324, -5e-324, 1e300, -1e300, 2.5, -2.5])
    ye, xe = (g.ravel() for g in np.meshgrid(edges, edges))  # x = 0, y = 0, |x| = |y|, signed zeros
    return np.r_[y1, y2, y3, ye], np.r_[x1, x2, x3, xe]


def test_atan2_error_bound(rng: np.random.Generator) -> None:
    """The polynomial atan2 on 2.2e6 points: ≤ 4e-16 from the exact value, ≤ 2 ulp from libm, libm's signs."""
    y, x = _atan2_points(rng)
    ours, libm = _ours_atan2(y, x), _libm_atan2(y, x)
    assert np.all(np.abs(ours) <= np.pi)
    ulp = np.spacing(np.abs(libm))
    assert np.all(np.abs(ours - libm) <= 2 * ulp)
    assert np.all(np.abs(ours - libm) <= 4.5e-16)  # 1 ulp of π is 4.44e-16
    np.testing.assert_array_equal(np.signbit(ours), np.signbit(libm))  # signed zeros, ±π
    exact_hits = (y == 0.0) | (x == 0.0) | (np.abs(x) == np.abs(y))
    np.testing.assert_array_equal(ours[exact_hits], libm[exact_hits])  # 0, ±π/2, ±π/4, ±3π/4, ±π
    if _HAS_EXTENDED:
        exact = np.arctan2(y.astype(np.longdouble), x.astype(np.longdouble))
        err = np.abs(ours.astype(np.longdouble) - exact)
        assert float(err.max()) <= 4e-16
        assert float(err.max()) >= 1e-17  # the check can see an error at all (rounding is visible)


def test_asin_error_bound(rng: np.random.Generator) -> None:
    x = np.r_[rng.uniform(-1, 1, 1_000_000), 1 - 10.0 ** rng.uniform(-16, -1, 1000), 0.0, -0.0, 1.0, -1.0, 0.5]
    x = np.r_[x, -x]
    ours, libm = _ours_asin(x), _libm_asin(x)
    assert np.all(np.abs(ours - libm) <= 2 * np.spacing(np.abs(libm)))
    assert np.all(np.abs(ours - libm) <= 4e-16)
    np.testing.assert_array_equal(np.signbit(ours), np.signbit(libm))
    assert ours[x == 1.0][0] == math.pi / 2 and ours[x == -1.0][0] == -math.pi / 2


_finite = st.floats(-1e300, 1e300, allow_nan=False, allow_infinity=False)


@settings(max_examples=400, deadline=None)
@given(y=_finite, x=_finite)
def test_atan2_property(y: float, x: float) -> None:
    """Property: for any finite pair the compiled atan2 is within 2 ulp of libm's, same sign."""
    ours = float(_ours_atan2(np.array([y]), np.array([x]))[0])
    ref = math.atan2(y, x)
    assert abs(ours - ref) <= 2 * math.ulp(ref) or ours == ref
    assert math.copysign(1.0, ours) == math.copysign(1.0, ref)


def test_atan_coefficients_are_the_derived_ones() -> None:
    """ATAN_COEFFS are what tools/fit_atan.py derives, and their fit error is as stated."""
    spec = importlib.util.spec_from_file_location("fit_atan", _TOOLS)
    assert spec is not None and spec.loader is not None
    fit = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fit)
    if _HAS_EXTENDED:
        np.testing.assert_allclose(fit.fit(), batch.ATAN_COEFFS, rtol=1e-10, atol=0)
        assert fit.max_relative_error(batch.ATAN_COEFFS) <= 1e-17
    # independent: the low-order coefficients are the Taylor series of atan(u)/u - 1 = -s/3 + s²/5 - ...
    np.testing.assert_allclose(batch.ATAN_COEFFS[:3], [-1 / 3, 1 / 5, -1 / 7], rtol=1e-9)
    pio4 = Fraction("3.14159265358979323846264338327950288419716939937510582097") / 4
    assert abs(Fraction(batch._PIO4_HI) + Fraction(batch._PIO4_LO) - pio4) < Fraction(1, 10**32)
    assert (Fraction(batch._PIO4_HI) * 3).denominator <= 2**52  # k·π/4 (k <= 4) exact in float64


# ----------------------------------------------------------------------------- kernel edge cases
def test_zero_length_leg_is_an_input_error(prototype: Geometry) -> None:
    """A platform point on its base point: InputError naming the pose and leg (not a ZeroDivisionError/NaN)."""
    p_trans = -prototype.leg_offsets[1]  # leg 2 of zero length, pure translation
    with pytest.raises(InputError, match=r"zero or non-finite length \(first: pose index 1, leg 2\)"):
        translation_batch(prototype, np.stack([prototype.home_position, p_trans]))
    p_pose = prototype.base_points[2] - prototype.platform_points[2]
    for parallel in (False, True):
        with pytest.raises(InputError, match=r"first: pose index 0, leg 3"):
            pose_joint_values(prototype, p_pose, np.eye(3), parallel=parallel)


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * a))


def test_pose_kernel_all_quadrants(prototype: Geometry, rng: np.random.Generator) -> None:
    """Rotations uniform over SO(3) (every atan2 quadrant of θ1, θ3, θ6): equal to the numpy closed form.

    Poses near the U-joint singularities (|ψ| or |θ5 - θ2_home| within 10° of 90°, where the angles are
    ill-conditioned) are left out; elsewhere 1e-12, angles compared modulo 2π (the ±π cut).
    """
    n = 20_000
    p = prototype.home_position + rng.uniform(-0.05, 0.05, (n, 3))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    r = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                  2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                  2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=1).reshape(n, 3, 3)
    ref = cf.leg_joint_values(prototype, p, r)
    th2h = prototype.theta2_home
    ok = np.all((np.abs(ref[..., 1] + th2h) < np.radians(80)) & (np.abs(ref[..., 4] - th2h) < np.radians(80)),
                axis=1)
    assert ok.sum() > n // 4
    got = pose_joint_values(prototype, p[ok], r[ok])
    diff = got.joints - ref[ok]
    diff[..., [0, 1, 2, 4, 5]] = _wrap(diff[..., [0, 1, 2, 4, 5]])
    np.testing.assert_allclose(diff, 0.0, rtol=0, atol=1e-12)
    quadrants = {(a > 0, b > 0) for a, b in zip(np.sin(ref[ok][..., 2]).ravel(), np.cos(ref[ok][..., 2]).ravel(),
                                                 strict=True)}
    assert len(quadrants) == 4  # θ3 really visits all four quadrants


def test_pose_kernel_one_rotation_for_all_poses(prototype: Geometry, rng: np.random.Generator) -> None:
    p, rots = random_workspace_poses(prototype, 300, rng)
    one = pose_joint_values(prototype, p, rots[0])
    np.testing.assert_array_equal(one.joints, pose_joint_values(prototype, p, np.repeat(rots[:1], 300, 0)).joints)
    np.testing.assert_array_equal(one.rotations, np.repeat(rots[:1], 300, 0))
    np.testing.assert_array_equal(pose_joint_values(prototype, p).joints,
                                  pose_joint_values(prototype, p, np.eye(3)).joints)


@pytest.mark.parametrize("n", [1, 2, 7, 127, 128, 129, 1000])
def test_block_edges(prototype: Geometry, rng: np.random.Generator, n: int) -> None:
    """N around the block size and the vector width: the same values as pose by pose."""
    p, rots = random_workspace_poses(prototype, n, rng)
    whole = pose_joint_values(prototype, p, rots)
    one_by_one = np.concatenate([pose_joint_values(prototype, p[i], rots[i]).joints for i in range(n)])
    np.testing.assert_array_equal(whole.joints, one_by_one)
    np.testing.assert_allclose(whole.joints, cf.leg_joint_values(prototype, p, rots), rtol=0, atol=1e-12)
    t = translation_batch(prototype, p)
    np.testing.assert_array_equal(t.joints, np.concatenate([translation_batch(prototype, x).joints for x in p]))


# ----------------------------------------------------------------------------- 512-bit vectors
def test_wide_vector_features() -> None:
    wide = jit.wide_vector_features("+sse2,+avx2,+avx512f,-avx512fp16")
    assert wide == "+sse2,+avx2,+avx512f,-avx512fp16,-prefer-256-bit"
    assert jit.wide_vector_features("+sse2,+avx2,-avx512f") is None  # no AVX-512: leave numba's default
    assert jit.wide_vector_features("+avx512f,-prefer-256-bit") is None
    assert jit.wide_vector_features("") is None


def test_user_cpu_features_are_respected(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NUMBA_CPU_FEATURES", "+sse2")
    assert jit.configure_vector_width() is None
