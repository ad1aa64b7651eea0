"""Commander: arming, flight modes, landed state and failsafes."""
