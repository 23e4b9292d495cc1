"""Calibration: fit model parameters and options to measured velocities (``wormopt calibrate``)."""

from wormopt.calibrate.run import calibrate, check, evaluate_target

__all__ = ["calibrate", "check", "evaluate_target"]
