"""Test-side access to the scripted-flight steps (they live in mavquad.scenario)."""

from mavquad.scenario import global_point, logged, ready_vehicle, rms, take_off, wait_disarmed  # noqa: F401
