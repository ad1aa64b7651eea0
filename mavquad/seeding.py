"""Seeded randomness: one independent, named stream per consumer.

Each consumer (wind, each sensor, ...) draws from its own stream derived
from the run's seed and its name, so adding or removing one never shifts the
numbers another one sees, and the same seed always gives the same flight.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    key = zlib.crc32(name.encode("utf-8"))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed), spawn_key=(key,))))
