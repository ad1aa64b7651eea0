"""The telemetry log (.tlog): every MAVLink frame sent or received, as MAVProxy and QGC write it.

Each record is an 8-byte big-endian timestamp in microseconds since the Unix
epoch, then the frame's bytes; pymavlink's mavlogdump and MAVExplorer read
it. The timestamp is the vehicle's simulated clock put on the Unix epoch
(the wall time the run started plus simulated seconds), so that a log made
at a speed-up replays at simulated speed.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Callable

_STAMP = struct.Struct(">Q")


class TlogWriter:
    def __init__(self, path: str | Path, clock: Callable[[], float]):
        """clock() -> seconds since the Unix epoch for each record."""
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        self._clock = clock
        self.records = 0

    def write(self, frame: bytes) -> None:
        self._file.write(_STAMP.pack(int(self._clock() * 1e6)) + frame)
        self.records += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
