"""Where a user waits (issue 11): general 6-DOF kernel, translation kernel at small N, Monte Carlo,
single-pose solve. Every figure is printed next to its baseline measured in the same run, timed the
same way (same repeats; best and median); first-call (compile / cache load) times are separate.

    python benchmarks/bench_speed.py [--repeat R] [--quick]

Baselines (the best a competent user would write):
* joint values: vectorised numpy ``closed_form.leg_joint_values`` (the same algebra, batched einsum);
* Monte Carlo: vectorised numpy, blocked (one ``Generator.random(out=...)`` per block, polar disks with
  numpy's SIMD sin/cos, float64, one ``states @ mapᵀ`` dgemm per block; :class:`NumpyMonteCarlo`);
* single-pose solve: ``scipy.optimize.least_squares(method="lm")`` with the same analytic closure
  Jacobian, the same warm start and a tolerance giving the same residual (<= 1e-12).
Asserts nothing about time.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np


def timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(best, median) wall time of ``repeat`` calls [s]."""
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return min(ts), float(np.median(ts))


def first_call_times() -> None:
    """Compile time of every kernel in a fresh cache dir, then the load time from that cache (subprocesses)."""
    code = ("import time, numpy as np; t=time.perf_counter();"
            "from upu_mb.geometry import load_geometry; from upu_mb.kinematics.batch import pose_joint_values, "
            "translation_batch; from upu_mb.clearance import montecarlo as mc; "
            "from upu_mb.clearance.model import make_spec; g=load_geometry('prototype'); t0=time.perf_counter();"
            "pose_joint_values(g, np.zeros((2,3))+[0,0,.1], parallel=False); pose_joint_values(g, "
            "np.zeros((2,3))+[0,0,.1], parallel=True); translation_batch(g, [0,0,.1], parallel=False); "
            "translation_batch(g, [0,0,.1], parallel=True); t1=time.perf_counter(); s=make_spec(1e-3);"
            "smp=mc.Sampler.build(np.ones((6,3)), s); k=mc.key_from_seed(0); mc.generate(smp, 10, k, False);"
            "mc.monte_carlo(smp, 100, k, False, np.ones(8), (50.0,), 3, 0); t2=time.perf_counter();"
            "print(f'{t1-t0:.2f} {t2-t1:.2f}')")
    with tempfile.TemporaryDirectory() as d:
        env = {**os.environ, "NUMBA_CACHE_DIR": d}
        for label in ("compile (empty cache)", "load from the user cache"):
            out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
            if out.returncode:
                raise SystemExit(f"first-call subprocess failed:\n{out.stderr}")
            k, m = out.stdout.split()
            print(f"first call, {label:26s}: pose+translation kernels {k} s, Monte Carlo kernels {m} s")


def interleaved(fns: list[Callable[[], object]], repeat: int) -> list[tuple[float, float]]:
    """(best, median) wall time of each function, the functions called in turn ``repeat`` times (same load)."""
    ts: list[list[float]] = [[] for _ in fns]
    for _ in range(repeat):
        for f, t_list in zip(fns, ts, strict=True):
            t = time.perf_counter()
            f()
            t_list.append(time.perf_counter() - t)
    return [(min(t_list), float(np.median(t_list))) for t_list in ts]


def cpu_per_call(fn: Callable[[], object], repeat: int) -> float:
    """Best CPU time of this thread over ``repeat`` calls [s] (a serial kernel's cost per core)."""
    best = math.inf
    for _ in range(repeat):
        t = time.thread_time()
        fn()
        best = min(best, time.thread_time() - t)
    return best


def bench_kernels(repeat: int, quick: bool) -> None:
    from scipy.spatial.transform import Rotation

    from upu_mb.geometry import load_geometry
    from upu_mb.kinematics import closed_form as cf
    from upu_mb.kinematics.batch import pose_joint_values, translation_batch

    g = load_geometry("prototype")
    rng = np.random.default_rng(1)
    n_max = 100_000 if quick else 1_000_000
    p = g.home_position + rng.uniform([-0.04, -0.04, 0.0], [0.04, 0.04, 0.08], (n_max, 3))
    r = Rotation.from_rotvec(rng.normal(0.0, 0.05, (n_max, 3)), ).as_matrix()
    pose_joint_values(g, p[:4], r[:4], parallel=False)
    pose_joint_values(g, p[:4], r[:4], parallel=True)
    translation_batch(g, p[:4], parallel=False)
    translation_batch(g, p[:4], parallel=True)
    print("\n== all 18 joint values of general 6-DOF poses (M poses/s: best / median; ours and numpy interleaved) ==")
    for n in (1_000, 10_000, n_max):
        pp, rr = p[:n], r[:n]
        out = pose_joint_values(g, pp, rr)
        nb = min(n, 100_000)
        (b, m), (vb, vm) = interleaved([lambda pp=pp, rr=rr, out=out: pose_joint_values(g, pp, rr, out=out),
                                        lambda nb=nb: cf.leg_joint_values(g, p[:nb], r[:nb])], repeat)
        print(f"N = {n:>9,}: fused kernel {n / b / 1e6:7.2f} / {n / m / 1e6:7.2f}   vectorised numpy "
              f"{nb / vb / 1e6:7.3f} / {nb / vm / 1e6:7.3f}   ratio {(n / b) / (nb / vb):6.1f}x (best)")
    for n in (10_000, n_max):
        out = pose_joint_values(g, p[:n], r[:n])
        c = cpu_per_call(lambda n=n, out=out: pose_joint_values(g, p[:n], r[:n], out=out, parallel=False), repeat)
        print(f"N = {n:>9,}, one thread: {c / n * 1e9:6.1f} ns CPU per pose ({n / c / 1e6:5.2f} M poses/s per core)")
    print("\n== translation kernel (lengths + eq. 7 Jacobian + joints), small N (threads by N; interleaved) ==")
    for n in (1_000, 10_000):
        (b, m), (vb, vm) = interleaved([lambda n=n: translation_batch(g, p[:n]),
                                        lambda n=n: (cf.inverse_kinematics(g, p[:n]), cf.jacobian(g, p[:n]),
                                                     cf.leg_joint_values(g, p[:n]))], repeat)
        print(f"N = {n:>9,}: fused kernel {n / b / 1e6:7.2f} / {n / m / 1e6:7.2f} M/s   vectorised numpy "
              f"{n / vb / 1e6:7.3f} / {n / vm / 1e6:7.3f}   ratio {vb / b:6.1f}x")
    c = cpu_per_call(lambda: translation_batch(g, p[:10_000], parallel=False), repeat)
    print(f"N =    10,000, one thread: {c / 1e4 * 1e9:6.1f} ns CPU per position")


def vector_code() -> None:
    """What the compiler made of the kernels' inner loops: SIMD width and opaque libm calls.

    Compiles uncached copies of the two per-block kernels (numba does not disassemble cached code).
    """
    import re

    import numba

    from upu_mb.kinematics import batch, jit

    print(f"\n== vector code (numba CPU features {'with -prefer-256-bit' if jit.CPU_FEATURES else 'default'}) ==")
    for f in (batch._pose_range, batch._translation_range):
        copy = numba.njit(fastmath=False, error_model="numpy", nogil=True)(f.py_func)
        t = time.perf_counter()
        if f is batch._pose_range:
            copy(0, 1, np.zeros(3), np.eye(3).ravel(), np.ones((3, 3)), np.zeros((3, 3)),
                 np.tile(np.eye(3), (3, 1, 1)), np.zeros(3), 0.1, np.empty(3), np.empty(18))
        else:
            copy(0, 1, np.zeros(3), np.ones((3, 3)), np.tile(np.eye(3), (3, 1, 1)), np.zeros(3), 0.1,
                 np.empty(3), np.empty(9), np.empty(18))
        dt = time.perf_counter() - t
        asm = next(iter(copy.inspect_asm().values()))
        count = {k: len(re.findall(k, asm)) for k in ("zmm", "ymm", "vdivpd", "vsqrtpd", "vdivsd")}
        libm = len(re.findall(r"call [^\n]*@\"?(atan2|asin)\"?\(", next(iter(copy.inspect_llvm().values()))))
        print(f"{f.__name__:20s}: {count}  libm atan2/asin calls {libm}   (compiled in {dt:.1f} s)")


class NumpyMonteCarlo:
    """Baseline Monte Carlo: the best plain numpy a competent user would write (float64, single process).

    Blocked (``block`` samples at a time, buffers allocated once), coordinate-major so that every slice
    is contiguous; the state rows reordered (boxes, then the x and y of every disk, then the balls; the
    map's columns permuted to match: the model is linear); one ``Generator.random(out=...)`` call fills
    every uniform of the block; each set shape transformed in vectorised, in-place form (box ``2u - 1``
    or a sign; disk by the polar method ``√u (cos 2πv, sin 2πv)`` — numpy's SIMD sin/cos, no rejection;
    ball: normalised Gaussian direction times ``∛u``); then ONE matrix product per block,
    ``map (R, M) @ states (M, B)`` (BLAS dgemm), into a preallocated output.
    """

    def __init__(self, a: np.ndarray, spec, block: int = 32_768) -> None:  # type: ignore[no-untyped-def]
        off = spec.offsets
        cols: dict[str, list[int]] = {"box": [], "dx": [], "dy": [], "ball": []}
        for k, src in enumerate(spec.sources):
            c = list(range(off[k], off[k + 1]))
            if src.shape in ("interval", "box"):
                cols["box"] += c
            elif src.shape == "disk":
                cols["dx"].append(c[0])
                cols["dy"].append(c[1])
            else:
                cols["ball"] += c
        order = cols["box"] + cols["dx"] + cols["dy"] + cols["ball"]
        sizes = np.concatenate([[s.size] * s.dim for s in spec.sources])
        self.a = np.ascontiguousarray((a * sizes)[:, order])  # (R, M), sizes folded in
        self.nb, self.nd, self.nball = len(cols["box"]), len(cols["dx"]), len(cols["ball"]) // 3
        self.block = block
        m = len(order)
        self.u = np.empty((m, block))
        self.s = np.empty((m, block))
        self.t = np.empty((max(self.nd, 1), block))
        self.g = np.empty((self.nball, 3, block))
        self.x = np.empty((self.a.shape[0], block))

    def run(self, n: int, rng: np.random.Generator, boundary: bool = False) -> np.ndarray:
        """``n`` samples; returns the last block's platform errors (R, B)."""
        nb, nd, nball = self.nb, self.nd, self.nball
        done = 0
        x = self.x
        while done < n:
            b = min(self.block, n - done)
            u, s, x = self.u[:, :b], self.s[:, :b], self.x[:, :b]
            rng.random(out=self.u) if b == self.block else u.__setitem__(slice(None), rng.random(u.shape))
            if nb:
                if boundary:
                    np.subtract(u[:nb], 0.5, out=s[:nb])
                    np.copysign(1.0, s[:nb], out=s[:nb])
                else:
                    np.multiply(u[:nb], 2.0, out=s[:nb])
                    np.subtract(s[:nb], 1.0, out=s[:nb])
            if nd:
                ang = self.t[:nd, :b]
                np.multiply(u[nb + nd:nb + 2 * nd], 2.0 * math.pi, out=ang)
                np.cos(ang, out=s[nb:nb + nd])
                np.sin(ang, out=s[nb + nd:nb + 2 * nd])
                if not boundary:
                    r = np.sqrt(u[nb:nb + nd], out=u[nb:nb + nd])
                    s[nb:nb + nd] *= r
                    s[nb + nd:nb + 2 * nd] *= r
            if nball:
                g = self.g[:, :, :b]
                g[...] = rng.standard_normal(g.shape)
                scale = 1.0 / np.sqrt((g * g).sum(axis=1))
                if not boundary:
                    scale *= np.cbrt(u[nb + 2 * nd:nb + 2 * nd + nball])
                g *= scale[:, None, :]
                s[nb + 2 * nd:] = g.reshape(3 * nball, b)
            np.matmul(self.a, s, out=x)
            done += b
        return x


def bench_monte_carlo(repeat: int, quick: bool) -> None:
    import numba

    from upu_mb.clearance import montecarlo as mc
    from upu_mb.clearance.bounds import statistical, variances
    from upu_mb.clearance.model import error_model_closed_form, make_spec
    from upu_mb.geometry import load_geometry

    g = load_geometry("prototype")
    d = math.radians(0.05)
    spec = make_spec(torsion_backlash=d, u_joint_play=d, hinge_axial=3e-6)  # 27 sources, 39 coordinates
    em = error_model_closed_form(g, g.home_position + np.array([0.01, 0.02, 0.03]), spec)
    n = 1_000_000 if quick else 4_000_000
    m = spec.n_vars
    smp = mc.Sampler.build(em.closed_loop, spec)
    key = mc.key_from_seed(0)
    base = NumpyMonteCarlo(em.closed_loop, spec)
    rng = np.random.default_rng(0)
    mc.generate(smp, 100, key, False)
    statistical(em, 100, 0)
    base.run(100, rng)
    # the baseline samples the same distributions: its standard deviations against the exact ones
    exact = np.sqrt(np.diag((em.closed_loop * variances(spec, "uniform")) @ em.closed_loop.T))
    xb = base.run(base.block, rng)
    xo = mc.generate(smp, base.block, key, False)
    print(f"\n== Monte Carlo of the linearised model, {len(spec.sources)} sources / {m} coordinates "
          f"({len(smp.box)} interval, {len(smp.disk)} disk), {n:,} samples (M samples/s: best / median) ==")
    print(f"check on {base.block:,} samples: max |std/exact - 1| numpy {np.abs(xb.std(1) / exact - 1).max():.3f}, "
          f"compiled {np.abs(xo.std(0) / exact - 1).max():.3f} (sampling error ~{2 / math.sqrt(base.block):.3f})")
    threads = numba.get_num_threads()
    res: dict[str, list[tuple[float, float]]] = {"ours": [], "ours1": [], "numpy": [], "stat": []}
    for _ in range(repeat):  # interleaved: every repeat runs each contender once, under the same load
        for name, fn in (("ours", lambda: mc.generate(smp, n, key, False)), ("numpy", lambda: base.run(n, rng)),
                         ("stat", lambda: statistical(em, n, 0))):
            w, c = time.perf_counter(), time.process_time()
            fn()
            res[name].append((time.perf_counter() - w, time.process_time() - c))
        numba.set_num_threads(1)
        try:
            w, c = time.perf_counter(), time.process_time()
            mc.generate(smp, n, key, False)
            res["ours1"].append((time.perf_counter() - w, time.process_time() - c))
        finally:
            numba.set_num_threads(threads)

    def rate(name: str) -> tuple[float, float, float]:
        walls = [t[0] for t in res[name]]
        cpu = min(t[1] for t in res[name])
        return n / min(walls) / 1e6, n / float(np.median(walls)) / 1e6, cpu / n / m * 1e9

    for label, name in ((f"compiled sampler, errors only ({threads} threads)", "ours"),
                        ("compiled sampler, errors only (1 thread)", "ours1"),
                        ("vectorised numpy baseline, errors only", "numpy"),
                        ("statistical() (2 passes, exact percentiles, bounded memory)", "stat")):
        b, md, ns = rate(name)
        print(f"{label:62s}: {b:7.2f} / {md:7.2f}   ({ns:5.2f} ns CPU per state coordinate)")
    print(f"ratio compiled / numpy (best): {rate('ours')[0] / rate('numpy')[0]:5.1f}x, "
          f"1 thread: {rate('ours1')[0] / rate('numpy')[0]:5.1f}x")


def bench_single_solve(repeat: int) -> None:
    """One pose, warm start 1 mm away. Baselines get the very same residual and analytic Jacobian functions
    (our preallocated workspace: one kinematics pass each) and the loosest tolerances that still reach a
    residual <= 1e-12 on every pose (printed): least_squares lm xtol=ftol=gtol=1e-8, root hybr tol=1e-10."""
    from scipy.optimize import least_squares, root

    from upu_mb.geometry import load_geometry
    from upu_mb.kinematics import closed_form as cf
    from upu_mb.kinematics.model import build_model
    from upu_mb.kinematics.solver import _newton, _workspace, closed_form_start, solve_pose

    g = load_geometry("prototype")
    cm = build_model(g)
    rng = np.random.default_rng(3)
    k = 200
    pos = g.home_position + rng.uniform([-0.03, -0.03, 0.01], [0.03, 0.03, 0.07], (20 * k, 3))
    dirs = rng.normal(size=(20 * k, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    inside = (np.all(cf.within_stroke(g, cf.inverse_kinematics(g, pos)), axis=1)
              & np.all(cf.within_stroke(g, cf.inverse_kinematics(g, pos + 1e-3 * dirs)), axis=1))
    pos, dirs = pos[inside][:k], dirs[inside][:k]
    starts = [closed_form_start(cm, pos[i] + 1e-3 * dirs[i]) for i in range(k)]  # 1 mm away
    for i in range(k):  # the platform at the requested pose (what solve_pose does first)
        starts[i][cm.platform_q_slice] = [*pos[i], 0.0, 0.0, 0.0, 1.0]
    qidx = cm.leg_q_index.ravel()
    vidx = cm.leg_v_index_flat
    ws = _workspace(cm, vidx)
    print(f"\n== one-pose closed-loop solve, warm start 1 mm away ({k} poses; us/solve: best / median) ==")

    def ours() -> None:
        for i in range(k):
            solve_pose(cm, pos[i], q0=starts[i])

    def core() -> None:
        for i in range(k):
            _newton(cm, starts[i].copy(), vidx, 1e-12, 30, "")

    worst = {"lm": 0.0, "hybr": 0.0}

    def scipy_run(method: str) -> Callable[[], None]:
        def run() -> None:
            for i in range(k):
                q = starts[i].copy()

                def fun(x: np.ndarray, q: np.ndarray = q) -> np.ndarray:
                    q[qidx] = x
                    ws.residual(q, jacobian=False)
                    return ws.r.copy()

                def jac(x: np.ndarray, q: np.ndarray = q) -> np.ndarray:
                    q[qidx] = x
                    ws.residual(q, jacobian=True)
                    return ws.jacobian().copy()

                if method == "lm":
                    x = least_squares(fun, q[qidx].copy(), jac=jac, method="lm", xtol=1e-8, ftol=1e-8,
                                      gtol=1e-8).x
                else:
                    x = root(fun, q[qidx].copy(), jac=jac, method="hybr", tol=1e-10).x
                worst[method] = max(worst[method], float(np.abs(fun(x)).max()))
        return run

    # interleaved (ours, loop, lm, hybr, ours, ...): a drift of the shared machine hits all four alike
    (b, m), (cb, cmed), (lb, lm), (hb, hm) = interleaved([ours, core, scipy_run("lm"), scipy_run("hybr")], repeat)
    sols = [solve_pose(cm, pos[i], q0=starts[i]) for i in range(k)]
    iters = np.mean([s.iterations for s in sols])
    res = max(s.residual for s in sols)
    exact_b, exact_m = timed(lambda: [solve_pose(cm, pos[i]) for i in range(k)], repeat)
    print(f"upu_mb solve_pose (public: checks + Newton, {iters:.2f} steps, max residual {res:.1e}): "
          f"{b / k * 1e6:7.1f} / {m / k * 1e6:7.1f}")
    print(f"  of which the Newton loop alone (_newton):              {cb / k * 1e6:7.1f} / {cmed / k * 1e6:7.1f}")
    print(f"scipy least_squares lm, same residual + Jacobian (max residual {worst['lm']:.1e}): "
          f"{lb / k * 1e6:7.1f} / {lm / k * 1e6:7.1f}   ratio {lb / b:5.1f}x (best)")
    print(f"scipy root hybr, same residual + Jacobian (max residual {worst['hybr']:.1e}):       "
          f"{hb / k * 1e6:7.1f} / {hm / k * 1e6:7.1f}   ratio {hb / b:5.1f}x (best)")
    print(f"solve_pose from the exact closed form (default q0, 0 steps): {exact_b / k * 1e6:7.1f} / "
          f"{exact_m / k * 1e6:7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="smaller N (a smoke run)")
    ap.add_argument("--only", choices=["first", "kernels", "asm", "mc", "solve"], help="run one part")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f} at start")
    parts = {"first": first_call_times, "kernels": lambda: bench_kernels(args.repeat, args.quick),
             "asm": vector_code,
             "mc": lambda: bench_monte_carlo(args.repeat, args.quick), "solve": lambda: bench_single_solve(args.repeat)}
    for name, fn in parts.items():
        if args.only in (None, name):
            fn()
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
