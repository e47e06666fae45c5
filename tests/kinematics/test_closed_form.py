from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from upu_mb.errors import InputError, PoseUnreachable
from upu_mb.geometry import Geometry
from upu_mb.kinematics import closed_form as cf
from upu_mb.rotations import rot_x, rot_y, rot_z

from helpers import random_rotations, random_workspace_positions


def test_ik_matches_paper_equations_3_to_5(prototype: Geometry, rng: np.random.Generator) -> None:
    a, b = prototype.platform_side, prototype.base_side
    s3 = np.sqrt(3)
    p = random_workspace_positions(prototype, 200, rng)
    x, y, z = p.T
    l1 = np.sqrt((a / s3 - b / s3 + x) ** 2 + y**2 + z**2)
    l2 = np.sqrt((b / (2 * s3) - a / (2 * s3) + x) ** 2 + (a / 2 - b / 2 + y) ** 2 + z**2)
    l3 = np.sqrt((b / (2 * s3) - a / (2 * s3) + x) ** 2 + (b / 2 - a / 2 + y) ** 2 + z**2)
    np.testing.assert_allclose(cf.inverse_kinematics(prototype, p), np.stack([l1, l2, l3], 1), rtol=0, atol=1e-15)


def test_jacobian_matches_eq7_and_finite_differences(prototype: Geometry, rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 50, rng)
    jac = cf.jacobian(prototype, p)
    h = 1e-7
    for k in range(3):
        dp = np.zeros(3)
        dp[k] = h
        fd = (cf.inverse_kinematics(prototype, p + dp) - cf.inverse_kinematics(prototype, p - dp)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, k], fd, rtol=0, atol=1e-8)
    # eq. (7): row i = (x + c_i1, y + c_i2, z + c_i3) / l_i
    lens = cf.inverse_kinematics(prototype, p)
    eq7 = (p[:, None, :] + prototype.leg_offsets) / lens[..., None]
    np.testing.assert_allclose(jac, eq7, atol=1e-15)


def test_full_jacobian_finite_differences(prototype: Geometry, rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 20, rng)
    rots = random_rotations(20, rng)
    jac = cf.full_jacobian(prototype, p, rots)
    h = 1e-7
    for k in range(3):
        dp = np.zeros(3)
        dp[k] = h
        fd = (cf.inverse_kinematics(prototype, p + dp, rots) - cf.inverse_kinematics(prototype, p - dp, rots)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, k], fd, atol=1e-8)
    for k, rot in enumerate((rot_x, rot_y, rot_z)):  # small rotation vector in the base frame
        fd = (cf.inverse_kinematics(prototype, p, rot(h) @ rots) - cf.inverse_kinematics(prototype, p, rot(-h) @ rots))
        np.testing.assert_allclose(jac[:, :, 3 + k], fd / (2 * h), atol=1e-8)


def test_fk_ik_roundtrip_both_modes(prototype: Geometry, rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 1000, rng)
    lens = cf.inverse_kinematics(prototype, p)
    up, ok = cf.forward_kinematics(prototype, lens, "up")
    assert ok.all()
    np.testing.assert_allclose(up, p, atol=1e-11)
    down, ok = cf.forward_kinematics(prototype, lens, "down")
    np.testing.assert_allclose(down, p * [1, 1, -1], atol=1e-11)
    np.testing.assert_allclose(cf.inverse_kinematics(prototype, down), lens, atol=1e-12)


def test_fk_flags_lengths_that_cannot_close(prototype: Geometry) -> None:
    pos, ok = cf.forward_kinematics(prototype, [0.05, 0.3, 0.3])
    assert not ok[0]
    assert np.isnan(pos[0, 2])


def test_joint_values_zero_at_home(prototype: Geometry) -> None:
    for arr in ("tangent", "radial"):
        g = prototype.with_arrangement(arr)  # type: ignore[arg-type]
        np.testing.assert_allclose(cf.leg_joint_values(g, g.home_position), 0.0, atol=1e-14)


def test_joint_values_rebuild_the_chain(prototype: Geometry, rng: np.random.Generator) -> None:
    """Forward chain R_0_1 Ry(θ1) Rz(θ2h+θ2) Rx(θ3) Rz(θ5) Rz(-θ2h) Ry(θ6) reproduces R R_0_1 and A_i."""
    for arr in ("tangent", "radial"):
        g = prototype.with_arrangement(arr)  # type: ignore[arg-type]
        p = random_workspace_positions(g, 100, rng)
        rots = random_rotations(100, rng)
        q = cf.leg_joint_values(g, p, rots)
        r01 = g.frame1_rotations
        h = g.theta2_home
        for n in range(len(p)):
            for k in range(3):
                t1, t2, t3, d, t5, t6 = q[n, k]
                pre = r01[k] @ rot_y(t1) @ rot_z(h[k] + t2) @ rot_x(t3)
                chain = pre @ rot_z(t5) @ rot_z(-h[k]) @ rot_y(t6)
                np.testing.assert_allclose(chain, rots[n] @ r01[k], atol=1e-12)
                a_pt = g.base_points[k] + (g.home_length + d) * pre[:, 0]
                np.testing.assert_allclose(a_pt, p[n] + rots[n] @ g.platform_points[k], atol=1e-12)


def test_pure_translation_has_no_torsion_and_mirrored_ujoints(prototype: Geometry, rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 300, rng)
    q = cf.leg_joint_values(prototype, p)
    np.testing.assert_allclose(q[..., 2], 0.0, atol=1e-12)  # θ3
    np.testing.assert_allclose(q[..., 4], -q[..., 1], atol=1e-12)  # θ5 = -θ2 (eq. 1: q_i2 = q_i4)
    np.testing.assert_allclose(q[..., 5], -q[..., 0], atol=1e-12)  # θ6 = -θ1 (q_i1 = q_i5)


@given(angle=st.floats(-0.2, 0.2))
def test_z_rotation_is_threefold_symmetric(prototype: Geometry, angle: float) -> None:
    q = cf.leg_joint_values(prototype, prototype.home_position, rot_z(angle))[0]
    np.testing.assert_allclose(q - q[0], 0.0, atol=1e-12)


def test_sensitivity_rows_are_unit(prototype: Geometry, rng: np.random.Generator) -> None:
    jac = cf.jacobian(prototype, random_workspace_positions(prototype, 100, rng))
    np.testing.assert_allclose(np.linalg.norm(jac, axis=-1), 1.0, atol=1e-14)


def test_bad_inputs(prototype: Geometry) -> None:
    with pytest.raises(InputError, match=r"positions must have shape \(3,\) or \(N, 3\), got \(2,\)"):
        cf.inverse_kinematics(prototype, [0.0, 0.1])
    with pytest.raises(InputError, match="NaN or infinite"):
        cf.inverse_kinematics(prototype, [0.0, np.nan, 0.1])
    with pytest.raises(InputError, match="rotations must have shape"):
        cf.leg_joint_values(prototype, [0, 0, 0.1], np.eye(2))
    with pytest.raises(InputError, match="lengths must have shape"):
        cf.forward_kinematics(prototype, [0.2, 0.2])
    with pytest.raises(InputError, match="assembly mode"):
        cf.forward_kinematics(prototype, [0.2, 0.2, 0.2], mode="sideways")  # type: ignore[arg-type]


def test_check_reachable_names_leg_and_stroke(prototype: Geometry) -> None:
    lens = cf.inverse_kinematics(prototype, [0.0, 0.0, 0.3])
    with pytest.raises(PoseUnreachable, match=r"leg 1 needs length 333\.167 mm, stroke is 159\.000\.\.245\.000 mm"):
        cf.check_reachable(prototype, lens)


@given(
    l1=st.floats(0.0, 1.0), l2=st.floats(0.0, 1.0), l3=st.floats(0.0, 1.0)
)
def test_property_fk_then_ik_is_identity(prototype: Geometry, l1: float, l2: float, l3: float) -> None:
    span = prototype.stroke_max - prototype.stroke_min
    lens = prototype.stroke_min + span * np.array([l1, l2, l3])
    pos, ok = cf.forward_kinematics(prototype, lens)
    assert ok[0]  # every stroke combination of the prototype assembles
    np.testing.assert_allclose(cf.inverse_kinematics(prototype, pos)[0], lens, rtol=0, atol=1e-12)
    assert pos[0, 2] > 0


@given(seed=st.integers(0, 2**31 - 1), scale=st.sampled_from([0.5, 1.0, 1.0 + 1e-10, 2.0]))
def test_joints_within_limits_is_check_joint_limits(prototype: Geometry, seed: int, scale: float) -> None:
    """The scalar one-pose test says yes exactly when the raising vectorised check passes."""
    from upu_mb.errors import JointLimitExceeded

    rng = np.random.default_rng(seed)
    lim = np.array([prototype.u_joint_range, prototype.u_joint_range, prototype.torsion_range, 1.0,
                    prototype.u_joint_range, prototype.u_joint_range])
    j = rng.uniform(-1.0, 1.0, (3, 6)) * lim * scale
    if seed % 7 == 0:
        j[seed % 3, seed % 6] = np.nan
    if seed % 5 == 0:  # exactly on a limit, and one tolerance beyond it
        j[1, 2] = prototype.torsion_range + (2e-9 if seed % 2 else 0.0)
    try:
        cf.check_joint_limits(prototype, j)
        ok = True
    except JointLimitExceeded:
        ok = False
    assert cf.joints_within_limits(prototype, j) == ok
