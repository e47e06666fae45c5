from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from upu_mb.rotations import matrix_to_rpy, rot_x, rot_y, rot_z, rotation_angle, rpy_to_matrix

angle = st.floats(-3.0, 3.0)


@given(r=angle, p=st.floats(-1.5, 1.5), y=angle)
def test_rpy_roundtrip(r: float, p: float, y: float) -> None:
    m = rpy_to_matrix([r, p, y])
    np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(m)), m, atol=1e-12)
    np.testing.assert_allclose(m, rot_z(y) @ rot_y(p) @ rot_x(r), atol=1e-15)


@given(r=angle, y=angle, sign=st.sampled_from([-1.0, 1.0]))
def test_rpy_gimbal_lock(r: float, y: float, sign: float) -> None:
    m = rpy_to_matrix([r, sign * np.pi / 2, y])
    np.testing.assert_allclose(rpy_to_matrix(matrix_to_rpy(m)), m, atol=1e-12)


@given(a=st.floats(0.0, 3.1))
def test_rotation_angle(a: float) -> None:
    assert abs(float(rotation_angle(rot_y(a))) - a) < 1e-14


@given(a=st.floats(1e-12, 1e-4), axis=st.integers(0, 2))
def test_rotation_angle_tiny(a: float, axis: int) -> None:
    """Tiny angles keep their relative precision (arccos of (tr - 1)/2 would return 0 below ~1e-8 rad)."""
    r = (rot_x, rot_y, rot_z)[axis](a)
    assert float(rotation_angle(r)) == pytest.approx(a, rel=1e-12)



# ----------------------------------------------------------------------------- the one pose validator
import math  # noqa: E402

from upu_mb.errors import InputError  # noqa: E402
from upu_mb.rotations import (  # noqa: E402
    MAX_ANGLE_DEG,
    ORTHONORMAL_TOL,
    check_angles_deg,
    validate_pose,
    validate_positions,
    validate_rotation,
    validate_rotations,
)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random proper rotation (QR of a Gaussian matrix, sign-fixed), independent of rpy."""
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q @ np.diag(np.sign(np.diag(r)))
    return q if np.linalg.det(q) > 0 else -q


@given(seed=st.integers(0, 2**32 - 1))
def test_validate_pose_accepts_every_proper_rotation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    rot = _random_rotation(rng)
    p = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(1e-6, 0.3)])
    p2, r2 = validate_pose(p, rot)
    np.testing.assert_array_equal(p2, p)
    np.testing.assert_array_equal(r2, rot)


@given(seed=st.integers(0, 2**32 - 1), eps=st.floats(10 * ORTHONORMAL_TOL, 0.5))
def test_validate_pose_rejects_non_rotations(seed: int, eps: float) -> None:
    """A reflection, a scaled rotation and a sheared rotation are refused, each naming the defect."""
    rot = _random_rotation(np.random.default_rng(seed))
    p = np.array([0.0, 0.0, 0.1])
    with pytest.raises(InputError, match=r"det R = -1"):
        validate_pose(p, -rot)  # orthonormal but improper (det -1)
    with pytest.raises(InputError, match="not a proper rotation"):
        validate_pose(p, (1.0 + eps) * rot)
    shear = np.eye(3)
    shear[0, 1] = eps
    with pytest.raises(InputError, match="not a proper rotation"):
        validate_pose(p, rot @ shear)


def test_validate_pose_tolerance_is_the_stated_one() -> None:
    p = np.array([0.0, 0.0, 0.1])
    validate_rotation(np.diag([1.0 + 0.4 * ORTHONORMAL_TOL, 1.0, 1.0]))  # |RᵀR - I| = 0.8 tol: accepted
    with pytest.raises(InputError, match="not a proper rotation"):
        validate_pose(p, np.diag([1.0 + 0.6 * ORTHONORMAL_TOL, 1.0, 1.0]))  # 1.2 tol: refused


@pytest.mark.parametrize(("position", "match"), [
    ([0.0, 0.0, 0.0], "above the base plane"), ([0.0, 0.0, -0.1], "above the base plane"),
    ([0.0, 0.0, -0.0], "above the base plane"), ([np.nan, 0.0, 0.1], "finite"), ([0.0, np.inf, 0.1], "finite"),
    ([0.0, 0.1], "3 finite numbers"), ([[0.0, 0.0, 0.1]], "3 finite numbers"), (["a", 0, 1], "3 finite"),
    ([1e308, 0.0, 0.1], "within"), ([0.0, 0.0, 2e3], "within"),
])
def test_validate_pose_rejects_bad_positions(position: list, match: str) -> None:
    with pytest.raises(InputError, match=match):
        validate_pose(position, None)


def test_validate_pose_below_base_allowed_when_asked() -> None:
    p, r = validate_pose([0.0, 0.0, -0.1], None, above_base=False)
    assert p[2] == -0.1 and np.array_equal(r, np.eye(3))


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("rot", [np.full((3, 3), np.nan), np.eye(2), np.eye(3)[None], np.zeros((3, 3)),
                                 np.full((3, 3), 1e200)])
def test_validate_rotation_rejects_bad_shapes_and_values(rot: np.ndarray) -> None:
    with pytest.raises(InputError):
        validate_rotation(rot)


@pytest.mark.filterwarnings("error")
def test_validate_rotations_batch_names_the_bad_one() -> None:
    with pytest.raises(InputError, match="rotation 1 "):
        validate_rotations(np.stack([np.eye(3), np.full((3, 3), 1e200)]), 2)
    rots = np.stack([np.eye(3), rot_z(0.3), np.diag([1.0, 1.0, -1.0])])
    with pytest.raises(InputError, match="rotation 2 "):
        validate_rotations(rots, 3)
    assert validate_rotations(np.eye(3), 4).shape == (4, 3, 3)
    with pytest.raises(InputError, match=r"shape \(3, 3\) or \(2, 3, 3\)"):
        validate_rotations(rots, 2)


def test_validate_positions_names_the_bad_one() -> None:
    pts = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.2], [0.0, 0.0, -0.1]])
    with pytest.raises(InputError, match="at position 2"):
        validate_positions(pts)
    assert validate_positions(pts[:2]).shape == (2, 3)


@pytest.mark.parametrize("angle", [MAX_ANGLE_DEG * 1.0000001, -1e308, 1e17, math.inf, math.nan])
def test_angles_losing_precision_are_refused(angle: float) -> None:
    # 1e308 deg modulo 360 has no meaningful value (θ3 = 132.8° was printed for it): refuse instead
    with pytest.raises(InputError, match="out of range"):
        check_angles_deg([0.0, 0.0, angle])


def test_angles_within_two_turns_are_exact() -> None:
    check_angles_deg([MAX_ANGLE_DEG, -MAX_ANGLE_DEG, 0.0])
    # within ±720° the rotation keeps full precision: R(720°) = I to round-off
    np.testing.assert_allclose(rot_z(np.radians(MAX_ANGLE_DEG)), np.eye(3), atol=1e-14)


@given(seed=st.integers(0, 2**31 - 1), noise=st.sampled_from([0.0, 1e-12, 1e-6, 0.3, 3.0]))
def test_scalar_orthonormality_is_the_matrix_formula(seed: int, noise: float) -> None:
    """max |RᵀR - I| and det R of the one-pose scalar path equal numpy's matrix products."""
    from upu_mb.rotations import _orthonormality

    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    m = q + noise * rng.normal(size=(3, 3))
    err, det = _orthonormality(m.tolist())
    if np.abs(m).max() > 2.0:
        assert err == np.inf and np.isnan(det)
        return
    ref = np.abs(m.T @ m - np.eye(3)).max()
    assert err == pytest.approx(ref, rel=1e-12, abs=1e-15)
    if ref <= 1.0:
        assert det == pytest.approx(np.linalg.det(m), rel=1e-12, abs=1e-15)
    else:
        assert np.isnan(det)
