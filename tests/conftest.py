"""Shared fixtures: camera profiles and the thesis landmark pattern."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.profile import load_profile


@pytest.fixture(params=["ci", "pelican"])
def profile(request):
    return load_profile(request.param)


@pytest.fixture
def landmarks_W() -> np.ndarray:
    """The default board of the hover scenario (centroid at the origin, z = 0)."""
    return np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
