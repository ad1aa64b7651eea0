"""Navigation: where the vehicle may fly and where the pilot and the mission want it."""
