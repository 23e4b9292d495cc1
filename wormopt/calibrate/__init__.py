"""Calibration: fit model parameters and options to measured velocities (``wormopt calibrate``)."""

from wormopt.calibrate.log import LOG_NAME
from wormopt.calibrate.run import calibrate, check, evaluate_target

__all__ = ["LOG_NAME", "calibrate", "check", "evaluate_target"]
