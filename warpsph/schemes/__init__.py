"""Pressure schemes on the shared core: each supplies its pressure and the accelerations of a step."""
