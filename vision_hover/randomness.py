"""Seeded random streams: every source of noise draws from its own generator, derived
from the scenario seed and a stable stream name, so adding a sensor never changes
another sensor's draws."""

from __future__ import annotations

import zlib

import numpy as np


def rng_for(seed: int, stream: str) -> np.random.Generator:
    """The generator of stream ``stream`` (e.g. 'gyro', 'camera', 'mocap') under scenario ``seed``:
    numpy's SeedSequence with the stream name's CRC-32 as spawn key."""
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(zlib.crc32(stream.encode()),)))
