"""Calibration: fit model parameters and options to measured velocities (``wormopt calibrate``)."""

from wormopt.calibrate.fit import calibrate, check, evaluate_target
from wormopt.calibrate.log import LOG_NAME

__all__ = ["LOG_NAME", "calibrate", "check", "evaluate_target"]
