from __future__ import annotations

import pytest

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


def test_every_error_derives_from_the_root() -> None:
    for cls in (GeometryError, InputError, PoseUnreachable, SingularPose, ClosureNotConverged, ModelMismatch,
                SolverFailed):
        assert issubclass(cls, UpuError)


def test_errors_carry_their_data() -> None:
    e = PoseUnreachable(2, 0.3, (0.159, 0.245), "pose index 4")
    assert (e.leg, e.length, e.stroke) == (2, 0.3, (0.159, 0.245))
    assert str(e) == ("pose out of reach: leg 2 needs length 300.000 mm, stroke is 159.000..245.000 mm "
                      "(pose index 4)")
    s = SingularPose("rotational", 1e-9, 1e-6)
    assert s.kind == "rotational" and "1.000e-09 below threshold 1.0e-06" in str(s)
    c = ClosureNotConverged(1e-3, 30)
    assert (c.residual, c.iterations) == (1e-3, 30) and "after 30 iterations" in str(c)
    assert SolverFailed("infeasible").status == "infeasible"
    assert GeometryError("bad", key="base_side_mm").key == "base_side_mm"


def test_tiny_stroke_violations_are_shown_with_enough_digits() -> None:
    e = PoseUnreachable(1, 0.158999998, (0.159, 0.245))
    assert "158.999998000 mm" in str(e)


def test_value_errors_are_catchable_as_value_error() -> None:
    with pytest.raises(ValueError):
        raise InputError("x")
