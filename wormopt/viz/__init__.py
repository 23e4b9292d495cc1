"""Pictures of the gait: kymographs of segment strain and animations of the worm crawling.

Sits below runs and report (imports model and simulator only); every file is written atomically. Typical use::

    traj, steady = Simulator(model, masked).trajectory(active)
    kymograph(traj, model.dynamics.L0, run_dir / "kymograph.png", masked=masked)
    try:
        animate(traj, model.dynamics.L0, run_dir / "trajectory.mp4", run_dir / "trajectory.gif", masked=masked)
    except AnimationError as err:  # one line; err.written lists what was written all the same
        warn(str(err))
    kymographs([("5 actuators", traj5), ("7 actuators", traj7)], model.dynamics.L0, out / "kymographs.png")
"""

from wormopt.viz.animation import AnimationError, animate
from wormopt.viz.kymo import kymograph, kymographs, last_seconds, strain

__all__ = ["AnimationError", "animate", "kymograph", "kymographs", "last_seconds", "strain"]
