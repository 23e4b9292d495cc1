"""Time the pictures of a default simulate run: ``python bench/bench_pictures.py [CONFIG] [REPEATS]``.

Simulates CONFIG (default full activation) with the default model (10 gait cycles recorded at 100 Hz), then draws
the MP4's frames alone (no encoding) and writes the kymograph, the MP4 and the GIF, each REPEATS times (default 3)
into a temporary folder, and prints the median wall time and CPU time (this process plus ffmpeg) of each. Pin it
to one core with ``taskset -c 0`` to measure one core.
"""

from __future__ import annotations

import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

from wormopt.model import configuration
from wormopt.model.params import WormModel
from wormopt.simulator.engine import Simulator
from wormopt.viz import animate, kymograph
from wormopt.viz.animation import frame_rows, frames


def _cpu() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main(argv: list[str]) -> None:
    model = WormModel()
    config = argv[0] if argv else "X" * model.n
    repeats = int(argv[1]) if len(argv) > 1 else 3
    traj, _ = Simulator(model).trajectory(configuration.parse(config, model.n))
    L0 = model.dynamics.L0
    rows = frame_rows(traj.time, fps=50.0, speed=0.5)
    jobs = {
        "frames only": lambda out: sum(1 for _ in frames(traj, L0, rows, 960, 240, 0.75)),
        "kymograph.png": lambda out: kymograph(traj, L0, out / "kymograph.png"),
        "trajectory.mp4": lambda out: animate(traj, L0, out / "trajectory.mp4", None),
        "trajectory.gif": lambda out: animate(traj, L0, None, out / "trajectory.gif"),
    }
    print(f"configuration {config}: {traj.time.size} samples over {traj.time[-1]:.2f} s; median of {repeats}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for name, job in jobs.items():
            walls, cpus = [], []
            for _ in range(repeats):
                wall, cpu = time.perf_counter(), _cpu()
                job(out)
                walls.append(time.perf_counter() - wall)
                cpus.append(_cpu() - cpu)
            size = f"{(out / name).stat().st_size / 1e6:6.2f} MB" if (out / name).is_file() else f"{rows.size} frames"
            print(f"{name:15s} wall {statistics.median(walls):6.2f} s   cpu {statistics.median(cpus):6.2f} s   {size}")


if __name__ == "__main__":
    main(sys.argv[1:])
