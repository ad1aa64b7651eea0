"""The MAVLink layer: a Simulation as a PX4-personality MAVLink vehicle on UDP/TCP links.

Entry points: `MavlinkVehicle` (vehicle.py) with `VehicleConfig`, links from
`transport.parse_link` / `transport.open_link`; `mavquad run` (mavquad/run.py)
builds all of it from the command line.
"""
