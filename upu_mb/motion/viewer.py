"""3-D view of the mechanism (paper Fig. 15): meshcat scene / animation exported as self-contained HTML,
and a static matplotlib PNG for reports.

The meshcat scene is built with meshcat's own ``Visualizer`` API (geometry, transforms, animation)
and exported with meshcat's static-HTML format (the same page ``Visualizer.static_html()`` returns:
the bundled ``main.min.js`` inlined and every scene command embedded as a base64 msgpack
``data:`` URI). By default no server is started: :class:`RecordingWindow` stands in for meshcat's
ZMQ window and keeps the scene tree itself. ``server=True`` uses a real meshcat server on loopback
(``vis.static_html()``) and kills it afterwards. The HTML needs no network (checked by
:func:`external_urls`).

Bodies are drawn from the URDF collision geometry (:mod:`upu_mb.motion.collision`): base and platform
discs, leg housings and rods, the base triangle as a line; positions in metres, base frame O(XYZ).
Any pose can be drawn: a platform rotation ``R`` (base frame; default identity, the nominal
translating 3-UPU) tilts the platform disc and moves the leg ends to ``A_i = p + R a_i`` — the
backlash case, where the connectors' θ3 is free. θ3 itself turns the housings and rods about their
own (symmetry) axes and is therefore not visible.
"""

from __future__ import annotations

import base64
import re
from collections.abc import Iterator
from pathlib import Path as FsPath
from typing import Any

import numpy as np
import umsgpack
from numpy.typing import ArrayLike, NDArray

from upu_mb.errors import InputError
from upu_mb.fileio import atomic_path, write_text
from upu_mb.geometry import Geometry
from upu_mb.kinematics import closed_form as cf
from upu_mb.motion.collision import BodyModel, as_rotations, body_model, cylinder_endpoints, platform_disc_transform
from upu_mb.rotations import matrix_to_rpy, validate_positions
from upu_mb.units import to_deg, to_mm

F64 = NDArray[np.float64]
_URL = re.compile(r"""(?:src|href)\s*=\s*["']?(https?:)?//|https?://(?!www\.w3\.org)[\w.-]+""", re.I)


class RecordingWindow:
    """A stand-in for meshcat's ViewerWindow: records commands into a scene tree, no server."""

    def __init__(self) -> None:
        self.objects: dict[str, bytes] = {}
        self.transforms: dict[str, bytes] = {}
        self.properties: dict[str, list[bytes]] = {}
        self.animation: bytes | None = None

    def send(self, command: Any) -> None:
        """Record a meshcat command (``command.lower()`` packed with msgpack, as the server does)."""
        data = command.lower()
        packed = umsgpack.packb(data)
        kind, path = data["type"], data["path"]
        if kind == "set_object":
            self.objects[path] = packed
            self.properties.pop(path, None)
        elif kind == "set_transform":
            self.transforms[path] = packed
        elif kind == "set_property":
            self.properties.setdefault(path, []).append(packed)
        elif kind == "set_animation":
            self.animation = packed
        elif kind == "delete":
            for d in (self.objects, self.transforms, self.properties):
                for k in [k for k in d if k.startswith(path)]:
                    del d[k]

    def _blobs(self) -> Iterator[bytes]:
        for path in sorted(set(self.objects) | set(self.transforms) | set(self.properties)):
            if path in self.objects:
                yield self.objects[path]
            yield from self.properties.get(path, [])
            if path in self.transforms:
                yield self.transforms[path]
        if self.animation is not None:
            yield self.animation

    def get_scene(self, title: str = "upu_mb 3-UPU") -> str:
        """The static HTML page (meshcat's format); ``title`` (user text, e.g. the geometry name) is escaped.
        The scene commands are base64 (no user text reaches the page unencoded)."""
        import html
        from importlib import resources

        js = resources.files("meshcat").joinpath("viewer", "dist", "main.min.js").read_text(encoding="utf-8")
        cmds = "".join(
            'fetch("data:application/octet-binary;base64,{}").then(res => res.arrayBuffer())'
            ".then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n".format(
                base64.b64encode(b).decode("ascii"))
            for b in self._blobs()
        )
        return ("<!DOCTYPE html>\n<html><head><meta charset=utf-8><title>" + html.escape(title, quote=True)
                + "</title></head><body>"
                '<div id="meshcat-pane"></div><script>' + js + "</script><script>"
                'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n' + cmds +
                "</script><style>body {margin: 0;} #meshcat-pane {width: 100vw; height: 100vh; overflow: hidden;}"
                "</style></body></html>\n")

    def close(self) -> None:
        """Nothing to release."""


def external_urls(html: str) -> list[str]:
    """Network references (http(s) URLs other than XML namespaces, protocol-relative src/href) in ``html``."""
    return [m.group(0) for m in _URL.finditer(html)]


def _cyl_transform(p: F64, q: F64) -> F64:
    """Homogeneous transform placing meshcat's Y-axis cylinder (centred) on segment p -> q."""
    axis = q - p
    y = axis / np.linalg.norm(axis)
    x = np.cross(y, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-9:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = 0.5 * (p + q)
    return t


_Y_TO_Z = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)  # meshcat Y-axis disc -> Z-axis disc


def _pose_transforms(bm: BodyModel, position: F64, rotation: F64 | None = None) -> dict[str, F64]:
    """meshcat transforms (4, 4) of the moving bodies at one pose: position (3,) [m], rotation (3, 3) or None."""
    rot = None if rotation is None else rotation[None]
    p, q, _ = cylinder_endpoints(bm, position[None], rot)
    out = {c.name: _cyl_transform(p[0, k], q[0, k]) for k, c in enumerate(bm.cylinders)}
    t = platform_disc_transform(bm, position[None], rot)[0]
    t[:3, :3] = t[:3, :3] @ _Y_TO_Z
    out["platform"] = t
    return out


def _poses(geom: Geometry, src: ArrayLike, rotation: ArrayLike | None) -> tuple[F64, F64 | None]:
    """Validated positions (N, 3) and rotations (N, 3, 3) or None, checked inside the leg strokes."""
    pts = validate_positions(src)  # the one validator: finite, above the base plane
    rots = as_rotations(rotation, len(pts))
    cf.check_pose(geom, pts, rots)
    return pts, rots


def build_scene(vis: Any, geom: Geometry, position: F64, rotation: F64 | None = None) -> None:
    """Draw the mechanism at ``position`` [m] (platform rotation ``rotation`` (3, 3), default identity)
    into a meshcat ``Visualizer``."""
    import meshcat.geometry as mg

    bm = body_model(geom)
    root = vis["upu"]
    base = np.eye(4)
    base[:3, :3] = _Y_TO_Z
    base[2, 3] = bm.base.z_offset
    root["base"].set_object(mg.Cylinder(2 * bm.base.half_height, bm.base.radius),
                            mg.MeshLambertMaterial(color=0x8C8C99, opacity=0.8))
    root["base"].set_transform(base)
    root["platform"].set_object(mg.Cylinder(2 * bm.platform.half_height, bm.platform.radius),
                                mg.MeshLambertMaterial(color=0xD98033))
    for c in bm.cylinders:
        color = 0x4D66B3 if c.kind == "housing" else 0xCCCCD9
        root[c.name].set_object(mg.Cylinder(c.s1 - c.s0, c.radius), mg.MeshLambertMaterial(color=color))
    for name, t in _pose_transforms(bm, position, rotation).items():
        root[name].set_transform(t)
    pts = np.vstack([geom.base_points, geom.base_points[:1]]).T
    root["base_triangle"].set_object(mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=0x222222)))


def _new_visualizer(server: bool) -> Any:
    import meshcat

    if server:
        return meshcat.Visualizer()
    return meshcat.Visualizer(window=RecordingWindow())


def _close(vis: Any, server: bool) -> None:
    if server:
        proc = getattr(vis.window, "server_proc", None)
        if proc is not None:
            proc.kill()
            proc.wait(timeout=10)


def scene_html(geom: Geometry, position: ArrayLike | None = None, path: ArrayLike | None = None,
               fps: int = 30, server: bool = False, rotation: ArrayLike | None = None) -> str:
    """Self-contained HTML of the mechanism at a pose, or animated along a path (N, 3) [m].

    Args:
        rotation: platform rotation(s) in the base frame: (3, 3) for the pose or for every path
            sample, or (N, 3, 3) per path sample; default identity (pure translation).

    Raises:
        InputError: both or neither of ``position`` and ``path`` given, bad shapes, a matrix that is
            not a rotation.
        PoseUnreachable: a pose needs a leg length outside the stroke (leg, length and stroke named).
        JointLimitExceeded: a pose needs a passive joint beyond the geometry's range.
    """
    from meshcat.animation import Animation

    if (position is None) == (path is None):
        raise InputError("give exactly one of a pose (position) or a path to view")
    src = position if path is None else path
    assert src is not None
    pts, rots = _poses(geom, src, rotation)
    if not isinstance(fps, int) or fps < 1:
        raise InputError(f"fps must be a positive integer, got {fps!r}")
    vis = _new_visualizer(server)
    try:
        build_scene(vis, geom, pts[0], None if rots is None else rots[0])
        if len(pts) > 1:
            bm = body_model(geom)
            anim = Animation(default_framerate=fps)
            for k, p in enumerate(pts):
                with anim.at_frame(vis, k) as frame:
                    for name, t in _pose_transforms(bm, p, None if rots is None else rots[k]).items():
                        frame["upu"][name].set_transform(t)
            vis.set_animation(anim, play=True, repetitions=0)
        return str(vis.static_html()) if server else vis.window.get_scene(title=f"upu_mb 3-UPU: {geom.name}")
    finally:
        _close(vis, server)


def write_html(out: str | FsPath, geom: Geometry, position: ArrayLike | None = None,
               path: ArrayLike | None = None, server: bool = False, rotation: ArrayLike | None = None) -> FsPath:
    """Write :func:`scene_html` (``rotation`` as there) to ``out`` (.html). Raises InputError if it cannot
    be written."""
    o = FsPath(out)
    if o.suffix.lower() != ".html":
        raise InputError(f"view output must be an .html file, got {str(o)!r}")
    html = scene_html(geom, position, path, server=server, rotation=rotation)
    try:
        write_text(o, html, mkdir=True)
    except OSError as exc:
        raise InputError(f"cannot write {str(o)!r}: {exc.strerror}") from exc
    return o


def render_png(out: str | FsPath, geom: Geometry, position: ArrayLike, path: ArrayLike | None = None,
               title: str = "", rotation: ArrayLike | None = None) -> FsPath:
    """Static matplotlib 3-D rendering (legs as segments, base/platform triangles, optional path) [PNG].

    ``position`` (3,) [m] and ``rotation`` (3, 3) (base frame, default identity) give the drawn pose;
    ``path`` (N, 3) [m] is drawn as a polyline. Raises PoseUnreachable / InputError as :func:`scene_html`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts, rots = _poses(geom, position, rotation)
    if len(pts) != 1:
        raise InputError(f"render_png draws one pose: position must have shape (3,), got {np.shape(position)}")
    p = pts[0]
    b = to_mm(geom.base_points)
    a = cf.platform_points_world(geom, pts, rots)[0] * 1e3
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    for tri, col in ((b, "0.4"), (a, "tab:orange")):
        loop = np.vstack([tri, tri[:1]])
        ax.plot(loop[:, 0], loop[:, 1], loop[:, 2], color=col, lw=2)
    for k in range(3):
        ax.plot([b[k, 0], a[k, 0]], [b[k, 1], a[k, 1]], [b[k, 2], a[k, 2]], color="tab:blue", lw=4)
        ax.text(*b[k], f"B{k + 1}")
    if path is not None:
        pp = cf.as_positions(path) * 1e3
        ax.plot(pp[:, 0], pp[:, 1], pp[:, 2], color="tab:red", lw=1)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    allp = np.vstack([b, a])
    span = np.ptp(allp, axis=0)
    ax.set_box_aspect(tuple(np.maximum(span, 1.0)))
    if not title:
        title = f"{geom.name}: platform at ({to_mm(p[0]):.1f}, {to_mm(p[1]):.1f}, {to_mm(p[2]):.1f}) mm"
        if rots is not None:
            rpy = to_deg(matrix_to_rpy(rots[0]))
            title += f", rpy ({rpy[0]:.2f}, {rpy[1]:.2f}, {rpy[2]:.2f}) deg"
    ax.set_title(title)
    o = FsPath(out)
    try:
        with atomic_path(o, mkdir=True) as tmp:
            fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    except OSError as exc:
        raise InputError(f"cannot write {str(o)!r}: {exc.strerror or exc}") from exc
    finally:
        plt.close(fig)
    return o
