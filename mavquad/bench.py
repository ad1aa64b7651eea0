"""`mavquad bench`: the simulator's speed, measured in one run so that ratios compare.

Machines are shared and noisy: each figure is the best of a few repeats.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

from .analysis.trim import hover_trim
from .geo import Home
from .plant.frame import Frame
from .plant.plant import Plant
from .plant.sensors import SensorSuite

RATE = 1000.0


def _hovering_plant(frame: Frame) -> Plant:
    trim = hover_trim(frame)
    plant = Plant(frame, rate=RATE, position=(0.0, 0.0, -50.0), rotor_speed=trim.rotor_speed)
    plant.set_pwm([trim.pwm] * plant.n_rotors)
    return plant


def _best_of(fn, repeats: int = 3) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def plant_step_seconds(frame: Frame, steps: int) -> float:
    """Wall seconds per physics step, the plant alone, one step per call (the lock-step pattern)."""
    plant = _hovering_plant(frame)
    plant.step(1)  # compile / load the cached kernel outside the timing

    def run():
        for _ in range(steps):
            plant.step(1)

    return _best_of(run) / steps


def plant_with_sensors_seconds(frame: Frame, steps: int) -> float:
    plant = _hovering_plant(frame)
    sensors = SensorSuite(frame, plant, Home(), seed=1)
    plant.step(1)
    sensors.poll(plant)

    def run():
        for _ in range(steps):
            plant.step(1)
            sensors.poll(plant)

    return _best_of(run) / steps


_INTERPRETED = """
import time
from mavquad.bench import _hovering_plant
from mavquad.plant.frame import load_frame
plant = _hovering_plant(load_frame({frame!r}))
t0 = time.perf_counter()
for _ in range({steps}):
    plant.step(1)
print((time.perf_counter() - t0) / {steps})
"""


def interpreted_step_seconds(frame_name: str, steps: int = 300) -> float | None:
    """The same kernel with numba's JIT disabled: what plain Python floats would cost."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    code = _INTERPRETED.format(frame=frame_name, steps=steps)
    try:
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                             timeout=120, check=True)
        return float(out.stdout.strip().splitlines()[-1])
    except (subprocess.SubprocessError, ValueError, IndexError):
        return None


def run_benchmarks(frame: Frame, seconds: float = 20.0) -> None:
    steps = max(1000, int(seconds * RATE))
    print(f"mavquad bench: frame {frame.name}, physics {RATE:.0f} Hz RK4, {steps} steps per figure, best of 3")
    t_plant = plant_step_seconds(frame, steps)
    print(f"  plant step (compiled kernel)      {t_plant * 1e6:8.2f} us/step   real-time factor {1 / (t_plant * RATE):8.1f}x")
    t_sens = plant_with_sensors_seconds(frame, steps)
    print(f"  plant + sensors (IMU 500 Hz, ...) {t_sens * 1e6:8.2f} us/step   real-time factor {1 / (t_sens * RATE):8.1f}x")
    t_py = interpreted_step_seconds(frame.name)
    if t_py is not None:
        print(f"  plant step, interpreted (no JIT)  {t_py * 1e6:8.2f} us/step   real-time factor {1 / (t_py * RATE):8.1f}x"
              f"   (compiled is {t_py / t_plant:.0f}x faster)")
