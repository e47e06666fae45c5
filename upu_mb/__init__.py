"""upu_mb: a 3-UPU translational parallel mechanism as a closed-loop Pinocchio multibody model.

SI units and radians inside; mm and degrees only at the edges (TOML, CLI, report).
"""

from upu_mb.errors import (
    ClosureNotConverged,
    GeometryError,
    InputError,
    ModelMismatch,
    PoseUnreachable,
    SingularPose,
    SolverFailed,
    UpuError,
)
from upu_mb.geometry import Geometry, load_geometry

__all__ = [
    "ClosureNotConverged",
    "Geometry",
    "GeometryError",
    "InputError",
    "ModelMismatch",
    "PoseUnreachable",
    "SingularPose",
    "SolverFailed",
    "UpuError",
    "load_geometry",
]
__version__ = "0.1.0"
