"""The flight log: truth, estimate, setpoints, modes, motor outputs and battery, at a fixed rate.

Columns are plain lists while flying and numpy arrays when read; `save`
writes one .npz that `load` (and `mavquad plot`) read back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

COLUMNS = (
    "time",
    "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw",  # truth, NED / rad
    "est_x", "est_y", "est_z", "est_vx", "est_vy", "est_vz", "est_roll", "est_pitch", "est_yaw",
    "armed", "mode", "landed_state", "thrust_sp",
    "pwm1", "pwm2", "pwm3", "pwm4",
    "rotor1", "rotor2", "rotor3", "rotor4",
    "battery_v", "battery_a", "battery_remaining", "energy_wh", "on_ground", "touchdown_speed",
)


class FlightLog:
    def __init__(self):
        self._rows: list[tuple[float, ...]] = []
        self.events: list[tuple[float, str]] = []  # (time, text): mode changes, failsafes, messages

    def append(self, row: tuple[float, ...]) -> None:
        self._rows.append(row)

    def note(self, time: float, text: str) -> None:
        self.events.append((time, text))

    def __len__(self) -> int:
        return len(self._rows)

    def array(self) -> np.ndarray:
        return np.array(self._rows, dtype=np.float64).reshape(-1, len(COLUMNS))

    def column(self, name: str) -> np.ndarray:
        return self.array()[:, COLUMNS.index(name)]

    def columns(self) -> dict[str, np.ndarray]:
        a = self.array()
        return {name: a[:, i] for i, name in enumerate(COLUMNS)}

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, data=self.array(), columns=np.array(COLUMNS),
                            event_times=np.array([t for t, _ in self.events], dtype=np.float64),
                            event_texts=np.array([e for _, e in self.events], dtype=str))
        return path

    @classmethod
    def load(cls, path: str | Path) -> "FlightLog":
        with np.load(path, allow_pickle=False) as f:
            if tuple(f["columns"]) != COLUMNS:
                raise ValueError(f"{path}: not a mavquad flight log of this version")
            log = cls()
            log._rows = [tuple(r) for r in f["data"]]
            log.events = list(zip(f["event_times"].tolist(), f["event_texts"].tolist()))
        return log
