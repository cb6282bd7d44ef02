"""Running one scenario: the world it builds, the control loop, the run directory."""
