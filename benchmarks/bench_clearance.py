"""Benchmark of the clearance worst-case map and Monte Carlo (prints throughput and ratios; asserts nothing).

* closed-form worst-case map (issue 11 item 4), N = 10³, 10⁴, 10⁵ workspace poses (random sample of a
  2 mm grid), full clearance model (72 state coordinates): ours = :func:`worst_case_map` (compiled
  pose-by-pose kernel with the support functions fused in, chunks of 1024 poses, one thread per CPU)
  against the baseline a competent user writes: the same formulas in vectorised numpy (batched LAPACK
  QR / SVD / inverse over the full adjoints, support functions over whole arrays), chunked the same
  way (``worst_case_map(method="numpy")``), timed identically and interleaved (best and median of
  ``--repeats``); per-10⁴-pose time and the growth t(10⁴)/t(10³) (10 = linear). The kernel's compile
  time (empty numba cache, a fresh process) and its load-from-cache first call are measured in
  subprocesses and reported separately (``--no-compile`` skips them).
* worst-case map of >= 10,000 workspace poses x 6 components, full clearance model (torsion, U-joint
  play, hinge radial/axial, prismatic radial/torsion: 72 state coordinates):
  - closed form: vectorised batch linear map + support functions;
  - DPP + Clarabel: one compiled cvxpy problem (8 poses per solve), re-solved for every pose;
  - baseline: naive cvxpy, problem rebuilt from constants for every pose, timed on a subset and
    extrapolated (stated in the output).
  Both paths are cross-checked (closed form vs Pinocchio linear map on a subset; cvxpy vs closed form).
* Monte Carlo: clearance samples per second through the linear map.

Run: ``python benchmarks/bench_clearance.py [--only map|cvxpy|mc] [--repeats 5] [--poses N] [--cvxpy-poses N]``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cvxpy as cp
import numpy as np

from upu_mb.clearance.bounds import WorstCaseProblem, component_worst, sample_errors, worst_case_map
from upu_mb.clearance.design import workspace_points
from upu_mb.clearance.model import batch_linear_map, error_model, make_spec
from upu_mb.geometry import load_geometry
from upu_mb.kinematics.model import build_model


def naive_solve(a: np.ndarray, spec) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Rebuild and solve a cvxpy problem from constants for one pose (6 columns)."""
    z = cp.Variable((spec.n_vars, 6))
    sizes = np.concatenate([[s.size] * s.dim for s in spec.sources])
    g = (a * sizes).T
    g = g / np.abs(g).max(axis=0)
    cons = []
    off = spec.offsets
    for k, s in enumerate(spec.sources):
        blk = z[off[k]:off[k + 1], :]
        cons.append(cp.abs(blk) <= 1 if s.shape in ("interval", "box") else cp.norm(blk, 2, axis=0) <= 1)
    prob = cp.Problem(cp.Maximize(cp.sum(cp.multiply(g, z))), cons)
    prob.solve(solver=cp.CLARABEL)
    return np.asarray(z.value)


ROOT = Path(__file__).resolve().parents[1]
FIRST_CALL = """
import math, sys, time
t0 = time.perf_counter()
from upu_mb.clearance.bounds import worst_case_map
from upu_mb.clearance.design import workspace_points
from upu_mb.clearance.model import make_spec
from upu_mb.geometry import load_geometry
geom = load_geometry("prototype"); d = math.radians(0.05)
spec = make_spec(d, d, 5e-6, 3e-6, 4e-6, d); pts = workspace_points(geom, 0.01)[:100]
t1 = time.perf_counter(); worst_case_map(geom, pts, spec); t2 = time.perf_counter()
worst_case_map(geom, pts, spec); t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def _first_call(cache: str) -> tuple[float, float, float]:
    """(imports, first call, second call) [s] of a fresh process with ``NUMBA_CACHE_DIR=cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True, text=True, env=env, check=True)
    a, b, c = (float(x) for x in out.stdout.split())
    return a, b, c


def bench_map(repeats: int, sizes: tuple[int, ...], compile_time: bool) -> None:
    """Worst-case map: ours (compiled, fused) vs vectorised numpy of the same formulas, interleaved."""
    geom = load_geometry("prototype")
    d = math.radians(0.05)
    spec = make_spec(d, d, 5e-6, 3e-6, 4e-6, d)
    pts_all = workspace_points(geom, 0.002)
    rng = np.random.default_rng(0)
    load = os.getloadavg()
    print(f"== closed-form worst-case map: {spec.n_vars} clearance coordinates, 6 components, {repeats} repeats "
          f"interleaved; load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} on {os.cpu_count()} CPUs ==")
    if compile_time:
        with tempfile.TemporaryDirectory() as cache:
            imp, comp, warm = _first_call(cache)
            _, loaded, warm2 = _first_call(cache)
        print(f"first call, empty numba cache (fresh process): imports {imp:.2f} s, compile + 100 poses {comp:.1f} s "
              f"(then {warm * 1e3:.1f} ms); kernel loaded from the cache: {loaded:.2f} s (then {warm2 * 1e3:.1f} ms)")
    worst_case_map(geom, pts_all[:200], spec)  # kernel loaded (not timed)
    results: dict[int, dict[str, list[float]]] = {}
    for n in sizes:
        idx = rng.choice(len(pts_all), n, replace=n > len(pts_all))
        pts = pts_all[idx]
        runs: dict[str, list[float]] = {"ours": [], "ours 1 thread": [], "numpy": []}
        cpu: dict[str, list[float]] = {k: [] for k in runs}
        cases = {"ours": {}, "ours 1 thread": {"threads": 1}, "numpy": {"method": "numpy"}}
        reps = repeats if n <= 10_000 else max(1, repeats // 2)
        res = {}
        for _ in range(reps):  # round-robin: machine load hits all of them alike
            for name, kw in cases.items():
                t, c = time.perf_counter(), time.process_time()
                res[name] = worst_case_map(geom, pts, spec, **kw)  # type: ignore[arg-type]
                runs[name].append(time.perf_counter() - t)
                cpu[name].append(time.process_time() - c)
        diff = np.abs(res["ours"].worst - res["numpy"].worst).max() / np.abs(res["numpy"].worst).max()
        results[n] = runs
        print(f"N = {n:>7,}: " + "; ".join(
            f"{name} best {min(v):.4f} s / median {statistics.median(v):.4f} s "
            f"({min(v) / n * 1e4:.4f} s per 1e4)" for name, v in runs.items())
            + f"; numpy/ours {min(runs['numpy']) / min(runs['ours']):.1f}x best, "
            f"{statistics.median(runs['numpy']) / statistics.median(runs['ours']):.1f}x median; max |diff| "
            f"{diff:.1e} of the largest value")
        print(f"{'':>12} CPU time (process, all threads) per 1e4 poses, best: "
              + "; ".join(f"{name} {min(v) / n * 1e4:.4f} s" for name, v in cpu.items()))
    if 1000 in results and 10_000 in results:
        for name in ("ours", "ours 1 thread", "numpy"):
            g = min(results[10_000][name]) / min(results[1000][name])
            print(f"growth t(1e4)/t(1e3), {name}: {g:.1f} (10 = linear)")
    if 10_000 in results and 100_000 in results:
        for name in ("ours", "ours 1 thread", "numpy"):
            g = min(results[100_000][name]) / min(results[10_000][name])
            print(f"growth t(1e5)/t(1e4), {name}: {g:.1f} (10 = linear)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=("map", "cvxpy", "mc"), default=None, help="run one part only")
    ap.add_argument("--repeats", type=int, default=5, help="timed runs per case for the map (default 5)")
    ap.add_argument("--map-sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    ap.add_argument("--no-compile", action="store_true", help="skip the compile / first-call subprocesses")
    ap.add_argument("--poses", type=int, default=10_000)
    ap.add_argument("--cvxpy-poses", type=int, default=0, help="poses for the DPP path (default: all)")
    ap.add_argument("--naive-poses", type=int, default=40)
    ap.add_argument("--mc-samples", type=int, default=2_000_000)
    args = ap.parse_args()
    if args.only in (None, "map"):
        bench_map(args.repeats, tuple(args.map_sizes), not args.no_compile)
        if args.only == "map":
            return
    geom = load_geometry("prototype")
    d = math.radians(0.05)
    spec = make_spec(d, d, 5e-6, 3e-6, 4e-6, d)
    pts = workspace_points(geom, 0.004)
    rng = np.random.default_rng(0)
    pts = pts[rng.permutation(len(pts))[: args.poses]] if len(pts) >= args.poses else pts
    n = len(pts)
    print(f"{n} workspace poses (prototype), {spec.n_vars} clearance coordinates, 6 components")

    t = time.perf_counter()
    bm = batch_linear_map(geom, pts, spec)
    t_map = time.perf_counter() - t
    t = time.perf_counter()
    w_cf = component_worst(bm.closed_loop, spec)
    t_sup = time.perf_counter() - t
    t_cf = t_map + t_sup
    print(f"closed form: batch linear map {t_map:.3f} s + support functions {t_sup:.3f} s = {t_cf:.3f} s "
          f"({n / t_cf:,.0f} poses/s)")

    cm = build_model(geom)
    sub = rng.choice(n, 50, replace=False)
    t = time.perf_counter()
    err = max(np.abs(error_model(cm, pts[i], spec).closed_loop - bm.closed_loop[i]).max()
              / np.abs(bm.closed_loop[i]).max() for i in sub)
    t_pin = (time.perf_counter() - t) / len(sub)
    print(f"cross-check Pinocchio linear map vs batch closed form on 50 poses: max rel diff {err:.2e} "
          f"(Pinocchio path {t_pin * 1e3:.2f} ms/pose -> {t_pin * n:.1f} s for all, extrapolated)")

    m = args.cvxpy_poses or n
    block = 8
    t = time.perf_counter()
    prob = WorstCaseProblem(spec, block)
    t_build = time.perf_counter() - t
    w_cv = np.empty((m, 6))
    t = time.perf_counter()
    for i in range(0, m, block):
        w_cv[i:i + block] = prob.solve(bm.closed_loop[i:min(i + block, m)])[0]
    t_dpp = time.perf_counter() - t
    rel = np.abs(w_cv / w_cf[:m] - 1).max()
    print(f"DPP + Clarabel: build {t_build:.2f} s, {m} poses solved in {t_dpp:.2f} s "
          f"({t_dpp / m * 1e3:.2f} ms/pose); max rel diff vs closed form {rel:.1e}"
          + ("" if m == n else f"; extrapolated to {n} poses: {t_dpp / m * n:.1f} s"))

    k = min(args.naive_poses, n)
    t = time.perf_counter()
    for i in range(k):
        naive_solve(bm.closed_loop[i], spec)
    t_naive = (time.perf_counter() - t) / k
    print(f"naive cvxpy rebuild per pose: {t_naive * 1e3:.1f} ms/pose measured on {k} poses, "
          f"extrapolated to {n} poses: {t_naive * n:.1f} s")
    print(f"ratios: DPP path {t_naive / (t_dpp / m):.1f}x faster than naive; closed form "
          f"{t_naive * n / t_cf:,.0f}x faster than naive, {(t_dpp / m * n) / t_cf:,.0f}x faster than DPP")

    if args.only == "cvxpy":
        return
    em_a = bm.closed_loop[0]
    ns = args.mc_samples
    chunk = 250_000
    t = time.perf_counter()
    done = 0
    while done < ns:
        c = min(chunk, ns - done)
        x = sample_errors(em_a, spec, c, rng)
        done += c
    t_mc = time.perf_counter() - t
    t = time.perf_counter()
    loop_n = 20_000
    for _ in range(loop_n):
        s = np.concatenate([rng.uniform(-1, 1, s.dim) * s.size for s in spec.sources])
        em_a @ s
    t_loop = (time.perf_counter() - t) / loop_n
    print(f"Monte Carlo: {ns:,} samples in {t_mc:.2f} s = {ns / t_mc:,.0f} samples/s through the linear map "
          f"(per-sample Python loop baseline {1 / t_loop:,.0f} samples/s: {t_loop * ns / t_mc:.0f}x); "
          f"last |x| max {np.abs(x).max():.3g}")


if __name__ == "__main__":
    main()
