from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from upu_mb.errors import ClosureNotConverged, InputError, PoseUnreachable, UpuError, WrongBranch
from upu_mb.geometry import Geometry, load_geometry
from upu_mb.kinematics import closed_form as cf
from upu_mb.kinematics.model import ClosedLoopModel, build_model, cached_model
from upu_mb.kinematics.solver import (
    closed_form_start,
    forward_start,
    solve_forward,
    solve_forward_sweep,
    solve_pose,
    solve_pose_sweep,
)
from upu_mb.rotations import rot_z

from helpers import random_workspace_poses, random_workspace_positions

CM = build_model(load_geometry("prototype"))


@pytest.fixture(scope="module")
def cm() -> ClosedLoopModel:
    return CM


def test_pinocchio_path_agrees_with_closed_form(cm: ClosedLoopModel, prototype: Geometry,
                                                 rng: np.random.Generator) -> None:
    """1000 seeded random 6-DOF poses: solver == closed form to 1e-9, residual < 1e-10."""
    n = 1000
    p, rots = random_workspace_poses(prototype, n, rng)
    ref = cf.leg_joint_values(prototype, p, rots)
    for k in range(n):  # rotated poses at the workspace edge may need a U-joint beyond the preset's 45°
        sol = solve_pose(cm, p[k], rots[k], torsion="free", check_limits=False)
        assert sol.residual < 1e-10
        np.testing.assert_allclose(sol.joints, ref[k], atol=1e-9)
        np.testing.assert_allclose(sol.lengths, cf.inverse_kinematics(prototype, p[k], rots[k])[0], atol=1e-12)


def test_locked_torsion_translation(cm: ClosedLoopModel, prototype: Geometry, rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 100, rng)
    for k in range(100):
        sol = solve_pose(cm, p[k], torsion="locked")
        np.testing.assert_allclose(sol.joints, cf.leg_joint_values(prototype, p[k])[0], atol=1e-9)
        assert sol.joints[:, 2].tolist() == [0.0, 0.0, 0.0]


def test_locked_torsion_rejects_rotation(cm: ClosedLoopModel, prototype: Geometry) -> None:
    with pytest.raises(ClosureNotConverged, match="θ3 locked") as info:
        solve_pose(cm, prototype.home_position + np.array([0, 0, 0.02]), rot_z(0.05), torsion="locked", max_iter=10)
    assert info.value.iterations == 10
    assert info.value.residual > 1e-3


def test_forward_roundtrip(cm: ClosedLoopModel, prototype: Geometry, rng: np.random.Generator) -> None:
    """IK∘FK round trip on the Pinocchio path, and FK == closed-form three-sphere intersection."""
    p = random_workspace_positions(prototype, 200, rng)
    lens = cf.inverse_kinematics(prototype, p)
    for k in range(200):
        fk = solve_forward(cm, lens[k])
        assert fk.residual < 1e-10
        np.testing.assert_allclose(fk.position, p[k], atol=1e-9)
        np.testing.assert_allclose(fk.rotation, np.eye(3), atol=1e-9)
        ik = solve_pose(cm, fk.position, fk.rotation)
        np.testing.assert_allclose(ik.lengths, lens[k], atol=1e-9)


@given(t3=st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3))
def test_forward_with_given_torsion_is_consistent(t3: list[float]) -> None:
    g = CM.geometry
    assert g is not None
    lens = cf.inverse_kinematics(g, g.home_position + np.array([0.01, -0.01, 0.03]))[0]
    fk = solve_forward(CM, lens, theta3=np.array(t3))
    # the closed-form joints of the resulting pose reproduce the prescribed torsion and lengths
    q = cf.leg_joint_values(g, fk.position, fk.rotation)[0]
    np.testing.assert_allclose(q[:, 2], t3, atol=1e-9)
    np.testing.assert_allclose(cf.inverse_kinematics(g, fk.position, fk.rotation)[0], lens, atol=1e-10)


def test_sweep_stays_on_branch_and_warm_starts(cm: ClosedLoopModel, prototype: Geometry) -> None:
    t = np.linspace(0, 2 * np.pi, 200)
    pos = np.stack([0.02 * np.cos(t), 0.02 * np.sin(t), 0.11 + 0 * t], 1)
    sols = solve_pose_sweep(cm, pos)
    np.testing.assert_allclose([s.joints for s in sols], cf.leg_joint_values(prototype, pos), atol=1e-9)
    assert np.mean([s.iterations for s in sols]) < 2.5  # warm start: about one Newton step per pose


def test_forward_warm_start_keeps_assembly_mode(cm: ClosedLoopModel, prototype: Geometry) -> None:
    lens = cf.inverse_kinematics(prototype, [0.0, 0.0, 0.12])[0]
    q_down = cm.q_from([0.0, 0.0, -0.12], None, cf.leg_joint_values(prototype, [0.0, 0.0, -0.12])[0])
    fk = solve_forward(cm, lens, q0=q_down)
    assert fk.position[2] == pytest.approx(-0.12, abs=1e-9)


def test_bad_inputs(cm: ClosedLoopModel, prototype: Geometry) -> None:
    with pytest.raises(PoseUnreachable, match="leg 1 needs length"):
        solve_pose(cm, [0.0, 0.0, 0.3])
    with pytest.raises(PoseUnreachable, match=r"leg 2 needs length 300\.000 mm"):
        solve_forward(cm, [0.2, 0.3, 0.2])
    with pytest.raises(InputError, match="position must be 3 finite numbers"):
        solve_pose(cm, [0.0, np.nan, 0.1])
    with pytest.raises(InputError, match="not a proper rotation"):
        solve_pose(cm, prototype.home_position, np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match="torsion must be 'free' or 'locked'"):
        solve_pose(cm, prototype.home_position, torsion="loose")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="theta3 must be 3 finite angles"):
        solve_forward(cm, [0.2, 0.2, 0.2], theta3=[0.0, 0.0])
    with pytest.raises(InputError, match="positions must be a finite array"):
        solve_pose_sweep(cm, np.zeros((4, 2)))
    with pytest.raises(PoseUnreachable, match="sweep sample 1"):
        solve_pose_sweep(cm, np.array([[0, 0, 0.1], [0, 0, 0.3]]))
    with pytest.raises(ClosureNotConverged, match="after 0 iterations"):
        solve_pose(cm, [0.02, 0.0, 0.15], q0=cm.q_home(), max_iter=0)
    with pytest.raises(InputError, match="branch must be 'principal' or 'any'"):
        solve_pose(cm, prototype.home_position, branch="main")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="assembly mode must be 'up' or 'down'"):
        solve_forward(cm, [0.2, 0.2, 0.2], mode="left")  # type: ignore[arg-type]


def test_forward_sweep_follows_the_warm_start_branch(cm: ClosedLoopModel, prototype: Geometry) -> None:
    t = np.linspace(0, 2 * np.pi, 60)
    pos = np.stack([0.02 * np.cos(t), 0.02 * np.sin(t), 0.11 + 0.01 * np.sin(2 * t)], 1)
    lens = cf.inverse_kinematics(prototype, pos)
    up = solve_forward_sweep(cm, lens)
    np.testing.assert_allclose([s.position for s in up], pos, atol=1e-9)
    down_start = cm.q_from(pos[0] * [1, 1, -1], None, cf.leg_joint_values(prototype, pos[0] * [1, 1, -1])[0])
    down = solve_forward_sweep(cm, lens, q0=down_start)
    np.testing.assert_allclose([s.position for s in down], pos * [1, 1, -1], atol=1e-9)
    with pytest.raises(PoseUnreachable, match="sweep sample 2"):
        solve_forward_sweep(cm, np.vstack([lens[:2], [[0.3, 0.2, 0.2]]]))
    with pytest.raises(InputError, match=r"theta3 must have shape \(60, 3\)"):
        solve_forward_sweep(cm, lens, theta3=np.zeros(3))


# ----------------------------------------------------------------------------- explicit branches (issue 10 item 13)
def test_forward_mode_is_explicit_and_solver_matches_closed_form(tables: Geometry) -> None:
    """Seeded round trips pose -> (lengths, θ3) -> pose on the wide tables geometry, rotations to 45°.

    From home (the old default start) Newton silently lands on another assembly for a share of them
    (46 of the 136 in-stroke samples of this seed when written); warm-started on the requested branch:
    0. Every pose solve agrees with the closed form's branch (0 iterations: exact warm start)."""
    from upu_mb.rotations import rpy_to_matrix

    cmt = build_model(tables)
    rng = np.random.default_rng(2024)
    n_try = 4000
    p = np.column_stack([rng.uniform(-0.1, 0.1, n_try), rng.uniform(-0.1, 0.1, n_try),
                         rng.uniform(0.005, tables.stroke_max, n_try)])
    r = rpy_to_matrix(rng.uniform(-1, 1, (n_try, 3)) * np.radians(45.0))
    lens = cf.inverse_kinematics(tables, p, r)
    ok = np.all((lens > tables.stroke_min) & (lens < tables.stroke_max), axis=1)
    p, r, lens = p[ok][:60], r[ok][:60], lens[ok][:60]
    joints = cf.leg_joint_values(tables, p, r)
    wrong_home = wrong_new = 0
    for k in range(len(p)):
        try:
            old = solve_forward(cmt, lens[k], theta3=joints[k, :, 2], q0=cmt.q_home(), branch="any")
            wrong_home += int(np.abs(old.position - p[k]).max() > 1e-6)
        except UpuError:  # the old default also failed to converge here: a wrong answer too
            wrong_home += 1
        start = cmt.q_from(p[k], r[k], joints[k])
        new = solve_forward(cmt, lens[k], theta3=joints[k, :, 2], q0=start)
        wrong_new += int(np.abs(new.position - p[k]).max() > 1e-9)
        sol = solve_pose(cmt, p[k], r[k], check_limits=False)  # branch agreement, not joint ranges
        np.testing.assert_allclose(sol.joints, joints[k], rtol=0, atol=1e-9)
        assert sol.iterations == 0
    assert wrong_home > 0, "the seeded sample no longer reproduces the old failure"
    assert wrong_new == 0


def test_pure_translation_uses_the_unique_up_solution(cm: ClosedLoopModel, prototype: Geometry,
                                                      rng: np.random.Generator) -> None:
    p = random_workspace_positions(prototype, 100, rng)
    lens = cf.inverse_kinematics(prototype, p)
    for k in range(100):
        fk = solve_forward(cm, lens[k])
        assert fk.mode == "up" and fk.iterations == 0  # the closed-form start is already the answer
        np.testing.assert_allclose(fk.position, p[k], rtol=0, atol=1e-12)
        down = solve_forward(cm, lens[k], mode="down")
        np.testing.assert_allclose(down.position, p[k] * [1, 1, -1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(forward_start(cm, lens[0])[cm.platform_q_slice][:3], p[0], atol=1e-12)


def test_wrong_branch_raises(cm: ClosedLoopModel, prototype: Geometry) -> None:
    p = prototype.home_position + np.array([0.01, 0.0, 0.03])
    lens = cf.inverse_kinematics(prototype, p)[0]
    q_down = forward_start(cm, lens, "down")
    with pytest.raises(WrongBranch, match="other assembly mode"):
        solve_forward(cm, lens, q0=q_down, mode="up")
    assert solve_forward(cm, lens, q0=q_down).position[2] < 0  # mode inferred from the warm start
    # θ3 shifted by 180° on one leg: the chain closes, but on another joint branch
    q = closed_form_start(cm, p)
    j = cm.leg_joints(q)
    j[0, 2] += np.pi
    j[0, 4] = np.pi - j[0, 4]
    j[0, 1] = np.pi - j[0, 1]
    q_other = cm.q_from(p, None, j)
    sol_any = solve_pose(cm, p, q0=q_other, branch="any")  # closes the loops, on another joint branch
    assert sol_any.residual < 1e-10
    d = sol_any.joints - cf.leg_joint_values(prototype, p)[0]
    d[:, [0, 1, 2, 4, 5]] = (d[:, [0, 1, 2, 4, 5]] + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(d).max() > 0.1
    with pytest.raises(WrongBranch, match="principal"):
        solve_pose(cm, p, q0=q_other)


def test_evaluated_state_and_cached_model(prototype: Geometry) -> None:
    """evaluate(q) returns copies: a later evaluation at another q does not change an earlier state."""
    cm1 = cached_model(prototype)
    assert cached_model(prototype) is cm1
    assert cached_model(prototype.with_arrangement("radial")) is not cm1
    q1 = closed_form_start(cm1, prototype.home_position + np.array([0.01, 0.0, 0.02]))
    s1 = cm1.evaluate(q1)
    j1 = s1.joint_jacobians.copy()
    t1 = s1.placements[int(cm1.platform_joint_id)].translation.copy()
    cm1.evaluate(closed_form_start(cm1, prototype.home_position))
    np.testing.assert_array_equal(s1.joint_jacobians, j1)
    np.testing.assert_array_equal(s1.placements[int(cm1.platform_joint_id)].translation, t1)
    np.testing.assert_allclose(t1, prototype.home_position + np.array([0.01, 0.0, 0.02]), atol=1e-15)
    assert s1.residual_norm < 1e-12
    np.testing.assert_allclose(s1.closure_jacobian, cm1.closure_jacobian(q1), atol=0)


# ---------------------------------------------------------------- fast single-pose path (issue 11 item 5)
def _flip(joints: np.ndarray, th2h: np.ndarray, leg: int, base: bool, platform: bool) -> np.ndarray:
    """Another exact joint solution of one leg: the base U-joint's and/or the platform side's mirror branch.

    Base: Ry(θ1 + π) Rz(π - ψ) x̂ = Ry(θ1) Rz(ψ) x̂ (same leg direction), ψ = θ2 + θ2_home. Platform:
    Rx(θ3 + π) Rz(π - β) Ry(θ6 + π) = Rx(θ3) Rz(β) Ry(θ6), β = θ5 - θ2_home (both by hand, Ry(π)/Rx(π)
    conjugation); the base flip also turns the leg frame by Ry(π) about its axis's normal, which the
    platform side then absorbs, so Newton is started from the flipped values and left to close the loop.
    """
    j = joints.copy()
    if base:
        psi = j[leg, 1] + th2h[leg]
        j[leg, 0] += np.pi
        j[leg, 1] = np.pi - psi - th2h[leg]
    if platform:
        beta = j[leg, 4] - th2h[leg]
        j[leg, 2] += np.pi
        j[leg, 4] = np.pi - beta + th2h[leg]
        j[leg, 5] += np.pi
    return j


@given(seed=st.integers(0, 2**31 - 1), leg=st.integers(0, 2), base=st.booleans(), platform=st.booleans(),
       turns=st.integers(-1, 1))
def test_principal_test_agrees_with_the_closed_form(cm: ClosedLoopModel, prototype: Geometry, seed: int, leg: int,
                                                    base: bool, platform: bool, turns: int) -> None:
    """The scalar branch test (|ψ| < 90°, |θ5 - θ2_home| < 90°, length > 0) accepts exactly the closed loops
    whose joints are the closed form's, modulo 2π (the oracle: comparison with leg_joint_values)."""
    from upu_mb.kinematics.solver import principal_violation

    rng = np.random.default_rng(seed)
    p, r = random_workspace_poses(prototype, 1, rng, max_deg=5.0)
    ref = cf.leg_joint_values(prototype, p[0], r[0])[0]
    start = _flip(ref, prototype.theta2_home, leg, base, platform)
    start[:, [0, 2, 5]] += 2 * np.pi * turns  # also a whole turn away: the same configuration
    sol = solve_pose(cm, p[0], r[0], q0=cm.q_from(p[0], r[0], start), branch="any", check_limits=False)
    assert sol.residual < 1e-12
    d = sol.joints - ref
    d[:, [0, 1, 2, 4, 5]] = (d[:, [0, 1, 2, 4, 5]] + np.pi) % (2 * np.pi) - np.pi
    same = bool(np.abs(d).max() < 1e-8)
    viol = principal_violation(prototype.theta2_home, sol.joints, sol.lengths)
    assert same == (viol < 0.0), (base, platform, viol, np.abs(d).max())
    if base or platform:
        assert not same  # a flipped start closes on the flipped branch (Newton from an exact solution)
        with pytest.raises(WrongBranch, match="principal"):
            solve_pose(cm, p[0], r[0], q0=cm.q_from(p[0], r[0], start), check_limits=False)
    else:  # principal, a whole turn away: returned wrapped into (-180°, 180°], equal to the closed form
        np.testing.assert_allclose(solve_pose(cm, p[0], r[0], q0=cm.q_from(p[0], r[0], start),
                                              check_limits=False).joints, ref, rtol=0, atol=1e-10)


def test_principal_violation_edges(prototype: Geometry) -> None:
    from upu_mb.kinematics.solver import principal_violation

    h = prototype.theta2_home
    j = np.zeros((3, 6))
    ln = np.full(3, 5.0)  # long legs: the angle terms are the largest
    assert principal_violation(h, j, ln) == pytest.approx(-np.pi / 2 + np.abs(h).max(), abs=1e-15)
    j[1, 1] = np.pi / 2 - h[1]  # ψ = 90° exactly: the boundary is outside (singular)
    assert principal_violation(h, j, ln) == pytest.approx(0.0, abs=1e-15)
    j[1, 1] = 0.0
    assert principal_violation(h, j, np.array([5.0, -0.1, 5.0])) == pytest.approx(0.1, abs=1e-15)
    j[2, 4] = np.nan
    assert principal_violation(h, j, ln) == np.inf


def test_single_pose_newton_from_1mm(cm: ClosedLoopModel, prototype: Geometry) -> None:
    """Warm start 1 mm away: quadratic convergence to 1e-12 in at most 3 steps (the factorisation of step 2 is
    reused for step 3), the closed form's joints to 1e-10; the caller's q0 is not modified."""
    rng = np.random.default_rng(11)
    p, r = random_workspace_poses(prototype, 20, rng, max_deg=3.0)
    for k in range(20):
        d = rng.normal(size=3)
        q0 = closed_form_start(cm, p[k] + 1e-3 * d / np.linalg.norm(d))
        q0_copy = q0.copy()
        sol = solve_pose(cm, p[k], r[k], q0=q0, check_limits=False)
        np.testing.assert_array_equal(q0, q0_copy)
        assert sol.residual < 1e-12 and 2 <= sol.iterations <= 3
        np.testing.assert_allclose(sol.joints, cf.leg_joint_values(prototype, p[k], r[k])[0], rtol=0, atol=1e-10)


def test_limits_checked_on_the_solution_with_a_warm_start(cm: ClosedLoopModel, prototype: Geometry) -> None:
    """With q0 given the ranges are checked on the converged joints (no closed form up front): same error."""
    from upu_mb.errors import JointLimitExceeded
    from upu_mb.rotations import rpy_to_matrix

    pos = np.array([0.0, 0.0, 0.1])
    rot = rpy_to_matrix(np.radians([0.0, 0.0, 20.0]))  # twist about Z: θ3 beyond the ±10° connector range
    ref = cf.leg_joint_values(prototype, pos, rot)[0]
    assert np.abs(ref[:, 2]).max() > prototype.torsion_range
    q0 = cm.q_from(pos, rot, ref + 1e-3)
    with pytest.raises(JointLimitExceeded, match="theta3"):
        solve_pose(cm, pos, rot, q0=q0)
    with pytest.raises(JointLimitExceeded, match="theta3"):
        solve_pose(cm, pos, rot)
    assert solve_pose(cm, pos, rot, q0=q0, check_limits=False).residual < 1e-12
