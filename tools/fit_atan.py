"""Derive the polynomial of the compiled ``atan`` in :mod:`upu_mb.kinematics.batch` (issue 11).

The kernels evaluate ``atan(u)`` for ``|u| <= tan(π/8)`` (after the octant reduction of ``atan2``) as

    atan(u) = u + u·s·P(s),   s = u²,   P(s) = c0 + c1 s + ... + c10 s^10.

``g(s) = atan(√s)/√s - 1 = s·P(s)`` is the *relative* error of the bare ``u``; fitting it by least
squares on Chebyshev nodes of ``[0, tan²(π/8)]`` is a near-minimax fit of the relative error of the
approximation. Targets are computed in x87 extended precision (``np.longdouble``, 64-bit mantissa;
libm's ``atanl``), the system is solved in float64 with iterative refinement (residuals in extended
precision), so the printed float64 coefficients are accurate to their last bit; their measured
approximation error (in extended precision, float64 coefficients) is printed as well.

    python tools/fit_atan.py            # prints the coefficients and the measured max relative error

Used by ``tests/kinematics/test_batch.py`` to check that the coefficients in ``batch.py`` are the
ones this derivation gives (no copied constants).
"""

from __future__ import annotations

import numpy as np

DEGREE = 11
NODES = 2000


def s_max() -> float:
    """``tan²(π/8) = (√2 - 1)²`` rounded to float64, the end of the fitted interval."""
    t = np.sqrt(np.longdouble(2)) - 1
    return float(t * t)


def _horner(c: np.ndarray, s: np.ndarray) -> np.ndarray:
    p = np.zeros_like(s)
    for cj in c[::-1]:
        p = p * s + cj
    return p


def fit(degree: int = DEGREE, nodes: int = NODES) -> tuple[float, ...]:
    """The float64 coefficients ``c0..c_{degree-1}`` of ``P`` (see the module docstring)."""
    sm = np.longdouble(s_max())
    k = np.arange(nodes)
    x = np.cos((2 * k + 1) * np.pi / (2 * nodes)).astype(np.longdouble)
    s = sm * (1 + x) / 2
    u = np.sqrt(s)
    g = np.arctan(u) / u - 1
    a = np.stack([(s / sm) ** (j + 1) for j in range(degree)], axis=1)  # scaled monomials: condition ~1e6
    c = np.zeros(degree, dtype=np.longdouble)
    for _ in range(4):  # iterative refinement: residual in extended precision, correction in float64
        dc, *_ = np.linalg.lstsq(a.astype(float), (g - a @ c).astype(float), rcond=None)
        c = c + dc.astype(np.longdouble)
    return tuple(float(v) for v in c / sm ** np.arange(1, degree + 1))


def max_relative_error(coeffs: tuple[float, ...], points: int = 400_001) -> float:
    """Max over ``u ∈ (0, tan(π/8)]`` of ``|u + u s P(s) - atan u| / atan u``, in extended precision."""
    s = np.linspace(0, np.longdouble(s_max()), points)[1:]
    u = np.sqrt(s)
    c = np.array(coeffs, dtype=np.longdouble)
    ref = np.arctan(u)
    return float(np.max(np.abs(u + u * s * _horner(c, s) - ref) / ref))


def main() -> None:
    coeffs = fit()
    print("ATAN_COEFFS = (")
    for v in coeffs:
        print(f"    {v!r},")
    print(")")
    print(f"# max relative approximation error on [0, tan(pi/8)]: {max_relative_error(coeffs):.3g}")


if __name__ == "__main__":
    main()
