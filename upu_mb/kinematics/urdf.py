"""URDF generation for a 3-UPU geometry, with loop-closure frames and a YAML sidecar.

URDF has no loop closures. Following the Pinocchio ecosystem's convention (Gepetto's
example-parallel-robots, "Extended URDF"), we write an open tree plus pairs of closure frames and a
small YAML sidecar that names the pairs and their type:

* ``base`` (root) and ``platform``, attached to the base by a *floating* joint ``platform_joint``
  whose configuration is the platform pose in the base frame O(XYZ) (joint origin = identity);
* per leg i (1..3) the six joints of §4 / Fig. 7: ``leg{i}_theta1`` (about Y1, at B_i, frame F1),
  ``leg{i}_theta2`` (about Z2), ``leg{i}_theta3`` (torsion about X3), ``leg{i}_d`` (prismatic along X4),
  ``leg{i}_theta5`` (about Z5, at A_i), ``leg{i}_theta6`` (about Y6); every value is zero at home;
* closure frames ``closedloop{i}_A`` (fixed to the last leg link, at A_i) and ``closedloop{i}_B``
  (fixed to the platform, at A_i) that coincide when the loop is closed: 6D closures.

Collision/visual geometry is simple: a base disc, a platform disc, and per leg a housing cylinder
(link 3, after the torsion joint) and a rod cylinder (link 4, after the prismatic joint), each kept
clear of its own U-joint centres so that leg-base and leg-platform distances are meaningful.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from upu_mb.errors import InputError, ModelMismatch
from upu_mb.fileio import write_text
from upu_mb.geometry import Geometry
from upu_mb.kinematics import chain
from upu_mb.rotations import matrix_to_rpy
from upu_mb.units import to_mm

F64 = NDArray[np.float64]

SIDECAR_SUFFIX = "_closures.yaml"
PLATFORM_JOINT = "platform_joint"
BASE_THICKNESS = 0.010  # [m]


def joint_name(leg: int, joint: str) -> str:
    """URDF joint name of ``joint`` (one of :data:`upu_mb.kinematics.chain.JOINTS`) of leg ``leg`` (1..3)."""
    return f"leg{leg}_{joint}"


def _f(x: float) -> str:
    v = float(x)
    if v == 0.0:
        return "0"
    return repr(v)


def _vec(v: Any) -> str:
    return " ".join(_f(x) for x in v)


def leg_segments(geom: Geometry) -> dict[str, float]:
    """Lengths [m] of the collision cylinders along the leg axis, measured from B_i.

    ``housing`` (moves with the base U-joint) spans ``start .. housing_end``; the ``rod`` (moves with
    the platform side) spans ``l - rod_length .. l - start``. The housing ends ``start`` short of the
    platform joint at minimum length; the rod is as short as full overlap with the housing at maximum
    length allows (plus 2 leg radii), so that its lower end stays clear of the base U-joint and plate.
    """
    r = geom.leg_radius
    start = 2.5 * r
    housing_end = max(start + r, geom.stroke_min - start)
    rod_length = min(geom.stroke_min - start, max(geom.stroke_max - housing_end + 2 * r, 3 * r))
    return {"start": start, "housing_end": housing_end, "rod_length": rod_length}


def _cylinder_x(name: str, x0: float, x1: float, radius: float, rgba: str) -> str:
    """Visual + collision cylinder along the local X axis from x0 to x1."""
    length = x1 - x0
    mid = 0.5 * (x0 + x1)
    origin = f'<origin xyz="{_f(mid)} 0 0" rpy="0 {_f(math.pi / 2)} 0"/>'
    geo = f'<geometry><cylinder radius="{_f(radius)}" length="{_f(length)}"/></geometry>'
    return (
        f'    <visual name="{name}_visual">{origin}{geo}<material name="{name}_mat"><color rgba="{rgba}"/>'
        f"</material></visual>\n"
        f'    <collision name="{name}_collision">{origin}{geo}</collision>\n'
    )


# ----------------------------------------------------------------------------- mass properties
#: radius of the ball screw as a fraction of the leg radius (inertia only)
SCREW_RADIUS_FRACTION = 0.4
#: radius of the moving tube (rod) as a fraction of the leg radius (drawing, collision, inertia)
ROD_RADIUS_FRACTION = 0.6


def _cyl_x(mass: float, radius: float, x0: float, x1: float) -> tuple[float, F64, F64]:
    """Solid cylinder along local X from x0 to x1: (mass [kg], com (3,) [m], inertia about com (3, 3) [kg m²])."""
    length = x1 - x0
    ia = 0.5 * mass * radius**2
    it = mass * (3 * radius**2 + length**2) / 12.0
    return mass, np.array([0.5 * (x0 + x1), 0.0, 0.0]), np.diag([ia, it, it])


def _cyl_z(mass: float, radius: float, thickness: float, z: float) -> tuple[float, F64, F64]:
    """Solid disc about local Z centred at (0, 0, z)."""
    ia = 0.5 * mass * radius**2
    it = mass * (3 * radius**2 + thickness**2) / 12.0
    return mass, np.array([0.0, 0.0, z]), np.diag([it, it, ia])


def _cube(mass: float, side: float) -> tuple[float, F64, F64]:
    """Solid cube at the origin."""
    return mass, np.zeros(3), np.eye(3) * (mass * side**2 / 6.0)


def _combine(parts: list[tuple[float, F64, F64]]) -> tuple[float, F64, F64]:
    """Mass, centre of mass and inertia about it of rigid parts (parallel-axis theorem)."""
    m = sum(p[0] for p in parts)
    if m == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = sum(p[0] * p[1] for p in parts) / m
    inertia = np.zeros((3, 3))
    for mi, ci, ii in parts:
        d = ci - c
        inertia += ii + mi * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return m, np.asarray(c, dtype=float), inertia


def link_inertials(geom: Geometry) -> dict[str, tuple[float, F64, F64]]:
    """Inertial of every URDF link: name -> (mass [kg], com (3,) [m], inertia (3, 3) [kg m²] about the com).

    Frames are the URDF link frames (joint frames after the joint motion). Parts (docs/dynamics.md):
    base disc; platform disc (``platform_mass``) + payload point mass at ``payload_com``; per leg,
    links 1/5 (U-joint crosses) and 2/6 (yokes) half a ``ujoint_block_mass`` each as cubes of side
    2·leg_radius at the joint centre; link 3 the housing (solid cylinder, radius leg_radius) and the
    screw (radius 0.4·leg_radius) over the housing span; link 4 the tube over the rod span; the six
    closure links carry an explicit zero inertial.
    """
    seg = leg_segments(geom)
    r = geom.leg_radius
    l0 = geom.home_length
    out: dict[str, tuple[float, F64, F64]] = {
        "base": _cyl_z(geom.base_mass, geom.base_radius + 3 * r, BASE_THICKNESS, -BASE_THICKNESS / 2),
        "platform": _combine([
            _cyl_z(geom.platform_mass, geom.platform_radius, geom.platform_thickness,
                   geom.platform_thickness / 2 + r),
            (geom.payload_mass, geom.payload_com, np.zeros((3, 3))),
        ]),
    }
    half = 0.5 * geom.ujoint_block_mass
    for i in (1, 2, 3):
        for j in (1, 2, 5, 6):
            out[f"leg{i}_link{j}"] = _cube(half, 2 * r)
        out[f"leg{i}_link3"] = _combine([
            _cyl_x(geom.housing_mass, r, seg["start"], seg["housing_end"]),
            _cyl_x(geom.screw_mass, SCREW_RADIUS_FRACTION * r, seg["start"], seg["housing_end"]),
        ])
        out[f"leg{i}_link4"] = _cyl_x(geom.leg_tube_mass, ROD_RADIUS_FRACTION * r, l0 - seg["rod_length"],
                                      l0 - seg["start"])
        for side in ("A", "B"):
            out[f"closedloop{i}_{side}"] = (0.0, np.zeros(3), np.zeros((3, 3)))
    return out


def _inertial(props: tuple[float, F64, F64]) -> str:
    mass, com, ii = props
    return (
        f'    <inertial><origin xyz="{_vec(com)}" rpy="0 0 0"/><mass value="{_f(mass)}"/>'
        f'<inertia ixx="{_f(ii[0, 0])}" iyy="{_f(ii[1, 1])}" izz="{_f(ii[2, 2])}" '
        f'ixy="{_f(ii[0, 1])}" ixz="{_f(ii[0, 2])}" iyz="{_f(ii[1, 2])}"/></inertial>\n'
    )


def robot_name(geom: Geometry) -> str:
    """URDF robot name of a geometry."""
    return f"upu_mb_{geom.name}"


def generate_urdf(geom: Geometry) -> str:
    """The URDF (open tree + closure frames) of ``geom`` as a string; deterministic."""
    seg = leg_segments(geom)
    r = geom.leg_radius
    l0 = geom.home_length
    inert = link_inertials(geom)
    out: list[str] = [
        '<?xml version="1.0"?>\n',
        f"<!-- Generated by upu_mb.kinematics.urdf from geometry {geom.name!r}: b = {to_mm(geom.base_side):.6g} mm, "
        f"a = {to_mm(geom.platform_side):.6g} mm, "
        f"stroke {to_mm(geom.stroke_min):.6g}..{to_mm(geom.stroke_max):.6g} mm, "
        f"home height {to_mm(geom.home_height):.9g} mm, arrangement {geom.arrangement}. Do not edit. -->\n",
        f'<robot name="{robot_name(geom)}">\n',
        '  <link name="base">\n',
        _inertial(inert["base"]),
        f'    <visual name="base_plate_visual"><origin xyz="0 0 {_f(-BASE_THICKNESS / 2)}"/><geometry>'
        f'<cylinder radius="{_f(geom.base_radius + 3 * r)}" length="{_f(BASE_THICKNESS)}"/></geometry>'
        '<material name="base_mat"><color rgba="0.55 0.55 0.6 1"/></material></visual>\n',
        f'    <collision name="base_plate_collision"><origin xyz="0 0 {_f(-BASE_THICKNESS / 2 - 1e-4)}"/><geometry>'
        f'<cylinder radius="{_f(geom.base_radius + 3 * r)}" length="{_f(BASE_THICKNESS)}"/></geometry></collision>\n',
        "  </link>\n",
        '  <link name="platform">\n',
        _inertial(inert["platform"]),
        f'    <visual name="platform_plate_visual"><origin xyz="0 0 {_f(geom.platform_thickness / 2 + r)}"/><geometry>'
        f'<cylinder radius="{_f(geom.platform_radius)}" length="{_f(geom.platform_thickness)}"/></geometry>'
        '<material name="platform_mat"><color rgba="0.85 0.5 0.2 1"/></material></visual>\n',
        f'    <collision name="platform_plate_collision"><origin xyz="0 0 {_f(geom.platform_thickness / 2 + r)}"/>'
        f'<geometry><cylinder radius="{_f(geom.platform_radius)}" length="{_f(geom.platform_thickness)}"/>'
        "</geometry></collision>\n",
        "  </link>\n",
        f'  <joint name="{PLATFORM_JOINT}" type="floating"><parent link="base"/><child link="platform"/>'
        '<origin xyz="0 0 0" rpy="0 0 0"/></joint>\n',
    ]
    rpys = matrix_to_rpy(geom.frame1_rotations)
    lo, hi = geom.stroke_min - l0, geom.stroke_max - l0
    ur = geom.u_joint_range if math.isfinite(geom.u_joint_range) else math.pi / 2
    tr = geom.torsion_range if math.isfinite(geom.torsion_range) else math.pi
    for k in range(3):
        i = k + 1
        b_pt = geom.base_points[k]
        a_pt = geom.platform_points[k]
        th2h = float(geom.theta2_home[k])
        names = [f"leg{i}_link{j}" for j in range(1, 7)]
        out.append(f"  <!-- leg {i} -->\n")
        for j, name in enumerate(names, start=1):
            out.append(f'  <link name="{name}">\n')
            out.append(_inertial(inert[name]))
            if j == 3:
                out.append(_cylinder_x(f"leg{i}_housing", seg["start"], seg["housing_end"], r, "0.3 0.4 0.7 1"))
            elif j == 4:
                out.append(_cylinder_x(f"leg{i}_rod", l0 - seg["rod_length"], l0 - seg["start"],
                                       ROD_RADIUS_FRACTION * r, "0.8 0.8 0.85 1"))
            out.append("  </link>\n")
        joints = [
            ("theta1", "base", names[0], _vec(b_pt), _vec(rpys[k]), -ur, ur),
            ("theta2", names[0], names[1], "0 0 0", f"0 0 {_f(th2h)}", -ur, ur),
            ("theta3", names[1], names[2], "0 0 0", "0 0 0", -tr, tr),
            ("d", names[2], names[3], "0 0 0", "0 0 0", lo, hi),
            ("theta5", names[3], names[4], f"{_f(l0)} 0 0", "0 0 0", -ur, ur),
            ("theta6", names[4], names[5], "0 0 0", f"0 0 {_f(-th2h)}", -ur, ur),
        ]
        for suffix, parent, child, xyz, rpy, lower, upper in joints:
            jtype, axis = chain.JOINT_TYPE[suffix], chain.axis_xyz(suffix)
            out.append(
                f'  <joint name="{joint_name(i, suffix)}" type="{jtype}"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                f'<limit lower="{_f(lower)}" upper="{_f(upper)}" effort="1000" velocity="10"/></joint>\n'
            )
        out.append(f'  <link name="closedloop{i}_A">\n{_inertial(inert[f"closedloop{i}_A"])}  </link>\n')
        out.append(
            f'  <joint name="closedloop{i}_A_joint" type="fixed"><parent link="{names[5]}"/>'
            f'<child link="closedloop{i}_A"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>\n'
        )
        out.append(f'  <link name="closedloop{i}_B">\n{_inertial(inert[f"closedloop{i}_B"])}  </link>\n')
        out.append(
            f'  <joint name="closedloop{i}_B_joint" type="fixed"><parent link="platform"/>'
            f'<child link="closedloop{i}_B"/><origin xyz="{_vec(a_pt)}" rpy="{_vec(rpys[k])}"/></joint>\n'
        )
    out.append("</robot>\n")
    return "".join(out)


def sidecar_dict(geom: Geometry) -> dict[str, Any]:
    """The closure sidecar content (names the closure frame pairs and their type)."""
    return {
        "robot": robot_name(geom),
        "geometry": geom.to_toml_dict(),
        "closures": [
            {"name": f"closure{i}", "frame_a": f"closedloop{i}_A", "frame_b": f"closedloop{i}_B", "type": "6d"}
            for i in (1, 2, 3)
        ],
        "actuated": [joint_name(i, "d") for i in (1, 2, 3)],
        "torsion": [joint_name(i, "theta3") for i in (1, 2, 3)],
        "platform_joint": PLATFORM_JOINT,
    }


def generate_sidecar(geom: Geometry) -> str:
    """The YAML sidecar of ``geom`` as a string; deterministic."""
    header = (
        f"# Loop closures of {robot_name(geom)}.urdf (Extended-URDF sidecar), generated by upu_mb.kinematics.urdf.\n"
        "# Each closure pairs a frame on a leg's last link with a frame on the platform; type 6d = full\n"
        "# rigid closure (pinocchio.FrameAnchorConstraintModel).\n"
    )
    return header + yaml.safe_dump(sidecar_dict(geom), sort_keys=False, default_flow_style=False)


def write_urdf(geom: Geometry, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``<name>.urdf`` and ``<name>_closures.yaml`` into ``out_dir`` atomically; returns both paths.

    Raises:
        InputError: if the directory cannot be created or written.
    """
    d = Path(out_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
        urdf_path = d / f"{geom.name}.urdf"
        side_path = d / f"{geom.name}{SIDECAR_SUFFIX}"
        for path, text in ((urdf_path, generate_urdf(geom)), (side_path, generate_sidecar(geom))):
            write_text(path, text)  # atomic: a reader never sees a half-written file
    except OSError as exc:
        raise InputError(f"cannot write URDF to {str(d)!r}: {exc.strerror}") from exc
    return urdf_path, side_path


def _yaml_error_line(exc: yaml.YAMLError) -> str:
    """A YAML error on one line: ``line L, column C: problem``."""
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return f"{where}{' '.join(str(problem).split())}"


def _sidecar_str(value: object, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ModelMismatch(f"closure sidecar: {what} must be a non-empty string, got {_brief(value)}")
    return value


def _brief(value: object) -> str:
    r = f"{type(value).__name__} {value!r}"
    return r if len(r) <= 80 else r[:68] + "...(truncated)"


def read_sidecar(text: str) -> dict[str, Any]:
    """Parse and check a closure sidecar (every key's type, so that nothing malformed reaches Pinocchio).

    Raises:
        ModelMismatch: malformed YAML (one line with line/column) or a missing/invalid field (named).
    """
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ModelMismatch(f"closure sidecar is not valid YAML: {_yaml_error_line(exc)}") from None
    except RecursionError:
        raise ModelMismatch("closure sidecar is not valid YAML: nested too deeply") from None
    if not isinstance(data, dict) or "closures" not in data or "robot" not in data:
        raise ModelMismatch("closure sidecar must be a mapping with keys 'robot' and 'closures'")
    _sidecar_str(data["robot"], "'robot'")
    closures = data["closures"]
    if not isinstance(closures, list) or not closures:
        raise ModelMismatch(f"closure sidecar: 'closures' must be a non-empty list, got {_brief(closures)}")
    for k, c in enumerate(closures):
        if not isinstance(c, dict) or not {"frame_a", "frame_b", "type"} <= set(c):
            raise ModelMismatch(f"closure sidecar: each closure needs frame_a, frame_b, type; got {_brief(c)}")
        for key in ("frame_a", "frame_b", "type"):
            _sidecar_str(c[key], f"closure {k + 1} '{key}'")
        if "name" in c:
            _sidecar_str(c["name"], f"closure {k + 1} 'name'")
        if c["type"] not in ("6d", "3d"):
            raise ModelMismatch(f"closure sidecar: closure type must be '6d' or '3d', got {c['type']!r}")
    if "geometry" in data:
        g = data["geometry"]
        if not isinstance(g, dict):
            raise ModelMismatch(f"closure sidecar: 'geometry' must be a mapping of TOML keys, got {_brief(g)}")
        for key, val in g.items():
            if not isinstance(key, str) or isinstance(val, bool) or not isinstance(val, (str, int, float)):
                raise ModelMismatch(f"closure sidecar: geometry key {key!r} must be a number or a string, "
                                    f"got {_brief(val)}")
            if isinstance(val, int) and not -1e300 < val < 1e300:
                raise ModelMismatch(f"closure sidecar: geometry key {key!r} is out of range, got {_brief(val)}")
    return data


def home_closure_error(geom: Geometry) -> float:
    """Max distance [m] between the closure frame pairs at home from the generated transforms (self-check)."""
    rots = geom.frame1_rotations
    err = 0.0
    for k in range(3):
        a_world = geom.base_points[k] + geom.home_length * (rots[k] @ np.array(
            [math.cos(geom.theta2_home[k]), math.sin(geom.theta2_home[k]), 0.0]))
        err = max(err, float(np.linalg.norm(a_world - (geom.home_position + geom.platform_points[k]))))
    return err
