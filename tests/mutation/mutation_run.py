"""Hand-made mutation run on the core formulas (issue 10, "Done when").

Each mutant is a small plausible textual bug in one core formula. For every mutant the script copies
the package, the tests and ``pyproject.toml`` to a fresh temporary directory, applies the patch there
(the working tree is never modified, so no mutant can be left applied), runs the test files that cover
that module and records whether the mutant was *killed* (some test failed) or *survived*.

Usage (from the repository root; about 1-3 min per mutant on a busy 2-core machine)::

    PYTHONPATH=$PWD .venv/bin/python tests/mutation/mutation_run.py            # all mutants
    PYTHONPATH=$PWD .venv/bin/python tests/mutation/mutation_run.py -k hoeff   # names containing 'hoeff'
    PYTHONPATH=$PWD .venv/bin/python tests/mutation/mutation_run.py --list

Not collected by pytest (the file name does not start with ``test_``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Mutant:
    """One textual mutation: replace the unique occurrence of ``old`` by ``new`` in ``path``."""

    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]


B = "upu_mb/clearance/bounds.py"
S = "upu_mb/properties/stiffness.py"
CF = "upu_mb/kinematics/closed_form.py"
SG = "upu_mb/properties/singularity.py"
WS = "upu_mb/properties/workspace.py"
BA = "upu_mb/kinematics/batch.py"
TBA = ("tests/kinematics/test_batch.py",)
TB = ("tests/clearance/test_bounds.py",)
MC = "upu_mb/clearance/montecarlo.py"
TMC = ("tests/clearance/test_montecarlo.py", "tests/clearance/test_bounds.py")
TCL = ("tests/clearance/test_bounds.py", "tests/clearance/test_model.py", "tests/clearance/test_design.py")
TS = ("tests/properties/test_stiffness.py",)

MUTANTS: tuple[Mutant, ...] = (
    # ---- item 25
    Mutant("abs_sum_rot_norm_closed_loop", B, "per_source_norm_max(em.serial[ROT], em.spec)",
           "per_source_norm_max(em.closed_loop[ROT], em.spec)", TB),
    Mutant("hoeffding_no_factor_2", B, "np.sqrt(2.0 * math.log(2.0 / 0.01)", "np.sqrt(math.log(2.0 / 0.01)", TB),
    Mutant("p99_z_1960", B, "Z99 = 2.5758293035489", "Z99 = 1.959963984540054", TCL),
    Mutant("bracket_max_times_cos", B, "sweep_max / math.cos(gamma)", "sweep_max * math.cos(gamma)", TB),
    Mutant("payload_moment_sign", S, "np.cross(off, force)", "np.cross(force, off)", TS),
    Mutant("theta6_hinge_zero", S, "kq = np.array([ku, ku, kt, ka, ku, ku])",
           "kq = np.array([ku, ku, kt, ka, ku, 0.0])", TS),
    # ---- statistics: RSS variance constants, Hoeffding alpha, Chebyshev k, disk sampling
    Mutant("var_interval_c2_over_2", B, 'v = s.size**2 / 3.0 if distribution == "uniform"',
           'v = s.size**2 / 2.0 if distribution == "uniform"', TCL),
    Mutant("var_disk_r2_over_3", B, 'v = s.size**2 / 4.0 if distribution == "uniform"',
           'v = s.size**2 / 3.0 if distribution == "uniform"', TCL),
    Mutant("var_ball_r2_over_4", B, 'v = s.size**2 / 5.0 if distribution == "uniform"',
           'v = s.size**2 / 4.0 if distribution == "uniform"', TCL),
    Mutant("hoeffding_alpha_one_sided", B, "math.log(2.0 / 0.01)", "math.log(1.0 / 0.01)", TB),
    Mutant("chebyshev_k_3", B, "mom.max, 10.0 * std", "mom.max, 3.0 * std", TB),
    Mutant("disk_sample_accept_half", MC, "ok = p0 * p0 + p1 * p1 <= 1.0", "ok = p0 * p0 + p1 * p1 <= 0.5", TMC),
    Mutant("box_sample_half_width", MC, "s0[k] = 2.0 * _u53(_mix(h)) - 1.0", "s0[k] = _u53(_mix(h)) - 0.5", TMC),
    # ---- support functions / norm bracket
    Mutant("box_support_no_abs", B, "out = np.abs(g) @ lay.box_weight if lay.has_box",
           "out = g @ lay.box_weight if lay.has_box", TCL),
    Mutant("hemisphere_gamma_half_step", B, "return d, 0.5 * (th[1] + ph[1])", "return d, 0.25 * (th[1] + ph[1])",
           TB),
    # ---- closed-form IK / Jacobian
    Mutant("full_jacobian_cross_order", CF, "return np.concatenate([u, np.cross(ra, u)], axis=-1)",
           "return np.concatenate([u, np.cross(u, ra)], axis=-1)",
           ("tests/kinematics/test_closed_form.py", "tests/kinematics/test_batch.py",
            "tests/properties/test_sensitivity.py")),
    Mutant("ik_rotation_transposed", CF, 'return pos[:, None, :] + np.einsum("nij,kj->nki", r, geom.platform_points)',
           'return pos[:, None, :] + np.einsum("nji,kj->nki", r, geom.platform_points)',
           ("tests/kinematics/test_closed_form.py", "tests/kinematics/test_batch.py")),
    # ---- stiffness assembly
    Mutant("leg_jacobian_lever_sign", S, "lever = pos[:, None, None, :] - origin",
           "lever = origin - pos[:, None, None, :]", TS),
    Mutant("stiffness_assembly_transpose", S, 'np.einsum("nlji,j,nljk->nlik", jinv, kq, jinv)',
           'np.einsum("nlij,j,nljk->nlik", jinv, kq, jinv)', TS),
    # ---- singularity measures
    Mutant("rot_closed_form_3_4_to_1_2", SG, "return pos[:, 2] * s * (3.0 * geom.radius_difference**2 - 0.75 * rho2)",
           "return pos[:, 2] * s * (3.0 * geom.radius_difference**2 - 0.5 * rho2)",
           ("tests/properties/test_singularity.py",)),
    Mutant("cylinder_radius_delta", SG, "    return 2.0 * geom.radius_difference\n",
           "    return geom.radius_difference * math.sqrt(3.0)\n",
           ("tests/properties/test_singularity.py", "tests/paper/test_claims.py")),
    # ---- workspace stroke test
    Mutant("stroke_mask_any_leg", WS, "        ok &= cf.within_stroke_squared(geom, (pos[:, 0]",
           "        ok |= cf.within_stroke_squared(geom, (pos[:, 0]",
           ("tests/properties/test_workspace.py", "tests/properties/test_sections.py")),
    Mutant("stroke_grid_max_shrunk", CF, "(l2 <= (geom.stroke_max + STROKE_TOL) ** 2)",
           "(l2 <= 0.98 * (geom.stroke_max + STROKE_TOL) ** 2)",
           ("tests/properties/test_workspace.py", "tests/properties/test_sections.py")),
    # ---- issue 11: the one-pose fast paths
    Mutant("cf_m21_sign", CF, "m21 = s1 * rel[..., 0, 1] + c1 * rel[..., 2, 1]",
           "m21 = -s1 * rel[..., 0, 1] + c1 * rel[..., 2, 1]",
           ("tests/kinematics/test_closed_form.py", "tests/kinematics/test_solver.py")),
    Mutant("principal_platform_half_turn", "upu_mb/kinematics/solver.py",
           "b = abs(_wrap1(j[k][4] - h[k])) - 0.5 * math.pi", "b = abs(_wrap1(j[k][4] - h[k])) - math.pi",
           ("tests/kinematics/test_solver.py",)),
    Mutant("newton_reuse_too_early", "upu_mb/kinematics/solver.py", "REUSE_BELOW = 1e-5", "REUSE_BELOW = 1e-1",
           ("tests/kinematics/test_solver.py",)),
    Mutant("orthonormality_term_dropped", "upu_mb/rotations.py", "abs(a * b + d * e + g * h)", "abs(a * b + d * e)",
           ("tests/test_rotations.py",)),
    Mutant("within_stroke_tolerance_inward", CF, "return (ln >= geom.stroke_min - STROKE_TOL)",
           "return (ln >= geom.stroke_min + STROKE_TOL)",
           ("tests/properties/test_workspace.py", "tests/kinematics/test_closed_form.py")),
    # ---- compiled batch kernels: the polynomial atan2 and the fused 6-DOF algebra
    Mutant("atan2_octant_swap_sign", BA, "        k = 2.0 - k", "        k = 2.0 + k", TBA),
    Mutant("atan2_pi4_low_part_dropped", BA, "_PIO4_LO = 3.061616997868383e-17", "_PIO4_LO = 0.0", TBA),
    Mutant("pose_kernel_cross_product_sign", BA, "e1x = e2y * uz - e2z * uy", "e1x = e2y * uz + e2z * uy", TBA),
)


def _copy_tree(dst: Path, root: Path = ROOT) -> None:
    ign = shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis", ".pytest_cache")
    for d in ("upu_mb", "tests", "urdf", "tools"):
        if (root / d).exists():
            shutil.copytree(root / d, dst / d, ignore=ign)
    shutil.copy2(root / "pyproject.toml", dst / "pyproject.toml")


def apply(m: Mutant, dst: Path) -> None:
    """Apply ``m`` to the copy in ``dst``; the original text must occur exactly once."""
    f = dst / m.path
    text = f.read_text(encoding="utf-8")
    n = text.count(m.old)
    if n != 1:
        raise SystemExit(f"mutant {m.name}: expected 1 occurrence of the original text in {m.path}, found {n}")
    f.write_text(text.replace(m.old, m.new), encoding="utf-8")


def run(m: Mutant, python: str, timeout: float, root: Path = ROOT) -> tuple[str, float, str]:
    """('killed' | 'survived' | 'timeout', seconds, last output line) for one mutant."""
    with tempfile.TemporaryDirectory(prefix=f"mut-{m.name}-") as tmp:
        dst = Path(tmp)
        _copy_tree(dst, root)
        apply(m, dst)
        env = {**os.environ, "PYTHONPATH": str(dst), "NUMBA_CACHE_DIR": str(dst / ".numba")}
        t0 = time.perf_counter()
        try:
            r = subprocess.run([python, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *m.tests],
                               cwd=dst, env=env, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return "timeout", time.perf_counter() - t0, ""
        dt = time.perf_counter() - t0
        last = (r.stdout.strip().splitlines() or [""])[-1]
        return ("survived" if r.returncode == 0 else "killed"), dt, last


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("-k", default="", help="run only mutants whose name contains one of these (comma-separated)")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--timeout", type=float, default=900.0)
    ap.add_argument("--root", type=Path, default=ROOT,
                    help="source tree to copy (default: this checkout), e.g. an exported older commit")
    a = ap.parse_args(argv)
    sel = [m for m in MUTANTS if any(k in m.name for k in a.k.split(","))]
    # every mutant must apply to the current source (catches a stale mutant after a refactor)
    for m in MUTANTS:
        if (a.root / m.path).read_text(encoding="utf-8").count(m.old) != 1:
            raise SystemExit(f"mutant {m.name}: original text not found exactly once in {m.path}")
    if a.list:
        for m in sel:
            print(f"{m.name:34s} {m.path}: {m.old!r} -> {m.new!r}")
        return 0
    killed = 0
    for m in sel:
        res, dt, last = run(m, a.python, a.timeout, a.root)
        killed += res == "killed"
        print(f"{res:9s} {m.name:34s} {dt:6.1f} s  {last}", flush=True)
    print(f"killed {killed} of {len(sel)} mutants")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
