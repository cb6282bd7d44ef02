"""Simulators of the robots' bodies in the flow: kinematic and PyBullet."""
