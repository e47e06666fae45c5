"""Shared test fixtures: seeded randomness and deterministic Hypothesis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from upu_mb.geometry import Geometry, load_geometry

settings.register_profile(
    "upu", derandomize=True, deadline=None, max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("upu")


@pytest.fixture(scope="session")
def prototype() -> Geometry:
    return load_geometry("prototype")


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def tables() -> Geometry:
    return load_geometry("tables")
