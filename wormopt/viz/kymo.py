"""Kymographs: segment strain ``l_j / L0 - 1`` over time (x) and segment (y, head at the top).

The standard picture of peristaltic locomotion: a retrograde contraction wave shows as diagonal bands running from
the head down to the tail as time goes on. A strip left of each image marks the active segments (orange).
"""

from __future__ import annotations

import dataclasses
import io
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.gridspec import SubplotSpec  # noqa: E402
from matplotlib.image import AxesImage  # noqa: E402

from wormopt.atomic import write_atomic  # noqa: E402
from wormopt.model import configuration  # noqa: E402
from wormopt.simulator.engine import Trajectory  # noqa: E402

ACTIVE_COLOR = "#e8772e"  # the orange of active segments, here and in the animation
IDLE_COLOR = "#c8c8c8"
MASKED_COLOR = "#6f6f6f"  # unavailable segments (a mask), crossed in the strip
STRAIN_CMAP = "RdBu_r"  # diverging, centred on 0: blue = contracted, red = extended
STRAIN_LABEL = r"strain $l_j / L_0 - 1$"


def strain(traj: Trajectory, L0: float) -> np.ndarray:
    """Segment strain ``l_j / L0 - 1`` [-], (R, N): negative = contracted, positive = extended."""
    return np.asarray(traj.length, dtype=np.float64) / L0 - 1.0


def last_seconds(traj: Trajectory, seconds: float | None) -> Trajectory:
    """The samples of the last ``seconds`` of ``traj`` (time >= time[-1] - seconds), e.g. its steady state;
    all of it for None."""
    if seconds is None:
        return traj
    keep = traj.time >= traj.time[-1] - seconds - 1e-9
    return dataclasses.replace(
        traj, **{f.name: getattr(traj, f.name)[keep] for f in dataclasses.fields(traj) if f.name != "active"}
    )


def strain_limit(trajs: Sequence[Trajectory], L0: float) -> float:
    """Symmetric colour limit [-]: the largest |strain| of all trajectories, rounded up to 0.05 (at least 0.05)."""
    peak = max((float(np.max(np.abs(strain(t, L0)))) for t in trajs if t.length.size), default=0.0)
    return max(0.05, float(np.ceil(peak * 20.0 - 1e-9) / 20.0))


def segment_kinds(active: np.ndarray, masked: np.ndarray | None = None) -> np.ndarray:
    """Per segment (N,) int: 0 idle, 1 active, 2 masked (unavailable)."""
    kinds = np.asarray(active, dtype=bool).astype(np.int64)
    if masked is not None:
        kinds[np.asarray(masked, dtype=bool)] = 2
    return kinds


def draw(
    strip: plt.Axes,
    ax: plt.Axes,
    traj: Trajectory,
    L0: float,
    vmax: float,
    labels: bool = True,
    masked: np.ndarray | None = None,
) -> AxesImage:
    """Draw one kymograph on ``ax`` and the segment strip (active orange, idle grey, ``masked`` (N,) dark and
    crossed) on ``strip``; returns the strain image, whose array is ``strain(traj, L0).T`` (N, R): row j is
    segment j + 1, head first."""
    n = traj.length.shape[1]
    half = 0.5 * (traj.time[1] - traj.time[0]) if traj.time.size > 1 else 0.5
    extent = (traj.time[0] - half, traj.time[-1] + half, n + 0.5, 0.5)  # segment 1 (head) at the top
    image = ax.imshow(
        strain(traj, L0).T,
        cmap=STRAIN_CMAP,
        vmin=-vmax,
        vmax=vmax,
        aspect="auto",
        origin="upper",
        extent=extent,
        interpolation="nearest",  # crisp rows: one row per segment
    )
    ax.set_yticks(range(1, n + 1))
    ax.tick_params(axis="y", left=False, labelleft=False)
    ax.set_xlabel("time (s)")
    kinds = segment_kinds(traj.active, masked)
    strip.imshow(
        kinds.reshape(n, 1).astype(float),
        cmap=ListedColormap([IDLE_COLOR, ACTIVE_COLOR, MASKED_COLOR]),
        vmin=0,
        vmax=2,
        aspect="auto",
        origin="upper",
        extent=(0, 1, n + 0.5, 0.5),
    )
    for j in range(1, n):  # thin separators so that single segments can be counted
        strip.axhline(j + 0.5, color="white", lw=0.8)
    for j in np.flatnonzero(kinds == 2).tolist():
        strip.text(0.5, j + 1, "\u00d7", color="white", ha="center", va="center", fontsize=7)
    strip.set_xticks([])
    strip.set_yticks(range(1, n + 1))
    strip.tick_params(axis="y", labelsize=7, length=2, labelleft=labels)
    if labels:
        strip.set_ylabel("segment (1 = head)")
    for tick, kind in zip(strip.get_yticklabels(), kinds):
        tick.set_color(ACTIVE_COLOR if kind == 1 else "0.35")
        tick.set_fontweight("bold" if kind == 1 else "normal")
    return image


def _panel(fig: plt.Figure, spec: SubplotSpec, traj: Trajectory, L0: float, vmax: float, labels: bool, masked):
    inner = spec.subgridspec(1, 2, width_ratios=[1, 28], wspace=0.03)
    strip = fig.add_subplot(inner[0, 0])
    ax = fig.add_subplot(inner[0, 1], sharey=strip)
    return strip, ax, draw(strip, ax, traj, L0, vmax, labels, masked)


def _save(fig: plt.Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return write_atomic(Path(path), buffer.getvalue())


def kymograph(
    traj: Trajectory, L0: float, path: Path, title: str | None = None, masked: np.ndarray | None = None
) -> Path:
    """Write the kymograph of one trajectory as a PNG at ``path`` (atomically); returns ``path``.

    ``L0`` is the segment rest length [m]; ``title`` defaults to the configuration string; ``masked`` (N,) bool
    marks unavailable segments in the strip (the simulator's ``masked``).
    """
    fig = plt.figure(figsize=(6.4, 3.4))
    grid = fig.add_gridspec(1, 1)
    _, ax, image = _panel(fig, grid[0, 0], traj, L0, strain_limit([traj], L0), True, masked)
    ax.set_title(title if title is not None else f"Segment strain, configuration {configuration.format(traj.active)}")
    bar = fig.colorbar(image, ax=fig.axes, fraction=0.05, pad=0.02)
    bar.set_label(STRAIN_LABEL)
    return _save(fig, path)


Panel = tuple[str, Trajectory] | tuple[str, Trajectory, np.ndarray | None]


def kymographs(panels: Sequence[Panel], L0: float, path: Path, cols: int = 3, seconds: float | None = None) -> Path:
    """Small multiples of kymographs with one shared colour scale, titled by their labels, as a PNG at ``path``.

    ``panels`` is a list of (label, trajectory) or (label, trajectory, masked (N,) bool), drawn row by row;
    ``cols`` panels per row at most; ``seconds`` shows only the last seconds of each trajectory (its steady
    state), None all of it.
    """
    if not panels:
        raise ValueError("kymographs needs at least one panel")
    masks = [panel[2] if len(panel) > 2 else None for panel in panels]
    shown = [(panel[0], last_seconds(panel[1], seconds)) for panel in panels]
    cols = max(1, min(cols, len(shown)))
    rows = -(-len(shown) // cols)
    vmax = strain_limit([t for _, t in shown], L0)
    fig = plt.figure(figsize=(3.3 * cols + 0.8, 2.5 * rows))
    grid = fig.add_gridspec(rows, cols, hspace=0.55, wspace=0.12)
    images = []
    for k, ((label, traj), masked) in enumerate(zip(shown, masks)):
        _, ax, image = _panel(fig, grid[k // cols, k % cols], traj, L0, vmax, k % cols == 0, masked)
        ax.set_title(f"{label}\n{configuration.format(traj.active)}", fontsize=9, family="monospace")
        ax.tick_params(labelsize=7)
        ax.xaxis.label.set_size(8)
        if k + cols < len(shown):  # a panel below shares the time axis label
            ax.set_xlabel("")
        images.append(image)
    bar = fig.colorbar(images[0], ax=fig.axes, fraction=0.03, pad=0.02, aspect=30)
    bar.set_label(STRAIN_LABEL)
    return _save(fig, path)
