"""The closed-loop Pinocchio model of a 3-UPU: URDF open tree + 6D loop closures.

``ClosedLoopModel`` bundles the :class:`pinocchio.Model` built from the generated URDF, its data,
the three :class:`pinocchio.FrameAnchorConstraintModel` closures named by the sidecar, and index
maps from (leg, joint) to configuration/velocity indices.

Configuration ``q`` (nq = 25): 18 leg joint values (Pinocchio order, see ``leg_q_index``) and the
platform free-flyer ``[x, y, z, qx, qy, qz, qw]`` = platform pose in the base frame. Velocity ``v``
(nv = 24): 18 leg joint rates and the platform twist ``[v; ω]`` expressed in the platform frame
(Pinocchio's LOCAL convention for the free-flyer).

Closure residual of closure i: ``log6(c1Mc2)`` (Pinocchio's ``constraint_position_error``), where
c1 = ``closedloop{i}_A`` on the leg and c2 = ``closedloop{i}_B`` on the platform; its Jacobian
(``FrameAnchorConstraintModel.jacobian``) is 6 × nv, expressed in the local frame of c1.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from upu_mb.errors import InputError, ModelMismatch
from upu_mb.geometry import Geometry
from upu_mb.kinematics.chain import JOINT_AXIS, JOINTS
from upu_mb.kinematics.urdf import (
    PLATFORM_JOINT,
    generate_sidecar,
    generate_urdf,
    joint_name,
    read_sidecar,
    robot_name,
)
from upu_mb.units import to_mm

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class KinematicState:
    """Kinematics evaluated for one configuration ``q`` (read-only; nothing refers back to ``pin.Data``).

    Like pink's ``Configuration``: "kinematics computed for q". Build it with
    :meth:`ClosedLoopModel.evaluate`.

    Attributes:
        q: (nq,) the configuration (a copy).
        placements: world placements ``oMi`` of every joint (list indexed by Pinocchio joint id;
            element 0 is the universe), copies.
        joint_jacobians: (6, nv) ``data.J`` after ``computeJointJacobians``: the world spatial motion of
            every velocity DOF, Pinocchio order [v at the world origin; ω], frame WORLD.
        closure_residual: (18,) stacked ``log6(c1Mc2)`` per closure, [linear [m]; angular [rad]].
        closure_jacobian: (18, nv) stacked closure Jacobians, closure k's rows in the local frame of c1.
    """

    q: F64
    placements: tuple[pin.SE3, ...]
    joint_jacobians: F64
    closure_residual: F64
    closure_jacobian: F64

    @property
    def residual_norm(self) -> float:
        """Infinity norm of the closure residual [m | rad]."""
        return float(np.abs(self.closure_residual).max())


@dataclass
class ClosedLoopModel:
    """A Pinocchio model of the 3-UPU with its loop closures (mutable workspace ``data``).

    Attributes:
        geometry: the geometry the model was generated from (None when loaded from files alone).
        model: the Pinocchio model (open tree).
        data: a Pinocchio data workspace (not thread-safe: one per thread).
        constraints: the closure models, one per leg, in leg order.
        constraint_datas: their data.
        leg_q_index: (3, 6) configuration indices of (θ1, θ2, θ3, d, θ5, θ6) per leg.
        leg_v_index: (3, 6) velocity indices of the same joints.
        platform_q_slice: slice of the platform free-flyer in q (7 entries).
        platform_v_slice: slice of the platform twist in v (6 entries, LOCAL frame).
        leg_joint_ids: (3, 6) Pinocchio joint ids.
        platform_joint_id: Pinocchio joint id of the platform free-flyer.
    """

    geometry: Geometry | None
    model: pin.Model
    data: pin.Data  # scratch workspace of the methods below; read results from evaluate() instead
    constraints: list[pin.FrameAnchorConstraintModel]
    constraint_datas: list[pin.FrameAnchorConstraintData]
    leg_q_index: NDArray[np.int64]
    leg_v_index: NDArray[np.int64]
    platform_q_slice: slice
    platform_v_slice: slice
    leg_joint_ids: NDArray[np.int64]
    platform_joint_id: int
    home_length: float
    closure_frame_ids: list[tuple[int, int]] = field(default_factory=list)
    #: preallocated solver workspaces keyed by their use (tied to ``data``; not thread-safe, like ``data``)
    scratch: dict[object, object] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.leg_v_index_flat = self.leg_v_index.ravel().copy()
        self.leg_v_index_no_torsion = self.leg_v_index[:, [0, 1, 3, 4, 5]].ravel().copy()

    # ------------------------------------------------------------------ configurations
    def q_from(self, position: ArrayLike, rotation: ArrayLike | None, joints: ArrayLike) -> F64:
        """Configuration from a platform pose (position [m], rotation matrix) and leg joints (3, 6).

        ``joints`` rows are (θ1, θ2, θ3, d, θ5, θ6) with ``d`` the prismatic displacement from home [m].
        """
        q = np.zeros(self.model.nq)
        j = np.asarray(joints, dtype=float)
        if j.shape != (3, 6):
            raise InputError(f"leg joints must have shape (3, 6), got {j.shape}")
        q[self.leg_q_index] = j
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
        q[self.platform_q_slice] = pin.SE3ToXYZQUAT(pin.SE3(rot, np.asarray(position, dtype=float)))
        return q

    def q_home(self) -> F64:
        """Home configuration: platform at home, every joint zero."""
        if self.geometry is None:
            raise ModelMismatch("q_home needs the geometry the model was generated from")
        return self.q_from(self.geometry.home_position, None, np.zeros((3, 6)))

    def leg_joints(self, q: ArrayLike) -> F64:
        """Leg joint values (3, 6) from a configuration: (θ1, θ2, θ3, d, θ5, θ6) [rad, m]."""
        return np.asarray(q, dtype=float)[self.leg_q_index]

    def platform_pose(self, q: ArrayLike) -> pin.SE3:
        """Platform pose oMp (platform frame in the base frame) from a configuration."""
        return pin.XYZQUATToSE3(np.asarray(q, dtype=float)[self.platform_q_slice])

    def leg_lengths(self, q: ArrayLike) -> F64:
        """Actuated leg lengths |B_i A_i| [m] (home length + prismatic displacement)."""
        return self.home_length + self.leg_joints(q)[:, 3]

    # ------------------------------------------------------------------ closures
    def closure_residual(self, q: ArrayLike, kinematics: bool = True) -> F64:
        """Stacked closure errors (18,): per leg ``log6(c1Mc2)`` = [linear (3) [m], angular (3) [rad]].

        Args:
            q: configuration.
            kinematics: run forward kinematics first (set False if ``data`` is already up to date).
        """
        if kinematics:
            pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        model, data = self.model, self.data
        out = np.empty(6 * len(self.constraints))
        k = 0
        for cm, cd in zip(self.constraints, self.constraint_datas, strict=True):
            cm.calc(model, data, cd)
            out[k : k + 6] = cd.constraint_position_error
            k += 6
        return out

    def closure_jacobian(self, q: ArrayLike, kinematics: bool = True) -> F64:
        """Stacked closure Jacobians (18, nv) w.r.t. v; closure k's rows in the local frame of c1.

        Consistent with :meth:`closure_residual` to first order at a closed configuration
        (checked against finite differences on the manifold in the tests).
        """
        if kinematics:
            pin.computeJointJacobians(self.model, self.data, np.asarray(q, dtype=float))
        model, data = self.model, self.data
        out = np.empty((6 * len(self.constraints), model.nv))
        k = 0
        for cm, cd in zip(self.constraints, self.constraint_datas, strict=True):
            cm.calc(model, data, cd)
            out[k : k + 6] = cm.jacobian(model, data, cd)
            k += 6
        return out

    def closure_residual_and_jacobian(self, q: ArrayLike) -> tuple[F64, F64]:
        """Both :meth:`closure_residual` (18,) and :meth:`closure_jacobian` (18, nv) in one kinematics pass."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, np.asarray(q, dtype=float))
        r = np.empty(6 * len(self.constraints))
        jac = np.empty((6 * len(self.constraints), model.nv))
        k = 0
        for cm, cd in zip(self.constraints, self.constraint_datas, strict=True):
            cm.calc(model, data, cd)
            r[k : k + 6] = cd.constraint_position_error
            jac[k : k + 6] = cm.jacobian(model, data, cd)
            k += 6
        return r, jac

    def evaluate(self, q: ArrayLike) -> KinematicState:
        """Every kinematic quantity the analyses read, evaluated for ``q`` in one pass (no hidden state)."""
        qq = np.array(q, dtype=float)
        r, jac = self.closure_residual_and_jacobian(qq)
        data = self.data
        return KinematicState(qq, tuple(m.copy() for m in data.oMi), np.array(data.J), r, jac)

    # ------------------------------------------------------------------ joint frames
    def joint_placements(self, q: ArrayLike) -> list[list[pin.SE3]]:
        """World placements oMi of every leg joint frame, [leg][joint] (after forward kinematics)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return [[self.data.oMi[int(j)].copy() for j in row] for row in self.leg_joint_ids]

    def joint_axes(self, q: ArrayLike) -> F64:
        """Unit joint axes of every leg joint in the base frame, shape (3, 6, 3).

        Revolute joints: the rotation axis; prismatic joint: the sliding direction.
        """
        axes = np.empty((3, 6, 3))
        for k, row in enumerate(self.joint_placements(q)):
            for j, m in enumerate(row):
                axes[k, j] = m.rotation[:, JOINT_AXIS[JOINTS[j]]]
        return axes

    def joint_origins(self, q: ArrayLike) -> F64:
        """Origins of every leg joint frame in the base frame, shape (3, 6, 3) [m]."""
        return np.array([[m.translation for m in row] for row in self.joint_placements(q)])


def _index_maps(model: pin.Model) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], int]:
    qi = np.zeros((3, 6), dtype=np.int64)
    vi = np.zeros((3, 6), dtype=np.int64)
    ids = np.zeros((3, 6), dtype=np.int64)
    for k in range(3):
        for j, suffix in enumerate(JOINTS):
            name = joint_name(k + 1, suffix)
            if not model.existJointName(name):
                raise ModelMismatch(f"URDF has no joint {name!r}")
            jid = model.getJointId(name)
            if model.nqs[jid] != 1:
                raise ModelMismatch(f"joint {name!r} must have one degree of freedom, has {model.nqs[jid]}")
            ids[k, j] = jid
            qi[k, j] = model.idx_qs[jid]
            vi[k, j] = model.idx_vs[jid]
    if not model.existJointName(PLATFORM_JOINT):
        raise ModelMismatch(f"URDF has no floating joint {PLATFORM_JOINT!r}")
    pid = model.getJointId(PLATFORM_JOINT)
    if model.nqs[pid] != 7:
        raise ModelMismatch(f"joint {PLATFORM_JOINT!r} must be floating (nq = 7), has nq = {model.nqs[pid]}")
    return qi, vi, ids, pid


def model_from_strings(urdf: str, sidecar: str, geometry: Geometry | None = None) -> ClosedLoopModel:
    """Build the closed-loop model from URDF and sidecar texts.

    Raises:
        ModelMismatch: the URDF does not parse, the sidecar does not match it (robot name, frames,
            joints), or the geometry recorded in the sidecar differs from ``geometry``.
    """
    side = read_sidecar(sidecar)
    check_urdf_xml(urdf)
    with captured_c_output() as lines:
        try:
            model = pin.buildModelFromXML(urdf)
        except (RuntimeError, ValueError) as exc:
            err: Exception | None = exc
        else:
            err = None
    if err is not None:
        detail = " ".join(str(err).split()) or "unknown error"
        first = next((ln.strip() for ln in lines if ln.strip()), "")
        raise ModelMismatch(f"URDF does not parse: {detail}" + (f" (parser: {first[:160]})" if first else "")) \
            from None
    if side["robot"] != model.name:
        raise ModelMismatch(f"sidecar is for robot {side['robot']!r} but the URDF is {model.name!r}")
    if geometry is not None and "geometry" in side:
        expected = geometry.to_toml_dict()
        got = side["geometry"]
        for key, val in expected.items():
            gv = got.get(key)
            same = gv == val if isinstance(val, str) else (
                isinstance(gv, (int, float)) and abs(float(gv) - float(val)) <= 1e-9 * max(1.0, abs(val)))
            if not same:
                raise ModelMismatch(f"sidecar geometry {key} = {gv!r} does not match the geometry's {val!r}")
    qi, vi, ids, pid = _index_maps(model)
    constraints: list[pin.FrameAnchorConstraintModel] = []
    frame_ids: list[tuple[int, int]] = []
    for c in side["closures"]:
        if c["type"] != "6d":
            raise ModelMismatch(f"closure {c.get('name', '?')!r}: only 6d closures describe a UPU loop")
        fids = []
        for key in ("frame_a", "frame_b"):
            fname = c[key]
            if not model.existFrame(fname):
                raise ModelMismatch(f"sidecar names frame {fname!r} ({key}) that the URDF does not have")
            fids.append(model.getFrameId(fname))
        fa, fb = (model.frames[f] for f in fids)
        cm = pin.FrameAnchorConstraintModel(model, fa.parentJoint, fa.placement, fb.parentJoint, fb.placement)
        cm.name = c.get("name", "")
        constraints.append(cm)
        frame_ids.append((fids[0], fids[1]))
    if len(constraints) != 3:
        raise ModelMismatch(f"a 3-UPU needs 3 closures, the sidecar names {len(constraints)}")
    # home length from the URDF itself: origin of theta5 along X4
    j5 = int(ids[0, 4])
    home_length = float(model.jointPlacements[j5].translation[0])
    if geometry is not None and abs(home_length - geometry.home_length) > 1e-12:
        raise ModelMismatch(
            f"URDF home leg length {to_mm(home_length):.9g} mm differs from the geometry's "
            f"{to_mm(geometry.home_length):.9g} mm"
        )
    return ClosedLoopModel(
        geometry=geometry,
        model=model,
        data=model.createData(),
        constraints=constraints,
        constraint_datas=[cm.createData() for cm in constraints],
        leg_q_index=qi,
        leg_v_index=vi,
        platform_q_slice=slice(int(model.idx_qs[pid]), int(model.idx_qs[pid]) + 7),
        platform_v_slice=slice(int(model.idx_vs[pid]), int(model.idx_vs[pid]) + 6),
        leg_joint_ids=ids,
        platform_joint_id=pid,
        home_length=home_length,
        closure_frame_ids=frame_ids,
    )


def build_model(geom: Geometry) -> ClosedLoopModel:
    """Generate the URDF + sidecar of ``geom`` in memory and build the closed-loop model."""
    return model_from_strings(generate_urdf(geom), generate_sidecar(geom), geom)


_CACHE = threading.local()
CACHE_SIZE = 8


def cached_model(geom: Geometry) -> ClosedLoopModel:
    """The closed-loop model of ``geom``, built once per thread and geometry (build once, solve many).

    Keyed by the (frozen, hashable) geometry's value; one cache per thread, because a
    :class:`ClosedLoopModel` carries a ``pin.Data`` scratch workspace that is not thread-safe. Every
    method of the model recomputes the kinematics it reads, so sharing the model between sequential
    callers of one thread is safe. At most :data:`CACHE_SIZE` geometries are kept per thread
    (least recently used dropped).
    """
    store: dict[Geometry, ClosedLoopModel] | None = getattr(_CACHE, "models", None)
    if store is None:
        store = {}
        _CACHE.models = store
    cm = store.pop(geom, None)
    if cm is None:
        cm = build_model(geom)
        while len(store) >= CACHE_SIZE:
            store.pop(next(iter(store)))
    store[geom] = cm  # most recently used last
    return cm


def load_model(urdf_path: str | Path, sidecar_path: str | Path | None = None,
               geometry: Geometry | None = None) -> ClosedLoopModel:
    """Load a closed-loop model from a URDF file and its sidecar (default ``<stem>_closures.yaml``).

    Raises:
        ModelMismatch: missing files or a URDF/sidecar mismatch.
    """
    up = Path(urdf_path)
    sp = Path(sidecar_path) if sidecar_path is not None else up.with_name(up.stem + "_closures.yaml")
    return model_from_strings(_read_text(up, "URDF"), _read_text(sp, "closure sidecar"), geometry)


#: model files larger than this are refused [bytes] (the generated URDF is ~20 kB)
MAX_MODEL_FILE_BYTES = 20_000_000


def _read_text(path: Path, what: str) -> str:
    """UTF-8 text of a model file, or :class:`ModelMismatch` (missing, unreadable, too large, not UTF-8)."""
    try:
        if "\0" in str(path) or not path.is_file():
            raise ModelMismatch(f"file not found: {str(path)!r}")
        if path.stat().st_size > MAX_MODEL_FILE_BYTES:
            raise ModelMismatch(f"{what} {str(path)!r} is larger than {MAX_MODEL_FILE_BYTES} bytes")
        return path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise ModelMismatch(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ModelMismatch(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start}: "
                            f"{exc.object[exc.start:exc.start + 1]!r})") from None


def check_urdf_xml(urdf: str) -> None:
    """Pre-validate a URDF with Python's XML parser, so that a malformed file gets one clear line (with
    line and column) and never reaches the C++ parser. DTDs/entities are refused (a URDF has none).

    Raises:
        ModelMismatch: not well-formed XML, a DOCTYPE/ENTITY declaration, or a root that is not ``<robot>``.
    """
    import xml.etree.ElementTree as ET

    if "<!DOCTYPE" in urdf or "<!ENTITY" in urdf:
        raise ModelMismatch("URDF does not parse: DOCTYPE/ENTITY declarations are not allowed in a URDF")
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        line, col = exc.position
        msg = str(exc).split(":")[0]
        raise ModelMismatch(f"URDF does not parse: {msg} at line {line}, column {col + 1}") from None
    except RecursionError:
        raise ModelMismatch("URDF does not parse: nested too deeply") from None
    if root.tag != "robot":
        raise ModelMismatch(f"URDF does not parse: the root element is <{root.tag[:40]}>, expected <robot>")


@contextmanager
def captured_c_output() -> Iterator[list[str]]:
    """Redirect the process-level stdout/stderr (file descriptors 1 and 2, where C++ libraries such as
    urdfdom print) to a temporary file for the duration of the block; yields the list that receives the
    captured lines when the block ends. Python-level output is flushed first. If the descriptors cannot be
    duplicated, nothing is redirected."""
    lines: list[str] = []
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    try:
        saved = (os.dup(1), os.dup(2))
    except OSError:
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            tmp.seek(0)
            lines.extend(tmp.read(65536).decode("utf-8", "replace").splitlines())


__all__ = ["ClosedLoopModel", "KinematicState", "build_model", "cached_model", "load_model", "model_from_strings",
           "robot_name"]
