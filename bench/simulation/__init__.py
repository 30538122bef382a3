"""Simulation studies of the attitude algorithms (seed section 4), run with ``bench simulate``."""
