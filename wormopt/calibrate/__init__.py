"""Calibration: fit model parameters and options to measured velocities (``wormopt calibrate``)."""

from wormopt.calibrate.run import calibrate

__all__ = ["calibrate"]
