"""The ``upu-mb`` command line: a thin layer that parses mm/deg, calls the package, formats output.

Each sub-command lives in ``upu_mb.commands.<name>`` and exposes ``register(subparsers)``; the
parser it adds sets ``func(args) -> int``. Every deliberate error (:class:`~upu_mb.errors.UpuError`)
becomes one line on stderr and exit status 2; argparse usage errors also exit with 2.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

from upu_mb.errors import UpuError

#: sub-command modules, in the order they appear in ``--help``
COMMAND_MODULES: tuple[str, ...] = (
    "kinematics",
    "analyses",
    "clearance",
    "motion",
    "report",
)


def finite_float(text: str) -> float:
    """argparse type: a finite float (rejects nan/inf with a clear message)."""
    try:
        val = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(val):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return val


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


def int_at_least(minimum: int) -> Callable[[str], int]:
    """argparse type factory: an integer >= ``minimum``."""

    def parse(text: str) -> int:
        try:
            val = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if val < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {text!r}")
        return val

    return parse


def add_geometry_arg(p: argparse.ArgumentParser) -> None:
    """``--geometry NAME|FILE.toml`` (default: prototype)."""
    p.add_argument("--geometry", default="prototype", metavar="NAME|FILE.toml",
                   help="preset name (prototype, tables) or a TOML file in mm/deg (default: prototype)")


def add_pose_arg(p: argparse.ArgumentParser, required: bool = True) -> None:
    """``--pose X Y Z RX RY RZ`` in mm and degrees (URDF roll-pitch-yaw)."""
    p.add_argument("--pose", nargs=6, type=finite_float, required=required,
                   metavar=("X_MM", "Y_MM", "Z_MM", "RX_DEG", "RY_DEG", "RZ_DEG"),
                   help="platform centre in O(XYZ) [mm] and roll-pitch-yaw [deg], R = Rz·Ry·Rx")


def add_json_arg(p: argparse.ArgumentParser) -> None:
    """``--json``: machine-readable output on stdout."""
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON (NaN is never allowed through)."""
    print(json.dumps(obj, indent=2, allow_nan=False))


def build_parser() -> argparse.ArgumentParser:
    """The full ``upu-mb`` parser with every registered sub-command."""
    parser = argparse.ArgumentParser(
        prog="upu-mb",
        description="3-UPU parallel mechanism toolkit (Pinocchio closed-loop model). "
        "Lengths in mm, angles in degrees on the command line.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            mod = importlib.import_module(f"upu_mb.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"upu_mb.commands.{name}":
                continue  # a command group not built yet
            raise
        mod.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
        return int(exc.code) if isinstance(exc.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except UpuError as exc:
        print(f"upu-mb {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"upu-mb {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
