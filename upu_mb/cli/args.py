"""Argument types and shared options of the ``upu-mb`` sub-commands (mm and degrees at this edge).

Imports only the standard library at module level (the parser must build instantly); numpy and the
package are imported inside the helpers that need them.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

#: preset geometry names (pinned to ``upu_mb.geometry.PRESETS`` by a test; geometry imports numpy)
PRESETS: tuple[str, ...] = ("prototype", "tables")

#: largest magnitude of any number on the command line (a bound far beyond every physical input, so
#: that no product or square of inputs overflows and every error names the value): 1e9
MAX_MAGNITUDE = 1e9

#: largest accepted seed (numpy's SeedSequence takes any non-negative integer; 2**63 - 1 keeps it an int64)
MAX_SEED = 2**63 - 1


def finite_float(text: str) -> float:
    """argparse type: a finite float of magnitude <= :data:`MAX_MAGNITUDE` (rejects nan/inf/1e308)."""
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(val):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    if abs(val) > MAX_MAGNITUDE:
        raise argparse.ArgumentTypeError(f"out of range: |{text}| > {MAX_MAGNITUDE:g}")
    return val


def any_finite_float(text: str) -> float:
    """argparse type: any finite float, huge ones included (for scale-free inputs such as a direction)."""
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(val):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return val


def float_in(lo: float, hi: float, lo_open: bool = False) -> Callable[[str], float]:
    """argparse type factory: a finite float within ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""

    def parse(text: str) -> float:
        val = any_finite_float(text)
        if val > hi or val < lo or (lo_open and val == lo):
            raise argparse.ArgumentTypeError(f"must be within {'(' if lo_open else '['}{lo:g}, {hi:g}], got {text!r}")
        return val

    return parse


def positive_float(text: str) -> float:
    """argparse type: a finite float > 0."""
    val = finite_float(text)
    if val <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return val


def nonnegative_float(text: str) -> float:
    """argparse type: a finite float >= 0."""
    val = finite_float(text)
    if val < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return val


def int_at_least(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """argparse type factory: an integer >= ``minimum`` (and <= ``maximum`` if given)."""

    def parse(text: str) -> int:
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if val < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text!r}")
        if maximum is not None and val > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum:,}, got {text!r}")
        return val

    return parse


def seed_int(text: str) -> int:
    """argparse type: a random seed, an integer within 0..2**63-1."""
    return int_at_least(0, MAX_SEED)(text)


def add_geometry_arg(p: argparse.ArgumentParser) -> None:
    """``--geometry NAME|FILE.toml`` (default: prototype)."""
    p.add_argument("--geometry", default="prototype", metavar="NAME|FILE.toml",
                   help=f"preset name ({', '.join(PRESETS)}) or a TOML file in mm/deg (default: prototype)")


def add_pose_arg(p: argparse.ArgumentParser, required: bool = True) -> None:
    """``--pose X Y Z RX RY RZ`` in mm and degrees (URDF roll-pitch-yaw)."""
    p.add_argument("--pose", nargs=6, type=finite_float, required=required,
                   metavar=("X_MM", "Y_MM", "Z_MM", "RX_DEG", "RY_DEG", "RZ_DEG"),
                   help="platform centre in O(XYZ) [mm] (z > 0) and roll-pitch-yaw [deg] (each within "
                   "±720), R = Rz·Ry·Rx")


def pose_from_args(pose: list[float]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``--pose X Y Z RX RY RZ`` [mm, deg] -> validated ``(p (3,) [m], R (3, 3))`` (the one validator,
    :func:`upu_mb.rotations.validate_pose`, after the angle-range check)."""
    import numpy as np

    from upu_mb.rotations import check_angles_deg, rpy_to_matrix, validate_pose
    from upu_mb.units import from_deg, from_mm

    check_angles_deg(pose[3:], "--pose angle")
    return validate_pose(from_mm(np.array(pose[:3], dtype=float)),
                         rpy_to_matrix(from_deg(np.array(pose[3:], dtype=float))))


def position_from_args(xyz_mm: list[float]) -> NDArray[np.float64]:
    """``X Y Z`` [mm] -> validated platform centre (3,) [m] (z > 0), :func:`upu_mb.rotations.validate_position`."""
    import numpy as np

    from upu_mb.rotations import validate_position
    from upu_mb.units import from_mm

    return validate_position(from_mm(np.array(xyz_mm, dtype=float)))


def check_output_path(text: str, suffixes: tuple[str, ...], option: str) -> Path:
    """Validate an output file path BEFORE any work; nothing is created.

    Refused: an empty name or a NUL byte, a suffix not in ``suffixes`` (lower-case, with the dot), an
    existing directory, an ancestor that is a file, an existing ancestor directory we cannot write to,
    an existing file we cannot overwrite.

    Raises:
        InputError: naming the option, the path and what is wrong.
    """
    from upu_mb.errors import InputError

    if not text or "\x00" in text:
        raise InputError(f"{option} must be a file name, got {text!r}")
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise InputError(f"{option} must name a {' or '.join(suffixes)} file, got {text!r}")
    try:
        if path.is_dir():
            raise InputError(f"{option} {text!r} is a directory; give a file name")
        if path.exists() and not os.access(path, os.W_OK):
            raise InputError(f"{option} {text!r} exists and is not writable")
        _check_nearest_existing_dir(path.absolute().parent, option, text)
    except OSError as exc:
        raise InputError(f"cannot write {option} {text!r}: {exc.strerror or exc}") from None
    return path


def _check_nearest_existing_dir(start: Path, option: str, text: str) -> None:
    """The nearest existing ancestor of ``start`` (itself included) must be a writable directory."""
    from upu_mb.errors import InputError

    parent = start
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"cannot write {option} {text!r}: {str(parent)!r} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {option} {text!r}: directory {str(parent)!r} is not writable")


def check_output_dir(text: str, option: str) -> Path:
    """Validate an output directory BEFORE any work; nothing is created.

    Refused: an empty name or a NUL byte, an existing file, an ancestor that is a file, an existing
    directory (or nearest existing ancestor) we cannot write to.

    Raises:
        InputError: naming the option, the path and what is wrong.
    """
    from upu_mb.errors import InputError

    if not text or "\x00" in text:
        raise InputError(f"{option} must be a directory name, got {text!r}")
    path = Path(text)
    try:
        if path.exists() and not path.is_dir():
            raise InputError(f"{option} {text!r} is a file, not a directory")
        _check_nearest_existing_dir(path.absolute(), option, text)
    except OSError as exc:
        raise InputError(f"cannot write {option} {text!r}: {exc.strerror or exc}") from None
    return path


@contextlib.contextmanager
def native_stderr_captured() -> Iterator[list[str]]:
    """Capture what C/C++ libraries (urdfdom, Pinocchio, coal) write to file descriptor 2 meanwhile.

    Yields a list that holds the captured lines (stripped, non-empty) once the block exits, so that a
    command can fold them into its one error line instead of letting them print before it.
    """
    import sys
    import tempfile

    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lines
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(s.strip() for s in tmp.read().decode("utf-8", "replace").splitlines() if s.strip())


@contextlib.contextmanager
def atomic_output(path: Path, newline: str | None = None) -> Iterator[IO[str]]:
    """Open a text file for writing that appears at ``path`` only when complete (:mod:`upu_mb.fileio`).

    The folder is created if missing; on an exception (an interrupt, a kill signal turned into one, a
    disk error) the temporary file is removed and the previous ``path`` is left as it was.

    Raises:
        InputError: the directory or the file cannot be written.
    """
    from upu_mb.errors import InputError
    from upu_mb.fileio import atomic_open

    try:
        with atomic_open(path, "w", newline=newline, mkdir=True) as fh:
            yield fh
    except OSError as exc:  # the folder, the temporary file, a write or the rename (the old file is kept)
        raise InputError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None


def add_json_arg(p: argparse.ArgumentParser) -> None:
    """``--json``: machine-readable output on stdout."""
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON (NaN/inf are never allowed through: a bug, not output)."""
    print(json.dumps(obj, indent=2, allow_nan=False))
