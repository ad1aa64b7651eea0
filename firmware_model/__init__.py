"""An embedded-style autopilot: sensor samples in, PWM out, on simulated time only."""
