"""Sensors between the world and the robots: localizer and flow probe."""
