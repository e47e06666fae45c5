"""Tests of upu_mb.viewer: self-contained meshcat HTML (no network), animation, server clean-up, PNG."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest
import umsgpack

from upu_mb.errors import InputError, PoseUnreachable
from upu_mb.trajectory import shape_path
from upu_mb.viewer import external_urls, render_png, scene_html, write_html

P = np.array([0.0, 0.0, 0.13])


def _commands(html: str) -> list[dict]:
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_pose_html_self_contained(prototype) -> None:  # type: ignore[no-untyped-def]
    html = scene_html(prototype, position=P)
    assert external_urls(html) == []
    assert "MeshCat.Viewer" in html
    cmds = _commands(html)
    objs = {c["path"] for c in cmds if c["type"] == "set_object"}
    assert "/meshcat/upu/platform" in objs and "/meshcat/upu/leg3_rod" in objs
    tf = next(c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat/upu/platform")
    m = np.array(tf["matrix"]).reshape(4, 4).T  # column-major
    np.testing.assert_allclose(m[:3, 3], P + np.array([0, 0, 0.011]), atol=1e-12)


def test_external_urls_detects_network() -> None:
    assert external_urls('<script src="https://cdn.example.com/x.js"></script>')
    assert external_urls("<img src='//example.com/a.png'>")
    assert external_urls('<svg xmlns="http://www.w3.org/2000/svg"></svg>') == []


def test_path_animation(prototype, tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = shape_path("circle", P, 0.04, "xy", 12)
    out = write_html(tmp_path / "anim.html", prototype, path=path.points)
    html = out.read_text()
    anim = [c for c in _commands(html) if c["type"] == "set_animation"]
    assert len(anim) == 1 and len(anim[0]["animations"]) >= 7


def test_server_mode_cleans_up(prototype, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import upu_mb.viewer as v

    procs = []
    real = v._new_visualizer

    def spy(server: bool):  # type: ignore[no-untyped-def]
        vis = real(server)
        procs.append(vis.window.server_proc)
        return vis

    monkeypatch.setattr(v, "_new_visualizer", spy)
    html = scene_html(prototype, position=P, server=True)
    assert external_urls(html) == [] and "MeshCat.Viewer" in html
    assert procs and procs[0].poll() is not None  # the loopback server was killed


def test_png(prototype, tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = render_png(tmp_path / "v.png", prototype, P, shape_path("square", P, 0.03, "xy", 20).points)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bad_view_input(prototype, tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="exactly one"):
        scene_html(prototype)
    with pytest.raises(InputError, match="exactly one"):
        scene_html(prototype, position=P, path=np.array([P, P]))
    with pytest.raises(InputError, match=r"\.html"):
        write_html(tmp_path / "x.png", prototype, position=P)
    with pytest.raises(PoseUnreachable):
        scene_html(prototype, position=[0.3, 0.0, 0.1])
