"""Wind: a steady wind plus seeded turbulence.

Turbulence is first-order Gauss-Markov noise per world axis (the filtered-
noise form of the Dryden model at a fixed length scale): standard deviation
`turbulence`, correlation time `time_constant`. The vertical axis gets half
the horizontal intensity, as near the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WindConfig:
    speed: float = 0.0  # m/s
    direction: float = 0.0  # deg, where the wind blows FROM (meteorological), clockwise from north
    turbulence: float = 0.0  # m/s, 1-sigma gust intensity
    time_constant: float = 2.0  # s

    def __post_init__(self):
        for name in ("speed", "direction", "turbulence", "time_constant"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"wind {name} must be finite, got {value}")
        if self.speed < 0 or self.speed > 40:
            raise ValueError(f"wind speed {self.speed} m/s out of range [0, 40]")
        if self.turbulence < 0 or self.turbulence > 20:
            raise ValueError(f"wind turbulence {self.turbulence} m/s out of range [0, 20]")
        if self.time_constant <= 0:
            raise ValueError(f"wind time constant must be positive, got {self.time_constant}")


class WindModel:
    """Air-mass velocity in NED, advanced in fixed updates of `period` seconds."""

    def __init__(self, config: WindConfig, rng: np.random.Generator, period: float = 0.01):
        self.config = config
        self.period = period
        d = math.radians(config.direction)
        self._steady = (-config.speed * math.cos(d), -config.speed * math.sin(d), 0.0)
        self._a = math.exp(-period / config.time_constant)
        self._b = config.turbulence * math.sqrt(1.0 - self._a * self._a)
        self._rng = rng
        self._gust = [0.0, 0.0, 0.0]
        if config.turbulence > 0:
            start = rng.standard_normal(3) * config.turbulence
            self._gust = [float(start[0]), float(start[1]), 0.5 * float(start[2])]
        self.velocity = np.array([self._steady[i] + self._gust[i] for i in range(3)])

    @property
    def turbulent(self) -> bool:
        return self._b > 0.0

    def update(self) -> np.ndarray:
        if self._b > 0.0:
            n = self._rng.standard_normal(3)
            g = self._gust
            a, b = self._a, self._b
            g[0] = a * g[0] + b * n[0]
            g[1] = a * g[1] + b * n[1]
            g[2] = a * g[2] + 0.5 * b * n[2]
            v = self.velocity
            v[0], v[1], v[2] = self._steady[0] + g[0], self._steady[1] + g[1], self._steady[2] + g[2]
        return self.velocity
