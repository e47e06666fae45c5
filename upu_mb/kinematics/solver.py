"""Constrained solver on the closed-loop Pinocchio model (the general path).

* :func:`solve_pose` — platform pose (any of 6 DOF) -> all 18 leg joint values, by Newton's method
  on the stacked closure residual ``log6(c1Mc2)`` with the platform fixed, warm-started by default
  from the exact closed form (:func:`closed_form_start`), so a reachable pose needs no Newton step.
  ``torsion="free"`` lets θ3 take whatever a rotated pose demands (backlash studies, Tables III–V); ``torsion="locked"``
  keeps θ3 = 0 (the nominal 3-UPU: such a pose is reachable only if it is a pure translation, and
  a rotated pose raises :class:`~upu_mb.errors.ClosureNotConverged` with its residual).
* :func:`solve_forward` — actuated leg lengths (θ3 locked at 0, or given) -> platform pose on an
  explicit assembly mode: ``"up"`` (z > 0, the working mode; default) or ``"down"`` (its mirror image
  z < 0). Without a warm start it starts from the unique closed-form translation of that mode
  (:func:`forward_start`: three-sphere intersection, exact when θ3 = 0); with ``q0`` it stays on
  q0's branch (a sweep).

**Branches are explicit.** The closed form (:func:`upu_mb.kinematics.closed_form.leg_joint_values`)
defines the principal joint branch (|θ2 + θ2_home| < 90°, |θ5 - θ2_home| < 90°, θ3 and θ6 in
(-180°, 180°]). With ``branch="principal"`` (default) a converged solution whose joints are not the
closed form's joints of its own pose (e.g. θ3 shifted by 180°) raises
:class:`~upu_mb.errors.WrongBranch`, as does a forward solution on the other assembly mode
(z of the wrong sign); ``branch="any"`` returns whatever Newton converged to.
* :func:`solve_pose_sweep` — a sequence of poses, warm-started with a first-order predictor.

Nothing returns a half-solved configuration: non-convergence raises with the residual norm and
iteration count; a singular closure Jacobian raises :class:`~upu_mb.errors.SingularPose`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import eigenpy
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from upu_mb.errors import ClosureNotConverged, InputError, PoseUnreachable, SingularPose, WrongBranch
from upu_mb.geometry import STROKE_TOL, Geometry
from upu_mb.kinematics import closed_form as cf
from upu_mb.kinematics.model import ClosedLoopModel
from upu_mb.rotations import validate_position, validate_rotation
from upu_mb.units import to_mm

F64 = NDArray[np.float64]
Torsion = Literal["free", "locked"]
Mode = Literal["up", "down"]
Branch = Literal["principal", "any"]

DEFAULT_TOL = 1e-12  # [m] / [rad], infinity norm of the closure residual
DEFAULT_MAX_ITER = 30
MAX_STEP = 0.5  # [rad] or [m]: Newton steps are scaled down to this infinity norm


@dataclass(frozen=True)
class JointSolution:
    """Result of :func:`solve_pose`.

    Attributes:
        position: requested platform-centre position in the base frame [m], (3,).
        rotation: requested platform rotation in the base frame, (3, 3).
        torsion: "free" or "locked".
        q: configuration (nq,) with the loops closed.
        joints: (3, 6) per leg (θ1, θ2, θ3, d, θ5, θ6) [rad; d in m, displacement from home].
        lengths: (3,) leg lengths |B_i A_i| [m].
        residual: infinity norm of the closure residual at ``q`` [m | rad].
        iterations: Newton iterations performed.
    """

    position: F64
    rotation: F64
    torsion: Torsion
    q: F64
    joints: F64
    lengths: F64
    residual: float
    iterations: int


@dataclass(frozen=True)
class ForwardSolution:
    """Result of :func:`solve_forward`.

    Attributes:
        lengths: requested leg lengths [m], (3,).
        theta3: torsion angles held fixed [rad], (3,).
        position: platform-centre position in the base frame [m], (3,).
        rotation: platform rotation in the base frame, (3, 3).
        q: configuration (nq,) with the loops closed.
        residual: infinity norm of the closure residual [m | rad].
        iterations: Newton iterations performed.
        mode: the assembly mode requested ("up": z > 0, "down": z < 0).
    """

    lengths: F64
    theta3: F64
    position: F64
    rotation: F64
    q: F64
    residual: float
    iterations: int
    mode: Mode = "up"


def _check_rotation(rotation: ArrayLike | None) -> F64:
    return validate_rotation(rotation)  # the one validator (upu_mb.rotations)


def _check_position(position: ArrayLike) -> F64:
    return validate_position(position)  # finite, (3,), above the base plane (the working assembly mode)


def _stroke(cm: ClosedLoopModel) -> tuple[float, float]:
    """The stroke (shortest, longest leg) [m] from the model's prismatic joint limits (cached per model)."""
    cached = cm.scratch.get("stroke")
    if cached is None:
        j = int(cm.leg_joint_ids[0, 3])
        lo = float(cm.model.lowerPositionLimit[cm.model.idx_qs[j]])
        hi = float(cm.model.upperPositionLimit[cm.model.idx_qs[j]])
        cached = cm.scratch["stroke"] = (cm.home_length + lo, cm.home_length + hi)
    return cached  # type: ignore[return-value]


def _check_lengths(cm: ClosedLoopModel, lengths: F64, detail: str = "") -> None:
    lo, hi = _stroke(cm)
    tol = STROKE_TOL
    for k, length in enumerate(lengths):
        if not (lo - tol <= length <= hi + tol):
            raise PoseUnreachable(k + 1, float(length), (lo, hi), detail)


def _wrap(a: F64) -> F64:
    return np.asarray((a + np.pi) % (2 * np.pi) - np.pi)


def _wrap1(a: float) -> float:
    """An angle [rad] wrapped into [-π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def principal_violation(theta2_home: ArrayLike, joints: ArrayLike, lengths: ArrayLike) -> float:
    """Signed distance of closed-loop joint values from the closed form's principal branch [rad | m].

    The branch is the one :func:`upu_mb.kinematics.closed_form.leg_joint_values` defines: per leg
    ``|θ2 + θ2_home| < 90°`` (the leg elevation ψ = θ2 + θ2_home, from asin), ``|θ5 - θ2_home| < 90°``
    (from asin) and a positive leg length. For a configuration whose loops are closed these conditions
    make θ1, θ3 and θ6 unique modulo 2π (cos ψ > 0 and cos(θ5 - θ2_home) > 0 fix the atan2 quadrants),
    so a closed configuration meeting them has exactly the closed form's joints, up to 2π on the angles.

    Args:
        theta2_home: (3,) the geometry's θ2_home [rad].
        joints: (3, 6) joint values (θ1, θ2, θ3, d, θ5, θ6) [rad; d in m].
        lengths: (3,) leg lengths [m] (home length + d).

    Returns:
        the largest of ``|ψ| - 90°``, ``|θ5 - θ2_home| - 90°`` [rad] and ``-length`` [m] over the legs:
        negative on the principal branch, >= 0 off it (inf for non-finite values).
    """
    j = joints if isinstance(joints, list) else np.asarray(joints, dtype=float).tolist()
    h = np.asarray(theta2_home, dtype=float).tolist()
    ls = lengths if isinstance(lengths, list) else np.asarray(lengths, dtype=float).tolist()
    worst = -math.inf
    for k in range(3):
        a = abs(_wrap1(j[k][1] + h[k])) - 0.5 * math.pi
        b = abs(_wrap1(j[k][4] - h[k])) - 0.5 * math.pi
        c = -ls[k]
        if not math.isfinite(a + b + c):  # (max() would silently skip a NaN)
            return math.inf
        worst = max(worst, a, b, c)
    return worst


def _check_branch(cm: ClosedLoopModel, q: F64, branch: str, what: str) -> None:
    if branch not in ("principal", "any"):
        raise InputError(f"branch must be 'principal' or 'any', got {branch!r}")
    if branch == "any" or cm.geometry is None:
        return
    joints = q[cm.leg_q_index].tolist()  # scalar test: one pose
    dev = principal_violation(cm.geometry.theta2_home, joints, [cm.home_length + row[3] for row in joints])
    if dev >= 0.0:
        raise WrongBranch("principal", dev, f"{what}: the joints are not the closed form's principal branch "
                      "(|θ2 + θ2_home| or |θ5 - θ2_home| beyond 90°, e.g. θ3 shifted by 180°); pass "
                      "branch='any' to accept it")


def _wrap_angles(cm: ClosedLoopModel, q: F64) -> None:
    """Wrap the leg angles of ``q`` into (-π, π] in place (the closed form's convention; same configuration)."""
    idx = cm.leg_q_index[:, [0, 1, 2, 4, 5]]
    vals = q[idx]
    flat = vals.ravel().tolist()
    if not (max(flat) <= math.pi and min(flat) > -math.pi):  # rare: a warm start 2π away
        q[idx] = -_wrap(-vals)


def closed_form_start(cm: ClosedLoopModel, position: ArrayLike, rotation: ArrayLike | None = None,
                      torsion: Torsion = "free") -> F64:
    """Configuration (nq,) from the exact closed-form joint values of a pose (principal branch).

    The warm start :func:`solve_pose` uses by default (``joints``/CLI: no Newton step is needed for a
    reachable pose, the solve only certifies the closure). With ``torsion="locked"`` θ3 is set to 0.

    Raises:
        ModelMismatch: the model carries no geometry.
    """
    if cm.geometry is None:
        from upu_mb.errors import ModelMismatch

        raise ModelMismatch("the closed-form warm start needs the geometry the model was generated from")
    p = _check_position(position)
    r = _check_rotation(rotation)
    return _start_from(cm, p, r, cf.leg_joint_values(cm.geometry, p, r)[0], torsion)


def _start_from(cm: ClosedLoopModel, p: F64, r: F64, joints: F64, torsion: Torsion) -> F64:
    """Configuration of a validated pose from its closed-form joints (3, 6) (θ3 zeroed when locked)."""
    if torsion == "locked":
        joints = joints.copy()
        joints[:, 2] = 0.0
    return cm.q_from(p, r, joints)


def forward_start(cm: ClosedLoopModel, lengths: ArrayLike, mode: Mode = "up") -> F64:
    """Configuration (nq,) of the pure translation with these leg lengths on assembly mode ``mode``.

    Three-sphere intersection (:func:`upu_mb.kinematics.closed_form.forward_kinematics`): the unique
    solution with z > 0 ("up") or z < 0 ("down"); exact for the nominal 3-UPU (θ3 = 0).

    Raises:
        InputError: bad mode or lengths; PoseUnreachable: spheres that do not meet.
    """
    g = cm.geometry
    if g is None:
        from upu_mb.errors import ModelMismatch

        raise ModelMismatch("the closed-form warm start needs the geometry the model was generated from")
    lens = np.asarray(lengths, dtype=float)
    pos, valid = cf.forward_kinematics(g, lens, mode)
    if not valid[0]:
        raise PoseUnreachable(1, float(lens[0]), (g.stroke_min, g.stroke_max),
                              "the three leg spheres do not meet (no assembly for these lengths)")
    p = pos[0]
    return cm.q_from(p, None, cf.leg_joint_values(g, p)[0])


#: a factorisation computed where the residual was below this [m | rad] is reused for the next step:
#: its Jacobian is then within O(1e-5) of the current one, so the step still contracts the error by ~1e-5
#: (Newton's quadratic rate is kept to working precision while a factorisation is saved)
REUSE_BELOW = 1e-5


class _Workspace:
    """Preallocated buffers of Newton's method on one model for one set of unknowns (velocity indices)."""

    def __init__(self, cm: ClosedLoopModel, v_idx: NDArray[np.int64]) -> None:
        model = cm.model
        self.model, self.data = model, cm.data
        self.pairs = tuple(zip(cm.constraints, cm.constraint_datas, strict=True))
        n_r = 6 * len(self.pairs)
        self.v_idx = np.asarray(v_idx, dtype=np.int64).copy()
        self.r = np.empty(n_r)
        self.full = np.empty((n_r, model.nv))
        self.jac = np.empty((n_r, len(self.v_idx)))
        self.square = len(self.v_idx) == n_r
        self.lu = eigenpy.PartialPivLU(n_r) if self.square else None
        # unknowns that are all one-DOF joints (nq = nv = 1) update q in place: q[i] -= step (no integrate)
        q_of_v = np.full(model.nv, -1, dtype=np.int64)
        for jid in range(1, model.njoints):
            if model.nqs[jid] == 1 and model.nvs[jid] == 1:
                q_of_v[model.idx_vs[jid]] = model.idx_qs[jid]
        q_idx = q_of_v[self.v_idx]
        self.q_idx: NDArray[np.int64] | slice | None = q_idx if bool(np.all(q_idx >= 0)) else None
        self.v_cols: NDArray[np.int64] | slice = self.v_idx
        if self.q_idx is not None and _is_range(q_idx):  # contiguous: slices instead of fancy indexing
            self.q_idx = slice(int(q_idx[0]), int(q_idx[-1]) + 1)
        if _is_range(self.v_idx):
            self.v_cols = slice(int(self.v_idx[0]), int(self.v_idx[-1]) + 1)
        self.dv = np.zeros(model.nv)

    def residual(self, q: F64, jacobian: bool) -> float:
        """Kinematics at q (with joint Jacobians if asked), the residual into ``self.r``; its infinity norm."""
        model, data, r = self.model, self.data, self.r
        if jacobian:
            pin.computeJointJacobians(model, data, q)
        else:
            pin.forwardKinematics(model, data, q)
        k = 0
        for c, d in self.pairs:
            c.calc(model, data, d)
            r[k : k + 6] = d.constraint_position_error
            k += 6
        rl = r.tolist()  # a Python max over 18 floats: a numpy reduction costs more than the whole list
        res = max(max(rl), -min(rl))
        return res if math.isfinite(res) else math.inf

    def factorise(self) -> None:
        """:meth:`jacobian`, then its LU factorisation (square systems)."""
        self.jacobian()
        if self.lu is not None:
            self.lu.compute(self.jac)

    def jacobian(self) -> F64:
        """Closure Jacobian w.r.t. the unknowns into ``self.jac`` (rows: closure k in the local frame of its
        leg-side frame c1), at the configuration of the last :meth:`residual` with ``jacobian=True``."""
        model, data, full = self.model, self.data, self.full
        k = 0
        for c, d in self.pairs:
            full[k : k + 6] = c.jacobian(model, data, d)
            k += 6
        if isinstance(self.v_cols, slice):
            self.jac[:] = full[:, self.v_cols]
        else:
            np.take(full, self.v_cols, axis=1, out=self.jac)
        return self.jac

    def step(self) -> F64:
        """Newton / Gauss-Newton step solving ``J s = r`` with the current factorisation."""
        if self.lu is not None:
            return np.asarray(self.lu.solve(self.r))
        return np.asarray(np.linalg.lstsq(self.jac, self.r, rcond=None)[0])


def _is_range(idx: NDArray[np.int64]) -> bool:
    """True if ``idx`` is a non-empty run of consecutive increasing integers."""
    return len(idx) > 0 and bool(np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))))


def _workspace(cm: ClosedLoopModel, v_idx: NDArray[np.int64]) -> _Workspace:
    key = ("newton", v_idx.tobytes())
    ws = cm.scratch.get(key)
    if not isinstance(ws, _Workspace) or ws.data is not cm.data:  # (a model whose data was replaced)
        ws = _Workspace(cm, v_idx)
        cm.scratch[key] = ws
    return ws


def _newton(
    cm: ClosedLoopModel, q: F64, v_idx: NDArray[np.int64], tol: float, max_iter: int, detail: str
) -> tuple[F64, float, int]:
    """Newton (square system) / Gauss-Newton on the closure residual over velocity indices ``v_idx``.

    One kinematics pass per iteration (residual and, when needed, the joint Jacobians in the same pass),
    at most one factorisation per iteration (none when the last one was made close enough to the
    solution, :data:`REUSE_BELOW`), buffers preallocated per model. ``q`` is updated in place.
    """
    ws = _workspace(cm, v_idx)
    factor_res = math.inf  # residual where the current factorisation was computed (inf: none yet)
    res = math.inf
    for it in range(max_iter + 1):
        need_jac = factor_res >= REUSE_BELOW
        res = ws.residual(q, jacobian=need_jac)
        if res < tol:
            return q, res, it
        if it == max_iter:
            break
        if not need_jac and res > 1e-3 * factor_res:  # the reused factorisation stopped contracting fast
            pin.computeJointJacobians(cm.model, cm.data, q)  # same q: the residual just computed stands
            need_jac = True
        if need_jac:
            ws.factorise()
            factor_res = res
        step = ws.step()
        s = step.tolist()
        if not math.isfinite(sum(s)):
            sv = np.linalg.svd(ws.jac, compute_uv=False)
            raise SingularPose("closure", float(sv[-1] / sv[0]) if sv[0] > 0 else 0.0, 1e-15,
                               f"closure Jacobian singular ({detail})")
        big = max(map(abs, s))
        if big > MAX_STEP:
            step *= MAX_STEP / big
        if ws.q_idx is not None:
            q[ws.q_idx] -= step
        else:
            ws.dv[ws.v_idx] = -step
            q[:] = pin.integrate(cm.model, q, ws.dv)
    raise ClosureNotConverged(res, max_iter, detail)


def solve_pose(
    cm: ClosedLoopModel,
    position: ArrayLike,
    rotation: ArrayLike | None = None,
    torsion: Torsion = "free",
    q0: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    branch: Branch = "principal",
    check_limits: bool = True,
) -> JointSolution:
    """All leg joint values for a platform pose, on the Pinocchio model.

    Args:
        cm: the closed-loop model.
        position: platform-centre position in the base frame [m], (3,).
        rotation: platform rotation in the base frame (3, 3); identity if None.
        torsion: "free" (θ3 unknown) or "locked" (θ3 = 0).
        q0: warm start configuration (its leg joints are used); if None, the exact closed form
            (:func:`closed_form_start`) when the model has its geometry, else home.
        tol: convergence threshold on the infinity norm of the closure residual.
        max_iter: Newton iteration limit.
        branch: "principal" (raise :class:`WrongBranch` if the joints are not the closed form's
            branch) or "any".
        check_limits: reject (default) a pose whose closed-form joint values exceed the geometry's
            U-joint or torsion range; False to solve it anyway (needs ``cm.geometry``).

    Raises:
        PoseUnreachable: a leg length outside the stroke (leg, length and stroke named).
        JointLimitExceeded: a passive joint beyond the geometry's range (leg, joint, value, range).
        ClosureNotConverged: no closure within ``max_iter`` (e.g. a rotated pose with θ3 locked).
        SingularPose: singular closure Jacobian.
        WrongBranch: converged on another joint branch (``branch="principal"``).
    """
    if torsion not in ("free", "locked"):
        raise InputError(f"torsion must be 'free' or 'locked', got {torsion!r}")
    if branch not in ("principal", "any"):
        raise InputError(f"branch must be 'principal' or 'any', got {branch!r}")
    p = _check_position(position)
    r = _check_rotation(rotation)
    g = cm.geometry
    start = None  # closed-form joints (3, 6) when computed
    if g is not None:
        _check_lengths(cm, _leg_lengths(g, p, r))
        if check_limits and (branch == "any" or q0 is None):  # branch "any": limits of the closed form's joints
            start = cf.leg_joint_values(g, p, r)[0]
            cf.check_joint_limits(g, start)
    if q0 is None:
        if g is None:
            q = cm.q_home()
        else:
            q = _start_from(cm, p, r, cf.leg_joint_values(g, p, r)[0] if start is None else start, torsion)
    else:
        q = np.array(q0, dtype=float)
    if q.shape != (cm.model.nq,):
        raise InputError(f"q0 must have shape ({cm.model.nq},), got {q.shape}")
    principal = branch == "principal" and g is not None
    try:
        sol = _solve_pose_checked(cm, p, r, torsion, q, tol, max_iter, wrap=principal)
        _check_branch(cm, sol.q, branch, "pose solve")
    except (ClosureNotConverged, SingularPose, WrongBranch):
        if g is not None and check_limits and start is None:  # a pose beyond the ranges is reported as such
            cf.check_joint_limits(g, cf.leg_joint_values(g, p, r))
        raise
    if principal and g is not None and check_limits and start is None and not cf.joints_within_limits(g, sol.joints):
        cf.check_joint_limits(g, sol.joints)  # (the converged joints are the closed form's: principal branch)
    return sol


def _leg_lengths(g: Geometry, p: F64, r: F64) -> F64:
    """|p + R a_k - b_k| of the three legs [m] (scalar arithmetic: one pose, no numpy reductions)."""
    x, y, z = p.tolist()
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r.tolist()
    out = []
    for (ax, ay, az), (bx, by, bz) in zip(g.platform_points.tolist(), g.base_points.tolist(), strict=True):
        vx = x + r00 * ax + r01 * ay + r02 * az - bx
        vy = y + r10 * ax + r11 * ay + r12 * az - by
        vz = z + r20 * ax + r21 * ay + r22 * az - bz
        out.append(math.sqrt(vx * vx + vy * vy + vz * vz))
    return np.array(out)


def _solve_pose_checked(
    cm: ClosedLoopModel, p: F64, r: F64, torsion: Torsion, q: F64, tol: float, max_iter: int, wrap: bool = False
) -> JointSolution:
    """:func:`solve_pose` after input validation (``q`` is modified in place); ``wrap``: leg angles into
    (-π, π] (the closed form's convention; not in a sweep, whose predictor needs continuous angles)."""
    q[cm.platform_q_slice] = pin.SE3ToXYZQUAT(pin.SE3(r, p))
    if torsion == "locked":
        q[cm.leg_q_index[:, 2]] = 0.0
        v_idx = cm.leg_v_index_no_torsion
        detail = "θ3 locked: the nominal 3-UPU only translates; use torsion='free' for rotated poses"
    else:
        v_idx = cm.leg_v_index_flat
        detail = "pose solve"
    q, res, it = _newton(cm, q, v_idx, tol, max_iter, detail)
    if wrap:
        _wrap_angles(cm, q)
    joints = q[cm.leg_q_index]
    return JointSolution(p, r, torsion, q, joints, cm.home_length + joints[:, 3], res, it)


def solve_forward(
    cm: ClosedLoopModel,
    lengths: ArrayLike,
    theta3: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    mode: Mode | None = None,
    branch: Branch = "principal",
) -> ForwardSolution:
    """Platform pose from actuated leg lengths, on the Pinocchio model, on an explicit assembly mode.

    Args:
        cm: the closed-loop model.
        lengths: leg lengths |B_i A_i| [m], (3,).
        theta3: torsion angles held fixed [rad], (3,); zero (locked) if None.
        q0: warm start; the solution stays on its branch. If None: :func:`forward_start` of ``mode``
            (the exact answer when θ3 = 0; with θ3 given, Newton from that translation: with free
            torsion the 3-UPU has several assemblies of one mode and z sign, and the one returned is
            the one Newton reaches from the translation), or home for a model without geometry.
        tol, max_iter: as in :func:`solve_pose`.
        mode: assembly mode "up" (platform above the base, z > 0) or "down" (z < 0). None: "up"
            without a warm start, the sign of q0's platform z with one.
        branch: "principal" (raise :class:`WrongBranch` if the result is on another assembly mode or
            its joints are not the closed form's branch) or "any".

    Raises:
        PoseUnreachable: a length outside the stroke.
        ClosureNotConverged: no assembly found from the warm start (e.g. lengths that cannot close).
        SingularPose: singular closure Jacobian.
        WrongBranch: converged on another assembly mode or joint branch (``branch="principal"``).
    """
    lens = np.asarray(lengths, dtype=float)
    if lens.shape != (3,) or not np.all(np.isfinite(lens)):
        raise InputError(f"lengths must be 3 finite numbers [m], got {lengths!r}")
    _check_lengths(cm, lens)
    th3 = np.zeros(3) if theta3 is None else np.asarray(theta3, dtype=float)
    if th3.shape != (3,) or not np.all(np.isfinite(th3)):
        raise InputError(f"theta3 must be 3 finite angles [rad], got {theta3!r}")
    if mode is not None and mode not in ("up", "down"):
        raise InputError(f"assembly mode must be 'up' or 'down', got {mode!r}")
    if branch not in ("principal", "any"):
        raise InputError(f"branch must be 'principal' or 'any', got {branch!r}")
    if q0 is None:
        mode = mode or "up"
        q = cm.q_home() if cm.geometry is None else forward_start(cm, lens, mode)
    else:
        q = np.array(q0, dtype=float)
        if q.shape != (cm.model.nq,):
            raise InputError(f"q0 must have shape ({cm.model.nq},), got {q.shape}")
        if mode is None:
            mode = "up" if q[cm.platform_q_slice][2] >= 0 else "down"
    q[cm.leg_q_index[:, 3]] = lens - cm.home_length
    leg_free = np.delete(cm.leg_v_index, [2, 3], axis=1).ravel()
    plat = np.arange(cm.platform_v_slice.start, cm.platform_v_slice.stop)
    v_idx = np.concatenate([plat, leg_free])
    q[cm.leg_q_index[:, 2]] = th3
    q, res, it = _newton(cm, q, v_idx, tol, max_iter, "forward kinematics")
    m = cm.platform_pose(q)
    if branch == "principal":
        z = float(m.translation[2])
        if (z <= 0.0) if mode == "up" else (z >= 0.0):
            raise WrongBranch(mode, abs(z), f"forward kinematics converged to the other assembly mode (z = "
                              f"{to_mm(z):.6g} mm); pass a warm start on the wanted branch or branch='any'")
        if mode == "up":  # the closed form's principal joint branch is that of the working mode
            _check_branch(cm, q, branch, "forward kinematics")
    return ForwardSolution(lens, th3, m.translation.copy(), m.rotation.copy(), q, res, it, mode)


def solve_pose_sweep(
    cm: ClosedLoopModel,
    positions: ArrayLike,
    rotations: ArrayLike | None = None,
    torsion: Torsion = "free",
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    check_limits: bool = True,
) -> list[JointSolution]:
    """Solve a sequence of poses, each warm-started by extrapolating the previous solutions
    (quadratic predictor from the last three), so a finely sampled sweep needs about one Newton step.

    The whole sweep is checked up front (strokes; joint ranges unless ``check_limits=False``), as
    :func:`solve_pose`, with the sample index in the error."""
    if torsion not in ("free", "locked"):
        raise InputError(f"torsion must be 'free' or 'locked', got {torsion!r}")
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or not np.all(np.isfinite(pos)):
        raise InputError(f"positions must be a finite array of shape (N, 3) [m], got shape {pos.shape}")
    if rotations is None:
        rots = np.broadcast_to(np.eye(3), (len(pos), 3, 3))
    else:
        rots = np.asarray(rotations, dtype=float)
        if rots.shape != (len(pos), 3, 3):
            raise InputError(f"rotations must have shape ({len(pos)}, 3, 3), got {rots.shape}")
        for n in range(len(pos)):
            _check_rotation(rots[n])
    if cm.geometry is not None:  # validate the whole sweep up front, vectorised
        g = cm.geometry
        lengths = np.linalg.norm(
            pos[:, None, :] + np.einsum("nij,kj->nki", rots, g.platform_points) - g.base_points, axis=-1)
        for n in np.flatnonzero(np.any((lengths < g.stroke_min - STROKE_TOL)
                                       | (lengths > g.stroke_max + STROKE_TOL), axis=1))[:1]:
            _check_lengths(cm, lengths[n], f"sweep sample {n}")
        if check_limits:
            cf.check_joint_limits(g, cf.leg_joint_values(g, pos, rots), "sweep")
    out: list[JointSolution] = []
    legs = cm.leg_q_index
    history: list[F64] = []  # leg joints of the last three solutions, newest last
    q0 = cm.q_home()
    for n in range(len(pos)):
        if len(history) == 3:  # quadratic extrapolation: error O(h³), one Newton step suffices
            q0[legs] = 3.0 * history[2] - 3.0 * history[1] + history[0]
        elif len(history) == 2:
            q0[legs] = 2.0 * history[1] - history[0]
        elif history:
            q0[legs] = history[0]
        sol = _solve_pose_checked(cm, pos[n], rots[n], torsion, q0.copy(), tol, max_iter)
        out.append(sol)
        history = [*history[-2:], sol.joints]
    return out


def solve_forward_sweep(
    cm: ClosedLoopModel,
    lengths: ArrayLike,
    theta3: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    mode: Mode | None = None,
) -> list[ForwardSolution]:
    """Forward kinematics along a sweep of leg lengths (N, 3) [m], each solve warm-started from the last.

    Args:
        lengths: (N, 3) leg lengths [m].
        theta3: (N, 3) torsion angles held fixed [rad], or None (locked at 0).
        q0: warm start of the first sample (:func:`forward_start` of ``mode`` if None); the sweep stays
            on its assembly branch.
        mode: as in :func:`solve_forward` (checked at every sample).

    Raises:
        InputError: bad shapes; PoseUnreachable (with the sample index) before any solve;
        ClosureNotConverged / SingularPose as :func:`solve_forward`.
    """
    lens = np.asarray(lengths, dtype=float)
    if lens.ndim != 2 or lens.shape[1] != 3 or not np.all(np.isfinite(lens)):
        raise InputError(f"lengths must be a finite array of shape (N, 3) [m], got shape {lens.shape}")
    th3 = None if theta3 is None else np.asarray(theta3, dtype=float)
    if th3 is not None and th3.shape != lens.shape:
        raise InputError(f"theta3 must have shape {lens.shape}, got {th3.shape}")
    for n in range(len(lens)):
        _check_lengths(cm, lens[n], f"sweep sample {n}")
    out: list[ForwardSolution] = []
    q = None if q0 is None else np.asarray(q0, dtype=float)
    for n in range(len(lens)):
        sol = solve_forward(cm, lens[n], None if th3 is None else th3[n], q, tol, max_iter, mode=mode)
        out.append(sol)
        q = sol.q
    return out
