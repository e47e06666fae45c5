"""The compiled clearance map (upu_mb.clearance.map_kernel) and the chunked worst-case map.

References, independent of the code under test: the numpy path of ``batch_linear_map`` (batched LAPACK
QR / SVD / inverse on the full adjoints), the Pinocchio closed-loop model (``error_model``: the 18 × 24
closure Jacobian of the FrameAnchor constraints) and the support functions written out source by source
from their definitions (box: vertex enumeration; disk / ball: the maximising state on the boundary).
"""

from __future__ import annotations

import math
from itertools import product

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from upu_mb.clearance.bounds import (
    WorstCaseMap,
    component_worst,
    maximizer,
    per_source_norm_max,
    worst_case_map,
)
from upu_mb.clearance.model import ClearanceSource, ClearanceSpec, batch_linear_map, error_model, make_spec
from upu_mb.errors import InputError
from upu_mb.geometry import load_geometry
from upu_mb.kinematics.model import build_model

from helpers import random_workspace_poses

GEOM = load_geometry("prototype")
D = math.radians(0.05)
FULL = make_spec(D, D, 5e-6, 3e-6, 4e-6, D)  # 21 sources per leg kind mix, 72 coordinates


def _poses(seed: int, n: int, max_deg: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    return random_workspace_poses(GEOM, n, np.random.default_rng(seed), max_deg)


sizes = st.floats(min_value=0.0, max_value=1.0)


def _close_per_pose(x: np.ndarray, y: np.ndarray, rel: float) -> None:
    """|x - y| <= rel × (largest |y| of the same pose), pose = first axis."""
    scale = np.abs(y).reshape(len(y), -1).max(axis=1)
    err = np.abs(x - y).reshape(len(y), -1).max(axis=1)
    assert np.all(err <= rel * scale), f"max relative error {np.max(err / scale):.3e} > {rel:.1e}"


@st.composite
def specs(draw: st.DrawFn) -> ClearanceSpec:
    """A random mix of kinds, shapes and sizes (at least one source)."""
    vals = [draw(sizes) for _ in range(6)]
    if not any(v > 0 for v in vals):
        vals[0] = 0.5
    shape = draw(st.sampled_from(["disk", "box"]))
    legs = tuple(sorted(set(draw(st.lists(st.sampled_from([1, 2, 3]), min_size=1, max_size=3)))))
    ang, lin = math.radians(1.0), 1e-5
    return make_spec(vals[0] * ang, vals[1] * ang, vals[2] * lin, vals[3] * lin, vals[4] * lin, vals[5] * ang,
                     planar_shape=shape, legs=legs)


def _ball_spec() -> ClearanceSpec:
    """3-D sources (joint translations, balls and boxes) besides a torsion interval."""
    return ClearanceSpec((ClearanceSource(1, "theta3", "torsion", "interval", 1e-3),
                          ClearanceSource(1, "theta1", "joint_translation", "ball", 2e-6),
                          ClearanceSource(2, "theta6", "joint_translation", "box", 3e-6),
                          ClearanceSource(3, "d", "joint_translation", "ball", 1e-6),
                          ClearanceSource(3, "theta5", "hinge_tilt", "disk", 2e-4)))


# ----------------------------------------------------------------------------- compiled vs references
@settings(max_examples=25)
@given(seed=st.integers(0, 2**32 - 1), spec=specs(), max_deg=st.floats(0.0, 6.0))
def test_compiled_equals_numpy_path(seed: int, spec: ClearanceSpec, max_deg: float) -> None:
    pos, rot = _poses(seed, 9, max_deg)
    a = batch_linear_map(GEOM, pos, spec, rot, method="compiled")
    b = batch_linear_map(GEOM, pos, spec, rot, method="numpy")
    _close_per_pose(a.closed_loop, b.closed_loop, 1e-12)
    _close_per_pose(a.serial, b.serial, 1e-12)
    np.testing.assert_allclose(a.rcond, b.rcond, rtol=1e-10)  # same QR basis as LAPACK, accurate SVD
    np.testing.assert_allclose(a.rotational_measure, b.rotational_measure, rtol=0, atol=1e-13)


def test_compiled_with_ball_sources_equals_numpy_path() -> None:
    spec = _ball_spec()
    pos, rot = _poses(3, 20)
    a = batch_linear_map(GEOM, pos, spec, rot, method="compiled")
    b = batch_linear_map(GEOM, pos, spec, rot, method="numpy")
    np.testing.assert_allclose(a.closed_loop, b.closed_loop, rtol=0, atol=1e-12 * np.abs(b.closed_loop).max())
    np.testing.assert_allclose(a.serial, b.serial, rtol=0, atol=1e-15)


@pytest.fixture(scope="module")
def cm():
    return build_model(GEOM)


@settings(max_examples=8)
@given(seed=st.integers(0, 2**32 - 1))
def test_compiled_equals_pinocchio(cm, seed: int) -> None:
    """The closed form against the Pinocchio closed-loop model (another formulation: closure Jacobian)."""
    pos, rot = _poses(seed, 3)
    bm = batch_linear_map(GEOM, pos, FULL, rot, method="compiled")
    for k in range(len(pos)):
        em = error_model(cm, pos[k], FULL, rot[k])
        scale = np.abs(em.closed_loop).max()
        np.testing.assert_allclose(bm.closed_loop[k], em.closed_loop, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(bm.serial[k], em.serial, rtol=0, atol=1e-12)


def test_auto_method_threshold() -> None:
    """"auto" switches to the compiled kernel at COMPILED_MIN poses, with the numpy path's numbers."""
    from upu_mb.clearance import model

    pos, rot = _poses(11, model.COMPILED_MIN + 1)
    auto = batch_linear_map(GEOM, pos, FULL, rot)
    ref = batch_linear_map(GEOM, pos, FULL, rot, method="numpy")
    comp = batch_linear_map(GEOM, pos, FULL, rot, method="compiled")
    np.testing.assert_array_equal(auto.closed_loop, comp.closed_loop)
    _close_per_pose(auto.closed_loop, ref.closed_loop, 1e-12)


def test_singular_poses_give_nan_maps_in_both_paths() -> None:
    """Radial arrangement: on the Z axis the three leg couples are coplanar (constraint singularity)."""
    geom = load_geometry("prototype").with_arrangement("radial")
    pos = np.array([[0.0, 0.0, geom.home_height + 0.01], [0.02, 0.01, geom.home_height + 0.02]])
    for method in ("compiled", "numpy"):
        bm = batch_linear_map(geom, pos, FULL, method=method)
        assert bm.rcond[0] < 1e-14 and np.all(np.isnan(bm.closed_loop[0]))
        assert bm.rcond[1] > 1e-6 and np.all(np.isfinite(bm.closed_loop[1]))
        assert np.all(np.isfinite(bm.serial))


# ----------------------------------------------------------------------------- the chunked worst-case map
def _reference_worst(mat: np.ndarray, spec: ClearanceSpec) -> np.ndarray:
    """Σ_j max_{s_j ∈ S_j} e_kᵀ A_j s_j from the definition, source by source (…, 6, M) -> (…, 6)."""
    out = np.zeros(mat.shape[:-1])
    off = spec.offsets
    for k, src in enumerate(spec.sources):
        blk = mat[..., off[k]:off[k + 1]]
        if src.shape in ("interval", "box"):
            verts = np.array(list(product((-1.0, 1.0), repeat=src.dim))) * src.size
            out += np.einsum("...rm,vm->...rv", blk, verts).max(-1)
        else:  # the maximiser of gᵀs over ‖s‖ <= r is r g/‖g‖
            out += src.size * np.sqrt((blk**2).sum(-1))
    return out


@settings(max_examples=15)
@given(seed=st.integers(0, 2**32 - 1), spec=specs(), chunk=st.integers(1, 40))
def test_worst_case_map_equals_definition_any_chunk(seed: int, spec: ClearanceSpec, chunk: int) -> None:
    pos, rot = _poses(seed, 70)  # >= COMPILED_MIN: the compiled, fused path
    wm = worst_case_map(GEOM, pos, spec, rot, chunk=chunk)
    bm = batch_linear_map(GEOM, pos, spec, rot, method="numpy")
    _close_per_pose(wm.worst, _reference_worst(bm.closed_loop, spec), 1e-12)
    _close_per_pose(wm.serial_sum, _reference_worst(bm.serial, spec), 1e-12)
    np.testing.assert_allclose(wm.rcond, bm.rcond, rtol=1e-10)
    np.testing.assert_allclose(wm.rotational_measure, bm.rotational_measure, rtol=0, atol=1e-13)


def test_worst_case_map_independent_of_chunk_and_threads() -> None:
    pos, rot = _poses(5, 300)
    base = worst_case_map(GEOM, pos, FULL, rot, chunk=1024, threads=1)
    assert isinstance(base, WorstCaseMap) and base.worst.shape == (300, 6)
    for chunk in (1, 7, 64, 299):
        other = worst_case_map(GEOM, pos, FULL, rot, chunk=chunk, threads=2)
        np.testing.assert_array_equal(other.worst, base.worst)  # pose-by-pose kernel: bitwise the same
        np.testing.assert_array_equal(other.rcond, base.rcond)
    num = worst_case_map(GEOM, pos, FULL, rot, chunk=50, method="numpy", threads=2)
    np.testing.assert_allclose(num.worst, base.worst, rtol=1e-12)
    np.testing.assert_allclose(num.serial_sum, base.serial_sum, rtol=1e-12)


def test_worst_case_map_is_linear_in_the_sizes() -> None:
    """h_j is positively homogeneous: doubling every clearance doubles the worst case (exactly in binary)."""
    pos, rot = _poses(8, 80)
    one = worst_case_map(GEOM, pos, FULL, rot)
    two = worst_case_map(GEOM, pos, FULL.scaled(2.0), rot)
    np.testing.assert_allclose(two.worst, 2.0 * one.worst, rtol=1e-14)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"chunk": 0}, "chunk must be an integer >= 1"),
    ({"chunk": 2.5}, "chunk must be an integer >= 1"),
    ({"chunk": True}, "chunk must be an integer >= 1"),
    ({"threads": 0}, "threads must be an integer >= 1"),
    ({"method": "fast"}, "method must be"),
])
def test_worst_case_map_bad_inputs(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        worst_case_map(GEOM, GEOM.home_position[None], FULL, **kwargs)


def test_batch_map_bad_inputs() -> None:
    with pytest.raises(InputError, match="method must be"):
        batch_linear_map(GEOM, GEOM.home_position[None], FULL, method="jit")
    with pytest.raises(InputError, match="positions"):
        worst_case_map(GEOM, np.full((3, 3), np.nan), FULL)
    with pytest.raises(InputError, match="rotations must have shape"):
        worst_case_map(GEOM, np.zeros((2, 3)) + GEOM.home_position, FULL, np.eye(4))


def test_empty_batch() -> None:
    wm = worst_case_map(GEOM, np.empty((0, 3)), FULL)
    assert wm.worst.shape == (0, 6)


# ----------------------------------------------------------------------------- vectorised support functions
@settings(max_examples=30)
@given(seed=st.integers(0, 2**32 - 1), spec=specs())
def test_support_functions_equal_their_definitions(seed: int, spec: ClearanceSpec) -> None:
    rng = np.random.default_rng(seed)
    mat = rng.standard_normal((4, 6, spec.n_vars))
    np.testing.assert_allclose(component_worst(mat, spec), _reference_worst(mat, spec), rtol=1e-13)
    # the maximiser attains the support value and lies in the sets
    w = rng.standard_normal((4, 6))
    s = maximizer(mat, spec, w)
    np.testing.assert_allclose(np.einsum("nr,nrm,nm->n", w, mat, s),
                               component_worst(np.einsum("nr,nrm->nm", w, mat)[:, None, :], spec)[:, 0], rtol=1e-12)
    off = spec.offsets
    for k, src in enumerate(spec.sources):
        blk = s[:, off[k]:off[k + 1]]
        lim = np.abs(blk).max(-1) if src.shape in ("interval", "box") else np.linalg.norm(blk, axis=-1)
        assert np.all(lim <= src.size * (1 + 1e-12))


def test_per_source_norm_max_equals_definition() -> None:
    rng = np.random.default_rng(4)
    for spec in (FULL, _ball_spec(), make_spec(D, D, planar_shape="box")):
        mat = rng.standard_normal((5, 3, spec.n_vars))
        got = per_source_norm_max(mat, spec)
        off = spec.offsets
        for k, src in enumerate(spec.sources):
            blk = mat[..., off[k]:off[k + 1]]
            if src.shape in ("interval", "box"):
                verts = np.array(list(product((-1.0, 1.0), repeat=src.dim))) * src.size
                ref = np.linalg.norm(np.einsum("nrm,vm->nvr", blk, verts), axis=-1).max(-1)
            else:  # sup over the sphere of ‖B s‖ = r σ_max(B): dense sampling from below, SVD exact
                ref = src.size * np.array([np.linalg.svd(b, compute_uv=False)[0] for b in blk])
                u = rng.standard_normal((20000, src.dim))
                u /= np.linalg.norm(u, axis=1, keepdims=True)
                sampled = src.size * np.linalg.norm(np.einsum("nrm,vm->nvr", blk, u), axis=-1).max(-1)
                assert np.all(sampled <= ref * (1 + 1e-12)) and np.all(sampled >= ref * (1 - 1e-3))
            np.testing.assert_allclose(got[:, k], ref, rtol=1e-12)
