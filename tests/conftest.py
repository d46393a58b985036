"""Shared fixtures: camera profiles and the thesis landmark pattern."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from vision_hover.camera.profile import load_profile

# Property-based tests (tests/test_properties_*.py): the same examples on every run and machine
# (derandomize), no per-example deadline (a shared 2-core machine), a small example budget.
settings.register_profile("vision_hover", derandomize=True, deadline=None, max_examples=40, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
settings.load_profile("vision_hover")


@pytest.fixture(params=["ci", "pelican"])
def profile(request):
    return load_profile(request.param)


@pytest.fixture
def landmarks_W() -> np.ndarray:
    """The default board of the hover scenario (centroid at the origin, z = 0)."""
    return np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
