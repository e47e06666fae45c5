"""``synthesize``: space + requirements -> sweep on Dask -> table, front, best design, plots (one call).

Outputs in DIR (each written atomically: temporary file in DIR + rename):

* ``designs.parquet`` and ``designs.csv`` — every design: id, every geometry key (mm/deg), ``status``,
  every score (units in the names; ``inf`` = unbounded); ``pareto.csv`` — the front;
* ``best.toml`` — the best design as a geometry file (``upu-mb joints --geometry DIR/best.toml …``);
* ``summary.json`` — counts, the best design, the prototype against the front, the GCI direction;
* ``front.png`` (the front in the first two objectives, the prototype marked) and ``sensitivity.png``
  (main effect of every swept parameter on every objective);
* ``parts/`` and ``sweep.json`` — the partitions and the manifest that make the sweep resumable.

If no design meets the requirements the table is still written, then
:class:`~upu_mb.synthesis.results.RequirementsUnmet` is raised.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from upu_mb.fileio import write_bytes, write_text
from upu_mb.synthesis.results import SweepAnswer, answer, best_toml, summary_dict
from upu_mb.synthesis.space import NUMERIC_KEYS, Requirements, Space, load_requirements, load_space
from upu_mb.synthesis.sweep import SweepRun, read_parts, run_sweep


@dataclass(frozen=True)
class SynthesisResult:
    """A finished synthesis: the run, the table (column -> array), the answer and the files written."""

    run: SweepRun
    table: dict[str, np.ndarray]
    answer: SweepAnswer
    summary: dict[str, Any]
    files: tuple[Path, ...]


def table_dict(arrow_table: Any) -> dict[str, np.ndarray]:
    """A pyarrow table as column -> numpy array (nulls -> NaN in float columns, None in strings)."""
    return {n: arrow_table.column(n).to_numpy(zero_copy_only=False) for n in arrow_table.column_names}


def _write_csv(path: Path, arrow_table: Any) -> None:
    import pyarrow.csv as pacsv

    buf = io.BytesIO()
    pacsv.write_csv(arrow_table, buf)
    write_bytes(path, buf.getvalue())


def finalize(out: Path, req: Requirements, space: Space, run: SweepRun) -> SynthesisResult:
    """Assemble the partitions and write every output (see the module docstring)."""
    from upu_mb.synthesis.sweep import write_parquet_atomic

    at = read_parts(out)
    write_parquet_atomic(at, out / "designs.parquet")
    _write_csv(out / "designs.csv", at)
    table = table_dict(at)
    files = [out / "designs.parquet", out / "designs.csv"]
    ans = answer(table, req)  # may raise RequirementsUnmet after the table is written
    _write_csv(out / "pareto.csv", at.take(np.flatnonzero(ans.front)))
    did = int(table["design_id"][ans.best_row])
    write_text(out / "best.toml", best_toml(
        ans.best_geometry, f"best design #{did} of the sweep in {out.name} for objectives "
        + ", ".join(("-" if s < 0 else "") + n for n, s in req.objectives)))
    summary = summary_dict(table, req, ans)
    summary["run"] = {"executor": run.executor, "elapsed_s": run.elapsed, "computed_batches": run.computed_batches,
                      "n_batches": run.n_batches, "batch_size": run.batch_size}
    write_text(out / "summary.json", json.dumps(summary, indent=2))
    files += [out / "pareto.csv", out / "best.toml", out / "summary.json"]
    write_bytes(out / "front.png", front_png(table, req, ans))
    write_bytes(out / "sensitivity.png", sensitivity_png(table, req, space))
    files += [out / "front.png", out / "sensitivity.png"]
    return SynthesisResult(run, table, ans, summary, tuple(files))


def synthesize(space: str | Path | Space, requirements: str | Path | Requirements, out_dir: str | Path,
               workers: int = 2, scheduler: str | None = None, batch_size: int = 50, progress: bool = True,
               fresh: bool = False, connect_timeout: float = 10.0) -> SynthesisResult:
    """Run (or resume) a sweep and write every output (see the module docstring and :func:`run_sweep`)."""
    sp = space if isinstance(space, Space) else load_space(space)
    req = requirements if isinstance(requirements, Requirements) else load_requirements(requirements, sp)
    run = run_sweep(sp, req.settings, out_dir, workers=workers, scheduler=scheduler, batch_size=batch_size,
                    progress=progress, fresh=fresh, connect_timeout=connect_timeout)
    return finalize(run.out_dir, req, sp, run)


# ----------------------------------------------------------------------------- plots
def _figure(w: float, h: float, nrows: int = 1, ncols: int = 1) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=(w, h), squeeze=False)
    return fig, axes


def _png(fig: Any) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _finite(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float)


def front_png(table: dict[str, np.ndarray], req: Requirements, ans: SweepAnswer) -> bytes:
    """The front in the first two objectives (or objective vs design id), prototype and best marked."""
    fig, axes = _figure(7.0, 5.0)
    ax = axes[0, 0]
    names = [n for n, _ in req.objectives]
    x_name = names[0]
    y_name = names[1] if len(names) > 1 else None
    valid = np.asarray([s == "ok" for s in table["status"]], dtype=bool)
    xv = _finite(table[x_name])
    yv = _finite(table[y_name]) if y_name else _finite(table["design_id"])
    fin = valid & np.isfinite(xv) & np.isfinite(yv)
    ax.scatter(xv[fin & ~ans.feasible], yv[fin & ~ans.feasible], s=4, c="0.8", label="valid, infeasible")
    ax.scatter(xv[fin & ans.feasible], yv[fin & ans.feasible], s=5, c="tab:blue", label="feasible")
    ax.scatter(xv[ans.front & fin], yv[ans.front & fin], s=16, c="tab:red", label="Pareto front")
    b = ans.best_row
    ax.scatter([xv[b]], [yv[b]], marker="*", s=220, c="gold", edgecolors="k", label="best", zorder=5)
    px = ans.prototype.get(x_name)
    py = ans.prototype.get(y_name) if y_name else None
    if px is not None and (py is not None or y_name is None) and math.isfinite(px):
        ax.scatter([px], [py if py is not None else -1], marker="X", s=120, c="k", label="prototype", zorder=6)
    ax.set_xlabel(x_name)
    ax.set_ylabel(y_name or "design_id")
    ax.set_title("Designs and Pareto front" + ("" if len(names) <= 2 else f" (front in {len(names)} objectives)"))
    ax.legend(fontsize=8)
    return _png(fig)


def swept_keys(space: Space) -> list[str]:
    """Numeric keys the space varies."""
    return [d.key for d in space.dims if d.key in NUMERIC_KEYS and (d.kind == "range" or len(d.values) > 1)]


def main_effects(x: np.ndarray, y: np.ndarray, bins: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Median of ``y`` per distinct value of ``x`` (or per quantile bin when x has many values), finite y only.

    The median, not the mean: near a singularity a score (the torsion gain) grows without bound and
    one design would dominate a mean.
    """
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) == 0:
        return np.empty(0), np.empty(0)
    ux = np.unique(x)
    if len(ux) <= 40:
        return ux, np.array([float(np.median(y[x == u])) for u in ux])
    edges = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
    k = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    cen = np.array([x[k == i].mean() for i in range(len(edges) - 1) if np.any(k == i)])
    val = np.array([float(np.median(y[k == i])) for i in range(len(edges) - 1) if np.any(k == i)])
    return cen, val


def sensitivity_png(table: dict[str, np.ndarray], req: Requirements, space: Space) -> bytes:
    """Main effect of each swept numeric parameter on each objective (median over the valid designs)."""
    keys = swept_keys(space)[:6] or ["base_side_mm"]
    names = [n for n, _ in req.objectives][:4]
    fig, axes = _figure(3.0 * len(keys), 2.4 * len(names), len(names), len(keys))
    valid = np.asarray([s == "ok" for s in table["status"]], dtype=bool)
    for i, n in enumerate(names):
        for j, k in enumerate(keys):
            ax = axes[i, j]
            x, y = main_effects(_finite(table[k])[valid], _finite(table[n])[valid])
            ax.plot(x, y, "o-", ms=3)
            if i == len(names) - 1:
                ax.set_xlabel(k)
            if j == 0:
                ax.set_ylabel(n, fontsize=8)
    fig.suptitle("Parameter sensitivities: median objective over the valid designs at each parameter value")
    return _png(fig)


__all__ = ["SynthesisResult", "finalize", "front_png", "main_effects", "sensitivity_png", "swept_keys",
           "synthesize", "table_dict"]
