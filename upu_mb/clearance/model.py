"""Linearised clearance / backlash error model of the closed-loop 3-UPU at a pose.

Definitions (exact; docs/clearance.md repeats them):

* **Platform error** ``δx = [δp; δθ]`` (6,), Pinocchio's twist order [v; ω]: ``δp`` the displacement of
  the platform centre [m] and ``δθ`` the small rotation vector of the platform [rad], both expressed in
  the base frame O(XYZ) ("base-aligned at the platform centre"). Component order ``(x, y, z, rx, ry, rz)``
  (:data:`COMPONENTS`; slices :data:`TRANS`, :data:`ROT`).
* **Clearance source** j: a joint (leg i, one of θ1, θ2, θ3, d, θ5, θ6) and a kind of play. Its
  state ``s_j`` (m_j = 1, 2 or 3 numbers) lies in a set ``S_j`` of a shape and size: interval
  ``|s| ≤ c``, box ``|s_k| ≤ c``, disk/ball ``‖s‖ ≤ r``. The state is a small twist inserted in the
  leg's serial chain at joint j's frame (the Pinocchio joint frame *after* the joint motion):
  ``ξ_j = B_j s_j`` with ``B_j`` the kind's basis in joint-local coordinates (table ``KINDS``):
  torsion (θ3 rotation about X3, the leg axis: the backlash of the paper), hinge tilt (two rotations
  ⟂ the hinge axis, through the hinge centre), hinge radial / axial translation, prismatic radial
  translation and rotation about the guide axis, and a 3D translation of any joint.
* **Serial map** ``C_j`` (6 × m_j): ``ξ_j`` transported rigidly from joint j to the platform centre,
  i.e. the platform error if leg i were an open serial chain with every other joint held: the
  adjoint of the joint-to-base placement, re-referenced to the platform centre.
* **Closed-loop map** ``A_j`` (6 × m_j): the first-order platform error when the actuated lengths
  are locked, every θ3 without clearance is locked (θ3 = 0: ideal connector), the twelve U-joint
  angles (θ1, θ2, θ5, θ6 of each leg) are free and each loop stays closed. Per leg,
  ``δx = S_p,i q̇_p,i + Σ_{j∈leg i} C_j s_j`` (all twists at the platform centre); eliminating the
  passive rates with the two wrenches ``W_i`` reciprocal to leg i's four U-joint screws
  (a force along the leg and, for the paper's design, a couple along c_i = q_i1 × q_i2) gives
  ``K δx = Σ_i W_iᵀ Σ_j C_j s_j`` with ``K = [W_1 W_2 W_3]ᵀ`` (6 × 6). The closed-loop mobility is
  zero away from singularities, so the solution is exact (unique) to first order:
  ``δx = Σ_j A_j s_j``. A singular ``K`` (constraint/rotational or translational singularity)
  raises :class:`~upu_mb.errors.SingularPose`.

Two implementations, cross-checked in the tests: :func:`error_model` on the Pinocchio closed-loop
model (the 18 × 24 closure Jacobian ``FrameAnchorConstraintModel.jacobian``; clearance columns
through each leg's map from world twists to closure rows), and :func:`batch_linear_map`, a
vectorised closed form over (N, 3) poses (the fast path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from upu_mb.errors import ClosureNotConverged, InputError, SingularPose
from upu_mb.geometry import Geometry
from upu_mb.kinematics import chain
from upu_mb.kinematics import closed_form as cf
from upu_mb.kinematics.chain import HINGES, JOINT_AXIS, JOINTS
from upu_mb.kinematics.model import ClosedLoopModel, KinematicState
from upu_mb.properties.singularity import check_nonsingular, rotational_measure
from upu_mb.rotations import validate_pose
from upu_mb.units import from_deg, to_deg, to_mm

F64 = NDArray[np.float64]
Kind = Literal["torsion", "hinge_tilt", "hinge_radial", "hinge_axial", "prismatic_radial",
               "prismatic_torsion", "joint_translation"]
Shape = Literal["interval", "box", "disk", "ball"]

#: kind -> (allowed joints, "angle"|"length", "rot"|"trans", which local axes: "axis"|"perp"|"all")
KINDS: dict[str, tuple[tuple[str, ...], str, str, str]] = {
    "torsion": (("theta3",), "angle", "rot", "axis"),
    "hinge_tilt": (HINGES, "angle", "rot", "perp"),
    "hinge_radial": (HINGES, "length", "trans", "perp"),
    "hinge_axial": (HINGES, "length", "trans", "axis"),
    "prismatic_radial": (("d",), "length", "trans", "perp"),
    "prismatic_torsion": (("d",), "angle", "rot", "axis"),
    "joint_translation": (JOINTS, "length", "trans", "all"),
}
#: largest accepted clearance: beyond it a *linear* model is not a sensible answer
MAX_ANGLE = from_deg(5.0)  # [rad]
MAX_LENGTH = 1e-3  # [m]
DEFAULT_RCOND = 1e-7
#: platform-error components, Pinocchio twist order [v; ω]: translations [m] then rotations [rad]
COMPONENTS: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
TRANS = slice(0, 3)  #: δp rows of a platform error / twist
ROT = slice(3, 6)  #: δθ rows


@dataclass(frozen=True)
class ClearanceSource:
    """One clearance: leg (1..3), joint name, kind, set shape and size.

    ``size`` is the half-width (interval/box) or radius (disk/ball), in [rad] for angular kinds and
    [m] for translational kinds.
    """

    leg: int
    joint: str
    kind: Kind
    shape: Shape
    size: float

    def __post_init__(self) -> None:
        if self.leg not in (1, 2, 3):
            raise InputError(f"clearance leg must be 1, 2 or 3, got {self.leg!r}")
        if self.kind not in KINDS:
            raise InputError(f"unknown clearance kind {self.kind!r}; expected one of {', '.join(KINDS)}")
        joints, unit, _, _ = KINDS[self.kind]
        if self.joint not in joints:
            raise InputError(f"clearance kind {self.kind!r} applies to joints {', '.join(joints)}, "
                             f"got {self.joint!r}")
        dim = self.dim
        allowed = {1: ("interval",), 2: ("box", "disk"), 3: ("box", "ball")}[dim]
        if self.shape not in allowed:
            raise InputError(f"a {dim}-D clearance ({self.kind}) takes shape {' or '.join(allowed)}, "
                             f"got {self.shape!r}")
        v = self.size
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise InputError(f"clearance size of {self.label} must be a finite number >= 0, got {v!r}")
        limit = MAX_ANGLE if unit == "angle" else MAX_LENGTH
        if v > limit:
            shown = f"{to_deg(v):.4g} deg" if unit == "angle" else f"{to_mm(v):.4g} mm"
            cap = f"{to_deg(limit):.4g} deg" if unit == "angle" else f"{to_mm(limit):.4g} mm"
            raise InputError(f"clearance {self.label} = {shown} is absurd for a precision joint and beyond "
                             f"the linear model (limit {cap})")

    @property
    def dim(self) -> int:
        """Number of state coordinates m_j (1, 2 or 3)."""
        return {"axis": 1, "perp": 2, "all": 3}[KINDS[self.kind][3]]

    @property
    def unit(self) -> str:
        """"angle" [rad] or "length" [m]."""
        return KINDS[self.kind][1]

    @property
    def label(self) -> str:
        """e.g. ``leg2_theta3_torsion``."""
        return f"leg{self.leg}_{self.joint}_{self.kind}"

    def local_basis(self) -> F64:
        """Basis ``B_j`` (6, m_j): local twists ``[v; ω]`` (Pinocchio order) in the joint frame per unit state."""
        _, _, part, which = KINDS[self.kind]
        a = JOINT_AXIS[self.joint]
        axes = {"axis": [a], "perp": [(a + 1) % 3, (a + 2) % 3], "all": [0, 1, 2]}[which]
        out = np.zeros((6, len(axes)))
        off = 3 if part == "rot" else 0
        for c, ax in enumerate(axes):
            out[off + ax, c] = 1.0
        return out


@dataclass(frozen=True)
class ClearanceSpec:
    """An ordered set of clearance sources; the stacked state ``s`` follows this order."""

    sources: tuple[ClearanceSource, ...]

    def __post_init__(self) -> None:
        if not self.sources:
            raise InputError("no clearance given: every clearance size is zero")
        labels = [s.label for s in self.sources]
        dup = {x for x in labels if labels.count(x) > 1}
        if dup:
            raise InputError(f"clearance listed twice: {', '.join(sorted(dup))}")

    @property
    def dims(self) -> tuple[int, ...]:
        return tuple(s.dim for s in self.sources)

    @property
    def n_vars(self) -> int:
        """Total number of state coordinates M."""
        return sum(self.dims)

    @property
    def offsets(self) -> tuple[int, ...]:
        """Start column of each source in the stacked state (len = n_sources + 1)."""
        return tuple(int(x) for x in np.concatenate([[0], np.cumsum(self.dims)]))

    @property
    def sizes(self) -> F64:
        """Size of each source (n_sources,) [rad | m]."""
        return np.array([s.size for s in self.sources])

    def scaled(self, factor: float) -> ClearanceSpec:
        """Every size multiplied by ``factor`` (>= 0)."""
        return ClearanceSpec(tuple(ClearanceSource(s.leg, s.joint, s.kind, s.shape, s.size * factor)
                                   for s in self.sources))


def make_spec(torsion_backlash: float = 0.0, u_joint_play: float = 0.0, hinge_radial: float = 0.0,
              hinge_axial: float = 0.0, prismatic_radial: float = 0.0, prismatic_torsion: float = 0.0,
              planar_shape: Literal["disk", "box"] = "disk", legs: tuple[int, ...] = (1, 2, 3)) -> ClearanceSpec:
    """The same clearances on every leg (zero sizes are left out).

    Args:
        torsion_backlash: ±δ of θ3 (interval) [rad].
        u_joint_play: angular play of each of the four U-joint hinges, tilt ⟂ the hinge axis [rad].
        hinge_radial: radial clearance of each hinge (translation ⟂ the axis) [m].
        hinge_axial: axial clearance of each hinge (interval along the axis) [m].
        prismatic_radial: radial play of the prismatic guide [m].
        prismatic_torsion: rotational play of the guide about the leg axis (interval) [rad].
        planar_shape: set shape of the 2-D clearances ("disk": ‖s‖ ≤ r, "box": |s_k| ≤ r).
    """
    if planar_shape not in ("disk", "box"):
        raise InputError(f"planar_shape must be 'disk' or 'box', got {planar_shape!r}")
    out: list[ClearanceSource] = []
    for leg in legs:
        def add(joint: str, kind: Kind, shape: Shape, size: float, leg: int = leg) -> None:
            src = ClearanceSource(leg, joint, kind, shape, float(size))  # validates even zero sizes
            if size > 0:
                out.append(src)
        add("theta3", "torsion", "interval", torsion_backlash)
        for h in HINGES:
            add(h, "hinge_tilt", planar_shape, u_joint_play)
            add(h, "hinge_radial", planar_shape, hinge_radial)
            add(h, "hinge_axial", "interval", hinge_axial)
        add("d", "prismatic_radial", planar_shape, prismatic_radial)
        add("d", "prismatic_torsion", "interval", prismatic_torsion)
    return ClearanceSpec(tuple(out))


def torsion_only(delta: float) -> ClearanceSpec:
    """The torsional-backlash-only scenario: θ3 of each connector free within ±δ [rad]."""
    return make_spec(torsion_backlash=delta)


@dataclass(frozen=True)
class ErrorModel:
    """Linear clearance-to-platform-error maps at one pose.

    Attributes:
        geometry, position (3,) [m], rotation (3, 3), spec: inputs.
        closed_loop: A (6, M): ``δx = A s`` with the loops closed (see module docstring).
        serial: C (6, M): each source transported rigidly through its own leg to the platform centre.
        rotational_measure: ``n̂1·(n̂2×n̂3)`` (:func:`upu_mb.properties.singularity.rotational_measure`).
        rcond: reciprocal condition number of the (length-scaled) closure system.
        method: "pinocchio" or "closed-form".
        closure_residual: infinity norm of the closure residual of the configuration used [m | rad].
        status: "ok".
    """

    geometry: Geometry
    position: F64
    rotation: F64
    spec: ClearanceSpec
    closed_loop: F64
    serial: F64
    rotational_measure: float
    rcond: float
    method: str
    closure_residual: float = 0.0
    status: str = field(default="ok")

    def blocks(self, which: Literal["closed_loop", "serial"] = "closed_loop") -> list[F64]:
        """Per-source column blocks A_j (6, m_j)."""
        mat = self.closed_loop if which == "closed_loop" else self.serial
        o = self.spec.offsets
        return [mat[:, o[k]:o[k + 1]] for k in range(len(self.spec.sources))]


# ----------------------------------------------------------------------------- input checks
def check_pose(geom: Geometry, position: ArrayLike, rotation: ArrayLike | None) -> tuple[F64, F64]:
    """Validate a pose at the public boundary (:func:`upu_mb.rotations.validate_pose`, then stroke, joint
    ranges, det J)."""
    p, r = validate_pose(position, rotation)
    cf.check_pose(geom, p, r)
    check_nonsingular(geom, p[None])
    return p, r


def as_batch(geom: Geometry, positions: ArrayLike, rotations: ArrayLike | None) -> tuple[F64, F64]:
    """Positions (N, 3) [m] and rotations (N, 3, 3) (identity if None; one (3, 3) is broadcast), checked finite."""
    pos = cf.as_positions(positions)
    if rotations is None:
        rot = np.broadcast_to(np.eye(3), (len(pos), 3, 3)).copy()
    else:
        rot = np.asarray(rotations, dtype=float)
        if rot.shape == (3, 3):
            rot = np.broadcast_to(rot, (len(pos), 3, 3)).copy()
        if rot.shape != (len(pos), 3, 3) or not np.all(np.isfinite(rot)):
            raise InputError(f"rotations must have shape ({len(pos)}, 3, 3), got {np.shape(rotations)}")
    return pos, rot


def _twist_scale(length: float) -> F64:
    """Diagonal scaling making ``[v/L; ω]`` dimensionless (applied to the columns of K)."""
    return np.array([length, length, length, 1.0, 1.0, 1.0])


def _rcond(mat: F64) -> F64:
    """σ_min/σ_max of (..., n, n) after normalising each row to unit norm."""
    m = mat / np.linalg.norm(mat, axis=-1, keepdims=True)
    sv = np.linalg.svd(m, compute_uv=False)
    return np.asarray(sv[..., -1] / sv[..., 0])


def _raise_singular(rcond: float, threshold: float, rot_measure: float, detail: str = "") -> None:
    raise SingularPose(
        "constraint", float(rcond), threshold,
        f"closure system rank-deficient: the three leg couples c_i = q_i1 × q_i2 do not span space "
        f"(n1·(n2×n3) = {rot_measure:.3e}) or the legs are coplanar; clearance gain unbounded{detail}",
    )


# ----------------------------------------------------------------------------- closed form (batch)
@dataclass(frozen=True)
class BatchMap:
    """Vectorised linear maps at N poses (closed form).

    Attributes:
        positions (N, 3) [m], rotations (N, 3, 3), spec: inputs.
        closed_loop: (N, 6, M) closed-loop maps A (δx frame: base-aligned at the platform centre).
        serial: (N, 6, M) serial maps C.
        rotational_measure: (N,) ``n̂1·(n̂2×n̂3)``.
        rcond: (N,) reciprocal condition of the length-scaled 6 × 6 reciprocal-wrench matrix K.
    """

    positions: F64
    rotations: F64
    spec: ClearanceSpec
    closed_loop: F64
    serial: F64
    rotational_measure: F64
    rcond: F64


def joint_frames(geom: Geometry, positions: F64, rotations: F64) -> tuple[F64, F64]:
    """World rotations (N, 3, 6, 3, 3) and origins (N, 3, 6, 3) [m] of every leg joint frame at N poses.

    The chain of :mod:`upu_mb.kinematics.chain` (joint frames after the joint motion, as the URDF), with the
    closed-form joint values of the poses.
    """
    jv = cf.leg_joint_values(geom, positions, rotations)  # (N, 3, 6)
    a = positions[:, None, :] + np.einsum("nij,kj->nki", rotations, geom.platform_points)
    return chain.joint_rotations(geom, jv), chain.joint_origins(geom, jv, a)


def _adjoints(rots: F64, orig: F64, centre: F64) -> F64:
    """Twist transport matrices (..., 6, 6): local [v; ω] at a joint frame -> [v at the centre; ω] (base axes).

    ``[[R, -[c - o]× R], [0, R]]`` for frames (rots (..., 3, 3), origins (..., 3)) and centre (..., 3).
    """
    arm = centre - orig
    x, y, z = arm[..., 0], arm[..., 1], arm[..., 2]
    zero = np.zeros_like(x)
    skew = np.stack([np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1),
                     np.stack([-y, x, zero], -1)], -2)
    out = np.zeros((*rots.shape[:-2], 6, 6))
    out[..., :3, :3] = rots
    out[..., 3:, 3:] = rots
    out[..., :3, 3:] = -skew @ rots
    return out


#: batches of at least this many poses use the compiled kernel (:mod:`upu_mb.clearance.map_kernel`);
#: smaller ones the numpy path (no numba import: one-pose calls stay light)
COMPILED_MIN = 64
#: poses per chunk of the numpy path (bounds its (chunk, 3, 6, 6, 6) adjoint temporaries: ~5 KB/pose)
NUMPY_CHUNK = 1024
MapMethod = Literal["auto", "numpy", "compiled"]


@lru_cache(maxsize=64)
def _column_table(spec: ClearanceSpec) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Per state column (M,): leg index (0..2), joint index (:data:`JOINTS`) and local unit twist index
    (0-2 translation along local axis k, 3-5 rotation about local axis k-3; :meth:`ClearanceSource.local_basis`)."""
    legs: list[int] = []
    joints: list[int] = []
    twists: list[int] = []
    for src in spec.sources:
        basis = src.local_basis()
        for c in range(basis.shape[1]):
            legs.append(src.leg - 1)
            joints.append(JOINTS.index(src.joint))
            twists.append(int(np.flatnonzero(basis[:, c])[0]))
    return (np.array(legs, dtype=np.int64), np.array(joints, dtype=np.int64), np.array(twists, dtype=np.int64))


def batch_linear_map(geom: Geometry, positions: ArrayLike, spec: ClearanceSpec,
                     rotations: ArrayLike | None = None, method: MapMethod = "auto") -> BatchMap:
    """Closed-form closed-loop and serial maps at N poses, vectorised (no checks on stroke/singularity).

    Per leg i, the 4 U-joint screws S_p,i (6 × 4, twists at the platform centre) give the two
    reciprocal wrenches W_i (left null space, by a complete Householder QR); ``K = [W_1 W_2 W_3]ᵀ`` and
    ``A_j = K⁻¹[:, leg i] W_iᵀ Ad_j B_j`` with ``Ad_j`` the transport of joint j's frame.

    Time and memory are linear in N: the compiled kernel (``method="compiled"``, the default for
    N >= :data:`COMPILED_MIN`) holds one pose's 6 × 6 matrices at a time and writes straight into the
    outputs; the numpy path (``"numpy"``, the reference) works in chunks of :data:`NUMPY_CHUNK` poses.
    Both give the same maps to round-off (tests/clearance/test_map_kernel.py).

    Args:
        geom: the geometry.
        positions: (N, 3) platform-centre positions in the base frame [m].
        spec: the clearance sources.
        rotations: (N, 3, 3) platform rotations; identity if None.
        method: "auto" (compiled from :data:`COMPILED_MIN` poses), "numpy" or "compiled".

    Returns:
        A :class:`BatchMap`; poses with a singular K give non-finite maps and ``rcond`` ≈ 0, so callers
        at a public boundary must check ``rcond`` (see :func:`error_model_closed_form`).
    """
    if method not in ("auto", "numpy", "compiled"):
        raise InputError(f"method must be 'auto', 'numpy' or 'compiled', got {method!r}")
    pos, rot = as_batch(geom, positions, rotations)
    n = len(pos)
    closed = np.empty((n, 6, spec.n_vars))
    serial = np.empty((n, 6, spec.n_vars))
    rc = np.empty(n)
    meas = np.empty(n)
    fill_maps(geom, pos, rot, spec, closed, serial, rc, meas, method)
    return BatchMap(pos, rot, spec, closed, serial, meas, rc)


def fill_maps(geom: Geometry, pos: F64, rot: F64, spec: ClearanceSpec, closed: F64, serial: F64, rcond: F64,
              measure: F64, method: MapMethod = "auto") -> None:
    """:func:`batch_linear_map` into preallocated outputs (no input checks: ``pos`` (n, 3) and ``rot``
    (n, 3, 3) finite; ``closed``, ``serial`` (n, 6, M), ``rcond``, ``measure`` (n,) float64, C-contiguous).

    For chunked pipelines that reuse one set of buffers over many chunks of poses (e.g.
    :func:`upu_mb.clearance.bounds.worst_case_map`).
    """
    if method not in ("auto", "numpy", "compiled"):
        raise InputError(f"method must be 'auto', 'numpy' or 'compiled', got {method!r}")
    n = len(pos)
    table = _column_table(spec)
    axes = np.empty((n, 3, 2, 3))  # per leg: θ1 axis (Y1), θ2 axis (Z2) in the base frame
    use_compiled = method == "compiled" or (method == "auto" and n >= COMPILED_MIN)
    if n and use_compiled:
        _compiled_map(geom, pos, rot, spec, closed, serial, rcond, axes)
    else:
        for i in range(0, n, NUMPY_CHUNK):
            sl = slice(i, min(i + NUMPY_CHUNK, n))
            _numpy_map(geom, pos[sl], rot[sl], table, closed[sl], serial[sl], rcond[sl], axes[sl])
    measure[:] = rotational_measure(axes[:, :, 0], axes[:, :, 1])


@lru_cache(maxsize=64)
def _support_table(spec: ClearanceSpec) -> tuple[F64, NDArray[np.int64], F64]:
    """Per state column (M,): the size on interval/box columns (0 elsewhere) and the disk/ball slot
    (-1 for box columns); the slots' radii (n_round,)."""
    box = np.zeros(spec.n_vars)
    slot = np.full(spec.n_vars, -1, dtype=np.int64)
    radii: list[float] = []
    off = spec.offsets
    for k, src in enumerate(spec.sources):
        if src.shape in ("interval", "box"):
            box[off[k]:off[k + 1]] = src.size
        else:
            slot[off[k]:off[k + 1]] = len(radii)
            radii.append(src.size)
    return box, slot, np.array(radii, dtype=float)


def fill_worst(geom: Geometry, pos: F64, rot: F64, spec: ClearanceSpec, worst: F64, serial_sum: F64,
               rcond: F64, measure: F64) -> None:
    """Per-component closed-loop worst case and serial sum (n, 6) of n poses by the compiled kernel with
    the support functions fused in (the maps are never stored): the values of
    ``component_worst(batch_linear_map(...).closed_loop)`` and ``...serial`` to round-off.

    No input checks (as :func:`fill_maps`); outputs C-contiguous float64.
    """
    from upu_mb.clearance import map_kernel as mk  # numba: imported only for batches

    n = len(pos)
    if not n:
        return
    axes = np.empty((n, 3, 2, 3))
    kern: Any = mk._worst_range  # a numba dispatcher (its stub cannot count the arguments)
    kern(0, n, *_kernel_args(geom, pos, rot, spec), *_support_table(spec), worst, serial_sum, rcond, axes)
    measure[:] = rotational_measure(axes[:, :, 0], axes[:, :, 1])


def _kernel_args(geom: Geometry, pos: F64, rot: F64, spec: ClearanceSpec) -> tuple[Any, ...]:
    return (np.ascontiguousarray(pos), np.ascontiguousarray(rot), np.ascontiguousarray(geom.platform_points),
            np.ascontiguousarray(geom.base_points), np.ascontiguousarray(geom.frame1_rotations),
            np.cos(geom.theta2_home), np.sin(geom.theta2_home), float(geom.home_length), *_column_table(spec))


def _compiled_map(geom: Geometry, pos: F64, rot: F64, spec: ClearanceSpec, closed: F64, serial: F64, rc: F64,
                  axes: F64) -> None:
    from upu_mb.clearance import map_kernel as mk  # numba: imported only for batches

    ser: Any = mk._map_range  # a numba dispatcher (its stub cannot count the arguments)
    ser(0, len(pos), *_kernel_args(geom, pos, rot, spec), closed, serial, rc, axes)


def _numpy_map(geom: Geometry, pos: F64, rot: F64, table: tuple[NDArray[np.int64], ...], closed: F64,
               serial: F64, rc: F64, axes: F64) -> None:
    """The numpy path for one chunk of poses, into the given output views (the reference implementation)."""
    n = len(pos)
    col_leg, col_joint, col_twist = table
    rots, orig = joint_frames(geom, pos, rot)
    ad = _adjoints(rots, orig, pos[:, None, None, :])  # (n, 3, 6, 6, 6)
    axis_col = [JOINT_AXIS[name] + (0 if name == "d" else 3) for name in JOINTS]  # [v; ω] column
    passive = np.stack([ad[:, :, j, :, axis_col[j]] for j in (0, 1, 4, 5)], axis=-1)  # (n, 3, 6, 4)
    qmat = np.linalg.qr(passive, mode="complete")[0]
    wr = qmat[..., :, 4:6]  # (n, 3, 6, 2): reciprocal wrenches [f; m] (pairing = dot with [v; ω])
    wt = np.swapaxes(wr, -1, -2)  # (n, 3, 2, 6)
    kmat = wt.reshape(n, 6, 6)
    scale = _twist_scale(geom.home_length)
    rc[:] = _rcond(kmat * scale[None, None, :])
    ok = rc > 1e-14
    kinv = np.full((n, 6, 6), np.nan)
    kinv[ok] = np.linalg.inv(kmat[ok])
    proj = np.einsum("nrik,nikc->nirc", kinv.reshape(n, 6, 3, 2), wt)  # (n, 3, 6, 6)
    serial[:] = np.moveaxis(ad[:, col_leg, col_joint, :, col_twist], 0, -1)  # (M, n, 6) -> (n, 6, M)
    for leg in range(3):
        cols = np.flatnonzero(col_leg == leg)
        if len(cols):
            closed[:, :, cols] = proj[:, leg] @ serial[:, :, cols]
    axes[:, :, 0] = rots[:, :, 0, :, JOINT_AXIS["theta1"]]
    axes[:, :, 1] = rots[:, :, 1, :, JOINT_AXIS["theta2"]]


def error_model_closed_form(geom: Geometry, position: ArrayLike, spec: ClearanceSpec,
                            rotation: ArrayLike | None = None,
                            rcond_threshold: float = DEFAULT_RCOND) -> ErrorModel:
    """:class:`ErrorModel` at one pose from the closed form (checked pose; raises at singularities)."""
    p, r = check_pose(geom, position, rotation)
    bm = batch_linear_map(geom, p[None], spec, r[None])
    if not bm.rcond[0] > rcond_threshold:
        _raise_singular(float(bm.rcond[0]), rcond_threshold, float(bm.rotational_measure[0]))
    return ErrorModel(geom, p, r, spec, bm.closed_loop[0], bm.serial[0], float(bm.rotational_measure[0]),
                      float(bm.rcond[0]), "closed-form")


# ----------------------------------------------------------------------------- Pinocchio path
def configuration(cm: ClosedLoopModel, position: F64, rotation: F64) -> tuple[F64, float]:
    """Closed configuration q at a pose: closed-form joints, polished by the Pinocchio solver if needed."""
    geom = cm.geometry
    if geom is None:
        raise InputError("the closed-loop model must carry its geometry for the clearance analysis")
    joints = cf.leg_joint_values(geom, position, rotation)[0]
    q = cm.q_from(position, rotation, joints)
    res = float(np.abs(cm.closure_residual(q)).max())
    if res > 1e-10:
        from upu_mb.kinematics.solver import solve_pose  # local import: solver imports model only

        sol = solve_pose(cm, position, rotation, torsion="free", q0=q)
        q, res = sol.q, sol.residual
    if res > 1e-9:
        raise ClosureNotConverged(res, 0, "clearance model configuration")
    return q, res


def error_model(cm: ClosedLoopModel, position: ArrayLike, spec: ClearanceSpec,
                rotation: ArrayLike | None = None, rcond_threshold: float = DEFAULT_RCOND) -> ErrorModel:
    """Clearance error model at a pose from the Pinocchio closed-loop model.

    Closure Jacobian ``J_c`` (18 × 24, rows of closure i in the local frame of ``closedloop{i}_A``).
    For leg i, the closure rows of its six joints are ``M_i S_k`` with ``S_k`` the joint's world
    spatial motion (``data.J`` column, Pinocchio [v; ω] at the world origin), so
    ``M_i = J_c,i[:, leg] S_leg⁻¹`` and a clearance twist ξ at joint frame ``oMj`` contributes the
    column ``M_i · oMj.action · ξ``. With actuated d and ideal θ3 locked, the 18 × 18 system
    ``J_c[:, passive ∪ platform] [q̇_p; v_p] = -G s`` is solved for the platform twist ``v_p``
    (LOCAL free-flyer) and expressed as δx = [R v_p; R ω_p] (platform frame origin = platform centre).

    Args:
        cm: closed-loop model (with its geometry).
        position: platform centre in the base frame [m] (3,).
        spec: clearance sources.
        rotation: platform rotation (3, 3); identity if None.
        rcond_threshold: singularity threshold on the length-scaled system's reciprocal condition.

    Raises:
        PoseUnreachable, JointLimitExceeded, SingularPose (translational or constraint), InputError,
        ClosureNotConverged.
    """
    geom = cm.geometry
    if geom is None:
        raise InputError("the closed-loop model must carry its geometry for the clearance analysis")
    p, r = check_pose(geom, position, rotation)
    q, res = configuration(cm, p, r)
    state = cm.evaluate(q)  # explicit evaluated kinematics: closure Jacobian, data.J, oMi for this q
    jc = state.closure_jacobian
    jw = state.joint_jacobians
    passive = cm.leg_v_index[:, [0, 1, 4, 5]].ravel()
    plat = np.arange(cm.platform_v_slice.start, cm.platform_v_slice.stop)
    unk = np.concatenate([passive, plat])
    m_tot = spec.n_vars
    g = np.zeros((18, m_tot))
    serial = np.empty((6, m_tot))
    maps = []
    for i in range(3):
        legcols = cm.leg_v_index[i]
        maps.append(jc[6 * i:6 * i + 6, legcols] @ np.linalg.inv(jw[:, legcols]))
    off = spec.offsets
    for k, src in enumerate(spec.sources):
        i = src.leg - 1
        omj = state.placements[int(cm.leg_joint_ids[i, JOINTS.index(src.joint)])]
        xi = src.local_basis()  # [v; ω], Pinocchio ordering
        world = omj.toActionMatrix() @ xi  # (6, m) spatial motion at the world origin [v_O; ω]
        g[6 * i:6 * i + 6, off[k]:off[k + 1]] = maps[i] @ world
        w = world[ROT]
        serial[:, off[k]:off[k + 1]] = np.concatenate([world[TRANS] + np.cross(w.T, p).T, w], axis=0)
    sys = jc[:, unk]
    scale = np.ones(18)
    scale[12:15] = geom.home_length  # platform linear columns
    rowscale = np.tile(np.array([1 / geom.home_length] * 3 + [1.0] * 3), 3)
    rc = float(_rcond(rowscale[:, None] * sys * scale[None, :]))
    meas = _rotational_measure(cm, state)
    if not rc > rcond_threshold:
        _raise_singular(rc, rcond_threshold, meas)
    x = -np.linalg.solve(sys, g)
    oMp = cm.platform_pose(q)
    rp = oMp.rotation
    closed = np.concatenate([rp @ x[12:15], rp @ x[15:18]], axis=0)
    return ErrorModel(geom, p, r, spec, closed, serial, meas, rc, "pinocchio", res)


def _rotational_measure(cm: ClosedLoopModel, state: KinematicState) -> float:
    """n̂1·(n̂2×n̂3) (:func:`upu_mb.properties.singularity.rotational_measure`) from the base U-joint
    axes (θ1, θ2) in the world placements of an evaluated state."""
    ids = cm.leg_joint_ids
    a1 = np.array([state.placements[int(ids[k, 0])].rotation[:, JOINT_AXIS["theta1"]] for k in range(3)])
    a2 = np.array([state.placements[int(ids[k, 1])].rotation[:, JOINT_AXIS["theta2"]] for k in range(3)])
    return float(rotational_measure(a1, a2))


def leg_world_motion(cm: ClosedLoopModel, q: ArrayLike) -> F64:
    """World spatial motions (6, 24) of every velocity DOF (``data.J`` after computeJointJacobians).

    Pinocchio ordering [v at the world origin; ω], frame: WORLD.
    """
    return cm.evaluate(q).joint_jacobians


__all__ = [
    "COMPILED_MIN", "COMPONENTS", "ROT", "TRANS", "BatchMap", "ClearanceSource", "ClearanceSpec", "ErrorModel",
    "MapMethod", "as_batch", "batch_linear_map", "check_pose", "error_model", "error_model_closed_form", "fill_maps",
    "fill_worst", "joint_frames", "make_spec", "torsion_only",
]
