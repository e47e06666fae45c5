"""Two versions of ``upu_mb/kinematics/batch.py`` timed against each other, interleaved in one process.

    git show 9acf383:upu_mb/kinematics/batch.py > /tmp/batch_old.py
    PYTHONPATH=$PWD .venv/bin/python benchmarks/compare_batch_versions.py /tmp/batch_old.py

Prints the largest difference of their results and M poses/s (best / median of 7, the two called
alternately, so both see the same load) of ``pose_joint_values`` at N = 10³, 10⁴, 10⁶ and of
``translation_batch`` at N = 10³, 10⁴. Compile time is excluded (both warmed up first). Asserts nothing.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import time
from collections.abc import Callable

import numpy as np


def _load(path: str):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("batch_other", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"cannot import {path}")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["batch_other"] = mod  # dataclasses need the module registered
    spec.loader.exec_module(mod)
    return mod


def _pair(fa: Callable[[], object], fb: Callable[[], object], repeat: int = 7) -> tuple[list[float], list[float]]:
    ta: list[float] = []
    tb: list[float] = []
    for _ in range(repeat):
        t = time.perf_counter()
        fa()
        ta.append(time.perf_counter() - t)
        t = time.perf_counter()
        fb()
        tb.append(time.perf_counter() - t)
    return ta, tb


def main() -> None:
    from scipy.spatial.transform import Rotation

    from upu_mb.geometry import load_geometry
    from upu_mb.kinematics import batch as new

    old = _load(sys.argv[1])
    g = load_geometry("prototype")
    rng = np.random.default_rng(1)
    n_max = 1_000_000
    p = g.home_position + rng.uniform([-0.04, -0.04, 0.0], [0.04, 0.04, 0.08], (n_max, 3))
    r = Rotation.from_rotvec(rng.normal(0.0, 0.05, (n_max, 3))).as_matrix()
    for m in (old, new):
        for par in (False, True):
            m.pose_joint_values(g, p[:4], r[:4], parallel=par)
            m.translation_batch(g, p[:4], parallel=par)
    a, b = new.pose_joint_values(g, p, r), old.pose_joint_values(g, p, r)
    print(f"load {os.getloadavg()[0]:.2f}; max |this - other|: joints {np.abs(a.joints - b.joints).max():.2g}, "
          f"lengths {np.abs(a.lengths - b.lengths).max():.2g}")
    for n in (1_000, 10_000, n_max):
        on, oo = new.pose_joint_values(g, p[:n], r[:n]), old.pose_joint_values(g, p[:n], r[:n])
        tn, to = _pair(lambda n=n, on=on: new.pose_joint_values(g, p[:n], r[:n], out=on),
                       lambda n=n, oo=oo: old.pose_joint_values(g, p[:n], r[:n], out=oo))
        print(f"pose_joint_values N = {n:>9,}: this {n / min(tn) / 1e6:6.2f} / {n / np.median(tn) / 1e6:6.2f} M/s, "
              f"other {n / min(to) / 1e6:6.2f} / {n / np.median(to) / 1e6:6.2f}, ratio {min(to) / min(tn):5.1f}x")
    for n in (1_000, 10_000):
        tn, to = _pair(lambda n=n: new.translation_batch(g, p[:n]), lambda n=n: old.translation_batch(g, p[:n]))
        print(f"translation_batch N = {n:>9,}: this {n / min(tn) / 1e6:6.2f} / {n / np.median(tn) / 1e6:6.2f} M/s, "
              f"other {n / min(to) / 1e6:6.2f} / {n / np.median(to) / 1e6:6.2f}, ratio {min(to) / min(tn):5.1f}x")
    print(f"load {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
