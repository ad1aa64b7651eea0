"""Pacing simulated time against the wall clock at a speed-up.

At a speed-up X, simulated time t is due at wall time anchor + (t - t_anchor) / X.
When the simulation falls behind by more than `max_lag` of wall time (the
machine is slower than X, or the process was stopped), the anchor moves up
to now: the lost time is given up rather than raced through afterwards.
With no speed-up (`max`) everything is due at once.

`ratio` is the achieved speed (simulated seconds per wall second) over the
last `window` wall seconds: the value the firmware's liveness timeouts are
scaled with.
"""

from __future__ import annotations

import math

MAX_SPEED_GUESS = 50.0  # simulated s per wall s assumed at `max` before the first measurement


class Pacer:
    def __init__(self, speedup: float | None, wall_now: float, sim_now: float = 0.0, max_lag: float = 0.25,
                 window: float = 1.0):
        """speedup: simulated seconds per wall second, or None for as fast as possible."""
        if speedup is not None and not (math.isfinite(speedup) and speedup > 0):
            raise ValueError(f"speed-up must be a positive number, got {speedup}")
        self.speedup = speedup
        self.max_lag = max_lag
        self.window = window
        self._wall0, self._sim0 = wall_now, sim_now
        self._win_wall, self._win_sim = wall_now, sim_now
        # Until measured, `max` is guessed fast: a high guess only delays loss detection a little.
        self.ratio = speedup if speedup is not None else MAX_SPEED_GUESS

    def due(self, wall_now: float) -> float:
        """The simulated time that should have been reached by `wall_now` (inf at `max`)."""
        if self.speedup is None:
            return math.inf
        return self._sim0 + (wall_now - self._wall0) * self.speedup

    def wait(self, sim_time: float, wall_now: float) -> float:
        """Wall seconds until `sim_time` is due (0 if it already is)."""
        if self.speedup is None:
            return 0.0
        return max(0.0, self._wall0 + (sim_time - self._sim0) / self.speedup - wall_now)

    def observe(self, sim_now: float, wall_now: float) -> None:
        """Record progress: re-anchor when far behind, and update the achieved ratio."""
        if self.speedup is not None and (self.due(wall_now) - sim_now) / self.speedup > self.max_lag:
            self._wall0, self._sim0 = wall_now, sim_now
        span = wall_now - self._win_wall
        if span >= self.window:
            self.ratio = (sim_now - self._win_sim) / span
            self._win_wall, self._win_sim = wall_now, sim_now

    def liveness_scale(self) -> float:
        """The speed factor for timeouts that guard wall-clock clients.

        Overestimating it only makes a loss be noticed a little late, while
        underestimating it fires a failsafe on a client that is fine: so the
        measured ratio gets a 25 % margin, never above the requested speed-up.
        """
        scale = max(1.0, 1.25 * self.ratio)
        return min(scale, self.speedup) if self.speedup is not None else scale
