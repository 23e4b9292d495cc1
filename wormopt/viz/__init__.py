"""Pictures of the gait: kymographs of segment strain and animations of the worm crawling.

Sits below runs and report: it reads a :class:`wormopt.simulator.engine.Trajectory` and writes files atomically.
"""

from wormopt.viz.animation import animate
from wormopt.viz.files import AnimationError
from wormopt.viz.kymo import kymograph, kymographs, strain

__all__ = ["AnimationError", "animate", "kymograph", "kymographs", "strain"]
