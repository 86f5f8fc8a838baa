"""Measurements and calibrations behind docs/results.md and docs/physics.md."""
