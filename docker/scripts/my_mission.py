"""An example of your own script run against the vehicle container (see docker/compose.yaml).

It uses mavquad's ground_scripts helpers; any MAVSDK or pymavlink script works the same way:
connect with udpout://vehicle:14580 (the vehicle answers whoever talks to that port).
"""

import sys

from ground_scripts import takeoff_land

if __name__ == "__main__":
    sys.exit(takeoff_land.main(sys.argv[1:]))
