"""MAVSDK ground-station scripts (native `mavsdk` 4.x API) that fly a PX4-personality vehicle over MAVLink.

Each is `python -m ground_scripts.NAME [--connect URL] [options]`: it prints
what it measured from telemetry and exits 0 when the flight met its goal, 1
when it did not (or the vehicle could not be reached), 2 on bad arguments.
"""
