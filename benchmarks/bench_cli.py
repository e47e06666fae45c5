"""Benchmark of the CLI start-up (issue 11 item 1): wall time of real ``upu-mb`` processes.

Every command is timed the same way as its baseline, ``python -c "import numpy"`` (the floor of any
numpy program on this interpreter), in the same run: a fresh subprocess per repeat, interleaved
round-robin so that machine load hits all of them alike, ``--repeats`` runs each; best and median wall
time are printed with their ratio to the baseline's best/median. A first (cold) run of each command is
made before timing and reported separately (page cache, ``__pycache__``, numba cache).

Targets (issue 11, this 2-core machine): ``--help`` <= 0.3 s, ``joints``/``fk`` <= 0.8 s,
``clearance`` (one pose) <= 1.2 s. Nothing is asserted; on a loaded machine compare the ratios.

    PYTHONPATH=$PWD python benchmarks/bench_cli.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

COMMANDS: dict[str, list[str]] = {
    "baseline: python -c 'import numpy'": ["-c", "import numpy"],
    "python -c pass (interpreter floor)": ["-c", "pass"],
    "upu-mb --help": ["-m", "upu_mb", "--help"],
    "upu-mb joints": ["-m", "upu_mb", "joints", "--pose", "0", "0", "100", "0", "0", "5"],
    "upu-mb fk": ["-m", "upu_mb", "fk", "--lengths", "200", "190", "210"],
    "upu-mb clearance (one pose)": ["-m", "upu_mb", "clearance", "--pose", "0", "0", "100", "0", "0", "0",
                                    "--torsion-backlash-deg", "0.1", "--u-joint-play-deg", "0.01"],
    "upu-mb clearance, 1e6 samples (compiled)": ["-m", "upu_mb", "clearance", "--pose", "0", "0", "100", "0", "0",
                                                 "0", "--torsion-backlash-deg", "0.1", "--u-joint-play-deg", "0.01",
                                                 "--samples", "1000000"],
}
TARGETS_S = {"upu-mb --help": 0.3, "upu-mb joints": 0.8, "upu-mb fk": 0.8, "upu-mb clearance (one pose)": 1.2}
BASELINE = "baseline: python -c 'import numpy'"


def run_once(args: list[str], env: dict[str, str]) -> float:
    """Wall time [s] of one fresh ``python args`` process (output discarded; a failure aborts)."""
    t = time.perf_counter()
    r = subprocess.run([sys.executable, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                       cwd=ROOT, check=False)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({r.returncode}): {r.stderr.decode()[-500:]}")
    return dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per command (default 7)")
    ap.add_argument("--keep-dont-write-bytecode", action="store_true",
                    help="keep PYTHONDONTWRITEBYTECODE if set (default: drop it, as on a user's install, so the "
                         "cold run writes __pycache__ and the timed runs import compiled bytecode)")
    a = ap.parse_args()
    env = dict(os.environ)
    dropped = False
    if not a.keep_dont_write_bytecode and env.pop("PYTHONDONTWRITEBYTECODE", None) is not None:
        dropped = True  # every run would otherwise recompile every upu_mb module (~0.25 s here)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    cold = {name: run_once(args, env) for name, args in COMMANDS.items()}
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(a.repeats):  # round-robin: load fluctuations hit every command alike
        for name, args in COMMANDS.items():
            times[name].append(run_once(args, env))
    b_best, b_med = min(times[BASELINE]), statistics.median(times[BASELINE])
    try:
        load = os.getloadavg()
        load_s = f"load average {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} on {os.cpu_count()} CPUs"
    except OSError:  # pragma: no cover
        load_s = f"{os.cpu_count()} CPUs"
    print(f"== upu-mb start-up: {a.repeats} fresh processes each, interleaved; {load_s} ==")
    if dropped:
        print("(PYTHONDONTWRITEBYTECODE was set in this environment and is dropped for the runs: bytecode cached "
              "as on a normal install; --keep-dont-write-bytecode to keep it)")
    print(f"{'command':<42} {'first':>7} {'best':>7} {'median':>7} {'best/base':>10} {'med/base':>9} {'target':>7}")
    for name in COMMANDS:
        t = times[name]
        best, med = min(t), statistics.median(t)
        target = f"{TARGETS_S[name]:.1f} s" if name in TARGETS_S else ""
        print(f"{name:<42} {cold[name]:6.3f}s {best:6.3f}s {med:6.3f}s {best / b_best:9.2f}x {med / b_med:8.2f}x "
              f"{target:>7}")
    print("ratios are against the numpy-import baseline measured in the same run (best vs best, median vs "
          "median); 'first' is the untimed cold run")


if __name__ == "__main__":
    main()
